//! The `aeroelastic` and `flutter` options and the `simulate` request (tests/data/API.md,
//! "Aeroelastic options", "Time responses"): one type per JSON shape, the rules on the typed
//! value, and the resolved options recorded on jobs (the same types, every default filled).

use std::fmt;

use faer::Mat;
use serde::de::{self, Deserializer};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use utoipa::ToSchema;

use crate::contract::problem::Errors;
use crate::contract::typed::{parse_object, rows};
use crate::contract::Problem;
use crate::numerics::aeroelastic::{Flight, StructureInput};
use crate::numerics::jobs::{AeroelasticJob, FlutterJob, FlutterMethod as EngineFlutterMethod};

/// p-k convergence in k (relative) when `tolerance` is not given: NASTRAN's PK default EPS is
/// 1e-3 on k; 1e-8 costs a few more iterations of a 2n_s eigenvalue problem and leaves the
/// flutter speed limited by the data's interpolation, not by the iteration.
pub const DEFAULT_PK_TOLERANCE: f64 = 1e-8;
/// Most velocities of one flutter job (`{"from", "to", "count"}` or a list).
pub const MAX_VELOCITIES: usize = 10_000;
/// Most time steps of one simulate request (issue 22: "up to 10⁶ steps per request").
pub const MAX_STEPS: usize = 1_000_000;

/// The structure of an aeroelastic model: n_s × n_s real matrices in the generalized
/// coordinates that are the aerodynamic model's (dataset's) first n_s inputs and outputs (n_s
/// is the size of `mass`); further inputs are external inputs (control surfaces, gust),
/// further outputs are loads. M ü + C u̇ + K u = q·diag(output_scale)·Q(ik)·u + f, with
/// q = ρV²/2 and k = ωb/V (NASTRAN's MHH, BHH, KHH and QHH convention). A size that does not
/// match the model, or a mass matrix that is not symmetric positive definite, is a 422
/// naming the field.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Structure)]
pub struct StructureBody {
    /// M, symmetric positive definite (array of rows).
    #[schema(required = true, value_type = Vec<Vec<f64>>)]
    pub mass: Option<Vec<Vec<f64>>>,
    /// K (array of rows).
    #[schema(required = true, value_type = Vec<Vec<f64>>)]
    pub stiffness: Option<Vec<Vec<f64>>>,
    /// C (array of rows); zero when absent.
    pub damping: Option<Vec<Vec<f64>>>,
    /// Modal damping ratios ζ_i, adding 2ζ_i√(k_ii m_ii) on the diagonal of C (modal
    /// coordinates: M and K diagonal).
    pub damping_ratios: Option<Vec<f64>>,
    /// One factor per generalized force (n_s) or per aerodynamic output (the loads too);
    /// default ones. Paper 000's typical section: [−1, 2, 2] with a density of 2κ/(πb²).
    pub output_scale: Option<Vec<f64>>,
}

/// Options of an `aeroelastic` job: the continuous-time aeroelastic state space in seconds
/// at one flight condition (paper 000 eq. 2), state x = [u, u̇, x_a], inputs [external
/// inputs, generalized forces], outputs [u, u̇, loads].
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = AeroelasticOptions)]
pub struct AeroelasticOptionsBody {
    #[schema(required = true, value_type = StructureBody)]
    pub structure: Option<StructureBody>,
    /// b of k = ωb/V (NASTRAN's REFC/2), > 0.
    #[schema(required = true, value_type = f64)]
    pub reference_length: Option<f64>,
    /// ρ, > 0.
    #[schema(required = true, value_type = f64)]
    pub density: Option<f64>,
    /// V, > 0 (reference lengths per second).
    #[schema(required = true, value_type = f64)]
    pub velocity: Option<f64>,
    /// Required for a parametric model (the instance at this Mach), forbidden otherwise.
    pub mach: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FlutterMethod {
    /// eigenvalues of the aeroelastic A(V) of a model (the default for a model)
    StateSpace,
    /// NASTRAN's PK iteration (the default for a dataset; on a model, its exact response)
    Pk,
}

/// `count` velocities evenly spaced from `from` to `to`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct VelocityRange {
    #[schema(exclusive_minimum = 0.0, required = true, value_type = f64)]
    pub from: Option<f64>,
    #[schema(exclusive_minimum = 0.0, required = true, value_type = f64)]
    pub to: Option<f64>,
    #[schema(minimum = 2, maximum = 10000, required = true, value_type = u32)]
    pub count: Option<u64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum Velocities {
    /// positive, strictly increasing
    List(Vec<f64>),
    Range(VelocityRange),
}

/// Dispatched on the JSON shape by a visitor, so that errors inside keep their path
/// (`options.velocities.count`, `options.velocities[2]`).
impl<'de> Deserialize<'de> for Velocities {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Shapes;
        impl<'de> de::Visitor<'de> for Shapes {
            type Value = Velocities;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a list of velocities or {\"from\", \"to\", \"count\"}")
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, seq: A) -> Result<Velocities, A::Error> {
                Vec::deserialize(de::value::SeqAccessDeserializer::new(seq)).map(Velocities::List)
            }
            fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<Velocities, A::Error> {
                VelocityRange::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(Velocities::Range)
            }
        }
        deserializer.deserialize_any(Shapes)
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum NumberOrList {
    One(f64),
    List(Vec<f64>),
}

impl<'de> Deserialize<'de> for NumberOrList {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Shapes;
        impl<'de> de::Visitor<'de> for Shapes {
            type Value = NumberOrList;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or a list of numbers")
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<NumberOrList, E> {
                Ok(NumberOrList::One(x))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<NumberOrList, E> {
                Ok(NumberOrList::One(x as f64))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<NumberOrList, E> {
                Ok(NumberOrList::One(x as f64))
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, seq: A) -> Result<NumberOrList, A::Error> {
                Vec::deserialize(de::value::SeqAccessDeserializer::new(seq)).map(NumberOrList::List)
            }
        }
        deserializer.deserialize_any(Shapes)
    }
}

impl NumberOrList {
    fn values(&self) -> Vec<f64> {
        match self {
            NumberOrList::One(x) => vec![*x],
            NumberOrList::List(list) => list.clone(),
        }
    }
}

/// Options of a `flutter` job: the roots of the aeroelastic system over velocities, tracked
/// by eigenvector correlation, with every flutter and divergence crossing; one analysis per
/// (Mach, density).
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = FlutterOptions)]
pub struct FlutterOptionsBody {
    #[schema(required = true, value_type = StructureBody)]
    pub structure: Option<StructureBody>,
    /// b of k = ωb/V (NASTRAN's REFC/2), > 0.
    #[schema(required = true, value_type = f64)]
    pub reference_length: Option<f64>,
    /// ρ > 0, or a list of densities.
    #[schema(required = true, value_type = NumberOrList)]
    pub density: Option<NumberOrList>,
    #[schema(required = true, value_type = Velocities)]
    pub velocities: Option<Velocities>,
    /// Parametric inputs: a Mach number or a list (for a dataset, some of its Mach numbers);
    /// forbidden otherwise.
    pub mach: Option<NumberOrList>,
    /// Default: `state_space` for a model, `pk` for a dataset (which only `pk` reads).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method: Option<FlutterMethod>,
    /// `pk`: the relative convergence of k in the iteration, in (0, 1); default 1e-8.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
}

/// Body of `POST /v1/models/{id}/simulate`: inputs sampled every `time_step`, linear in
/// between (exact first-order hold of a continuous model; a discrete model's recursion, with
/// `time_step` its sampling time). A model with a D2 term (it needs the input's second
/// derivative) is a 422 naming `model_id`: assemble it into an aeroelastic model first, or
/// realize it with `polynomial_degree` ≤ 1.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"time_step": 0.012, "inputs": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.01]], "initial_state": null}))]
pub struct SimulateRequest {
    /// Seconds between input rows, > 0.
    #[schema(required = true, value_type = f64)]
    pub time_step: Option<f64>,
    /// `[n_steps][n_inputs]`, u(t_k) at t_k = k·time_step; at most `server.simulate_max_steps`
    /// rows.
    #[schema(required = true, value_type = Vec<Vec<f64>>)]
    pub inputs: Option<Vec<Vec<f64>>>,
    /// x(0), one value per state of the model's ODE form (zero when absent).
    pub initial_state: Option<Vec<f64>>,
    /// Required for a parametric model, forbidden otherwise.
    pub mach: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct SimulateResponse {
    /// t_k = k·time_step
    pub time: Vec<f64>,
    /// `[n_steps][n_outputs]`
    pub outputs: Vec<Vec<f64>>,
}

/// A checked `simulate` request.
#[derive(Debug, Clone)]
pub struct Simulation {
    pub time_step: f64,
    pub inputs: Vec<Vec<f64>>,
    pub initial_state: Option<Vec<f64>>,
    pub mach: Option<f64>,
}

fn object<'a>(v: Option<&'a Value>, field: &str) -> Result<&'a Map<String, Value>, Problem> {
    static EMPTY: std::sync::OnceLock<Map<String, Value>> = std::sync::OnceLock::new();
    match v {
        None | Some(Value::Null) => Ok(EMPTY.get_or_init(Map::new)),
        Some(Value::Object(map)) => Ok(map),
        Some(_) => Err(Problem::invalid_field(field, "must be a JSON object")),
    }
}

/// `value` > 0 and finite, else None and the error at `field`; absent: "is required".
fn required_positive(value: Option<f64>, field: &str, what: &str, errors: &mut Errors) -> f64 {
    match value {
        None => {
            errors.push(field, format!("is required: {what}"));
            1.0
        }
        Some(x) if x.is_finite() && x > 0.0 => x,
        Some(_) => {
            errors.push(field, format!("must be {what}"));
            1.0
        }
    }
}

fn mach(value: Option<f64>, field: &str, errors: &mut Errors) -> Option<f64> {
    let m = value?;
    let ok = (0.0..1.0).contains(&m);
    if !ok {
        errors.push(field, "must be a Mach number in [0, 1)");
    }
    ok.then_some(m)
}

/// A non-empty square matrix from its rows at `field`.
fn square(rows: &[Vec<f64>], field: &str, errors: &mut Errors) -> Option<Mat<f64>> {
    let n = rows.len();
    let m = Mat::from_fn(n, n, |i, j| rows[i].get(j).copied().unwrap_or(f64::NAN));
    let square = n > 0 && rows.iter().all(|r| r.len() == n);
    if !square {
        let cols = rows.first().map_or(0, Vec::len);
        errors.push(
            field,
            format!("must be a non-empty square matrix, is {n} × {cols}"),
        );
    }
    square.then_some(m)
}

/// `structure` (required): M and K required, C, ζ and the output scale optional. Sizes and
/// definiteness are checked against the input by the engine (`Structure::new`).
fn structure(input: Option<&StructureBody>, errors: &mut Errors) -> StructureInput {
    let empty = || StructureInput {
        mass: Mat::identity(1, 1),
        stiffness: Mat::identity(1, 1),
        damping: None,
        damping_ratios: None,
        output_scale: None,
    };
    let Some(s) = input else {
        errors.push(
            "options.structure",
            "is required: {\"mass\": M, \"stiffness\": K} (n_s × n_s, the model's first n_s \
             inputs and outputs), optionally \"damping\", \"damping_ratios\", \"output_scale\"",
        );
        return empty();
    };
    let mut matrix = |rows: &Option<Vec<Vec<f64>>>, key: &str, required: bool| {
        let field = format!("options.structure.{key}");
        match rows {
            None if required => {
                errors.push(field, "is required");
                None
            }
            None => None,
            Some(rows) => square(rows, &field, errors),
        }
    };
    let mass = matrix(&s.mass, "mass", true);
    let stiffness = matrix(&s.stiffness, "stiffness", true);
    let damping = matrix(&s.damping, "damping", false);
    match (mass, stiffness) {
        (Some(mass), Some(stiffness)) => StructureInput {
            mass,
            stiffness,
            damping,
            damping_ratios: s.damping_ratios.clone(),
            output_scale: s.output_scale.clone(),
        },
        _ => empty(),
    }
}

const REFERENCE_LENGTH: &str = "the reference length b of k = ωb/V (NASTRAN's REFC/2), > 0";

/// Options of an `aeroelastic` job.
pub fn parse_aeroelastic_options(v: Option<&Value>) -> Result<AeroelasticJob, Problem> {
    let body = object(v, "options")?;
    let mut errors = Errors::default();
    let typed = parse_object::<AeroelasticOptionsBody>(body, "options", &mut errors);
    let input = typed.unwrap_or_default();
    let job = AeroelasticJob {
        structure: structure(input.structure.as_ref(), &mut errors),
        flight: Flight {
            reference_length: required_positive(
                input.reference_length,
                "options.reference_length",
                REFERENCE_LENGTH,
                &mut errors,
            ),
            density: required_positive(
                input.density,
                "options.density",
                "the air density ρ, > 0",
                &mut errors,
            ),
            velocity: required_positive(
                input.velocity,
                "options.velocity",
                "the flight velocity V (reference lengths per second), > 0",
                &mut errors,
            ),
        },
        mach: mach(input.mach, "options.mach", &mut errors),
    };
    errors.into_result("the options")?;
    Ok(job)
}

/// Options of a `flutter` job; `model_input` picks the default method (`state_space` for a
/// model, `pk` for a dataset).
pub fn parse_flutter_options(v: Option<&Value>, model_input: bool) -> Result<FlutterJob, Problem> {
    let body = object(v, "options")?;
    let mut errors = Errors::default();
    let typed = parse_object::<FlutterOptionsBody>(body, "options", &mut errors);
    let input = typed.unwrap_or_default();
    let structure = structure(input.structure.as_ref(), &mut errors);
    let reference_length = required_positive(
        input.reference_length,
        "options.reference_length",
        REFERENCE_LENGTH,
        &mut errors,
    );
    let densities = densities(input.density.as_ref(), &mut errors);
    let velocities = velocities(input.velocities.as_ref(), &mut errors);
    let machs = match &input.mach {
        None => Vec::new(),
        Some(NumberOrList::One(m)) => mach(Some(*m), "options.mach", &mut errors)
            .into_iter()
            .collect(),
        Some(NumberOrList::List(list)) => list
            .iter()
            .enumerate()
            .filter_map(|(i, m)| mach(Some(*m), &format!("options.mach[{i}]"), &mut errors))
            .collect(),
    };
    let method = match input.method {
        None if model_input => EngineFlutterMethod::StateSpace,
        None | Some(FlutterMethod::Pk) => EngineFlutterMethod::Pk,
        Some(FlutterMethod::StateSpace) => EngineFlutterMethod::StateSpace,
    };
    if method == EngineFlutterMethod::StateSpace && !model_input {
        errors.push(
            "options.method",
            "\"state_space\" needs a model: give a model_id, or use \"pk\" on a dataset",
        );
    }
    let tolerance = match input.tolerance {
        None => DEFAULT_PK_TOLERANCE,
        Some(x) if x > 0.0 && x < 1.0 => x,
        Some(_) => {
            errors.push("options.tolerance", "must be a number in (0, 1)");
            DEFAULT_PK_TOLERANCE
        }
    };
    if input.tolerance.is_some() && method != EngineFlutterMethod::Pk {
        errors.push("options.tolerance", "only for \"method\": \"pk\"");
    }
    errors.into_result("the options")?;
    Ok(FlutterJob {
        structure,
        reference_length,
        densities,
        velocities,
        machs,
        method,
        tolerance,
    })
}

/// `density`: one ρ > 0 or a non-empty list of them.
fn densities(input: Option<&NumberOrList>, errors: &mut Errors) -> Vec<f64> {
    let Some(input) = input else {
        errors.push("options.density", "is required: a density ρ > 0, or a list");
        return Vec::new();
    };
    let list = input.values();
    if list.is_empty() {
        errors.push("options.density", "must not be empty");
    }
    if list.iter().any(|x| *x <= 0.0) {
        errors.push("options.density", "every density must be > 0");
    }
    list
}

/// `velocities`: a list (positive, strictly increasing) or `{"from", "to", "count"}`.
fn velocities(input: Option<&Velocities>, errors: &mut Errors) -> Vec<f64> {
    const FIELD: &str = "options.velocities";
    let list = match input {
        None => {
            errors.push(
                FIELD,
                "is required: a list of velocities, or {\"from\", \"to\", \"count\"}",
            );
            return Vec::new();
        }
        Some(Velocities::List(list)) => list.clone(),
        Some(Velocities::Range(range)) => return velocity_range(range, errors),
    };
    if list.is_empty() || list.len() > MAX_VELOCITIES {
        errors.push(FIELD, format!("must hold 1 to {MAX_VELOCITIES} velocities"));
    } else if list.iter().any(|x| *x <= 0.0) {
        errors.push(FIELD, "every velocity must be > 0");
    } else if list.windows(2).any(|w| w[1] <= w[0]) {
        errors.push(FIELD, "must be strictly increasing");
    }
    list
}

fn velocity_range(range: &VelocityRange, errors: &mut Errors) -> Vec<f64> {
    let mut end = |value: Option<f64>, key: &str| -> Option<f64> {
        let field = format!("options.velocities.{key}");
        match value {
            None => {
                errors.push(field, "is required");
                None
            }
            Some(v) if v.is_finite() && v > 0.0 => Some(v),
            Some(_) => {
                errors.push(field, "must be a velocity > 0");
                None
            }
        }
    };
    let (from, to) = (end(range.from, "from"), end(range.to, "to"));
    let count = match range.count {
        Some(n) if n >= 2 && n as usize <= MAX_VELOCITIES => Some(n as usize),
        _ => {
            errors.push(
                "options.velocities.count",
                format!("must be an integer in [2, {MAX_VELOCITIES}]"),
            );
            None
        }
    };
    let (Some(from), Some(to), Some(count)) = (from, to, count) else {
        return Vec::new();
    };
    if to <= from {
        errors.push("options.velocities.to", "must be greater than `from`");
        return Vec::new();
    }
    (0..count)
        .map(|i| from + (to - from) * i as f64 / (count - 1) as f64)
        .collect()
}

fn structure_body(s: &StructureInput) -> StructureBody {
    StructureBody {
        mass: Some(rows(&s.mass)),
        stiffness: Some(rows(&s.stiffness)),
        damping: s.damping.as_ref().map(rows),
        damping_ratios: s.damping_ratios.clone(),
        output_scale: s.output_scale.clone(),
    }
}

pub fn resolved_aeroelastic_options_json(job: &AeroelasticJob) -> Value {
    let body = AeroelasticOptionsBody {
        structure: Some(structure_body(&job.structure)),
        reference_length: Some(job.flight.reference_length),
        density: Some(job.flight.density),
        velocity: Some(job.flight.velocity),
        mach: job.mach,
    };
    serde_json::to_value(body).unwrap_or(Value::Null)
}

pub fn resolved_flutter_options_json(job: &FlutterJob) -> Value {
    let pk = job.method == EngineFlutterMethod::Pk;
    let body = FlutterOptionsBody {
        structure: Some(structure_body(&job.structure)),
        reference_length: Some(job.reference_length),
        density: Some(NumberOrList::List(job.densities.clone())),
        velocities: Some(Velocities::List(job.velocities.clone())),
        mach: (!job.machs.is_empty()).then(|| NumberOrList::List(job.machs.clone())),
        method: Some(if pk {
            FlutterMethod::Pk
        } else {
            FlutterMethod::StateSpace
        }),
        tolerance: pk.then_some(job.tolerance),
    };
    serde_json::to_value(body).unwrap_or(Value::Null)
}

/// `{"time_step", "inputs": [[u(t_0)…], …], "initial_state", "mach"}`; field paths are the
/// body's own (`inputs[3][1]`).
pub fn parse_simulate_request(v: &Value) -> Result<Simulation, Problem> {
    let body = object(Some(v), "body")?;
    let mut errors = Errors::default();
    let input = parse_object::<SimulateRequest>(body, "", &mut errors).unwrap_or_default();
    let time_step = match input.time_step {
        None => {
            errors.push("time_step", "is required: the time step h in seconds (> 0)");
            1.0
        }
        Some(h) if h.is_finite() && h > 0.0 => h,
        Some(_) => {
            errors.push("time_step", "must be a positive number of seconds");
            1.0
        }
    };
    let inputs = match input.inputs {
        None => {
            errors.push(
                "inputs",
                "is required: an array of n_steps rows of n_u input values",
            );
            Vec::new()
        }
        Some(rows) if rows.len() > MAX_STEPS => {
            errors.push(
                "inputs",
                format!(
                    "has {} steps, more than the limit of {MAX_STEPS}",
                    rows.len()
                ),
            );
            Vec::new()
        }
        Some(rows) => rows,
    };
    let mach = mach(input.mach, "mach", &mut errors);
    errors.into_result("the request")?;
    Ok(Simulation {
        time_step,
        inputs,
        initial_state: input.initial_state,
        mach,
    })
}
