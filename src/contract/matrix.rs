//! Matrices as arrays of rows (API.md conventions), read with field paths for every problem.

use faer::Mat;
use serde_json::Value;

use crate::contract::problem::Errors;

/// A number, or why it is not one (a string such as "NaN" in its place counts as not finite).
pub fn finite_number(v: &Value) -> Result<f64, &'static str> {
    match v {
        Value::Number(n) => n.as_f64().filter(|x| x.is_finite()).ok_or("not finite"),
        Value::String(_) => Err("not finite"),
        _ => Err("must be a number"),
    }
}

/// Reads a real matrix. `rows`/`cols` fix the expected shape where the context knows it; a
/// matrix with no rows is `[]` whatever its column count.
pub fn read_matrix(
    v: &Value,
    field: &str,
    rows: Option<usize>,
    cols: Option<usize>,
    errors: &mut Errors,
) -> Option<Mat<f64>> {
    let Some(list) = v.as_array() else {
        errors.push(field, "must be an array of rows");
        return None;
    };
    if let Some(r) = rows {
        if list.len() != r {
            errors.push(field, format!("expected {r} rows, found {}", list.len()));
            return None;
        }
    }
    let width = cols.or_else(|| list.first().and_then(|r| r.as_array()).map(|r| r.len()));
    let width = width.unwrap_or(0);
    let mut m = Mat::<f64>::zeros(list.len(), width);
    let mut ok = true;
    for (i, row) in list.iter().enumerate() {
        let Some(entries) = row.as_array() else {
            errors.push(format!("{field}[{i}]"), "must be an array");
            ok = false;
            continue;
        };
        if entries.len() != width {
            errors.push(
                format!("{field}[{i}]"),
                format!("expected {width} columns, found {}", entries.len()),
            );
            ok = false;
            continue;
        }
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

pub fn matrix_json(m: &Mat<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|i| Value::Array((0..m.ncols()).map(|j| number(m[(i, j)])).collect()))
            .collect(),
    )
}

/// JSON has no NaN: a non-finite number (which a valid model never produces) becomes null.
pub fn number(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}
