//! `imposed_poles: {"flutter_job_id", "velocity", "modes"}` of a `realize` request (API.md,
//! paper 001 §II, §VII.C): a finished flutter job's structural roots at one velocity, read from
//! its result document and written into the request as the explicit `re`/`im` list, which is
//! what the job records and the worker parses — the job stays reproducible when the flutter
//! result is deleted later.
//!
//! The document keeps, per mode and velocity, f = |Im p|/2π and NASTRAN's g = 2 Re p/|Im p|,
//! so an oscillating root is p = 2πf·(g/2 + i), in rad/s (the analysis' time is seconds: its
//! k = ωb/V). A real root keeps no value there (g is null), so it cannot be imposed.
//!
//! The frequency variable of the data: `hz` and `rad/s` data take poles in rad/s, as the
//! analysis gives them; `reduced` data are in s̄ = s·b/V (k = ωb/V), so a pole there is
//! p̄ = p·b/V, with b the flutter job's `reference_length` and V the requested velocity.

use faer::c64;
use serde_json::Value;

use crate::contract::aeroelastic_options::FlutterOptionsBody;
use crate::contract::flutter_result::{FlutterCaseView, FlutterModeView, FlutterResult};
use crate::contract::jobs::engine_problem;
use crate::contract::options::{ImposedPolesInput, FLUTTER_OR_LIST};
use crate::contract::Problem;
use crate::numerics::aeroelastic::roots_at::roots_at_velocity;

pub const FIELD: &str = "options.imposed_poles.flutter_job_id";

/// The flutter form of a request, checked on its own.
#[derive(Debug, Clone, PartialEq)]
pub struct FlutterPoles {
    pub job_id: String,
    pub velocity: f64,
    /// None: every mode
    pub modes: Option<Vec<usize>>,
}

/// The flutter form of `options.imposed_poles`, if the request uses it (None otherwise, and
/// when the value does not even parse: the options' own parser says why).
pub fn flutter_poles_request(options: Option<&Value>) -> Result<Option<FlutterPoles>, Problem> {
    let Some(value) = options.and_then(|o| o.get("imposed_poles")) else {
        return Ok(None);
    };
    let Ok(input) = serde_json::from_value::<ImposedPolesInput>(value.clone()) else {
        return Ok(None);
    };
    let Some(job_id) = input.flutter_job_id else {
        return Ok(None);
    };
    if input.re.is_some() || input.im.is_some() {
        return Err(Problem::invalid_field(
            "options.imposed_poles",
            FLUTTER_OR_LIST,
        ));
    }
    let velocity = match input.velocity {
        Some(v) if v.is_finite() && v > 0.0 => v,
        Some(_) => {
            return Err(Problem::invalid_field(
                "options.imposed_poles.velocity",
                "must be a finite velocity > 0",
            ))
        }
        None => {
            return Err(Problem::invalid_field(
                "options.imposed_poles.velocity",
                "is required with `flutter_job_id`: the velocity whose roots are imposed",
            ))
        }
    };
    let modes = input.modes.map(|m| checked_modes(&m)).transpose()?;
    Ok(Some(FlutterPoles {
        job_id,
        velocity,
        modes,
    }))
}

fn checked_modes(modes: &[u64]) -> Result<Vec<usize>, Problem> {
    let distinct = modes
        .iter()
        .enumerate()
        .all(|(i, m)| !modes[..i].contains(m));
    if modes.is_empty() || !distinct {
        return Err(Problem::invalid_field(
            "options.imposed_poles.modes",
            "must be a non-empty list of distinct mode indices",
        ));
    }
    Ok(modes.iter().map(|&m| m as usize).collect())
}

/// What the service read of the flutter job: its result document and resolved options.
pub struct FlutterSource<'a> {
    pub result: &'a str,
    pub options: &'a Value,
}

/// The request's options with the flutter form replaced by the roots it names, one per pair
/// (Im > 0), in the variable of data in `frequency_unit`.
pub fn resolve_flutter_poles(
    options: &Value,
    request: &FlutterPoles,
    source: &FlutterSource<'_>,
    frequency_unit: &str,
) -> Result<Value, Problem> {
    let result: FlutterResult = serde_json::from_str(source.result).map_err(|e| corrupt(&e))?;
    let flutter: FlutterOptionsBody =
        serde_json::from_value(source.options.clone()).map_err(|e| corrupt(&e))?;
    let case = one_case(&result)?;
    let modes = selected_modes(case, request.modes.as_deref())?;
    let curves: Vec<Vec<Option<c64>>> = modes.iter().map(|m| roots(m)).collect();
    let names: Vec<usize> = modes.iter().map(|m| m.mode).collect();
    let poles = roots_at_velocity(&case.velocities, &curves, &names, request.velocity)
        .map_err(engine_problem)?;
    let scale = match frequency_unit {
        // s̄ = s·b/V
        "reduced" => match flutter.reference_length {
            Some(b) => b / request.velocity,
            None => return Err(corrupt(&"no reference_length")),
        },
        _ => 1.0,
    };
    let mut out = options.clone();
    let resolved = ImposedPolesInput {
        re: Some(poles.iter().map(|p| p.re * scale).collect()),
        im: Some(poles.iter().map(|p| p.im * scale).collect()),
        ..ImposedPolesInput::default()
    };
    out["imposed_poles"] = serde_json::to_value(resolved).map_err(|e| corrupt(&e))?;
    Ok(out)
}

fn one_case(result: &FlutterResult) -> Result<&FlutterCaseView, Problem> {
    match result.cases().as_slice() {
        [one] => Ok(one),
        many => Err(Problem::invalid_field(
            FIELD,
            format!(
                "the flutter job analysed {} (Mach, density) cases; the roots to impose are \
                 read from a job with one case (one `mach`, one `density`)",
                many.len()
            ),
        )),
    }
}

fn selected_modes<'a>(
    case: &'a FlutterCaseView,
    wanted: Option<&[usize]>,
) -> Result<Vec<&'a FlutterModeView>, Problem> {
    let Some(wanted) = wanted else {
        return Ok(case.modes.iter().collect());
    };
    wanted
        .iter()
        .map(|&i| {
            case.modes.iter().find(|m| m.mode == i).ok_or_else(|| {
                Problem::invalid_field(
                    "options.imposed_poles.modes",
                    format!(
                        "the flutter result has modes 0 to {}: no mode {i}",
                        case.modes.len().saturating_sub(1)
                    ),
                )
            })
        })
        .collect()
}

/// The root of a mode at each velocity, p = 2πf·(g/2 + i); None where the document keeps no
/// value (a real root, or one that did not converge).
fn roots(mode: &FlutterModeView) -> Vec<Option<c64>> {
    mode.frequency_hz
        .iter()
        .zip(&mode.damping)
        .map(|(&f, g)| {
            let g = (*g)?;
            let omega = std::f64::consts::TAU * f;
            (omega.is_finite() && omega > 0.0 && g.is_finite())
                .then(|| c64::new(0.5 * g * omega, omega))
        })
        .collect()
}

fn corrupt(e: &dyn std::fmt::Display) -> Problem {
    Problem::new(
        500,
        "corrupt flutter job",
        format!("the stored flutter job cannot be read: {e}"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn result() -> String {
        json!({
            "mach": null, "density": 1.2, "velocities": [10.0, 20.0],
            "modes": [
                {"mode": 0, "frequency_hz": [1.0, 1.5], "damping": [-0.2, -0.1],
                 "damping_ratio": [0.1, 0.05], "reduced_frequency": [0.3, 0.2]},
                {"mode": 1, "frequency_hz": [0.0, 2.0], "damping": [null, -0.4],
                 "damping_ratio": [1.0, 0.2], "reduced_frequency": [0.0, 0.3]},
            ],
            "crossings": [], "method": "state_space", "warnings": [],
        })
        .to_string()
    }

    fn flutter_options() -> Value {
        json!({"reference_length": 0.5})
    }

    fn request(v: f64, modes: Option<Vec<usize>>) -> FlutterPoles {
        FlutterPoles {
            job_id: "j".into(),
            velocity: v,
            modes,
        }
    }

    fn resolve(unit: &str, r: &FlutterPoles) -> Result<Value, Problem> {
        let text = result();
        let options = flutter_options();
        let source = FlutterSource {
            result: &text,
            options: &options,
        };
        resolve_flutter_poles(&json!({"method": "sidort"}), r, &source, unit)
    }

    #[test]
    fn a_grid_root_in_rad_s_and_in_the_reduced_variable() {
        let w = std::f64::consts::TAU * 2.0;
        let out = resolve("hz", &request(20.0, Some(vec![1]))).unwrap();
        assert_eq!(out["method"], "sidort");
        let re = out["imposed_poles"]["re"][0].as_f64().unwrap();
        let im = out["imposed_poles"]["im"][0].as_f64().unwrap();
        assert!((re + 0.2 * w).abs() < 1e-14 * w && (im - w).abs() < 1e-14 * w);
        // p̄ = p·b/V
        let out = resolve("reduced", &request(20.0, Some(vec![1]))).unwrap();
        let im = out["imposed_poles"]["im"][0].as_f64().unwrap();
        assert!((im - w * 0.5 / 20.0).abs() < 1e-15);
    }

    #[test]
    fn between_the_grid_the_roots_are_interpolated_and_a_real_root_is_refused() {
        let out = resolve("rad/s", &request(15.0, Some(vec![0]))).unwrap();
        let (w0, w1) = (std::f64::consts::TAU, std::f64::consts::TAU * 1.5);
        let want_im = 0.5 * (w0 + w1);
        let want_re = 0.5 * (-0.1 * w0 - 0.05 * w1);
        assert!((out["imposed_poles"]["im"][0].as_f64().unwrap() - want_im).abs() < 1e-13);
        assert!((out["imposed_poles"]["re"][0].as_f64().unwrap() - want_re).abs() < 1e-13);
        // mode 1 is real at V = 10: every mode at 15 cannot be imposed
        let e = resolve("rad/s", &request(15.0, None)).unwrap_err();
        assert_eq!(e.errors[0].field, "options.imposed_poles.velocity");
        let e = resolve("rad/s", &request(25.0, None)).unwrap_err();
        assert_eq!(e.errors[0].field, "options.imposed_poles.velocity");
        let e = resolve("rad/s", &request(20.0, Some(vec![2]))).unwrap_err();
        assert_eq!(e.errors[0].field, "options.imposed_poles.modes");
        let all = resolve("rad/s", &request(20.0, None)).unwrap();
        assert_eq!(all["imposed_poles"]["re"].as_array().unwrap().len(), 2);
    }

    #[test]
    fn the_request_form_is_checked_on_its_own() {
        let form = |p: Value| flutter_poles_request(Some(&json!({"imposed_poles": p})));
        assert_eq!(form(json!({"re": [1.0], "im": [0.0]})).unwrap(), None);
        let ok = form(json!({"flutter_job_id": "a", "velocity": 3.0, "modes": [1]}));
        assert_eq!(
            ok.unwrap(),
            Some(FlutterPoles {
                job_id: "a".into(),
                velocity: 3.0,
                modes: Some(vec![1]),
            })
        );
        for (body, field) in [
            (
                json!({"flutter_job_id": "a", "velocity": 3.0, "re": [1.0], "im": [0.0]}),
                "options.imposed_poles",
            ),
            (
                json!({"flutter_job_id": "a"}),
                "options.imposed_poles.velocity",
            ),
            (
                json!({"flutter_job_id": "a", "velocity": -1.0}),
                "options.imposed_poles.velocity",
            ),
            (
                json!({"flutter_job_id": "a", "velocity": 1.0, "modes": [1, 1]}),
                "options.imposed_poles.modes",
            ),
        ] {
            let e = form(body).unwrap_err();
            assert_eq!(e.errors[0].field, field);
        }
    }
}
