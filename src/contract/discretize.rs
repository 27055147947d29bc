//! The `discretize` options of issue 10: strict parsing (an unknown name is an error), the
//! resolved form recorded on jobs, the checks against the model to discretize, and the job run
//! on a stored model through the engine's entry point.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use utoipa::ToSchema;

use crate::contract::jobs::engine_problem;
use crate::contract::model::StoredModel;
use crate::contract::names::{DiscretizeMethod as DiscretizeMethodName, Stabilize};
use crate::contract::problem::Errors;
use crate::contract::reduce::ModelFacts;
use crate::contract::typed::{count, nullable, parse_object};
use crate::contract::Problem;
use crate::numerics::discretization::{
    DiscretizeMethod, DiscretizeOptions, LoewnerDriven, LoewnerSize,
};
use crate::numerics::jobs::{self, DiscretizeJob};
use crate::numerics::{Monitor, Stabilize as EngineStabilize};

/// Options of a `discretize` job; an unknown name is a 422, a null is the same as an absent
/// option. The result is a discrete-time ODE-form model (`"time": "discrete"`,
/// `sampling_time` h) whose `quality.discretization` reports paper 004 eq. (36). The input
/// must be continuous-time (a discrete one is a 422 naming `model_id`).
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = DiscretizeOptions)]
#[schema(example = json!({"sampling_time": 0.05, "method": "loewner"}))]
pub struct DiscretizeOptionsBody {
    /// Required, > 0: h in seconds (for a model in reduced frequency also `velocity` and
    /// `reference_length`). A model whose fastest pole is beyond π/h is discretized, with a
    /// warning in the quality.
    #[schema(required = true, value_type = f64)]
    pub sampling_time: Option<f64>,
    /// Default `loewner` (paper 004 Algorithm 1: a stable discrete model fitted to
    /// R(iω)⁻¹K(iω) on (0, ω_N), through the bilinear map, by the realization engine);
    /// `zoh` / `foh`: exact zero-order / first-order (triangle, scipy's `foh`) hold from the
    /// matrix exponential; `tustin`: the bilinear map. The exact methods need a proper state
    /// space (no D1, D2; an invertible E): otherwise a 422 naming `model_id`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method: Option<DiscretizeMethodName>,
    /// `tustin` only: the prewarp frequency ω_p in rad/s, 0 < ω_p < π/h (the discrete
    /// response equals the continuous one there).
    #[serde(
        default,
        deserialize_with = "nullable",
        skip_serializing_if = "Option::is_none"
    )]
    #[schema(value_type = Option<f64>)]
    pub prewarp: Option<Option<f64>>,
    /// `loewner` only: frequencies sampled on (0, ω_N), default 200 (midpoints, so the
    /// spacing is ω_N/200). Too few for the size asked for is a 422 naming `options.points`.
    #[schema(minimum = 2)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub points: Option<u64>,
    /// `loewner` only: the Loewner step's order (Algorithm 1 step 4 with r = order), then
    /// the stable ODE form by `stabilize`. Excludes `states`.
    #[schema(minimum = 1, value_type = Option<u64>)]
    #[serde(
        default,
        deserialize_with = "nullable",
        skip_serializing_if = "Option::is_none"
    )]
    pub order: Option<Option<u64>>,
    /// `loewner` only: exactly this many states (minimal-state fit with stable pole
    /// refinement and minimax weights). Default, when neither `order` nor `states` is
    /// given: as many states as the continuous model has finite poles.
    #[schema(minimum = 1, value_type = Option<u64>)]
    #[serde(
        default,
        deserialize_with = "nullable",
        skip_serializing_if = "Option::is_none"
    )]
    pub states: Option<Option<u64>>,
    /// `loewner` with `order` only, default `mirror`: unstable poles of the fit (outside the
    /// unit circle) mirrored to 1/z̄, dropped, replaced by the optimal L∞ (Nehari) stable
    /// projection (`hinf`, eq. 40), or kept (`none`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stabilize: Option<Stabilize>,
    /// For, and only for, a model in reduced frequency k = ωb/V: the velocity V.
    pub velocity: Option<f64>,
    /// For, and only for, a model in reduced frequency: the reference length b (same length
    /// unit as `velocity`; b/V is the model's time unit in seconds).
    pub reference_length: Option<f64>,
    /// Required for a parametric model (the instance at this Mach is discretized), forbidden
    /// otherwise.
    pub mach: Option<f64>,
}

/// Frequencies sampled on (0, ω_N) by the Loewner-driven method when `points` is not given:
/// midpoints (k − ½)ω_N/200, a spacing of ω_N/200 (0.31 rad/s at h = 0.05 s). A 2 × 2 model
/// of 8 states then has 1 600 real equations for its 36 unknowns; lightly damped models want
/// at least two samples per half-power half-width |Re p| of their narrowest mode below ω_N
/// (the quality reports the spacing).
pub const DEFAULT_POINTS: usize = 200;

/// Parses `options` of a discretize job. Field paths are `options.<name>`. A null value counts
/// as absent, so that a job's resolved options can be sent again as they are.
pub fn parse_discretize_options(v: Option<&Value>) -> Result<DiscretizeJob, Problem> {
    let empty = Map::new();
    let body = match v {
        None | Some(Value::Null) => &empty,
        Some(Value::Object(map)) => map,
        Some(_) => return Err(Problem::invalid_field("options", "must be a JSON object")),
    };
    let mut errors = Errors::default();
    let typed = parse_object::<DiscretizeOptionsBody>(body, "options", &mut errors);
    let job = typed.map(|input| resolve(&input, &mut errors));
    errors.into_result("the options")?;
    job.ok_or_else(|| Problem::invalid_field("options", "must be a JSON object"))
}

/// `value` if it is a positive finite number, else None and the error at `field`.
fn positive(value: Option<f64>, field: &str, what: &str, errors: &mut Errors) -> Option<f64> {
    let v = value?;
    if v.is_finite() && v > 0.0 {
        Some(v)
    } else {
        errors.push(field, format!("must be {what}"));
        None
    }
}

/// The engine's job from the typed options, and every rule between them.
fn resolve(input: &DiscretizeOptionsBody, errors: &mut Errors) -> DiscretizeJob {
    let sampling_time = match input.sampling_time {
        None => {
            errors.push(
                "options.sampling_time",
                "is required: the sampling time h in seconds (> 0)",
            );
            None
        }
        h => positive(
            h,
            "options.sampling_time",
            "a positive number of seconds (h > 0)",
            errors,
        ),
    };
    let name = input.method.unwrap_or(DiscretizeMethodName::Loewner);
    let prewarp = prewarp(input, name, sampling_time, errors);
    let method = match name {
        DiscretizeMethodName::Zoh => DiscretizeMethod::Zoh,
        DiscretizeMethodName::Foh => DiscretizeMethod::Foh,
        DiscretizeMethodName::Tustin => DiscretizeMethod::Tustin { prewarp },
        DiscretizeMethodName::Loewner => DiscretizeMethod::Loewner(loewner_driven(input, errors)),
    };
    if name != DiscretizeMethodName::Loewner {
        let given = [
            ("points", input.points.is_some()),
            ("order", input.order.flatten().is_some()),
            ("states", input.states.flatten().is_some()),
            ("stabilize", input.stabilize.is_some()),
        ];
        for (key, _) in given.iter().filter(|(_, g)| *g) {
            errors.push(format!("options.{key}"), "only for \"method\": \"loewner\"");
        }
    }
    DiscretizeJob {
        options: DiscretizeOptions {
            sampling_time: sampling_time.unwrap_or(1.0),
            method,
        },
        velocity: positive(
            input.velocity,
            "options.velocity",
            "a positive velocity V (reference lengths per second)",
            errors,
        ),
        reference_length: positive(
            input.reference_length,
            "options.reference_length",
            "a positive reference length b (same length unit as the velocity)",
            errors,
        ),
        mach: input.mach.and_then(|m| {
            let ok = (0.0..1.0).contains(&m);
            if !ok {
                errors.push("options.mach", "must be a Mach number in [0, 1)");
            }
            ok.then_some(m)
        }),
    }
}

/// `prewarp`: tustin only, positive and below the Nyquist frequency.
fn prewarp(
    input: &DiscretizeOptionsBody,
    name: DiscretizeMethodName,
    sampling_time: Option<f64>,
    errors: &mut Errors,
) -> Option<f64> {
    let given = input.prewarp.flatten();
    let w = positive(
        given,
        "options.prewarp",
        "a positive frequency in rad/s, below the Nyquist frequency π/h",
        errors,
    );
    if let (Some(w), Some(h)) = (w, sampling_time) {
        let nyquist = std::f64::consts::PI / h;
        if w >= nyquist {
            errors.push(
                "options.prewarp",
                format!("must be below the Nyquist frequency π/h = {nyquist} rad/s"),
            );
        }
    }
    if given.is_some() && name != DiscretizeMethodName::Tustin {
        errors.push("options.prewarp", "only for \"method\": \"tustin\"");
    }
    w
}

/// The Loewner-driven method's settings: points, the size asked for, the stabilization.
fn loewner_driven(input: &DiscretizeOptionsBody, errors: &mut Errors) -> LoewnerDriven {
    let points = count(input.points, "options.points", errors);
    let order = count(input.order.flatten(), "options.order", errors);
    let states = count(input.states.flatten(), "options.states", errors);
    if order.is_some() && states.is_some() {
        errors.push(
            "options.order",
            "`order` and `states` exclude each other: give one (or neither: as many states as \
             the model has poles)",
        );
    }
    let stabilize = match input.stabilize {
        None => EngineStabilize::Mirror,
        Some(Stabilize::Relocate) => {
            errors.push(
                "options.stabilize",
                "must be \"mirror\", \"drop\", \"hinf\" or \"none\" (\"relocate\" is for \
                 realize's ODE form)",
            );
            EngineStabilize::Mirror
        }
        Some(rule) => rule.into(),
    };
    if input.stabilize.is_some() && input.states.flatten().is_some() {
        errors.push(
            "options.stabilize",
            "a `states` fit is stable by construction (its poles are kept inside the unit \
             circle); `stabilize` applies to an `order`",
        );
    }
    LoewnerDriven {
        points: points.unwrap_or(DEFAULT_POINTS),
        size: match (order, states) {
            (Some(r), _) => Some(LoewnerSize::Order(r)),
            (None, Some(n)) => Some(LoewnerSize::States(n)),
            (None, None) => None,
        },
        stabilize,
    }
}

/// The options as recorded on a job: every default filled in (`states` null: as many as the
/// model's poles, resolved when the job runs and reported in the quality). Sent back as they
/// are, they parse to the same job.
pub fn resolved_discretize_options_json(job: &DiscretizeJob) -> Value {
    serde_json::to_value(resolved_discretize_options(job)).unwrap_or(Value::Null)
}

/// The typed form of the resolved options.
pub fn resolved_discretize_options(job: &DiscretizeJob) -> DiscretizeOptionsBody {
    let o = &job.options;
    let mut body = DiscretizeOptionsBody {
        sampling_time: Some(o.sampling_time),
        method: Some(DiscretizeMethodName::named(o.method.as_str())),
        velocity: job.velocity,
        reference_length: job.reference_length,
        mach: job.mach,
        ..Default::default()
    };
    match o.method {
        DiscretizeMethod::Tustin { prewarp } => body.prewarp = Some(prewarp),
        DiscretizeMethod::Loewner(l) => {
            let size = |want: fn(LoewnerSize) -> Option<usize>| {
                Some(l.size.and_then(want).map(|n| n as u64))
            };
            body.points = Some(l.points as u64);
            body.order = size(|s| match s {
                LoewnerSize::Order(r) => Some(r),
                LoewnerSize::States(_) => None,
            });
            body.states = size(|s| match s {
                LoewnerSize::States(n) => Some(n),
                LoewnerSize::Order(_) => None,
            });
            if !matches!(l.size, Some(LoewnerSize::States(_))) {
                body.stabilize = Some(l.stabilize.into());
            }
        }
        _ => {}
    }
    body
}

/// The options must fit the model: continuous time, `mach` exactly for a parametric model and
/// within its range, `velocity` and `reference_length` exactly for a model in reduced
/// frequency, and enough `points` for the size asked for. `input_field` names the model.
pub fn check_discretize_against_model(
    job: &DiscretizeJob,
    model: &ModelFacts,
    input_field: &str,
) -> Result<(), Problem> {
    let mut errors = Errors::default();
    if model.time != "continuous" {
        errors.push(
            input_field,
            "is already a discrete-time model: discretize jobs read continuous-time models",
        );
    }
    match (model.parametric, job.mach, model.mach_range) {
        (true, None, range) => errors.push(
            "options.mach",
            format!(
                "is required for a parametric model: the Mach number of the instance to \
                 discretize{}",
                range.map_or(String::new(), |[lo, hi]| format!(", in [{lo}, {hi}]"))
            ),
        ),
        (true, Some(m), Some([lo, hi])) if m < lo || m > hi => errors.push(
            "options.mach",
            format!("{m} is outside the model's Mach range [{lo}, {hi}]"),
        ),
        (false, Some(_), _) => errors.push(
            "options.mach",
            "only for a parametric model: this model is not parametric",
        ),
        _ => {}
    }
    let reduced = model.frequency_unit == "reduced";
    let why = "the model is in reduced frequency k = ωb/V (reduced time): sampling it at h \
               seconds needs the velocity V and the reference length b to turn it into \
               physical time (b/V seconds per unit of reduced time)";
    for (key, value) in [
        ("velocity", job.velocity),
        ("reference_length", job.reference_length),
    ] {
        match (reduced, value) {
            (true, None) => errors.push(format!("options.{key}"), format!("is required: {why}")),
            (false, Some(_)) => errors.push(
                format!("options.{key}"),
                format!(
                    "only for a model in reduced frequency: this model is in \"{}\", physical \
                     time already",
                    model.frequency_unit
                ),
            ),
            _ => {}
        }
    }
    if let DiscretizeMethod::Loewner(l) = job.options.method {
        let size = l.size.unwrap_or(LoewnerSize::States(model.order.max(1)));
        if model.n_outputs > 0 && model.n_inputs > 0 {
            if let Err(crate::numerics::Error::InvalidOption { option, message }) =
                crate::numerics::jobs::discretize::check_points(
                    &l,
                    size,
                    model.n_outputs,
                    model.n_inputs,
                )
            {
                errors.push(format!("options.{option}"), message);
            }
        }
    }
    errors.into_result("the options")
}

/// Runs a `discretize` job on a stored model: checked against it, the engine's entry point,
/// then the stored form of the new model, with the input's names.
pub fn run_discretize(
    model: &StoredModel,
    job: &DiscretizeJob,
    input_field: &str,
    monitor: &dyn Monitor,
) -> Result<StoredModel, Problem> {
    check_discretize_against_model(job, &ModelFacts::of(model), input_field)?;
    let engine_model = model.to_model()?;
    let discrete = jobs::discretize(&engine_model, job, monitor).map_err(|e| match e {
        crate::numerics::Error::InvalidModel(message) => {
            Problem::invalid_field(input_field, message)
        }
        crate::numerics::Error::SingularAt { .. } => Problem::invalid_field(
            input_field,
            format!("{e}: the model has a pole on the imaginary axis inside (0, ω_N)"),
        ),
        crate::numerics::Error::NonFinite(what) => Problem::invalid_field(
            "options.sampling_time",
            format!(
                "{what} is not finite: the discrete model overflows at this sampling time (an \
                 unstable pole p gives e^{{ph}}); use a shorter sampling time"
            ),
        ),
        other => engine_problem(other),
    })?;
    model
        .derived(&discrete, "discretized")
        .map_err(engine_problem)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn fields(v: Value) -> Vec<String> {
        match parse_discretize_options(Some(&v)) {
            Ok(job) => panic!("accepted {v}: {job:?}"),
            Err(p) => {
                assert_eq!(p.status, 422, "{p:?}");
                p.errors.into_iter().map(|e| e.field).collect()
            }
        }
    }

    fn rejects(v: Value, field: &str) {
        let found = fields(v.clone());
        assert!(
            found.iter().any(|f| f == field),
            "{v}: expected an error naming {field}, got {found:?}"
        );
    }

    #[test]
    fn defaults_and_resolved_options_round_trip() {
        let job = parse_discretize_options(Some(&json!({"sampling_time": 0.05}))).unwrap();
        assert_eq!(job.options.sampling_time, 0.05);
        assert_eq!(
            job.options.method,
            DiscretizeMethod::Loewner(LoewnerDriven {
                points: DEFAULT_POINTS,
                size: None,
                stabilize: EngineStabilize::Mirror
            })
        );
        for options in [
            json!({"sampling_time": 0.05}),
            json!({"sampling_time": 0.05, "method": "zoh"}),
            json!({"sampling_time": 0.05, "method": "foh"}),
            json!({"sampling_time": 0.05, "method": "tustin", "prewarp": 10.0}),
            json!({"sampling_time": 0.05, "method": "tustin"}),
            json!({"sampling_time": 0.05, "states": 6, "points": 100}),
            json!({"sampling_time": 0.1, "order": 6, "stabilize": "hinf", "mach": 0.3}),
            json!({"sampling_time": 0.1, "velocity": 100.0, "reference_length": 2.0}),
        ] {
            let job = parse_discretize_options(Some(&options)).unwrap();
            let resolved = resolved_discretize_options_json(&job);
            let again = parse_discretize_options(Some(&resolved)).unwrap();
            assert_eq!(job, again, "{resolved}");
        }
    }

    #[test]
    fn every_bad_option_names_its_field() {
        rejects(json!({}), "options.sampling_time");
        for bad in [
            json!(0.0),
            json!(-0.1),
            json!("0.05"),
            json!("Infinity"),
            json!(null),
        ] {
            let v = json!({ "sampling_time": bad });
            rejects(v, "options.sampling_time");
        }
        rejects(
            json!({"sampling_time": 0.05, "samplingtime": 1}),
            "options.samplingtime",
        );
        rejects(
            json!({"sampling_time": 0.05, "method": "euler"}),
            "options.method",
        );
        rejects(
            json!({"sampling_time": 0.05, "method": "zoh", "prewarp": 1.0}),
            "options.prewarp",
        );
        rejects(
            json!({"sampling_time": 0.05, "method": "tustin", "prewarp": 0.0}),
            "options.prewarp",
        );
        // at or above π/h = 62.83 rad/s
        rejects(
            json!({"sampling_time": 0.05, "method": "tustin", "prewarp": 63.0}),
            "options.prewarp",
        );
        for key in ["points", "order", "states"] {
            for bad in [json!(0), json!(-2), json!(2.5), json!("8")] {
                rejects(
                    json!({"sampling_time": 0.05, key: bad}),
                    &format!("options.{key}"),
                );
            }
            rejects(
                json!({"sampling_time": 0.05, "method": "zoh", key: 4}),
                &format!("options.{key}"),
            );
        }
        rejects(
            json!({"sampling_time": 0.05, "order": 4, "states": 4}),
            "options.order",
        );
        rejects(
            json!({"sampling_time": 0.05, "stabilize": "flip"}),
            "options.stabilize",
        );
        rejects(
            json!({"sampling_time": 0.05, "states": 4, "stabilize": "hinf"}),
            "options.stabilize",
        );
        rejects(
            json!({"sampling_time": 0.05, "method": "tustin", "stabilize": "hinf"}),
            "options.stabilize",
        );
        rejects(
            json!({"sampling_time": 0.05, "velocity": -1.0}),
            "options.velocity",
        );
        rejects(
            json!({"sampling_time": 0.05, "reference_length": 0.0}),
            "options.reference_length",
        );
        rejects(json!({"sampling_time": 0.05, "mach": 1.2}), "options.mach");
        assert_eq!(
            parse_discretize_options(Some(&json!([1])))
                .unwrap_err()
                .errors[0]
                .field,
            "options"
        );
    }

    #[test]
    fn options_are_checked_against_the_model() {
        let linear = ModelFacts {
            parametric: false,
            time: "continuous".into(),
            order: 8,
            mach_range: None,
            frequency_unit: "rad/s".into(),
            n_outputs: 2,
            n_inputs: 2,
        };
        let job = |v: Value| parse_discretize_options(Some(&v)).unwrap();
        let field = |job: &DiscretizeJob, facts: &ModelFacts| {
            check_discretize_against_model(job, facts, "model_id")
                .unwrap_err()
                .errors[0]
                .field
                .clone()
        };
        assert!(check_discretize_against_model(
            &job(json!({"sampling_time": 0.05})),
            &linear,
            "model_id"
        )
        .is_ok());
        let discrete = ModelFacts {
            time: "discrete".into(),
            ..linear.clone()
        };
        assert_eq!(
            field(&job(json!({"sampling_time": 0.05})), &discrete),
            "model_id"
        );
        // 8 states of a 2 × 2 model: 8·4 + 4 = 36 unknowns, two equations each = 72 = 9 points
        assert_eq!(
            field(&job(json!({"sampling_time": 0.05, "points": 8})), &linear),
            "options.points"
        );
        assert!(check_discretize_against_model(
            &job(json!({"sampling_time": 0.05, "points": 9})),
            &linear,
            "model_id"
        )
        .is_ok());
        assert_eq!(
            field(
                &job(json!({"sampling_time": 0.05, "order": 30, "points": 10})),
                &linear
            ),
            "options.points"
        );
        let reduced = ModelFacts {
            frequency_unit: "reduced".into(),
            ..linear.clone()
        };
        assert_eq!(
            field(
                &job(json!({"sampling_time": 0.05, "velocity": 100.0})),
                &reduced
            ),
            "options.reference_length"
        );
        assert_eq!(
            field(
                &job(json!({"sampling_time": 0.05, "velocity": 100.0})),
                &linear
            ),
            "options.velocity"
        );
        assert_eq!(
            field(&job(json!({"sampling_time": 0.05, "mach": 0.3})), &linear),
            "options.mach"
        );
        let parametric = ModelFacts {
            parametric: true,
            mach_range: Some([0.1, 0.7]),
            ..linear.clone()
        };
        assert_eq!(
            field(&job(json!({"sampling_time": 0.05})), &parametric),
            "options.mach"
        );
        assert_eq!(
            field(
                &job(json!({"sampling_time": 0.05, "mach": 0.8})),
                &parametric
            ),
            "options.mach"
        );
    }
}
