//! The `flutter` job: a structure with an aerodynamic model (state-space eigenvalues, or p-k
//! on the model's exact response) or with sampled data (p-k on the samples), over velocities,
//! densities and Mach numbers: one analysis per (Mach, density).

use std::cell::Cell;

use crate::numerics::aeroelastic::analysis::{analyse, FlutterCase};
use crate::numerics::aeroelastic::crossings::Condition;
use crate::numerics::aeroelastic::flutter_state_space::StateSpaceFlutter;
use crate::numerics::aeroelastic::k_interpolation::SampledForces;
use crate::numerics::aeroelastic::pk::{Forces, PkFlutter, MAX_ITERATIONS};
use crate::numerics::aeroelastic::root_tracking::RootSolver;
use crate::numerics::aeroelastic::{Structure, StructureInput};
use crate::numerics::jobs::aeroelastic::aerodynamic_instance;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::monitor::CancelOnly;
use crate::numerics::{Error, FrequencyData, FrequencyUnit, Model, Monitor};

/// A sampled Mach and a requested one are the same when closer than this.
const MACH_MATCH: f64 = 1e-9;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlutterMethod {
    StateSpace,
    Pk,
}

impl FlutterMethod {
    pub fn as_str(self) -> &'static str {
        match self {
            FlutterMethod::StateSpace => "state_space",
            FlutterMethod::Pk => "pk",
        }
    }
}

/// The resolved options of a flutter job.
#[derive(Debug, Clone)]
pub struct FlutterJob {
    pub structure: StructureInput,
    pub reference_length: f64,
    pub densities: Vec<f64>,
    /// positive, increasing
    pub velocities: Vec<f64>,
    /// empty for a non-parametric input
    pub machs: Vec<f64>,
    pub method: FlutterMethod,
    /// p-k convergence in k, relative
    pub tolerance: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FlutterAnalysis {
    pub method: FlutterMethod,
    /// Mach-major, then density
    pub cases: Vec<FlutterCase>,
    pub warnings: Vec<String>,
}

/// The analysis of a stored aerodynamic model.
pub fn flutter_model(
    model: &Model,
    job: &FlutterJob,
    monitor: &dyn Monitor,
) -> Result<FlutterAnalysis, Error> {
    crate::numerics::threads::sequential_kernels();
    let machs = mach_list(&job.machs);
    let mut cases = Vec::new();
    let mut warnings = Vec::new();
    for (m, mach) in machs.iter().enumerate() {
        let aero = aerodynamic_instance(model, *mach)?;
        let ss = &aero.state_space;
        let structure = Structure::new(job.structure.clone(), ss.n_outputs(), ss.n_inputs())?;
        let run = |solver: &dyn RootSolver, cases: &mut Vec<FlutterCase>| {
            run_densities(
                solver,
                &structure,
                job,
                *mach,
                (m, machs.len()),
                monitor,
                cases,
            )
        };
        match job.method {
            FlutterMethod::StateSpace => {
                let solver = StateSpaceFlutter {
                    structure: &structure,
                    aero: ss,
                    reference_length: job.reference_length,
                };
                run(&solver, &mut cases)?;
            }
            FlutterMethod::Pk => {
                let forces = Forces::Model {
                    evaluator: Evaluator::from_state_space(ss),
                    n_s: structure.size(),
                    row_scale: structure.output_scale.clone(),
                };
                let solver = pk_solver(&structure, forces, job);
                run(&solver, &mut cases)?;
                warn_unconverged(&solver, *mach, &mut warnings);
            }
        }
    }
    Ok(FlutterAnalysis {
        method: job.method,
        cases,
        warnings,
    })
}

/// The p-k analysis of sampled data in reduced frequency.
pub fn flutter_data(
    data: &FrequencyData,
    job: &FlutterJob,
    monitor: &dyn Monitor,
) -> Result<FlutterAnalysis, Error> {
    crate::numerics::threads::sequential_kernels();
    if job.method == FlutterMethod::StateSpace {
        return Err(Error::option(
            "method",
            "\"state_space\" needs a model: give a model_id, or use \"pk\" on a dataset",
        ));
    }
    if data.unit != FrequencyUnit::Reduced {
        return Err(Error::option(
            "dataset_id",
            "is not in reduced frequency: the p-k method reads generalized aerodynamic forces \
             Q(ik) sampled at reduced frequencies k = ωb/V (frequency_unit \"reduced\")",
        ));
    }
    let machs = mach_list(&job.machs);
    let mut cases = Vec::new();
    let mut warnings = Vec::new();
    for (m, mach) in machs.iter().enumerate() {
        let sample = sample_at(data, *mach)?;
        let structure = Structure::new(job.structure.clone(), data.n_outputs(), data.n_inputs())?;
        let n_s = structure.size();
        let forces = SampledForces::new(
            &data.frequencies,
            &sample.values,
            n_s,
            n_s,
            &structure.output_scale,
        )?;
        let solver = pk_solver(&structure, Forces::Sampled(forces), job);
        run_densities(
            &solver,
            &structure,
            job,
            *mach,
            (m, machs.len()),
            monitor,
            &mut cases,
        )?;
        warn_unconverged(&solver, *mach, &mut warnings);
        warn_extrapolated(&cases, &data.frequencies, &mut warnings);
    }
    Ok(FlutterAnalysis {
        method: job.method,
        cases,
        warnings,
    })
}

fn mach_list(machs: &[f64]) -> Vec<Option<f64>> {
    if machs.is_empty() {
        vec![None]
    } else {
        machs.iter().map(|m| Some(*m)).collect()
    }
}

fn sample_at(data: &FrequencyData, mach: Option<f64>) -> Result<&crate::numerics::Sample, Error> {
    match (mach, data.is_parametric()) {
        (None, false) => Ok(&data.samples[0]),
        (None, true) => Err(Error::option(
            "mach",
            "is required for a parametric dataset: give one of its Mach numbers",
        )),
        (Some(_), false) => Err(Error::option(
            "mach",
            "this dataset is not parametric: omit `mach`",
        )),
        (Some(m), true) => data
            .samples
            .iter()
            .find(|s| s.mach.is_some_and(|x| (x - m).abs() <= MACH_MATCH))
            .ok_or_else(|| {
                Error::option(
                    "mach",
                    format!(
                        "{m} is not one of the dataset's Mach numbers: the p-k method reads the \
                         samples themselves (realize a parametric model and use \
                         \"state_space\" for other Mach numbers)"
                    ),
                )
            }),
    }
}

fn pk_solver<'a>(structure: &'a Structure, forces: Forces, job: &FlutterJob) -> PkFlutter<'a> {
    PkFlutter {
        structure,
        forces,
        reference_length: job.reference_length,
        tolerance: job.tolerance,
        unconverged: Cell::new(0),
    }
}

fn run_densities(
    solver: &dyn RootSolver,
    structure: &Structure,
    job: &FlutterJob,
    mach: Option<f64>,
    (m, n_m): (usize, usize),
    monitor: &dyn Monitor,
    cases: &mut Vec<FlutterCase>,
) -> Result<(), Error> {
    for (d, density) in job.densities.iter().enumerate() {
        let done = (m * job.densities.len() + d) as f64 / (n_m * job.densities.len()) as f64;
        crate::numerics::monitor::checkpoint(monitor, done)?;
        let condition = Condition {
            density: *density,
            mach,
            reference_length: job.reference_length,
        };
        cases.push(analyse(
            solver,
            structure,
            &job.velocities,
            &condition,
            &CancelOnly(monitor),
        )?);
    }
    Ok(())
}

fn warn_unconverged(solver: &PkFlutter<'_>, mach: Option<f64>, warnings: &mut Vec<String>) {
    let n = solver.unconverged.get();
    if n > 0 {
        let at = mach.map_or(String::new(), |m| format!(" at Mach {m}"));
        warnings.push(format!(
            "{n} p-k iterations{at} stopped after {MAX_ITERATIONS} steps without converging \
             in k; their last root is reported"
        ));
    }
}

fn warn_extrapolated(cases: &[FlutterCase], k: &[f64], warnings: &mut Vec<String>) {
    let top = k.last().copied().unwrap_or(0.0);
    let beyond = cases
        .iter()
        .flat_map(|c| &c.modes)
        .flat_map(|m| &m.reduced_frequency)
        .any(|x| *x > top);
    if beyond {
        let note = format!(
            "some roots have reduced frequencies above the highest sampled k = {top}: their \
             forces are extrapolated linearly"
        );
        if !warnings.contains(&note) {
            warnings.push(note);
        }
    }
}
