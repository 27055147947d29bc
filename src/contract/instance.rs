//! The JSON of a model instance (API.md): the body of `GET /v1/models/{id}/state-space`, and
//! the request and response of `POST /v1/models/{id}/evaluate`.

use faer::{c64, Mat};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

use crate::contract::names::{self, TimeDomain};
use crate::contract::problem::Errors;
use crate::contract::typed::{parse_object, rows};
use crate::contract::Problem;
use crate::numerics::models::instance::Instance as EngineInstance;
use crate::numerics::{Form, FrequencyUnit};

#[derive(Serialize, ToSchema)]
pub struct ComplexVector {
    pub re: Vec<f64>,
    pub im: Vec<f64>,
}

/// Body of `GET /v1/models/{id}/state-space`. For `form=ode` E is null and the polynomial
/// part sits in D, D1, D2; for `form=descriptor` D1 and D2 are null.
#[derive(Serialize, ToSchema)]
pub struct StateSpace {
    pub model_id: String,
    pub mach: Option<f64>,
    pub time: TimeDomain,
    pub sampling_time: Option<f64>,
    pub frequency_unit: names::FrequencyUnit,
    pub form: names::Form,
    pub order: u64,
    /// The model's input names; null when it has none.
    pub inputs: Option<Vec<String>>,
    /// The model's output names; null when it has none.
    pub outputs: Option<Vec<String>>,
    #[serde(rename = "E")]
    pub e: Option<Vec<Vec<f64>>>,
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    pub c: Vec<Vec<f64>>,
    #[serde(rename = "D")]
    pub d: Vec<Vec<f64>>,
    #[serde(rename = "D1")]
    pub d1: Option<Vec<Vec<f64>>>,
    #[serde(rename = "D2")]
    pub d2: Option<Vec<Vec<f64>>>,
    pub poles: ComplexVector,
    pub stable: bool,
}

/// Body of `POST /v1/models/{id}/evaluate`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"mach": 0.45, "frequencies": [0.01, 0.1, 1.0], "frequency_unit": "reduced"}))]
pub struct EvaluateRequest {
    /// Required for a parametric model (within mach_range), forbidden otherwise.
    pub mach: Option<f64>,
    /// At most `server.evaluate_max_points` values. A discrete-time model (sampling time h) is
    /// evaluated at z = e^{iωh}; a frequency above its Nyquist frequency π/h (|ω| > π/h, or
    /// |f| > 1/(2h) in Hz) is a 422 naming `frequencies`.
    pub frequencies: Vec<f64>,
    /// Defaults to the model's; rad/s ↔ hz converts, reduced ↔ physical is a 422.
    pub frequency_unit: Option<names::FrequencyUnit>,
}

#[derive(Serialize, ToSchema)]
pub struct EvaluateResponse {
    pub mach: Option<f64>,
    pub frequency_unit: names::FrequencyUnit,
    pub frequencies: Vec<f64>,
    /// `[n_frequencies][n_outputs][n_inputs]`
    pub re: Vec<Vec<Vec<f64>>>,
    /// Same shape as `re`.
    pub im: Vec<Vec<Vec<f64>>>,
}

/// An engine instance with what the contract shows beside it: names and the model's quality.
pub struct Instance {
    pub engine: EngineInstance,
    pub inputs: Option<Vec<String>>,
    pub outputs: Option<Vec<String>>,
    pub quality: Option<Value>,
}

impl Instance {
    /// Bytes it holds: the engine's arrays, the channel names and the quality document.
    pub fn heap_bytes(&self) -> u64 {
        let names = |n: &Option<Vec<String>>| {
            n.as_ref()
                .map_or(0, |n| n.iter().map(|s| s.len() as u64 + 24).sum())
        };
        let quality = self.quality.as_ref().map_or(0, |q| {
            serde_json::to_string(q).map_or(0, |t| t.len() as u64)
        });
        self.engine.heap_bytes() + names(&self.inputs) + names(&self.outputs) + quality
    }

    pub fn stable(&self) -> bool {
        self.engine.stable()
    }

    /// The body of `GET /v1/models/{id}/state-space`.
    pub fn state_space(&self, model_id: &str) -> StateSpace {
        let e = &self.engine;
        let ss = &e.state_space;
        let optional = |m: &Option<Mat<f64>>| m.as_ref().map(rows);
        let (d1, d2) = match e.form {
            Form::Ode => (optional(&ss.d1), optional(&ss.d2)),
            Form::Descriptor => (None, None),
        };
        StateSpace {
            model_id: model_id.to_string(),
            mach: e.mach,
            time: e.time.into(),
            sampling_time: e.time.sampling_time(),
            frequency_unit: e.unit.into(),
            form: e.form.into(),
            order: ss.order() as u64,
            inputs: self.inputs.clone(),
            outputs: self.outputs.clone(),
            e: optional(&ss.e),
            a: rows(&ss.a),
            b: rows(&ss.b),
            c: rows(&ss.c),
            d: rows(&ss.d),
            d1,
            d2,
            poles: ComplexVector {
                re: e.poles.iter().map(|p| p.re).collect(),
                im: e.poles.iter().map(|p| p.im).collect(),
            },
            stable: e.stable(),
        }
    }

    /// The body of `GET /v1/models/{id}/state-space` as JSON.
    pub fn state_space_json(&self, model_id: &str) -> Value {
        serde_json::to_value(self.state_space(model_id)).unwrap_or(Value::Null)
    }

    /// The state-space body with the model's quality block (the command line's output).
    pub fn state_space_with_quality_json(&self, model_id: Option<&str>) -> Value {
        let mut v = self.state_space_json(model_id.unwrap_or(""));
        v["model_id"] = model_id.map_or(Value::Null, |id| Value::String(id.to_string()));
        v["quality"] = self.quality.clone().unwrap_or(Value::Null);
        v
    }

    /// Body and response of `POST /v1/models/{id}/evaluate`.
    pub fn evaluate_json(&self, request: &Value) -> Result<Value, Problem> {
        let response = self.evaluate(request)?;
        Ok(serde_json::to_value(response).unwrap_or(Value::Null))
    }

    fn evaluate(&self, request: &Value) -> Result<EvaluateResponse, Problem> {
        let (frequencies, unit) = self.evaluation_request(request)?;
        let model_unit = self.engine.unit;
        let factor = model_unit.conversion_to(unit).map_or(1.0, |f| 1.0 / f);
        if let Some(h) = self.engine.time.sampling_time() {
            check_nyquist(&frequencies, |f| model_unit.angular(f * factor), h, unit)?;
        }
        let mut re = Vec::with_capacity(frequencies.len());
        let mut im = Vec::with_capacity(frequencies.len());
        for (k, &f) in frequencies.iter().enumerate() {
            let omega = model_unit.angular(f * factor);
            let singular = || {
                Problem::invalid_field(
                    format!("frequencies[{k}]"),
                    "the model is singular at this frequency",
                )
            };
            let h = self.engine.response_at(omega).map_err(|_| singular())?;
            // JSON has no infinity: at (or within rounding of) a pole the response overflows,
            // and a silent null in its place would read as a missing value (issue 23)
            if !(0..h.nrows()).all(|i| (0..h.ncols()).all(|j| h[(i, j)].is_finite())) {
                return Err(singular());
            }
            re.push(complex_rows(&h, |z| z.re));
            im.push(complex_rows(&h, |z| z.im));
        }
        Ok(EvaluateResponse {
            mach: self.engine.mach,
            frequency_unit: unit.into(),
            frequencies,
            re,
            im,
        })
    }

    fn evaluation_request(&self, request: &Value) -> Result<(Vec<f64>, FrequencyUnit), Problem> {
        let model_unit = self.engine.unit;
        let mut errors = Errors::default();
        let Some(body) = request.as_object() else {
            return Err(Problem::invalid_field(
                "",
                "the request must be a JSON object",
            ));
        };
        let typed = parse_object::<EvaluateRequest>(body, "", &mut errors);
        let unit = match typed.as_ref().and_then(|t| t.frequency_unit) {
            None => model_unit,
            Some(u) => {
                let u = FrequencyUnit::from(u);
                if model_unit.conversion_to(u).is_none() {
                    errors.push(
                        "frequency_unit",
                        format!(
                            "cannot convert between the model's \"{}\" and \"{}\"",
                            model_unit.as_str(),
                            u.as_str()
                        ),
                    );
                }
                u
            }
        };
        errors.into_result("the evaluation request")?;
        let frequencies = typed.map(|t| t.frequencies).unwrap_or_default();
        Ok((frequencies, unit))
    }
}

/// A discrete-time model's response is 2π/h-periodic in ω: above the Nyquist frequency π/h
/// it repeats (aliases) the band below and means nothing physical, so such frequencies are
/// refused. A frequency within a relative 1e-12 of π/h (rounding of a computed π/h) is the
/// Nyquist frequency.
fn check_nyquist(
    frequencies: &[f64],
    angular: impl Fn(f64) -> f64,
    h: f64,
    unit: FrequencyUnit,
) -> Result<(), Problem> {
    let nyquist = std::f64::consts::PI / h;
    let above: Vec<usize> = (0..frequencies.len())
        .filter(|&k| angular(frequencies[k]).abs() > nyquist * (1.0 + 1e-12))
        .collect();
    if above.is_empty() {
        return Ok(());
    }
    let limit = match unit {
        FrequencyUnit::Hz => format!("{} Hz", 0.5 / h),
        _ => format!("{nyquist} rad/s"),
    };
    Err(Problem::invalid_field(
        "frequencies",
        format!(
            "{} frequencies (the first: frequencies[{}] = {}) are above the Nyquist frequency \
             π/h = {limit} of this discrete-time model (sampling time {h} s), where its response \
             only repeats the band below",
            above.len(),
            above[0],
            frequencies[above[0]]
        ),
    ))
}

fn complex_rows(h: &Mat<c64>, part: impl Fn(c64) -> f64) -> Vec<Vec<f64>> {
    (0..h.nrows())
        .map(|i| (0..h.ncols()).map(|j| part(h[(i, j)])).collect())
        .collect()
}
