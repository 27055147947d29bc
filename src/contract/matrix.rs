//! Matrices as arrays of rows (API.md conventions), checked with a field path for every problem.

use std::fmt;

use faer::Mat;
use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::contract::problem::Errors;

/// A matrix entry of a typed body: a JSON number. A string in its place (the lenient reader
/// passes `NaN`, `Infinity` and out-of-range numbers as strings) is refused as not finite.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(transparent)]
pub struct Entry(pub f64);

impl<'de> Deserialize<'de> for Entry {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Entry, D::Error> {
        struct EntryVisitor;
        impl Visitor<'_> for EntryVisitor {
            type Value = Entry;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a finite number")
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<Entry, E> {
                if x.is_finite() {
                    Ok(Entry(x))
                } else {
                    Err(E::custom("not finite"))
                }
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<Entry, E> {
                Ok(Entry(x as f64))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<Entry, E> {
                Ok(Entry(x as f64))
            }
            fn visit_str<E: de::Error>(self, _: &str) -> Result<Entry, E> {
                Err(E::custom("not finite"))
            }
        }
        deserializer.deserialize_any(EntryVisitor)
    }
}

/// A typed matrix as its rows: every row as long as the first (or `cols`), `rows` of them
/// where the context fixes it; a matrix with no rows is `[]` whatever its column count.
pub fn matrix_from_rows(
    list: &[Vec<Entry>],
    field: &str,
    rows: Option<usize>,
    cols: Option<usize>,
    errors: &mut Errors,
) -> Option<Mat<f64>> {
    if let Some(r) = rows {
        if list.len() != r {
            errors.push(field, format!("expected {r} rows, found {}", list.len()));
            return None;
        }
    }
    let width = cols.or_else(|| list.first().map(Vec::len)).unwrap_or(0);
    let mut ok = true;
    for (i, row) in list.iter().enumerate() {
        if row.len() != width {
            errors.push(
                format!("{field}[{i}]"),
                format!("expected {width} columns, found {}", row.len()),
            );
            ok = false;
        }
    }
    ok.then(|| Mat::from_fn(list.len(), width, |i, j| list[i][j].0))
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
