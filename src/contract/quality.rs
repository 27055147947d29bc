//! The `quality` block of API.md from the engine's `Quality`.

use serde_json::{json, Value};

use crate::contract::matrix::number;
use crate::numerics::discretization::LoewnerSize;
use crate::numerics::models::quality::{
    ComparisonRow, DiscretizationQuality, HeldOut, Quality, ReductionQuality,
};

/// Singular values beyond this many carry no information for choosing an order.
const REPORTED_SINGULAR_VALUES: usize = 200;

pub fn quality_json(q: &Quality) -> Value {
    if let Some(r) = &q.reduction {
        return reduced_quality_json(q, r);
    }
    if let Some(d) = &q.discretization {
        let mut v = json!({
            "stable": q.stable,
            "states": q.states,
            "discretization": discretization_json(d),
        });
        if !q.warnings.is_empty() {
            v["warnings"] = json!(q.warnings);
        }
        return v;
    }
    let mut v = json!({
        "normalized_error": number(q.normalized_error),
        "max_abs_error": number(q.max_abs_error),
        "singular_values": q.singular_values.iter().take(REPORTED_SINGULAR_VALUES).map(|&s| number(s)).collect::<Vec<_>>(),
        "stable": q.stable,
    });
    if !q.per_mach.is_empty() {
        v["per_mach"] = q
            .per_mach
            .iter()
            .map(|t| json!({"mach": t.mach, "normalized_error": number(t.normalized_error)}))
            .collect();
    }
    if !q.warnings.is_empty() {
        v["warnings"] = json!(q.warnings);
    }
    if q.states > 0 {
        v["states"] = json!(q.states);
        v["fit_error"] = number(q.fit_error);
        v["validation_error"] = q.validation.as_ref().map_or(Value::Null, held_out_json);
    }
    if !q.candidates.is_empty() {
        v["candidates"] = q
            .candidates
            .iter()
            .map(|c| {
                json!({
                    "states": c.states,
                    "fit_error": number(c.fit_error),
                    "validation_error": c.validation_error.map(number),
                })
            })
            .collect();
    }
    if !q.comparison.is_empty() {
        v["comparison"] = q.comparison.iter().map(comparison_json).collect();
    }
    v
}

fn held_out_json(h: &HeldOut) -> Value {
    let mut v = json!({
        "value": number(h.error),
        "mean": number(h.mean),
        "standard_error": number(h.standard_error),
        "method": h.scheme.as_str(),
        "refits": h.refits,
        "points": h.points,
        "measure": "worst over the left-out frequencies of ‖Ĥ − H‖_F / ‖H‖_F, each refitted without it with the same options",
    });
    if let Some(r) = h.refinement {
        v["refinement"] = json!(r.as_str());
        if let Some(n) = r.iterations() {
            v["refinement_iterations"] = json!(n);
        }
    }
    if !h.alternatives.is_empty() {
        v["alternatives"] = h
            .alternatives
            .iter()
            .map(|(r, e)| {
                let mut a = json!({"refinement": r.as_str(), "value": number(*e)});
                if let Some(n) = r.iterations() {
                    a["iterations"] = json!(n);
                }
                a
            })
            .collect();
    }
    v
}

pub fn comparison_json(r: &ComparisonRow) -> Value {
    json!({
        "method": r.method,
        "states": r.states,
        "fit_error": r.fit_error.map(number),
        "validation_error": r.validation_error.map(number),
        "seconds": r.seconds,
        "note": r.note,
    })
}

/// A model made by a reduce job: not fitted to data, so no data errors; its stability, its
/// states and the `reduction` block.
fn reduced_quality_json(q: &Quality, r: &ReductionQuality) -> Value {
    let mut v = json!({
        "stable": q.stable,
        "states": q.states,
        "reduction": reduction_json(r),
    });
    if !q.warnings.is_empty() {
        v["warnings"] = json!(q.warnings);
    }
    v
}

/// The `reduction` block: every field always present, null where it does not apply.
pub fn reduction_json(r: &ReductionQuality) -> Value {
    let mut stages = serde_json::Map::new();
    for (name, seconds) in &r.stage_seconds {
        let before = stages.get(*name).and_then(Value::as_f64).unwrap_or(0.0);
        stages.insert(name.to_string(), number(before + seconds));
    }
    json!({
        "method": r.method,
        "states": r.states,
        "input_states": r.input_states,
        "hankel_singular_values": r.hankel_singular_values.iter().map(|&s| number(s)).collect::<Vec<_>>(),
        "hinf_bound": r.hinf_bound.map(number),
        "h2_error": number(r.h2_error),
        "hinf_error": number(r.hinf_error),
        "band_h2_error": r.band_h2_error.map(number),
        "hinf_grid_points": r.hinf_grid_points,
        "unstable_states_kept": r.unstable_states_kept,
        "iterations": r.iterations,
        "converged": r.converged,
        "stage_seconds": stages,
    })
}

/// The `discretization` block: every field always present, null where it does not apply.
pub fn discretization_json(d: &DiscretizationQuality) -> Value {
    let loewner = d.loewner.map(|l| {
        let (order, states) = match l.size {
            Some(LoewnerSize::Order(r)) => (json!(r), Value::Null),
            Some(LoewnerSize::States(n)) => (Value::Null, json!(n)),
            None => (Value::Null, Value::Null),
        };
        json!({
            "points": l.points,
            "sample_spacing": number(d.nyquist_frequency / l.points as f64),
            "order": order,
            "states": states,
            "stabilize": l.stabilize.as_str(),
        })
    });
    json!({
        "method": d.method,
        "sampling_time": number(d.sampling_time),
        "nyquist_frequency": number(d.nyquist_frequency),
        "error": number(d.error),
        "measure": "paper 004 eq. (36): max over the grid of ‖K(iω) − R(iω)·K_d(e^{iωh})‖₂ / max over the grid of ‖K(iω)‖₂, R(s) = (1 − e^{−sh})/(sh)",
        "absolute_error": number(d.absolute_error),
        "error_frequency": number(d.error_frequency),
        "peak_gain": number(d.peak_gain),
        "grid": {
            "points": d.grid_points,
            "spacing": number(d.grid_spacing),
            "first": number(d.grid_first),
            "last": number(d.grid_last),
            "refinement_points": d.refinement_points,
        },
        "states": d.states,
        "input_states": d.input_states,
        "largest_pole_modulus": number(d.largest_pole_modulus),
        "input_stable": d.input_stable,
        "input_fastest_pole": number(d.input_fastest_pole),
        "prewarp": d.prewarp.map(number),
        "loewner": loewner,
        "stage_seconds": {
            "method": number(d.method_seconds),
            "error": number(d.error_seconds),
        },
    })
}
