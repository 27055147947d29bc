//! The `reduce` options of issue 9: strict parsing (an unknown name is an error, so a typo never
//! falls back to a default), the resolved form recorded on jobs, the checks against the model
//! to reduce, and the job run on a stored model through the engine's entry point.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use utoipa::ToSchema;

use crate::contract::jobs::engine_problem;
use crate::contract::model::StoredModel;
use crate::contract::names::ReduceMethod as ReduceMethodName;
use crate::contract::problem::Errors;
use crate::contract::typed::{checked, parse_object};
use crate::contract::Problem;
use crate::numerics::jobs::{self, ReduceJob};
use crate::numerics::reduction::{ReduceMethod, ReduceOptions, TargetOrder};
use crate::numerics::{FrequencyUnit, Monitor};

/// Options of a `reduce` job; an unknown name is a 422, a null is the same as an absent
/// option (so the resolved options of a job can be sent again). `order` or `tolerance`,
/// exactly one.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = ReduceOptions)]
#[schema(example = json!({"method": "balanced_truncation", "order": 20}))]
pub struct ReduceOptionsBody {
    /// Default `balanced_truncation` (square-root method, paper 003 §2); `irka`: H2-optimal
    /// tangential interpolation (paper 003 Box 1); `frequency_limited`: H2 over `band`
    /// (paper 004 §3.3–3.4, FL-ISTIA).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method: Option<ReduceMethodName>,
    /// Integer ≥ 1: states of the reduced stable part (unstable poles are kept exactly, in
    /// addition); at most the model's order.
    #[schema(minimum = 1)]
    pub order: Option<u64>,
    /// Balanced truncation only, in (0, 1): drop the Hankel singular values below
    /// tolerance · σ₁.
    pub tolerance: Option<f64>,
    /// `frequency_limited` only (and required there): `[ω_lo, ω_hi]`, 0 ≤ ω_lo < ω_hi, in the
    /// model's frequency unit.
    #[schema(min_items = 2, max_items = 2)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub band: Option<Vec<f64>>,
    /// Required for a parametric model (the instance at this Mach, within `mach_range`, is
    /// reduced), forbidden otherwise.
    pub mach: Option<f64>,
    /// `irka`, `frequency_limited`: at most this many iterations (integer ≥ 1, default 100).
    #[schema(minimum = 1)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_iterations: Option<u64>,
    /// `irka`, `frequency_limited`: stop when the interpolation points move less than this,
    /// relatively; in (0, 1), default 1e-6.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub convergence_tolerance: Option<f64>,
}

/// Parses `options` of a reduce job. Field paths are `options.<name>`. The band stays in the
/// model's frequency unit (as sent); `engine_job` converts it for the engine. A null value
/// counts as absent, so that a job's resolved options can be sent again as they are.
pub fn parse_reduce_options(v: Option<&Value>) -> Result<ReduceJob, Problem> {
    let empty = Map::new();
    let body = match v {
        None | Some(Value::Null) => &empty,
        Some(Value::Object(map)) => map,
        Some(_) => return Err(Problem::invalid_field("options", "must be a JSON object")),
    };
    let mut errors = Errors::default();
    let typed = parse_object::<ReduceOptionsBody>(body, "options", &mut errors);
    let job = typed.map(|input| resolve(&input, &mut errors));
    errors.into_result("the options")?;
    job.ok_or_else(|| Problem::invalid_field("options", "must be a JSON object"))
}

/// The engine's job from the typed options, and every rule between them.
fn resolve(input: &ReduceOptionsBody, errors: &mut Errors) -> ReduceJob {
    let name = input.method.unwrap_or(ReduceMethodName::BalancedTruncation);
    let band = input.band.as_deref().and_then(|b| band(b, errors));
    let method = match name {
        ReduceMethodName::Irka => ReduceMethod::Irka,
        ReduceMethodName::FrequencyLimited => {
            if input.band.is_none() {
                errors.push(
                    "options.band",
                    "is required for \"method\": \"frequency_limited\": [ω_lo, ω_hi] in the \
                     model's frequency unit",
                );
            }
            ReduceMethod::FrequencyLimited {
                band: band.unwrap_or((0.0, 1.0)),
            }
        }
        ReduceMethodName::BalancedTruncation => ReduceMethod::BalancedTruncation,
    };
    if input.band.is_some() && name != ReduceMethodName::FrequencyLimited {
        errors.push("options.band", "only for \"method\": \"frequency_limited\"");
    }
    let target = target(input, method, errors);
    let iterative = method != ReduceMethod::BalancedTruncation;
    let given = [
        ("max_iterations", input.max_iterations.is_some()),
        (
            "convergence_tolerance",
            input.convergence_tolerance.is_some(),
        ),
    ];
    for (key, _) in given.iter().filter(|(_, g)| *g && !iterative) {
        errors.push(
            format!("options.{key}"),
            "only for the iterative methods \"irka\" and \"frequency_limited\"",
        );
    }
    let max_iterations = match input.max_iterations {
        None => ReduceOptions::DEFAULT_MAX_ITERATIONS,
        Some(0) => {
            errors.push("options.max_iterations", "must be an integer ≥ 1");
            ReduceOptions::DEFAULT_MAX_ITERATIONS
        }
        Some(n) => n as usize,
    };
    let convergence_tolerance = checked(
        input.convergence_tolerance,
        "options.convergence_tolerance",
        |t| t > 0.0 && t < 1.0,
        "must be a number in (0, 1)",
        errors,
    )
    .unwrap_or(ReduceOptions::DEFAULT_CONVERGENCE_TOLERANCE);
    let mach = checked(
        input.mach,
        "options.mach",
        |m| (0.0..1.0).contains(&m),
        "must be a Mach number in [0, 1)",
        errors,
    );
    ReduceJob {
        options: ReduceOptions {
            method,
            target,
            max_iterations,
            convergence_tolerance,
        },
        mach,
    }
}

/// `order` or `tolerance` (balanced truncation only), exactly one.
fn target(input: &ReduceOptionsBody, method: ReduceMethod, errors: &mut Errors) -> TargetOrder {
    let order = match input.order {
        Some(0) => {
            errors.push("options.order", "must be an integer ≥ 1");
            None
        }
        n => n.map(|n| n as usize),
    };
    let tolerance = checked(
        input.tolerance,
        "options.tolerance",
        |t| t > 0.0 && t < 1.0,
        "must be a number in (0, 1)",
        errors,
    );
    if input.tolerance.is_some() && method != ReduceMethod::BalancedTruncation {
        errors.push(
            "options.tolerance",
            "only for \"method\": \"balanced_truncation\"; \"irka\" and \"frequency_limited\" \
             take an `order`",
        );
    }
    match (input.order, input.tolerance) {
        (Some(_), Some(_)) => {
            errors.push(
                "options.order",
                "`order` and `tolerance` exclude each other: give one",
            );
            TargetOrder::Order(1)
        }
        (None, None) => {
            errors.push(
                "options.order",
                "is required: give `order` (states of the reduced stable part) or, for \
                 balanced truncation, `tolerance` (drop Hankel singular values below \
                 tolerance · σ₁)",
            );
            TargetOrder::Order(1)
        }
        (Some(_), None) => TargetOrder::Order(order.unwrap_or(1)),
        (None, Some(_)) => TargetOrder::Tolerance(tolerance.unwrap_or(0.5)),
    }
}

/// `band`: `[ω_lo, ω_hi]` with 0 ≤ ω_lo < ω_hi, both finite.
fn band(b: &[f64], errors: &mut Errors) -> Option<(f64, f64)> {
    match *b {
        [lo, hi] if lo.is_finite() && hi.is_finite() && lo >= 0.0 && lo < hi => Some((lo, hi)),
        [lo, hi] if lo.is_finite() && hi.is_finite() => {
            errors.push("options.band", "must satisfy 0 ≤ ω_lo < ω_hi");
            None
        }
        _ => {
            errors.push(
                "options.band",
                "must be [ω_lo, ω_hi]: two finite numbers in the model's frequency unit",
            );
            None
        }
    }
}

/// The options as recorded on a job: every default filled in. Sent back as they are, they
/// parse to the same job.
pub fn resolved_reduce_options_json(job: &ReduceJob) -> Value {
    serde_json::to_value(resolved_reduce_options(job)).unwrap_or(Value::Null)
}

/// The typed form of the resolved options.
pub fn resolved_reduce_options(job: &ReduceJob) -> ReduceOptionsBody {
    let o = &job.options;
    let iterative = o.method != ReduceMethod::BalancedTruncation;
    ReduceOptionsBody {
        method: Some(ReduceMethodName::named(o.method.as_str())),
        order: match o.target {
            TargetOrder::Order(n) => Some(n as u64),
            TargetOrder::Tolerance(_) => None,
        },
        tolerance: match o.target {
            TargetOrder::Tolerance(t) => Some(t),
            TargetOrder::Order(_) => None,
        },
        band: match o.method {
            ReduceMethod::FrequencyLimited { band: (lo, hi) } => Some(vec![lo, hi]),
            _ => None,
        },
        mach: job.mach,
        max_iterations: iterative.then_some(o.max_iterations as u64),
        convergence_tolerance: iterative.then_some(o.convergence_tolerance),
    }
}

/// What the options are checked against before a reduce job is queued.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFacts {
    pub parametric: bool,
    /// "continuous" or "discrete"
    pub time: String,
    /// states of the built form (of the instance at the middle training Mach when parametric)
    pub order: usize,
    pub mach_range: Option<[f64; 2]>,
    /// "rad/s", "hz" or "reduced"
    pub frequency_unit: String,
    pub n_outputs: usize,
    pub n_inputs: usize,
}

impl ModelFacts {
    pub fn of(model: &StoredModel) -> ModelFacts {
        ModelFacts {
            parametric: model.kind() == "parametric",
            time: model.time().to_string(),
            order: model.order(),
            mach_range: model.mach_range(),
            frequency_unit: model.frequency_unit().to_string(),
            n_outputs: model.n_outputs(),
            n_inputs: model.n_inputs(),
        }
    }
}

/// The options must fit the model: continuous time, `mach` exactly for a parametric model and
/// within its range, an `order` below the model's. `input_field` names the model in errors
/// (`model_id` for a job, the file's `time` for the command line).
pub fn check_against_model(
    job: &ReduceJob,
    model: &ModelFacts,
    input_field: &str,
) -> Result<(), Problem> {
    let mut errors = Errors::default();
    if model.time != "continuous" {
        errors.push(
            input_field,
            "is a discrete-time model: reduce jobs read continuous-time models",
        );
    }
    match (model.parametric, job.mach, model.mach_range) {
        (true, None, range) => errors.push(
            "options.mach",
            format!(
                "is required for a parametric model: the Mach number of the instance to reduce{}",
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
    if let TargetOrder::Order(n) = job.options.target {
        if !model.parametric && n > model.order {
            errors.push(
                "options.order",
                format!(
                    "the model has {} states: the reduced model can have at most that many",
                    model.order
                ),
            );
        }
    }
    errors.into_result("the options")
}

/// The job as the engine takes it: the band in radians per unit of the model's time (a model
/// in Hz is in seconds, so its band is multiplied by 2π).
pub fn engine_job(job: &ReduceJob, unit: FrequencyUnit) -> ReduceJob {
    let mut job = job.clone();
    if let ReduceMethod::FrequencyLimited { band: (lo, hi) } = job.options.method {
        job.options.method = ReduceMethod::FrequencyLimited {
            band: (unit.angular(lo), unit.angular(hi)),
        };
    }
    job
}

/// Runs a `reduce` job on a stored model: checked against it, the engine's entry point, then
/// the stored form of the new model, with the input's names.
pub fn run_reduce(
    model: &StoredModel,
    job: &ReduceJob,
    input_field: &str,
    monitor: &dyn Monitor,
) -> Result<StoredModel, Problem> {
    check_against_model(job, &ModelFacts::of(model), input_field)?;
    let engine_model = model.to_model()?;
    let job = engine_job(job, engine_model.unit());
    let reduced = jobs::reduce(&engine_model, &job, monitor).map_err(engine_problem)?;
    model.derived(&reduced, "reduced").map_err(engine_problem)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn fields(v: Value) -> Vec<String> {
        match parse_reduce_options(Some(&v)) {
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
        let job = parse_reduce_options(Some(&json!({"order": 20}))).unwrap();
        assert_eq!(job.options.method, ReduceMethod::BalancedTruncation);
        assert_eq!(job.options.target, TargetOrder::Order(20));
        assert_eq!(
            job.options.max_iterations,
            ReduceOptions::DEFAULT_MAX_ITERATIONS
        );
        assert_eq!(
            job.options.convergence_tolerance,
            ReduceOptions::DEFAULT_CONVERGENCE_TOLERANCE
        );
        assert_eq!(job.mach, None);
        for options in [
            json!({"order": 20}),
            json!({"tolerance": 1e-4}),
            json!({"method": "irka", "order": 8, "max_iterations": 30, "convergence_tolerance": 1e-8}),
            json!({"method": "frequency_limited", "order": 8, "band": [1.0, 10.0], "mach": 0.3}),
        ] {
            let job = parse_reduce_options(Some(&options)).unwrap();
            let resolved = resolved_reduce_options_json(&job);
            let again = parse_reduce_options(Some(&resolved)).unwrap();
            assert_eq!(job, again, "{resolved}");
        }
        let fl = parse_reduce_options(Some(
            &json!({"method": "frequency_limited", "order": 4, "band": [0.0, 2.0]}),
        ))
        .unwrap();
        let resolved = resolved_reduce_options_json(&fl);
        assert_eq!(resolved["band"], json!([0.0, 2.0]));
        assert_eq!(resolved["max_iterations"], 100);
        let hz = engine_job(&fl, FrequencyUnit::Hz);
        assert_eq!(
            hz.options.method,
            ReduceMethod::FrequencyLimited {
                band: (0.0, 4.0 * std::f64::consts::PI)
            }
        );
        assert_eq!(engine_job(&fl, FrequencyUnit::RadPerS), fl);
    }

    #[test]
    fn every_bad_option_names_its_field() {
        rejects(json!({"order": 4, "ordr": 3}), "options.ordr");
        rejects(json!({"order": 4, "method": "pod"}), "options.method");
        rejects(json!({"order": 4, "method": 3}), "options.method");
        rejects(json!({}), "options.order");
        rejects(json!({"order": 4, "tolerance": 1e-3}), "options.order");
        for bad in [json!(0), json!(-3), json!(2.5), json!("4"), json!(true)] {
            rejects(json!({ "order": bad }), "options.order");
        }
        for bad in [
            json!(0.0),
            json!(1.0),
            json!(-1e-3),
            json!(2),
            json!("1e-3"),
            json!("NaN"),
        ] {
            rejects(json!({ "tolerance": bad }), "options.tolerance");
        }
        rejects(
            json!({"method": "irka", "tolerance": 1e-3}),
            "options.tolerance",
        );
        rejects(
            json!({"method": "frequency_limited", "order": 4}),
            "options.band",
        );
        rejects(json!({"order": 4, "band": [1.0, 2.0]}), "options.band");
        rejects(
            json!({"method": "irka", "order": 4, "band": [1.0, 2.0]}),
            "options.band",
        );
        for bad in [
            json!([2.0, 1.0]),
            json!([1.0, 1.0]),
            json!([-1.0, 1.0]),
            json!([0.0, "Infinity"]),
            json!([1.0]),
            json!([1.0, 2.0, 3.0]),
            json!("1-2"),
            json!({"lo": 1, "hi": 2}),
        ] {
            rejects(
                json!({"method": "frequency_limited", "order": 4, "band": bad}),
                "options.band",
            );
        }
        for key in ["max_iterations", "convergence_tolerance"] {
            rejects(json!({"order": 4, key: 10}), &format!("options.{key}"));
        }
        for bad in [json!(0), json!(-1), json!(1.5), json!("10")] {
            rejects(
                json!({"method": "irka", "order": 4, "max_iterations": bad}),
                "options.max_iterations",
            );
        }
        for bad in [json!(0.0), json!(1.0), json!(-1e-6), json!("1e-6")] {
            rejects(
                json!({"method": "irka", "order": 4, "convergence_tolerance": bad}),
                "options.convergence_tolerance",
            );
        }
        for bad in [json!(1.0), json!(-0.1), json!("0.5"), json!([0.5])] {
            rejects(json!({"order": 4, "mach": bad}), "options.mach");
        }
        assert_eq!(
            parse_reduce_options(Some(&json!([1, 2])))
                .unwrap_err()
                .errors[0]
                .field,
            "options"
        );
        // every error at once
        let all = fields(json!({"order": 0, "method": "x", "mach": 2, "band": [1]}));
        for f in [
            "options.order",
            "options.method",
            "options.mach",
            "options.band",
        ] {
            assert!(all.iter().any(|g| g == f), "{f} in {all:?}");
        }
    }

    #[test]
    fn options_are_checked_against_the_model() {
        let linear = ModelFacts {
            parametric: false,
            time: "continuous".into(),
            order: 10,
            mach_range: None,
            frequency_unit: "rad/s".into(),
            n_outputs: 2,
            n_inputs: 2,
        };
        let parametric = ModelFacts {
            parametric: true,
            mach_range: Some([0.1, 0.7]),
            ..linear.clone()
        };
        let job = |v: Value| parse_reduce_options(Some(&v)).unwrap();
        let field = |job: &ReduceJob, facts: &ModelFacts| {
            check_against_model(job, facts, "model_id")
                .unwrap_err()
                .errors[0]
                .field
                .clone()
        };
        assert!(check_against_model(&job(json!({"order": 10})), &linear, "model_id").is_ok());
        assert_eq!(field(&job(json!({"order": 11})), &linear), "options.order");
        assert_eq!(
            field(&job(json!({"order": 4, "mach": 0.3})), &linear),
            "options.mach"
        );
        assert_eq!(
            field(&job(json!({"order": 4})), &parametric),
            "options.mach"
        );
        assert_eq!(
            field(&job(json!({"order": 4, "mach": 0.8})), &parametric),
            "options.mach"
        );
        assert!(
            check_against_model(&job(json!({"order": 4, "mach": 0.3})), &parametric, "x").is_ok()
        );
        let discrete = ModelFacts {
            time: "discrete".into(),
            ..linear.clone()
        };
        assert_eq!(field(&job(json!({"order": 4})), &discrete), "model_id");
    }
}
