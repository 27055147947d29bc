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
//! A flutter job may analyse several (Mach, density) cases: `mach` and `density` select one,
//! each needed only when the cases differ in it, matched to the result's value to 1e-9
//! relative. The job records where its `re`/`im` come from in `imposed_poles.from_flutter`
//! (`ImposedFlutterRoots`: job, velocity, modes, the case's Mach and density, the scale).
//!
//! The frequency variable of the data: `hz` and `rad/s` data take poles in rad/s, as the
//! analysis gives them; `reduced` data are in s̄ = s·b/V (k = ωb/V), so a pole there is
//! p̄ = p·b/V, with b the flutter job's `reference_length` and V the requested velocity.

use faer::c64;
use serde_json::Value;

use crate::contract::aeroelastic_options::FlutterOptionsBody;
use crate::contract::flutter_result::{FlutterCaseView, FlutterModeView, FlutterResult};
use crate::contract::jobs::engine_problem;
use crate::contract::options::{
    ImposedFlutterRoots, ImposedPolesInput, RealizeOptionsBody, FLUTTER_OR_LIST,
};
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
    /// The case's Mach number (None: not given)
    pub mach: Option<f64>,
    /// The case's density (None: not given)
    pub density: Option<f64>,
}

/// The fields of the case selection, as the errors name them.
pub const MACH_FIELD: &str = "options.imposed_poles.mach";
pub const DENSITY_FIELD: &str = "options.imposed_poles.density";

/// Relative tolerance of the case selection: a value typed from the result document (or
/// computed the same way as the flutter options') matches the stored one.
const CASE_MATCH: f64 = 1e-9;

/// The flutter form of `options.imposed_poles`, if the request uses it (None otherwise, and
/// when the value does not even parse: the options' own parser says why).
pub fn flutter_poles_request(options: Option<&Value>) -> Result<Option<FlutterPoles>, Problem> {
    let Some(value) = options.and_then(|o| o.get("imposed_poles")) else {
        return Ok(None);
    };
    let Ok(input) = serde_json::from_value::<ImposedPolesInput>(value.clone()) else {
        return Ok(None);
    };
    if input.from_flutter.is_some() {
        return Err(Problem::invalid_field(
            "options.imposed_poles.from_flutter",
            "is written by the service on the job it records (where the resolved `re`/`im` \
             come from), never sent: give `re`/`im` (they reproduce the job) or the flutter \
             form",
        ));
    }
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
    let mach = checked_selector(input.mach, MACH_FIELD, |m| m >= 0.0, "a finite Mach ≥ 0")?;
    let density = checked_selector(
        input.density,
        DENSITY_FIELD,
        |d| d > 0.0,
        "a finite density > 0",
    )?;
    Ok(Some(FlutterPoles {
        job_id,
        velocity,
        modes,
        mach,
        density,
    }))
}

fn checked_selector(
    value: Option<f64>,
    field: &str,
    ok: impl Fn(f64) -> bool,
    what: &str,
) -> Result<Option<f64>, Problem> {
    match value {
        Some(v) if !(v.is_finite() && ok(v)) => {
            Err(Problem::invalid_field(field, format!("must be {what}")))
        }
        other => Ok(other),
    }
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
/// (Im > 0), in the variable of data in `frequency_unit`; and where they come from, for the
/// job's record.
pub fn resolve_flutter_poles(
    options: &Value,
    request: &FlutterPoles,
    source: &FlutterSource<'_>,
    frequency_unit: &str,
) -> Result<(Value, ImposedFlutterRoots), Problem> {
    let result: FlutterResult = serde_json::from_str(source.result).map_err(|e| corrupt(&e))?;
    let flutter: FlutterOptionsBody =
        serde_json::from_value(source.options.clone()).map_err(|e| corrupt(&e))?;
    let case = selected_case(&result.cases(), request.mach, request.density)?;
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
    let origin = ImposedFlutterRoots {
        flutter_job_id: request.job_id.clone(),
        velocity: request.velocity,
        modes: names.iter().map(|&m| m as u64).collect(),
        mach: case.mach,
        density: case.density,
        scale,
    };
    Ok((out, origin))
}

/// The resolved options of the job with `imposed_poles.from_flutter` set: what the job
/// resource shows (and the model's `source.options`); the worker runs the options as sent.
pub fn record_origin(resolved: &Value, origin: ImposedFlutterRoots) -> Result<Value, Problem> {
    let internal = |e: &dyn std::fmt::Display| {
        Problem::new(
            500,
            "internal error",
            format!("cannot record the imposed poles' origin: {e}"),
        )
    };
    let mut body: RealizeOptionsBody =
        serde_json::from_value(resolved.clone()).map_err(|e| internal(&e))?;
    let Some(imposed) = body.imposed_poles.as_mut() else {
        return Err(internal(&"the resolved options impose no poles"));
    };
    imposed.from_flutter = Some(origin);
    serde_json::to_value(body).map_err(|e| internal(&e))
}

/// A flutter case's roots belong to one flight condition (Mach, density, velocity), a
/// parametric dataset spans several Mach numbers — and its models are built by methods that
/// impose no poles (Loewner, minimum-state): refused before the flutter job is read.
pub fn check_not_parametric(
    dataset_mach: Option<&[f64]>,
    mach: Option<f64>,
) -> Result<(), Problem> {
    let Some(machs) = dataset_mach else {
        return Ok(());
    };
    let advice = match mach.and_then(|m| machs.iter().position(|&d| same_value(d, m))) {
        Some(k) => format!("the dataset's sample {k} is at that Mach: "),
        None => String::new(),
    };
    Err(Problem::invalid_field(
        "options.imposed_poles",
        format!(
            "the dataset is parametric (Mach {}): its models are built with \"loewner\" or \
             \"minimum_state\", which impose no poles, and a flutter case's roots hold at \
             one Mach number only; {advice}realize the response at the flutter case's Mach \
             as a non-parametric dataset with \"sidort\" or \"sidpev\"",
            listed(machs)
        ),
    ))
}

fn same_value(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= CASE_MATCH * a.abs().max(b.abs())
}

fn listed(values: &[f64]) -> String {
    let text: Vec<String> = values.iter().map(f64::to_string).collect();
    text.join(", ")
}

/// Distinct values, in the result's order.
fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for v in values {
        if !out.iter().any(|&w| same_value(v, w)) {
            out.push(v);
        }
    }
    out
}

/// The case the request selects: by Mach first, then by density among that Mach's cases;
/// a selector is required only when the remaining cases differ in it.
fn selected_case<'a>(
    cases: &[&'a FlutterCaseView],
    mach: Option<f64>,
    density: Option<f64>,
) -> Result<&'a FlutterCaseView, Problem> {
    let machs = distinct(cases.iter().filter_map(|c| c.mach));
    let at_mach: Vec<&FlutterCaseView> = match mach {
        None if machs.len() > 1 => {
            return Err(Problem::invalid_field(
                MACH_FIELD,
                format!(
                    "is required: the flutter job analysed Mach {}; give the one whose roots \
                     are imposed",
                    listed(&machs)
                ),
            ))
        }
        None => cases.to_vec(),
        Some(m) if machs.is_empty() => {
            return Err(Problem::invalid_field(
                MACH_FIELD,
                format!(
                    "the flutter job analysed no Mach number (a non-parametric input): drop \
                     `mach` ({m})"
                ),
            ))
        }
        Some(m) => {
            let found: Vec<_> = cases
                .iter()
                .copied()
                .filter(|c| c.mach.is_some_and(|cm| same_value(cm, m)))
                .collect();
            if found.is_empty() {
                return Err(Problem::invalid_field(
                    MACH_FIELD,
                    format!(
                        "no case at Mach {m}: the flutter job analysed Mach {}",
                        listed(&machs)
                    ),
                ));
            }
            found
        }
    };
    let densities = distinct(at_mach.iter().map(|c| c.density));
    let at = |what: &str| match mach {
        Some(m) => format!("{what} at Mach {m}"),
        None => what.to_string(),
    };
    let chosen: Vec<_> = match density {
        None if densities.len() > 1 => {
            return Err(Problem::invalid_field(
                DENSITY_FIELD,
                format!(
                    "is required: the flutter job analysed {} {}; give the one whose roots \
                     are imposed",
                    at("the densities"),
                    listed(&densities)
                ),
            ))
        }
        None => at_mach,
        Some(d) => at_mach
            .into_iter()
            .filter(|c| same_value(c.density, d))
            .collect(),
    };
    match chosen.as_slice() {
        [one, ..] => Ok(one),
        [] => Err(Problem::invalid_field(
            DENSITY_FIELD,
            format!(
                "no case at density {}: the flutter job analysed {} {}",
                density.unwrap_or(f64::NAN),
                at("the densities"),
                listed(&densities)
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
            mach: None,
            density: None,
        }
    }

    fn resolve(unit: &str, r: &FlutterPoles) -> Result<Value, Problem> {
        let text = result();
        let options = flutter_options();
        let source = FlutterSource {
            result: &text,
            options: &options,
        };
        resolve_flutter_poles(&json!({"method": "sidort"}), r, &source, unit).map(|(v, _)| v)
    }

    /// Four cases, Mach-major: (0.3, 1.2), (0.3, 0.6), (0.5, 1.2), (0.5, 0.6); the root of
    /// mode 0 at V = 10 has f = 10·M + ρ Hz, so that each case's is told apart.
    fn cases() -> String {
        let case = |m: f64, rho: f64| {
            json!({
                "mach": m, "density": rho, "velocities": [10.0, 20.0],
                "modes": [{"mode": 0, "frequency_hz": [10.0 * m + rho, 1.0],
                           "damping": [-0.2, -0.1], "damping_ratio": [0.1, 0.05],
                           "reduced_frequency": [0.3, 0.2]}],
                "crossings": [],
            })
        };
        json!({"cases": [case(0.3, 1.2), case(0.3, 0.6), case(0.5, 1.2), case(0.5, 0.6)],
               "method": "state_space", "warnings": []})
        .to_string()
    }

    fn select(
        mach: Option<f64>,
        density: Option<f64>,
    ) -> Result<(f64, ImposedFlutterRoots), Problem> {
        let text = cases();
        let options = flutter_options();
        let source = FlutterSource {
            result: &text,
            options: &options,
        };
        let r = FlutterPoles {
            mach,
            density,
            ..request(10.0, None)
        };
        let (out, origin) = resolve_flutter_poles(&json!({}), &r, &source, "hz")?;
        let im = out["imposed_poles"]["im"][0].as_f64().unwrap();
        Ok((im / std::f64::consts::TAU, origin))
    }

    /// The job's record parses back: the command line runs a job's options as recorded, the
    /// `from_flutter` beside the `re`/`im` it explains.
    #[test]
    fn the_recorded_origin_parses_back_to_the_same_poles() {
        use crate::contract::options::{parse_realize_options, resolved_options_json};
        let (options, origin) = {
            let text = result();
            let flutter = flutter_options();
            let source = FlutterSource {
                result: &text,
                options: &flutter,
            };
            let body = json!({"method": "sidort", "order": 4});
            resolve_flutter_poles(&body, &request(20.0, Some(vec![1])), &source, "hz").unwrap()
        };
        let parsed = parse_realize_options(Some(&options)).unwrap();
        let recorded = record_origin(&resolved_options_json(&parsed), origin.clone()).unwrap();
        assert_eq!(
            recorded["imposed_poles"]["from_flutter"]["modes"],
            json!([1])
        );
        let again = parse_realize_options(Some(&recorded)).unwrap();
        assert_eq!(again, parsed);
        assert_eq!(origin.density, 1.2);
        assert_eq!(origin.mach, None);
    }

    #[test]
    fn a_case_of_several_is_selected_by_mach_and_density_and_recorded() {
        let (f, origin) = select(Some(0.5), Some(0.6)).unwrap();
        assert!((f - 5.6).abs() < 1e-12, "{f}");
        assert_eq!(origin.mach, Some(0.5));
        assert_eq!(origin.density, 0.6);
        assert_eq!(origin.modes, vec![0]);
        assert_eq!(origin.scale, 1.0);
        // to 1e-9 relative
        let (f, _) = select(Some(0.3 * (1.0 + 1e-12)), Some(1.2)).unwrap();
        assert!((f - 4.2).abs() < 1e-12, "{f}");
        for (mach, density, field, names) in [
            (None, Some(1.2), MACH_FIELD, "0.3, 0.5"),
            (Some(0.4), Some(1.2), MACH_FIELD, "0.3, 0.5"),
            (Some(0.3), None, DENSITY_FIELD, "1.2, 0.6"),
            (Some(0.3), Some(1.0), DENSITY_FIELD, "1.2, 0.6"),
        ] {
            let e = select(mach, density).unwrap_err();
            assert_eq!(e.errors[0].field, field, "{mach:?} {density:?}");
            assert!(
                e.errors[0].message.contains(names),
                "{}",
                e.errors[0].message
            );
        }
        // a result without Mach numbers: `mach` is refused, one density needs no selector
        let e = resolve(
            "hz",
            &FlutterPoles {
                mach: Some(0.3),
                ..request(20.0, None)
            },
        );
        assert_eq!(e.unwrap_err().errors[0].field, MACH_FIELD);
        let ok = resolve(
            "hz",
            &FlutterPoles {
                density: Some(1.2),
                ..request(20.0, None)
            },
        );
        assert!(ok.is_ok());
        let e = resolve(
            "hz",
            &FlutterPoles {
                density: Some(1.3),
                ..request(20.0, None)
            },
        );
        assert_eq!(e.unwrap_err().errors[0].field, DENSITY_FIELD);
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
                mach: None,
                density: None,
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
            (
                json!({"flutter_job_id": "a", "velocity": 1.0, "mach": -0.5}),
                MACH_FIELD,
            ),
            (
                json!({"flutter_job_id": "a", "velocity": 1.0, "density": 0.0}),
                DENSITY_FIELD,
            ),
            (
                json!({"re": [1.0], "im": [0.0], "from_flutter": {
                    "flutter_job_id": "a", "velocity": 1.0, "modes": [0], "mach": null,
                    "density": 1.2, "scale": 1.0}}),
                "options.imposed_poles.from_flutter",
            ),
        ] {
            let e = form(body).unwrap_err();
            assert_eq!(e.errors[0].field, field);
        }
    }
}
