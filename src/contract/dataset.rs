//! `POST /v1/datasets` bodies: complete validation with a field path for every problem, then
//! conversion into the engine's `FrequencyData`.

use faer::{c64, Mat};
use serde_json::{Map, Value};

use crate::contract::matrix::finite_number;
use crate::contract::problem::Errors;
use crate::contract::Problem;
use crate::numerics::{FrequencyData, FrequencyUnit, Sample};

const FIELDS: [&str; 8] = [
    "name",
    "description",
    "inputs",
    "outputs",
    "frequency_unit",
    "frequencies",
    "parameter",
    "samples",
];

/// A validated dataset: its summary fields and the engine data.
#[derive(Debug, Clone)]
pub struct Dataset {
    pub name: String,
    pub description: Option<String>,
    pub inputs: Option<Vec<String>>,
    pub outputs: Option<Vec<String>>,
    pub frequency_unit: FrequencyUnit,
    pub n_inputs: usize,
    pub n_outputs: usize,
    pub n_frequencies: usize,
    pub parameter: Option<String>,
    pub mach: Option<Vec<f64>>,
    pub data: FrequencyData,
}

pub fn validate_dataset(v: &Value) -> Result<Dataset, Problem> {
    let Some(body) = v.as_object() else {
        return Err(Problem::invalid_field(
            "",
            "the dataset must be a JSON object",
        ));
    };
    let mut errors = Errors::default();
    for key in body.keys().filter(|k| !FIELDS.contains(&k.as_str())) {
        errors.push(key.clone(), "unknown field");
    }
    let name = text_field(body, "name", true, &mut errors);
    let description = text_field(body, "description", false, &mut errors);
    let unit = frequency_unit(body, &mut errors);
    let frequencies = frequencies(body, &mut errors);
    let parametric = parameter(body, &mut errors);
    let samples = samples(
        body,
        parametric,
        frequencies.as_ref().map(Vec::len),
        &mut errors,
    );
    let (n_outputs, n_inputs) = samples
        .as_ref()
        .and_then(|s| s.first())
        .and_then(|s| s.values.first())
        .map_or((0, 0), |m| (m.nrows(), m.ncols()));
    let inputs = names(body, "inputs", n_inputs, samples.is_some(), &mut errors);
    let outputs = names(body, "outputs", n_outputs, samples.is_some(), &mut errors);
    errors.into_result("the dataset")?;

    let (Some(name), Some(unit), Some(frequencies), Some(samples)) =
        (name, unit, frequencies, samples)
    else {
        return Err(Problem::invalid_field("", "incomplete dataset"));
    };
    let mach = parametric.then(|| samples.iter().filter_map(|s| s.mach).collect());
    let n_frequencies = frequencies.len();
    let data = FrequencyData::new(unit, frequencies, samples)
        .map_err(|e| Problem::invalid_field("", e.to_string()))?;
    Ok(Dataset {
        name,
        description,
        inputs,
        outputs,
        frequency_unit: unit,
        n_inputs,
        n_outputs,
        n_frequencies,
        parameter: parametric.then(|| "mach".to_string()),
        mach,
        data,
    })
}

fn text_field(
    body: &Map<String, Value>,
    key: &str,
    required: bool,
    errors: &mut Errors,
) -> Option<String> {
    match body.get(key) {
        Some(Value::String(s)) if !(required && s.trim().is_empty()) => Some(s.clone()),
        Some(Value::String(_)) => {
            errors.push(key, "must not be empty");
            None
        }
        None | Some(Value::Null) if !required => None,
        None => {
            errors.push(key, "is required");
            None
        }
        Some(_) => {
            errors.push(key, "must be a string");
            None
        }
    }
}

fn frequency_unit(body: &Map<String, Value>, errors: &mut Errors) -> Option<FrequencyUnit> {
    match body.get("frequency_unit") {
        None => {
            errors.push("frequency_unit", "is required");
            None
        }
        Some(v) => {
            let unit = v.as_str().and_then(FrequencyUnit::parse);
            if unit.is_none() {
                errors.push("frequency_unit", "must be \"hz\", \"rad/s\" or \"reduced\"");
            }
            unit
        }
    }
}

fn frequencies(body: &Map<String, Value>, errors: &mut Errors) -> Option<Vec<f64>> {
    let Some(list) = body.get("frequencies").and_then(Value::as_array) else {
        errors.push("frequencies", "is required: an array of numbers");
        return None;
    };
    if list.len() < 2 {
        errors.push("frequencies", "at least 2 frequencies are needed");
    }
    let mut values = Vec::with_capacity(list.len());
    let mut ok = list.len() >= 2;
    for (k, x) in list.iter().enumerate() {
        let field = format!("frequencies[{k}]");
        match finite_number(x) {
            Ok(f) if f < 0.0 => {
                errors.push(field, "must not be negative");
                ok = false;
            }
            Ok(f) => {
                if let Some(&previous) = values.last() {
                    if f <= previous {
                        errors.push(field, "frequencies must be strictly increasing");
                        ok = false;
                    }
                }
                values.push(f);
            }
            Err(message) => {
                errors.push(field, message);
                ok = false;
            }
        }
    }
    ok.then_some(values)
}

/// true for a parametric ("mach") dataset.
fn parameter(body: &Map<String, Value>, errors: &mut Errors) -> bool {
    match body.get("parameter") {
        None | Some(Value::Null) => false,
        Some(Value::String(s)) if s == "mach" => true,
        Some(_) => {
            errors.push("parameter", "must be \"mach\" or absent");
            false
        }
    }
}

fn samples(
    body: &Map<String, Value>,
    parametric: bool,
    n_frequencies: Option<usize>,
    errors: &mut Errors,
) -> Option<Vec<Sample>> {
    let Some(list) = body.get("samples").and_then(Value::as_array) else {
        errors.push("samples", "is required: an array of samples");
        return None;
    };
    if parametric && list.len() < 2 {
        errors.push("samples", "a parametric dataset needs two or more samples");
    }
    if !parametric && list.len() != 1 {
        errors.push(
            "samples",
            "a dataset without `parameter` has exactly one sample",
        );
    }
    let mut shape: Option<(usize, usize)> = None;
    let mut parsed = Vec::with_capacity(list.len());
    let mut ok = !list.is_empty();
    for (k, sample) in list.iter().enumerate() {
        match one_sample(sample, k, parametric, n_frequencies, &mut shape, errors) {
            Some(s) => parsed.push(s),
            None => ok = false,
        }
    }
    let distinct = check_mach_values(&parsed, errors);
    let count_ok = if parametric {
        list.len() >= 2
    } else {
        list.len() == 1
    };
    (ok && distinct && count_ok).then_some(parsed)
}

fn one_sample(
    sample: &Value,
    k: usize,
    parametric: bool,
    n_frequencies: Option<usize>,
    shape: &mut Option<(usize, usize)>,
    errors: &mut Errors,
) -> Option<Sample> {
    let prefix = format!("samples[{k}]");
    let Some(object) = sample.as_object() else {
        errors.push(prefix, "must be an object with `re` and `im`");
        return None;
    };
    for key in object
        .keys()
        .filter(|key| !["mach", "re", "im"].contains(&key.as_str()))
    {
        errors.push(format!("{prefix}.{key}"), "unknown field");
    }
    let mach = sample_mach(object, &prefix, parametric, errors);
    let re = complex_part(
        object.get("re"),
        &format!("{prefix}.re"),
        n_frequencies,
        shape,
        errors,
    );
    let im = complex_part(
        object.get("im"),
        &format!("{prefix}.im"),
        n_frequencies,
        shape,
        errors,
    );
    let (re, im) = (re?, im?);
    let values = re
        .iter()
        .zip(&im)
        .map(|(r, i)| Mat::from_fn(r.nrows(), r.ncols(), |a, b| c64::new(r[(a, b)], i[(a, b)])))
        .collect();
    Some(Sample { mach, values })
}

fn sample_mach(
    object: &Map<String, Value>,
    prefix: &str,
    parametric: bool,
    errors: &mut Errors,
) -> Option<f64> {
    let field = format!("{prefix}.mach");
    match (object.get("mach"), parametric) {
        (None | Some(Value::Null), false) => None,
        (Some(_), false) => {
            errors.push(
                field,
                "only a parametric dataset (\"parameter\": \"mach\") has Mach values",
            );
            None
        }
        (None | Some(Value::Null), true) => {
            errors.push(field, "is required in a parametric dataset");
            None
        }
        (Some(v), true) => match finite_number(v) {
            Ok(m) if (0.0..1.0).contains(&m) => Some(m),
            Ok(_) => {
                errors.push(field, "must lie in [0, 1)");
                None
            }
            Err(message) => {
                errors.push(field, message);
                None
            }
        },
    }
}

/// false when two samples share a Mach value.
fn check_mach_values(samples: &[Sample], errors: &mut Errors) -> bool {
    let mut distinct = true;
    for (k, s) in samples.iter().enumerate() {
        let Some(m) = s.mach else { continue };
        if samples[..k].iter().any(|t| t.mach == Some(m)) {
            errors.push(
                format!("samples[{k}].mach"),
                format!("Mach {m} appears twice"),
            );
            distinct = false;
        }
    }
    distinct
}

/// Reads one `[n_f][n_y][n_u]` real array; the first one read fixes (n_y, n_u) for all others.
fn complex_part(
    v: Option<&Value>,
    field: &str,
    n_frequencies: Option<usize>,
    shape: &mut Option<(usize, usize)>,
    errors: &mut Errors,
) -> Option<Vec<Mat<f64>>> {
    let Some(list) = v.and_then(Value::as_array) else {
        errors.push(
            field,
            "is required: an array [n_frequencies][n_outputs][n_inputs]",
        );
        return None;
    };
    if let Some(n) = n_frequencies {
        if list.len() != n {
            errors.push(
                field,
                format!("expected {n} frequencies, found {}", list.len()),
            );
            return None;
        }
    }
    let mut out = Vec::with_capacity(list.len());
    let mut ok = true;
    for (k, entry) in list.iter().enumerate() {
        let path = format!("{field}[{k}]");
        match transfer_matrix(entry, &path, shape, errors) {
            Some(m) => out.push(m),
            None => ok = false,
        }
    }
    ok.then_some(out)
}

fn transfer_matrix(
    v: &Value,
    field: &str,
    shape: &mut Option<(usize, usize)>,
    errors: &mut Errors,
) -> Option<Mat<f64>> {
    let Some(rows) = v.as_array() else {
        errors.push(field, "must be an array of rows");
        return None;
    };
    let first_width = rows.first().and_then(Value::as_array).map_or(0, Vec::len);
    let (n_y, n_u) = *shape.get_or_insert((rows.len(), first_width));
    if n_y == 0 || n_u == 0 {
        errors.push(
            field,
            "transfer matrices need at least one output and one input",
        );
        return None;
    }
    if rows.len() != n_y {
        errors.push(
            field,
            format!("expected {n_y} outputs (rows), found {}", rows.len()),
        );
        return None;
    }
    let mut m = Mat::<f64>::zeros(n_y, n_u);
    let mut ok = true;
    for (i, row) in rows.iter().enumerate() {
        let Some(entries) = row.as_array().filter(|r| r.len() == n_u) else {
            errors.push(
                format!("{field}[{i}]"),
                format!("expected {n_u} inputs (columns)"),
            );
            ok = false;
            continue;
        };
        for (j, x) in entries.iter().enumerate() {
            match finite_number(x) {
                Ok(x) => m[(i, j)] = x,
                Err(message) => {
                    errors.push(format!("{field}[{i}][{j}]"), message);
                    ok = false;
                }
            }
        }
    }
    ok.then_some(m)
}

fn names(
    body: &Map<String, Value>,
    key: &str,
    expected: usize,
    shape_known: bool,
    errors: &mut Errors,
) -> Option<Vec<String>> {
    let v = body.get(key)?;
    if v.is_null() {
        return None;
    }
    let Some(list) = v.as_array() else {
        errors.push(key, "must be an array of strings");
        return None;
    };
    let names: Option<Vec<String>> = list
        .iter()
        .map(|n| n.as_str().map(str::to_string))
        .collect();
    let Some(names) = names else {
        errors.push(key, "must be an array of strings");
        return None;
    };
    if shape_known && names.len() != expected {
        errors.push(
            key,
            format!("has {} names but the data has {expected}", names.len()),
        );
    }
    Some(names)
}
