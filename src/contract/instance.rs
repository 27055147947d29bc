//! The JSON of a model instance (API.md): the body of `GET /v1/models/{id}/state-space`, and
//! the request and response of `POST /v1/models/{id}/evaluate`.

use faer::{c64, Mat};
use serde_json::{json, Value};

use crate::contract::matrix::{finite_number, matrix_json, number};
use crate::contract::problem::Errors;
use crate::contract::Problem;
use crate::numerics::models::instance::Instance as EngineInstance;
use crate::numerics::{Form, FrequencyUnit};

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
    pub fn state_space_json(&self, model_id: &str) -> Value {
        let e = &self.engine;
        let ss = &e.state_space;
        let optional = |m: &Option<Mat<f64>>| m.as_ref().map_or(Value::Null, matrix_json);
        let (d1, d2) = match e.form {
            Form::Ode => (optional(&ss.d1), optional(&ss.d2)),
            Form::Descriptor => (Value::Null, Value::Null),
        };
        json!({
            "model_id": model_id,
            "mach": e.mach,
            "time": e.time.as_str(),
            "sampling_time": e.time.sampling_time(),
            "frequency_unit": e.unit.as_str(),
            "form": e.form.as_str(),
            "order": ss.order(),
            "inputs": self.inputs,
            "outputs": self.outputs,
            "E": optional(&ss.e),
            "A": matrix_json(&ss.a),
            "B": matrix_json(&ss.b),
            "C": matrix_json(&ss.c),
            "D": matrix_json(&ss.d),
            "D1": d1,
            "D2": d2,
            "poles": {
                "re": e.poles.iter().map(|p| number(p.re)).collect::<Vec<_>>(),
                "im": e.poles.iter().map(|p| number(p.im)).collect::<Vec<_>>(),
            },
            "stable": e.stable(),
        })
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
            re.push(complex_json(&h, |z| z.re));
            im.push(complex_json(&h, |z| z.im));
        }
        Ok(json!({
            "mach": self.engine.mach,
            "frequency_unit": unit.as_str(),
            "frequencies": frequencies,
            "re": re,
            "im": im,
        }))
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
        for key in body
            .keys()
            .filter(|k| !["mach", "frequencies", "frequency_unit"].contains(&k.as_str()))
        {
            errors.push(key.clone(), "unknown field");
        }
        let unit = match body.get("frequency_unit") {
            None | Some(Value::Null) => model_unit,
            Some(v) => match v.as_str().and_then(FrequencyUnit::parse) {
                Some(u) if model_unit.conversion_to(u).is_some() => u,
                Some(u) => {
                    errors.push(
                        "frequency_unit",
                        format!(
                            "cannot convert between the model's \"{}\" and \"{}\"",
                            model_unit.as_str(),
                            u.as_str()
                        ),
                    );
                    model_unit
                }
                None => {
                    errors.push("frequency_unit", "must be \"hz\", \"rad/s\" or \"reduced\"");
                    model_unit
                }
            },
        };
        let mut frequencies = Vec::new();
        match body.get("frequencies").and_then(Value::as_array) {
            None => errors.push("frequencies", "is required: an array of numbers"),
            Some(list) => {
                for (k, x) in list.iter().enumerate() {
                    match finite_number(x) {
                        Ok(f) => frequencies.push(f),
                        Err(message) => errors.push(format!("frequencies[{k}]"), message),
                    }
                }
            }
        }
        errors.into_result("the evaluation request")?;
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

fn complex_json(h: &Mat<c64>, part: impl Fn(c64) -> f64) -> Value {
    Value::Array(
        (0..h.nrows())
            .map(|i| Value::Array((0..h.ncols()).map(|j| number(part(h[(i, j)]))).collect()))
            .collect(),
    )
}
