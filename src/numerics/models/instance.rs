//! One realization of a model in one form (at one Mach for a parametric model), ready to be
//! served: its matrices, its poles and a fast evaluator built once.

use faer::{c64, Mat};

use crate::numerics::models::data::FrequencyUnit;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::poles::descriptor_poles;
use crate::numerics::models::stability::is_stable;
use crate::numerics::models::state_space::{Form, StateSpace, TimeDomain};
use crate::numerics::Error;

pub struct Instance {
    pub mach: Option<f64>,
    pub form: Form,
    pub time: TimeDomain,
    pub unit: FrequencyUnit,
    pub state_space: StateSpace,
    /// every finite pole, with multiplicity
    pub poles: Vec<c64>,
    evaluator: Evaluator,
}

impl Instance {
    pub fn new(
        state_space: StateSpace,
        form: Form,
        time: TimeDomain,
        unit: FrequencyUnit,
        mach: Option<f64>,
    ) -> Result<Instance, Error> {
        let poles = descriptor_poles(&state_space)?;
        Ok(Instance {
            mach,
            form,
            time,
            unit,
            evaluator: Evaluator::from_state_space(&state_space),
            state_space,
            poles,
        })
    }

    /// Bytes of its matrices, poles and evaluator (what caching it costs).
    pub fn heap_bytes(&self) -> u64 {
        self.state_space.heap_bytes()
            + (self.poles.len() * std::mem::size_of::<c64>()) as u64
            + self.evaluator.heap_bytes()
    }

    /// Continuous time: every pole in the open left half plane; discrete: inside the unit circle.
    pub fn stable(&self) -> bool {
        match self.time {
            TimeDomain::Continuous => is_stable(&self.poles),
            TimeDomain::Discrete { .. } => self.poles.iter().all(|p| p.norm() < 1.0),
        }
    }

    /// H at the angular frequency ω (rad/s, or reduced) of the model's variable: s = iω, or
    /// z = e^{iωh} for a discrete-time model.
    pub fn response_at(&self, omega: f64) -> Result<Mat<c64>, Error> {
        let point = match self.time {
            TimeDomain::Continuous => c64::new(0.0, omega),
            TimeDomain::Discrete { sampling_time } => {
                c64::new((omega * sampling_time).cos(), (omega * sampling_time).sin())
            }
        };
        self.evaluator.eval(point)
    }
}
