//! Models as the contract stores them: an engine `Model` with its names and quality, in a
//! serde form that round-trips exactly (dimensions explicit, so empty matrices survive), and the
//! one call that turns a stored model into a servable instance.

use faer::{c64, Mat};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::contract::dataset::Dataset;
use crate::contract::instance::Instance;
use crate::contract::lfr::LfrModel;
use crate::contract::lpv::{LpvContext, LpvModel};
use crate::contract::options::{parse_realize_options, resolved_options_json, RealizeOptions};
use crate::contract::quality::quality_json;
use crate::contract::Problem;
use crate::numerics::jobs::{self, RealizeJob};
use crate::numerics::model::Parametric;
use crate::numerics::models::pole_residue::{PoleResidue, RealTerm};
use crate::numerics::models::scaling::Scaling;
use crate::numerics::models::state_space::{Descriptor, TimeDomain};
use crate::numerics::parametric::lfr::lfr;
use crate::numerics::parametric::lpv::Lpv;
use crate::numerics::parametric::{Method, ParametricModel};
use crate::numerics::{self, Form, FrequencyUnit, LinearModel, Model, Monitor, StateSpace};

/// What a model is called and what its inputs and outputs are called.
#[derive(Debug, Clone, Default)]
pub struct Names {
    pub name: String,
    pub inputs: Option<Vec<String>>,
    pub outputs: Option<Vec<String>>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StoredModel {
    pub name: String,
    pub time: String,
    pub sampling_time: Option<f64>,
    pub frequency_unit: String,
    pub inputs: Option<Vec<String>>,
    pub outputs: Option<Vec<String>>,
    /// the form the model was built in
    pub form: String,
    pub quality: Option<Value>,
    pub realizations: Realizations,
}

// one value per stored model: the size difference of the variants costs nothing worth boxing
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Realizations {
    StateSpace {
        ode: Option<MatrixSet>,
        descriptor: Option<MatrixSet>,
    },
    Parametric(Box<ParametricSet>),
}

/// A state space as stored: dimensions explicit so that empty matrices round-trip.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MatrixSet {
    pub n_states: usize,
    pub n_outputs: usize,
    pub n_inputs: usize,
    pub e: Option<Vec<f64>>,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub c: Vec<f64>,
    pub d: Vec<f64>,
    pub d1: Option<Vec<f64>>,
    pub d2: Option<Vec<f64>>,
}

fn flat(m: &Mat<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| m[(i, j)])
        .collect()
}

fn unflat(values: &[f64], rows: usize, cols: usize) -> Result<Mat<f64>, Problem> {
    if values.len() != rows * cols {
        return Err(Problem::new(
            500,
            "corrupt model",
            "stored matrix has the wrong size",
        ));
    }
    Ok(Mat::from_fn(rows, cols, |i, j| values[i * cols + j]))
}

impl MatrixSet {
    pub fn from_state_space(ss: &StateSpace) -> Self {
        MatrixSet {
            n_states: ss.order(),
            n_outputs: ss.n_outputs(),
            n_inputs: ss.n_inputs(),
            e: ss.e.as_ref().map(flat),
            a: flat(&ss.a),
            b: flat(&ss.b),
            c: flat(&ss.c),
            d: flat(&ss.d),
            d1: ss.d1.as_ref().map(flat),
            d2: ss.d2.as_ref().map(flat),
        }
    }

    pub fn to_state_space(&self) -> Result<StateSpace, Problem> {
        let (n, p, m) = (self.n_states, self.n_outputs, self.n_inputs);
        let optional = |v: &Option<Vec<f64>>, r, c| v.as_ref().map(|v| unflat(v, r, c)).transpose();
        Ok(StateSpace {
            e: optional(&self.e, n, n)?,
            a: unflat(&self.a, n, n)?,
            b: unflat(&self.b, n, m)?,
            c: unflat(&self.c, p, n)?,
            d: unflat(&self.d, p, m)?,
            d1: optional(&self.d1, p, m)?,
            d2: optional(&self.d2, p, m)?,
        })
    }
}

/// Runs a `realize` job on a validated dataset: the engine's entry point, then the stored form.
pub fn run_realize(
    dataset: &Dataset,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<StoredModel, numerics::Error> {
    let model = jobs::realize(&dataset.data, options, monitor)?;
    StoredModel::from_model(
        &model,
        Names {
            name: dataset.name.clone(),
            inputs: dataset.inputs.clone(),
            outputs: dataset.outputs.clone(),
        },
    )
}

impl StoredModel {
    /// The stored form of an engine model.
    /// A model a job made from this one (reduced, discretized): its channel names, and its
    /// name with what was done in parentheses.
    pub fn derived(&self, made: &Model, what: &str) -> Result<StoredModel, numerics::Error> {
        StoredModel::from_model(
            made,
            Names {
                name: format!("{} ({what})", self.name()),
                inputs: self.inputs.clone(),
                outputs: self.outputs.clone(),
            },
        )
    }

    pub fn from_model(model: &Model, names: Names) -> Result<StoredModel, numerics::Error> {
        let realizations = match model {
            Model::Linear(m) => Realizations::StateSpace {
                ode: m.ode.as_ref().map(MatrixSet::from_state_space),
                descriptor: m.descriptor.as_ref().map(MatrixSet::from_state_space),
            },
            Model::Parametric(p) => Realizations::Parametric(Box::new(ParametricSet::from_engine(
                &p.model,
                model.order()?,
            ))),
        };
        Ok(StoredModel {
            name: names.name,
            time: model.time().as_str().to_string(),
            sampling_time: model.time().sampling_time(),
            frequency_unit: model.unit().as_str().to_string(),
            inputs: names.inputs,
            outputs: names.outputs,
            form: model.form().as_str().to_string(),
            quality: model.quality().map(quality_json),
            realizations,
        })
    }

    /// The engine model back from its stored form.
    pub fn to_model(&self) -> Result<Model, Problem> {
        let corrupt = |what: &str| Problem::new(500, "corrupt model", what.to_string());
        let unit = FrequencyUnit::parse(&self.frequency_unit)
            .ok_or_else(|| corrupt("unknown frequency unit"))?;
        let form = parse_form(&self.form).ok_or_else(|| corrupt("unknown form"))?;
        match &self.realizations {
            Realizations::StateSpace { ode, descriptor } => {
                let time = match (self.time.as_str(), self.sampling_time) {
                    ("continuous", _) => TimeDomain::Continuous,
                    ("discrete", Some(h)) => TimeDomain::Discrete { sampling_time: h },
                    _ => return Err(corrupt("unknown time domain")),
                };
                let read = |set: &Option<MatrixSet>| {
                    set.as_ref().map(MatrixSet::to_state_space).transpose()
                };
                Ok(Model::Linear(LinearModel {
                    time,
                    unit,
                    form,
                    ode: read(ode)?,
                    descriptor: read(descriptor)?,
                    quality: None,
                }))
            }
            Realizations::Parametric(set) => Ok(Model::Parametric(Box::new(Parametric {
                unit,
                model: set.to_engine()?,
                quality: None,
            }))),
        }
    }

    /// Validates the body of `POST /v1/models`.
    pub fn import(v: &Value) -> Result<StoredModel, Problem> {
        crate::contract::import::import_model(v)
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn kind(&self) -> &'static str {
        match self.realizations {
            Realizations::StateSpace { .. } => "state_space",
            Realizations::Parametric(_) => "parametric",
        }
    }

    pub fn time(&self) -> &str {
        &self.time
    }

    pub fn sampling_time(&self) -> Option<f64> {
        self.sampling_time
    }

    pub fn frequency_unit(&self) -> &str {
        &self.frequency_unit
    }

    pub fn form(&self) -> &str {
        &self.form
    }

    fn built(&self) -> Option<&MatrixSet> {
        let Realizations::StateSpace { ode, descriptor } = &self.realizations else {
            return None;
        };
        let (first, second) = if self.form == "ode" {
            (ode, descriptor)
        } else {
            (descriptor, ode)
        };
        first.as_ref().or(second.as_ref())
    }

    pub fn order(&self) -> usize {
        match &self.realizations {
            Realizations::Parametric(p) => p.order,
            _ => self.built().map_or(0, |m| m.n_states),
        }
    }

    pub fn n_inputs(&self) -> usize {
        match &self.realizations {
            Realizations::Parametric(p) => p.n_inputs,
            _ => self.built().map_or(0, |m| m.n_inputs),
        }
    }

    pub fn n_outputs(&self) -> usize {
        match &self.realizations {
            Realizations::Parametric(p) => p.n_outputs,
            _ => self.built().map_or(0, |m| m.n_outputs),
        }
    }

    pub fn mach_range(&self) -> Option<[f64; 2]> {
        match &self.realizations {
            Realizations::Parametric(p) => Some([p.mach[0], p.mach[p.mach.len() - 1]]),
            _ => None,
        }
    }

    pub fn quality_json(&self) -> Option<Value> {
        self.quality.clone()
    }

    /// The stored LPV coefficients and the training Mach range; a 404 naming what the model
    /// is for any other model (`what`: the endpoint's body, e.g. "coefficient matrices").
    fn lpv_set(&self, model_id: &str, what: &str) -> Result<(&LpvSet, [f64; 2]), Problem> {
        let not_lpv = |kind: String| {
            Problem::not_found(format!(
                "model {model_id} is {kind}, not an LPV model: {what} exist for the models of \
                 a realize job with \"parametric\": {{\"method\": \"lpv\"}}"
            ))
        };
        let Realizations::Parametric(set) = &self.realizations else {
            return Err(not_lpv("a state-space model".into()));
        };
        let Some(lpv) = &set.lpv else {
            return Err(not_lpv(format!("a parametric model ({})", set.method)));
        };
        Ok((lpv, [set.mach[0], set.mach[set.mach.len() - 1]]))
    }

    /// The coefficient matrices of an LPV model (`GET /v1/models/{id}/lpv`).
    pub fn lpv(&self, model_id: &str) -> Result<LpvModel, Problem> {
        let (lpv, range) = self.lpv_set(model_id, "coefficient matrices")?;
        LpvModel::new(
            lpv,
            LpvContext {
                model_id,
                frequency_unit: &self.frequency_unit,
                inputs: self.inputs.clone(),
                outputs: self.outputs.clone(),
                mach_range: range,
            },
        )
    }

    /// An LPV model as a linear fractional representation (`GET /v1/models/{id}/lfr`).
    pub fn lfr(&self, model_id: &str) -> Result<LfrModel, Problem> {
        let (set, _) = self.lpv_set(model_id, "linear fractional representations")?;
        let lpv = set.to_engine()?;
        Ok(LfrModel::new(self.lpv(model_id)?, &lfr(&lpv)))
    }

    /// One realization of this model at `mach` in `form` (default: the built form).
    pub fn instantiate(&self, mach: Option<f64>, form: Option<&str>) -> Result<Instance, Problem> {
        let form = match form {
            None => None,
            Some(text) => Some(parse_form(text).ok_or_else(|| {
                Problem::invalid_field("form", "must be \"ode\" or \"descriptor\"")
            })?),
        };
        let engine = self
            .to_model()?
            .instance(mach, form)
            .map_err(instance_problem)?;
        Ok(Instance {
            engine,
            inputs: self.inputs.clone(),
            outputs: self.outputs.clone(),
            quality: self.quality.clone(),
        })
    }
}

fn parse_form(text: &str) -> Option<Form> {
    match text {
        "ode" => Some(Form::Ode),
        "descriptor" => Some(Form::Descriptor),
        _ => None,
    }
}

/// An option error names the query field; anything else means the model cannot be served.
fn instance_problem(error: numerics::Error) -> Problem {
    match error {
        numerics::Error::InvalidOption { option, message } => {
            Problem::invalid_field(option, message)
        }
        other => Problem::new(422, other.title(), other.to_string()),
    }
}

/// A parametric model as stored: everything its instances need, nothing they recompute.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ParametricSet {
    pub method: String,
    /// resolved options, as recorded on the job
    pub options: Value,
    pub mach: Vec<f64>,
    pub weights: Vec<f64>,
    pub omegas: Vec<f64>,
    pub scale: f64,
    pub n_outputs: usize,
    pub n_inputs: usize,
    /// training data per Mach, [k][i][j] flattened
    pub samples_re: Vec<Vec<f64>>,
    pub samples_im: Vec<Vec<f64>>,
    /// projected local realizations (global basis), in s/scale
    pub local: Vec<MatrixSet>,
    pub singular_values: Vec<f64>,
    /// the order of the built form at the middle training Mach
    pub order: usize,
    /// poles kept at every Mach (global basis)
    #[serde(default)]
    pub pole_count: Option<usize>,
    /// the factors H = diag(outputs)·H′·diag(inputs) the local realizations are built in
    /// (global basis; absent in models stored before it, which used the data's units)
    #[serde(default)]
    pub output_scaling: Option<Vec<f64>>,
    #[serde(default)]
    pub input_scaling: Option<Vec<f64>>,
    /// every training Mach's minimum-state model (common poles): A = diag(−bⱼ) and B = E the
    /// same at every Mach, in the data's variable
    #[serde(default)]
    pub local_ode: Vec<MatrixSet>,
    /// the coefficient matrices of an LPV model
    #[serde(default)]
    pub lpv: Option<LpvSet>,
}

/// An LPV model as stored (`numerics::parametric::lpv::Lpv`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LpvSet {
    pub degree: usize,
    pub centre: f64,
    pub half_width: f64,
    pub real_modes: usize,
    /// the coefficients of T₀(x), …, T_degree(x)
    pub terms: Vec<MatrixSet>,
    /// every training Mach's local model
    pub local: Vec<MatrixSet>,
}

impl LpvSet {
    fn from_engine(lpv: &Lpv) -> Self {
        let sets = |models: &[StateSpace]| models.iter().map(MatrixSet::from_state_space).collect();
        LpvSet {
            degree: lpv.degree,
            centre: lpv.centre,
            half_width: lpv.half_width,
            real_modes: lpv.real_modes,
            terms: sets(&lpv.terms),
            local: sets(&lpv.local),
        }
    }

    fn to_engine(&self) -> Result<Lpv, Problem> {
        let read = |sets: &[MatrixSet]| {
            sets.iter()
                .map(MatrixSet::to_state_space)
                .collect::<Result<Vec<_>, _>>()
        };
        let terms = read(&self.terms)?;
        let consistent = terms.len() == self.degree + 1
            && terms.iter().all(|t| t.d1.is_some() && t.d2.is_some())
            && self.half_width > 0.0
            && self.half_width.is_finite()
            && self.centre.is_finite();
        if !consistent {
            return Err(Problem::new(
                500,
                "corrupt model",
                "stored LPV coefficients",
            ));
        }
        Ok(Lpv {
            degree: self.degree,
            centre: self.centre,
            half_width: self.half_width,
            real_modes: self.real_modes,
            terms,
            local: read(&self.local)?,
        })
    }
}

impl ParametricSet {
    fn from_engine(model: &ParametricModel, order: usize) -> Self {
        let flatten = |part: fn(&c64) -> f64| -> Vec<Vec<f64>> {
            model
                .samples
                .iter()
                .map(|values| {
                    values
                        .iter()
                        .flat_map(|m| {
                            (0..m.nrows())
                                .flat_map(move |i| (0..m.ncols()).map(move |j| part(&m[(i, j)])))
                        })
                        .collect()
                })
                .collect()
        };
        let local = model
            .local
            .iter()
            .map(|d| {
                MatrixSet::from_state_space(&StateSpace {
                    e: Some(d.e.clone()),
                    a: d.a.clone(),
                    b: d.b.clone(),
                    c: d.c.clone(),
                    d: Mat::zeros(d.c.nrows(), d.b.ncols()),
                    d1: None,
                    d2: None,
                })
            })
            .collect();
        ParametricSet {
            method: method_name(model.method).to_string(),
            options: resolved_options_json(&RealizeJob {
                options: model.options.clone(),
                parametric: Some(model.method),
                compare: None,
            }),
            mach: model.mach.clone(),
            weights: model.weights.clone(),
            omegas: model.omegas.clone(),
            scale: model.scale,
            n_outputs: model.n_outputs(),
            n_inputs: model.n_inputs(),
            samples_re: flatten(|z| z.re),
            samples_im: flatten(|z| z.im),
            local,
            singular_values: model.singular_values.clone(),
            order,
            pole_count: model.pole_count,
            output_scaling: model.units.as_ref().map(|u| u.outputs.clone()),
            input_scaling: model.units.as_ref().map(|u| u.inputs.clone()),
            local_ode: model
                .local_ode
                .iter()
                .map(|pr| MatrixSet::from_state_space(&pr.to_state_space()))
                .collect(),
            lpv: model.lpv.as_ref().map(LpvSet::from_engine),
        }
    }

    /// The stored scaling, checked against the model's sizes.
    fn units(&self) -> Result<Option<Scaling>, Problem> {
        match (&self.output_scaling, &self.input_scaling) {
            (None, None) => Ok(None),
            (Some(outputs), Some(inputs))
                if outputs.len() == self.n_outputs
                    && inputs.len() == self.n_inputs
                    && outputs
                        .iter()
                        .chain(inputs)
                        .all(|x| x.is_finite() && *x > 0.0) =>
            {
                Ok(Some(Scaling {
                    outputs: outputs.clone(),
                    inputs: inputs.clone(),
                }))
            }
            _ => Err(Problem::new(500, "corrupt model", "stored scaling")),
        }
    }

    fn to_engine(&self) -> Result<ParametricModel, Problem> {
        let corrupt = |what: &str| Problem::new(500, "corrupt model", what.to_string());
        let options =
            parse_realize_options(Some(&self.options)).map_err(|_| corrupt("stored options"))?;
        let (p, m) = (self.n_outputs, self.n_inputs);
        let sizes_ok = self
            .samples_re
            .iter()
            .chain(&self.samples_im)
            .all(|v| v.len() == self.omegas.len() * p * m);
        let counts_ok = self.mach.len() >= 2
            && self.samples_re.len() == self.mach.len()
            && self.samples_im.len() == self.mach.len();
        if !sizes_ok || !counts_ok {
            return Err(corrupt("stored samples have the wrong size"));
        }
        let samples = self
            .samples_re
            .iter()
            .zip(&self.samples_im)
            .map(|(re, im)| {
                (0..self.omegas.len())
                    .map(|k| {
                        Mat::from_fn(p, m, |i, j| {
                            c64::new(re[k * p * m + i * m + j], im[k * p * m + i * m + j])
                        })
                    })
                    .collect()
            })
            .collect();
        let local = self
            .local
            .iter()
            .map(|set| {
                let ss = set.to_state_space()?;
                Ok(Descriptor {
                    e: ss.e.ok_or_else(|| corrupt("local realization without E"))?,
                    a: ss.a,
                    b: ss.b,
                    c: ss.c,
                })
            })
            .collect::<Result<Vec<_>, Problem>>()?;
        let local_ode = self
            .local_ode
            .iter()
            .map(|set| lag_model(&set.to_state_space()?).ok_or_else(|| corrupt("local lag model")))
            .collect::<Result<Vec<_>, Problem>>()?;
        let method = match (self.method.as_str(), options.parametric) {
            ("global_basis", _) => Method::GlobalBasis,
            ("common_poles", _) => Method::CommonPoles,
            ("lpv", Some(lpv @ Method::Lpv { .. })) => lpv,
            ("lpv", _) => return Err(corrupt("stored LPV options")),
            _ => Method::TmInterpolation,
        };
        let lpv = self.lpv.as_ref().map(LpvSet::to_engine).transpose()?;
        Ok(ParametricModel {
            method,
            options: options.options,
            mach: self.mach.clone(),
            weights: self.weights.clone(),
            omegas: self.omegas.clone(),
            scale: self.scale,
            samples,
            local,
            singular_values: self.singular_values.clone(),
            per_mach: Vec::new(),
            pole_count: self.pole_count,
            units: self.units()?,
            local_ode,
            validation: None,
            lpv,
        })
    }
}

fn method_name(method: Method) -> &'static str {
    match method {
        Method::GlobalBasis => "global_basis",
        Method::TmInterpolation => "tm_interpolation",
        Method::CommonPoles => "common_poles",
        Method::Lpv { .. } => "lpv",
    }
}

/// The pole–residue form of a stored lag model: A diagonal, one real pole per state, with
/// C's column and B's row its factors; None when A is not diagonal or E is present.
fn lag_model(ss: &StateSpace) -> Option<PoleResidue> {
    let n = ss.a.nrows();
    let diagonal = (0..n).all(|i| (0..n).all(|j| i == j || ss.a[(i, j)] == 0.0));
    if !diagonal || ss.e.is_some() {
        return None;
    }
    let zero = || Mat::<f64>::zeros(ss.d.nrows(), ss.d.ncols());
    Some(PoleResidue {
        real_terms: (0..n)
            .map(|j| RealTerm {
                pole: ss.a[(j, j)],
                c: Mat::from_fn(ss.c.nrows(), 1, |i, _| ss.c[(i, j)]),
                b: Mat::from_fn(1, ss.b.ncols(), |_, l| ss.b[(j, l)]),
            })
            .collect(),
        pair_terms: Vec::new(),
        d0: ss.d.clone(),
        d1: ss.d1.clone().unwrap_or_else(zero),
        d2: ss.d2.clone().unwrap_or_else(zero),
    })
}
