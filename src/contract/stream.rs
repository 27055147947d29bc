//! Reading large request bodies straight into typed arrays: serde visitors that never build a
//! `serde_json::Value` tree, accept any JSON in any place (a wrong type is a field error, not a
//! parse failure), record every problem with its field path, and stop storing values past a
//! configured count so that memory stays bounded by what the data may cost.

use std::fmt;

use serde::de::{DeserializeSeed, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};

use crate::contract::problem::Errors;

/// A number as the contract sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Number {
    Finite(f64),
    /// NaN, ±Infinity, beyond the double range, or a string in a number's place
    NotFinite,
    /// any other JSON value
    NotANumber,
    /// null (absent, for an optional number)
    Null,
}

impl Number {
    pub fn message(self) -> &'static str {
        match self {
            Number::Finite(_) => "",
            Number::NotFinite => "not finite",
            Number::NotANumber | Number::Null => "must be a number",
        }
    }
}

/// Reads one JSON value as a `Number`, whatever it is.
pub struct NumberSeed;

impl<'de> DeserializeSeed<'de> for NumberSeed {
    type Value = Number;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Number, D::Error> {
        d.deserialize_any(NumberVisitor)
    }
}

struct NumberVisitor;

impl<'de> Visitor<'de> for NumberVisitor {
    type Value = Number;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number")
    }
    fn visit_f64<E>(self, v: f64) -> Result<Number, E> {
        Ok(if v.is_finite() {
            Number::Finite(v)
        } else {
            Number::NotFinite
        })
    }
    fn visit_i64<E>(self, v: i64) -> Result<Number, E> {
        Ok(Number::Finite(v as f64))
    }
    fn visit_u64<E>(self, v: u64) -> Result<Number, E> {
        Ok(Number::Finite(v as f64))
    }
    fn visit_str<E>(self, _: &str) -> Result<Number, E> {
        Ok(Number::NotFinite)
    }
    fn visit_bool<E>(self, _: bool) -> Result<Number, E> {
        Ok(Number::NotANumber)
    }
    fn visit_unit<E>(self) -> Result<Number, E> {
        Ok(Number::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Number, A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(Number::NotANumber)
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Number, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(Number::NotANumber)
    }
}

/// A list of numbers (`frequencies`), each checked; None where the value was not a list.
pub struct NumberListSeed<'a> {
    pub field: &'a str,
    pub errors: &'a mut Errors,
}

impl<'de> DeserializeSeed<'de> for NumberListSeed<'_> {
    type Value = Option<Vec<Number>>;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for NumberListSeed<'_> {
    type Value = Option<Vec<Number>>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an array of numbers")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut out = Vec::new();
        while let Some(n) = seq.next_element_seed(NumberSeed)? {
            out.push(n);
        }
        Ok(Some(out))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        self.errors.push(self.field, "must be an array of numbers");
        Ok(None)
    }
    fn visit_str<E>(self, _: &str) -> Result<Self::Value, E> {
        self.errors.push(self.field, "must be an array of numbers");
        Ok(None)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Self::Value, E> {
        self.errors.push(self.field, "must be an array of numbers");
        Ok(None)
    }
    fn visit_i64<E>(self, _: i64) -> Result<Self::Value, E> {
        self.errors.push(self.field, "must be an array of numbers");
        Ok(None)
    }
    fn visit_u64<E>(self, _: u64) -> Result<Self::Value, E> {
        self.errors.push(self.field, "must be an array of numbers");
        Ok(None)
    }
    fn visit_bool<E>(self, _: bool) -> Result<Self::Value, E> {
        self.errors.push(self.field, "must be an array of numbers");
        Ok(None)
    }
    fn visit_unit<E>(self) -> Result<Self::Value, E> {
        self.errors.push(self.field, "must be an array of numbers");
        Ok(None)
    }
}

/// A `[n][rows][cols]` array of numbers read into one flat buffer, the first matrix fixing the
/// shape of all others. Problems are recorded under `field` with their indices.
pub struct Array3 {
    pub values: Vec<f64>,
    /// number of matrices read
    pub count: usize,
    pub shape: Option<(usize, usize)>,
    pub ok: bool,
    /// the value budget ran out before the array ended: it was not stored
    pub too_large: bool,
}

pub struct Array3Seed<'a> {
    pub field: &'a str,
    pub errors: &'a mut Errors,
    /// the shape every matrix must have (from another array already read), if known
    pub shape: Option<(usize, usize)>,
    /// values that may still be stored before the array is refused as too large
    pub budget: &'a mut usize,
}

impl<'de> DeserializeSeed<'de> for Array3Seed<'_> {
    type Value = Array3;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Array3, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Array3Seed<'_> {
    type Value = Array3;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an array [n_frequencies][n_outputs][n_inputs]")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Array3, A::Error> {
        let mut out = Array3 {
            values: Vec::new(),
            count: 0,
            shape: self.shape,
            ok: true,
            too_large: false,
        };
        let errors = self.errors;
        let budget = self.budget;
        while let Some(()) = seq.next_element_seed(MatrixSeed {
            field: self.field,
            index: out.count,
            errors: &mut *errors,
            out: &mut out,
            budget: &mut *budget,
        })? {
            out.count += 1;
        }
        Ok(out)
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Array3, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(self.wrong())
    }
    fn visit_str<E>(self, _: &str) -> Result<Array3, E> {
        Ok(self.wrong())
    }
    fn visit_f64<E>(self, _: f64) -> Result<Array3, E> {
        Ok(self.wrong())
    }
    fn visit_i64<E>(self, _: i64) -> Result<Array3, E> {
        Ok(self.wrong())
    }
    fn visit_u64<E>(self, _: u64) -> Result<Array3, E> {
        Ok(self.wrong())
    }
    fn visit_bool<E>(self, _: bool) -> Result<Array3, E> {
        Ok(self.wrong())
    }
    fn visit_unit<E>(self) -> Result<Array3, E> {
        Ok(self.wrong())
    }
}

impl Array3Seed<'_> {
    fn wrong(self) -> Array3 {
        self.errors.push(
            self.field,
            "is required: an array [n_frequencies][n_outputs][n_inputs]",
        );
        Array3 {
            values: Vec::new(),
            count: 0,
            shape: self.shape,
            ok: false,
            too_large: false,
        }
    }
}

/// One `[rows][cols]` matrix appended to the buffer.
struct MatrixSeed<'a> {
    field: &'a str,
    index: usize,
    errors: &'a mut Errors,
    out: &'a mut Array3,
    budget: &'a mut usize,
}

impl<'de> DeserializeSeed<'de> for MatrixSeed<'_> {
    type Value = ();

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for MatrixSeed<'_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an array of rows")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let path = format!("{}[{}]", self.field, self.index);
        let start = self.out.values.len();
        let mut rows = 0;
        let mut width = None;
        let mut row_ok = true;
        while let Some(row) = seq.next_element_seed(RowSeed {
            budget: &mut *self.budget,
            values: &mut self.out.values,
        })? {
            let row_path = format!("{path}[{rows}]");
            match row {
                Row::NotAnArray => {
                    self.errors.push(row_path, "must be an array");
                    row_ok = false;
                }
                Row::TooLarge => {
                    row_ok = false;
                    self.out.ok = false;
                    self.out.too_large = true;
                }
                Row::Numbers { length, problems } => {
                    for (j, number) in problems {
                        self.errors
                            .push(format!("{row_path}[{j}]"), number.message());
                        row_ok = false;
                    }
                    match width {
                        None => width = Some(length),
                        Some(w) if w != length => {
                            self.errors.push(
                                row_path,
                                format!("expected {w} inputs (columns), found {length}"),
                            );
                            row_ok = false;
                        }
                        Some(_) => {}
                    }
                }
            }
            rows += 1;
        }
        let found = (rows, width.unwrap_or(0));
        let expected = *self.out.shape.get_or_insert(found);
        if found.0 == 0 || found.1 == 0 {
            self.errors.push(
                path,
                "transfer matrices need at least one output and one input",
            );
            row_ok = false;
        } else if found.0 == expected.0 && found.1 != expected.1 {
            // every row has the same wrong length: name the first of them
            self.errors.push(
                format!("{path}[0]"),
                format!(
                    "expected {} inputs (columns), found {}",
                    expected.1, found.1
                ),
            );
            row_ok = false;
        } else if found != expected {
            self.errors.push(
                path,
                format!(
                    "expected {} outputs × {} inputs, found {} × {}",
                    expected.0, expected.1, found.0, found.1
                ),
            );
            row_ok = false;
        }
        if !row_ok {
            self.out.ok = false;
            self.out.values.truncate(start);
        }
        Ok(())
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        self.not_rows();
        Ok(())
    }
    fn visit_str<E>(self, _: &str) -> Result<(), E> {
        self.not_rows();
        Ok(())
    }
    fn visit_f64<E>(self, _: f64) -> Result<(), E> {
        self.not_rows();
        Ok(())
    }
    fn visit_i64<E>(self, _: i64) -> Result<(), E> {
        self.not_rows();
        Ok(())
    }
    fn visit_u64<E>(self, _: u64) -> Result<(), E> {
        self.not_rows();
        Ok(())
    }
    fn visit_bool<E>(self, _: bool) -> Result<(), E> {
        self.not_rows();
        Ok(())
    }
    fn visit_unit<E>(self) -> Result<(), E> {
        self.not_rows();
        Ok(())
    }
}

impl MatrixSeed<'_> {
    fn not_rows(self) {
        self.errors.push(
            format!("{}[{}]", self.field, self.index),
            "must be an array of rows",
        );
        self.out.ok = false;
    }
}

enum Row {
    NotAnArray,
    /// the value budget ran out: the array is not stored
    TooLarge,
    Numbers {
        length: usize,
        problems: Vec<(usize, Number)>,
    },
}

struct RowSeed<'a> {
    budget: &'a mut usize,
    values: &'a mut Vec<f64>,
}

impl<'de> DeserializeSeed<'de> for RowSeed<'_> {
    type Value = Row;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Row, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for RowSeed<'_> {
    type Value = Row;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an array of numbers")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Row, A::Error> {
        let mut length = 0;
        let mut problems = Vec::new();
        let mut too_large = false;
        while let Some(n) = seq.next_element_seed(NumberSeed)? {
            match n {
                Number::Finite(x) if !too_large && *self.budget > 0 => {
                    *self.budget -= 1;
                    self.values.push(x);
                }
                Number::Finite(_) => too_large = true,
                other => problems.push((length, other)),
            }
            length += 1;
        }
        if too_large {
            return Ok(Row::TooLarge);
        }
        Ok(Row::Numbers { length, problems })
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Row, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(Row::NotAnArray)
    }
    fn visit_str<E>(self, _: &str) -> Result<Row, E> {
        Ok(Row::NotAnArray)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Row, E> {
        Ok(Row::NotAnArray)
    }
    fn visit_i64<E>(self, _: i64) -> Result<Row, E> {
        Ok(Row::NotAnArray)
    }
    fn visit_u64<E>(self, _: u64) -> Result<Row, E> {
        Ok(Row::NotAnArray)
    }
    fn visit_bool<E>(self, _: bool) -> Result<Row, E> {
        Ok(Row::NotAnArray)
    }
    fn visit_unit<E>(self) -> Result<Row, E> {
        Ok(Row::NotAnArray)
    }
}
