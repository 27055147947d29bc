//! `POST /v1/datasets` bodies: read straight into typed arrays (`contract::stream`), validated
//! completely with a field path for every problem, then converted into the engine's
//! `FrequencyData`.

use std::fmt;

use faer::{c64, Mat};
use serde::de::{DeserializeSeed, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

use crate::contract::names::FrequencyUnit as UnitName;
use crate::contract::problem::Errors;
use crate::contract::stream::{Array3, Array3Seed, Number, NumberListSeed, NumberSeed};
use crate::contract::Problem;
use crate::numerics::models::data::{imaginary_at_zero, REAL_AT_ZERO_TOLERANCE};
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

/// What a dataset may hold.
#[derive(Debug, Clone, Copy)]
pub struct DatasetLimits {
    /// n_f · n_y · n_u summed over the samples
    pub max_points: usize,
}

impl Default for DatasetLimits {
    /// No limit beyond memory: for the command line and for data already stored.
    fn default() -> Self {
        DatasetLimits {
            max_points: usize::MAX / 4,
        }
    }
}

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

/// Parses and validates a body (JSON text, NaN and Infinity accepted so that they are
/// reported as "not finite").
pub fn parse_dataset(body: &[u8], limits: DatasetLimits) -> Result<Dataset, Problem> {
    let text = std::str::from_utf8(body)
        .map_err(|e| Problem::bad_request(format!("the body is not UTF-8: {e}")))?;
    let raw: Raw =
        crate::contract::json::parse_lenient_with(text, |d| DatasetSeed { limits }.deserialize(d))?;
    validate(raw, limits)
}

/// Validates a dataset already parsed into a JSON value.
pub fn validate_dataset(v: &Value) -> Result<Dataset, Problem> {
    let limits = DatasetLimits::default();
    let raw = DatasetSeed { limits }
        .deserialize(v)
        .map_err(|e| Problem::bad_request(e.to_string()))?;
    validate(raw, limits)
}

/// A text field as it came.
#[derive(Debug, Default)]
enum Text {
    #[default]
    Absent,
    Null,
    Str(String),
    Wrong(&'static str),
}

#[derive(Default)]
struct RawSample {
    /// None when absent or null
    mach: Option<Number>,
    re: Option<Array3>,
    im: Option<Array3>,
    /// field errors found while reading the sample, as (field, message)
    problems: Vec<(String, String)>,
    not_an_object: bool,
}

#[derive(Default)]
struct Raw {
    top_level_object: bool,
    unknown: Vec<String>,
    name: Text,
    description: Text,
    frequency_unit: Text,
    parameter: Text,
    inputs: Option<Result<Vec<String>, ()>>,
    outputs: Option<Result<Vec<String>, ()>>,
    frequencies: Option<Vec<Number>>,
    frequencies_given: bool,
    samples: Option<Vec<RawSample>>,
    samples_given: bool,
    errors: Errors,
    too_large: bool,
}

struct DatasetSeed {
    limits: DatasetLimits,
}

impl<'de> DeserializeSeed<'de> for DatasetSeed {
    type Value = Raw;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Raw, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for DatasetSeed {
    type Value = Raw;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a dataset object")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Raw, A::Error> {
        let mut raw = Raw {
            top_level_object: true,
            ..Raw::default()
        };
        let mut budget = self.limits.max_points.saturating_mul(2);
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "name" => raw.name = map.next_value_seed(TextSeed)?,
                "description" => raw.description = map.next_value_seed(TextSeed)?,
                "frequency_unit" => raw.frequency_unit = map.next_value_seed(TextSeed)?,
                "parameter" => raw.parameter = map.next_value_seed(TextSeed)?,
                "inputs" => raw.inputs = map.next_value_seed(NamesSeed)?,
                "outputs" => raw.outputs = map.next_value_seed(NamesSeed)?,
                "frequencies" => {
                    raw.frequencies_given = true;
                    raw.frequencies = map.next_value_seed(NumberListSeed {
                        field: "frequencies",
                        errors: &mut raw.errors,
                    })?;
                }
                "samples" => {
                    raw.samples_given = true;
                    raw.samples = map.next_value_seed(SamplesSeed {
                        budget: &mut budget,
                    })?;
                }
                _ => {
                    map.next_value::<IgnoredAny>()?;
                    raw.unknown.push(key);
                }
            }
        }
        raw.too_large = raw
            .samples
            .iter()
            .flatten()
            .flat_map(|s| [&s.re, &s.im])
            .flatten()
            .any(|a| a.too_large);
        Ok(raw)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Raw, A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(Raw::default())
    }
    fn visit_str<E>(self, _: &str) -> Result<Raw, E> {
        Ok(Raw::default())
    }
    fn visit_f64<E>(self, _: f64) -> Result<Raw, E> {
        Ok(Raw::default())
    }
    fn visit_i64<E>(self, _: i64) -> Result<Raw, E> {
        Ok(Raw::default())
    }
    fn visit_u64<E>(self, _: u64) -> Result<Raw, E> {
        Ok(Raw::default())
    }
    fn visit_bool<E>(self, _: bool) -> Result<Raw, E> {
        Ok(Raw::default())
    }
    fn visit_unit<E>(self) -> Result<Raw, E> {
        Ok(Raw::default())
    }
}

struct TextSeed;

impl<'de> DeserializeSeed<'de> for TextSeed {
    type Value = Text;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Text, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for TextSeed {
    type Value = Text;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a string")
    }
    fn visit_str<E>(self, v: &str) -> Result<Text, E> {
        Ok(Text::Str(v.to_string()))
    }
    fn visit_string<E>(self, v: String) -> Result<Text, E> {
        Ok(Text::Str(v))
    }
    fn visit_unit<E>(self) -> Result<Text, E> {
        Ok(Text::Null)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Text, E> {
        Ok(Text::Wrong("a number"))
    }
    fn visit_i64<E>(self, _: i64) -> Result<Text, E> {
        Ok(Text::Wrong("a number"))
    }
    fn visit_u64<E>(self, _: u64) -> Result<Text, E> {
        Ok(Text::Wrong("a number"))
    }
    fn visit_bool<E>(self, _: bool) -> Result<Text, E> {
        Ok(Text::Wrong("a boolean"))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Text, A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(Text::Wrong("an array"))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Text, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(Text::Wrong("an object"))
    }
}

/// `inputs`/`outputs`: Some(Err) when not an array of strings, None when null.
struct NamesSeed;

impl<'de> DeserializeSeed<'de> for NamesSeed {
    type Value = Option<Result<Vec<String>, ()>>;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for NamesSeed {
    type Value = Option<Result<Vec<String>, ()>>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an array of strings")
    }
    fn visit_unit<E>(self) -> Result<Self::Value, E> {
        Ok(None)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut names = Vec::new();
        let mut ok = true;
        while let Some(t) = seq.next_element_seed(TextSeed)? {
            match t {
                Text::Str(s) => names.push(s),
                _ => ok = false,
            }
        }
        Ok(Some(if ok { Ok(names) } else { Err(()) }))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(Some(Err(())))
    }
    fn visit_str<E>(self, _: &str) -> Result<Self::Value, E> {
        Ok(Some(Err(())))
    }
    fn visit_f64<E>(self, _: f64) -> Result<Self::Value, E> {
        Ok(Some(Err(())))
    }
    fn visit_i64<E>(self, _: i64) -> Result<Self::Value, E> {
        Ok(Some(Err(())))
    }
    fn visit_u64<E>(self, _: u64) -> Result<Self::Value, E> {
        Ok(Some(Err(())))
    }
    fn visit_bool<E>(self, _: bool) -> Result<Self::Value, E> {
        Ok(Some(Err(())))
    }
}

struct SamplesSeed<'a> {
    budget: &'a mut usize,
}

impl<'de> DeserializeSeed<'de> for SamplesSeed<'_> {
    type Value = Option<Vec<RawSample>>;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for SamplesSeed<'_> {
    type Value = Option<Vec<RawSample>>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an array of samples")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut out = Vec::new();
        let budget = self.budget;
        while let Some(sample) = seq.next_element_seed(SampleSeed {
            index: out.len(),
            budget: &mut *budget,
        })? {
            out.push(sample);
        }
        Ok(Some(out))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(None)
    }
    fn visit_str<E>(self, _: &str) -> Result<Self::Value, E> {
        Ok(None)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Self::Value, E> {
        Ok(None)
    }
    fn visit_i64<E>(self, _: i64) -> Result<Self::Value, E> {
        Ok(None)
    }
    fn visit_u64<E>(self, _: u64) -> Result<Self::Value, E> {
        Ok(None)
    }
    fn visit_bool<E>(self, _: bool) -> Result<Self::Value, E> {
        Ok(None)
    }
    fn visit_unit<E>(self) -> Result<Self::Value, E> {
        Ok(None)
    }
}

struct SampleSeed<'a> {
    index: usize,
    budget: &'a mut usize,
}

impl<'de> DeserializeSeed<'de> for SampleSeed<'_> {
    type Value = RawSample;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<RawSample, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for SampleSeed<'_> {
    type Value = RawSample;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a sample object")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<RawSample, A::Error> {
        let prefix = format!("samples[{}]", self.index);
        let mut sample = RawSample::default();
        let mut errors = Errors::default();
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "mach" => {
                    sample.mach = match map.next_value_seed(NumberSeed)? {
                        Number::Null => None,
                        n => Some(n),
                    };
                }
                "re" | "im" => {
                    let field = format!("{prefix}.{key}");
                    let shape = [&sample.re, &sample.im]
                        .into_iter()
                        .flatten()
                        .find_map(|a| a.shape);
                    let array = map.next_value_seed(Array3Seed {
                        field: &field,
                        errors: &mut errors,
                        shape,
                        budget: &mut *self.budget,
                    })?;
                    if key == "re" {
                        sample.re = Some(array);
                    } else {
                        sample.im = Some(array);
                    }
                }
                _ => {
                    map.next_value::<IgnoredAny>()?;
                    errors.push(format!("{prefix}.{key}"), "unknown field");
                }
            }
        }
        sample.problems = errors.into_list();
        Ok(sample)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<RawSample, A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(not_an_object())
    }
    fn visit_str<E>(self, _: &str) -> Result<RawSample, E> {
        Ok(not_an_object())
    }
    fn visit_f64<E>(self, _: f64) -> Result<RawSample, E> {
        Ok(not_an_object())
    }
    fn visit_i64<E>(self, _: i64) -> Result<RawSample, E> {
        Ok(not_an_object())
    }
    fn visit_u64<E>(self, _: u64) -> Result<RawSample, E> {
        Ok(not_an_object())
    }
    fn visit_bool<E>(self, _: bool) -> Result<RawSample, E> {
        Ok(not_an_object())
    }
    fn visit_unit<E>(self) -> Result<RawSample, E> {
        Ok(not_an_object())
    }
}

fn not_an_object() -> RawSample {
    RawSample {
        not_an_object: true,
        ..RawSample::default()
    }
}

/// Every rule of API.md's dataset section, all problems reported together.
fn validate(raw: Raw, limits: DatasetLimits) -> Result<Dataset, Problem> {
    if !raw.top_level_object {
        return Err(Problem::invalid_field(
            "",
            "the dataset must be a JSON object",
        ));
    }
    let mut errors = raw.errors;
    for key in &raw.unknown {
        errors.push(
            key.clone(),
            format!("unknown field; the fields are: {}", FIELDS.join(", ")),
        );
    }
    if raw.too_large {
        errors.push(
            "samples",
            format!(
                "more than {} values (n_frequencies × n_outputs × n_inputs over all samples): \
                 the configured limits.max_points_per_dataset",
                limits.max_points
            ),
        );
        return Err(errors.into_problem("the dataset"));
    }
    let name = text_field(&raw.name, "name", true, &mut errors);
    let description = text_field(&raw.description, "description", false, &mut errors);
    let unit = frequency_unit(&raw.frequency_unit, &mut errors);
    let frequencies = frequencies(
        raw.frequencies.as_deref(),
        raw.frequencies_given,
        &mut errors,
    );
    let parametric = parameter(&raw.parameter, &mut errors);
    let n_frequencies = frequencies.as_ref().map(Vec::len);
    let samples = samples(
        raw.samples,
        raw.samples_given,
        parametric,
        n_frequencies,
        &mut errors,
    );
    let (n_outputs, n_inputs) = samples
        .as_ref()
        .and_then(|s| s.first())
        .and_then(|s| s.values.first())
        .map_or((0, 0), |m| (m.nrows(), m.ncols()));
    let inputs = names(
        raw.inputs,
        "inputs",
        n_inputs,
        samples.is_some(),
        &mut errors,
    );
    let outputs = names(
        raw.outputs,
        "outputs",
        n_outputs,
        samples.is_some(),
        &mut errors,
    );
    if let (Some(f), Some(s)) = (&frequencies, &samples) {
        check_real_at_zero(f, s, &mut errors);
    }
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

fn text_field(text: &Text, key: &str, required: bool, errors: &mut Errors) -> Option<String> {
    match text {
        Text::Str(s) if !(required && s.trim().is_empty()) => Some(s.clone()),
        Text::Str(_) => {
            errors.push(key, "must not be empty");
            None
        }
        Text::Absent | Text::Null if !required => None,
        Text::Absent | Text::Null => {
            errors.push(key, "is required");
            None
        }
        Text::Wrong(found) => {
            errors.push(key, format!("must be a string, found {found}"));
            None
        }
    }
}

fn frequency_unit(text: &Text, errors: &mut Errors) -> Option<FrequencyUnit> {
    match text {
        Text::Absent => {
            errors.push("frequency_unit", "is required");
            None
        }
        Text::Str(s) if FrequencyUnit::parse(s).is_some() => FrequencyUnit::parse(s),
        _ => {
            errors.push("frequency_unit", "must be \"hz\", \"rad/s\" or \"reduced\"");
            None
        }
    }
}

fn frequencies(list: Option<&[Number]>, given: bool, errors: &mut Errors) -> Option<Vec<f64>> {
    let Some(list) = list else {
        if !given {
            errors.push("frequencies", "is required: an array of numbers");
        }
        return None;
    };
    if list.len() < 2 {
        errors.push("frequencies", "at least 2 frequencies are needed");
    }
    let mut values = Vec::with_capacity(list.len());
    let mut ok = list.len() >= 2;
    for (k, x) in list.iter().enumerate() {
        let field = format!("frequencies[{k}]");
        match *x {
            Number::Finite(f) if f < 0.0 => {
                errors.push(field, "must not be negative");
                ok = false;
            }
            Number::Finite(f) => {
                if values.last().is_some_and(|&previous| f <= previous) {
                    errors.push(field, "frequencies must be strictly increasing");
                    ok = false;
                }
                values.push(f);
            }
            other => {
                errors.push(field, other.message());
                ok = false;
            }
        }
    }
    ok.then_some(values)
}

/// true for a parametric ("mach") dataset.
fn parameter(text: &Text, errors: &mut Errors) -> bool {
    match text {
        Text::Absent | Text::Null => false,
        Text::Str(s) if s == "mach" => true,
        _ => {
            errors.push("parameter", "must be \"mach\" or absent");
            false
        }
    }
}

fn samples(
    list: Option<Vec<RawSample>>,
    given: bool,
    parametric: bool,
    n_frequencies: Option<usize>,
    errors: &mut Errors,
) -> Option<Vec<Sample>> {
    let Some(list) = list else {
        let message = if given {
            "must be an array of samples"
        } else {
            "is required: an array of samples"
        };
        errors.push("samples", message);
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
    let count_ok = if parametric {
        list.len() >= 2
    } else {
        list.len() == 1
    };
    let mut shape: Option<(usize, usize)> = None;
    let mut parsed = Vec::with_capacity(list.len());
    let mut ok = !list.is_empty();
    for (k, sample) in list.into_iter().enumerate() {
        match one_sample(sample, k, parametric, n_frequencies, &mut shape, errors) {
            Some(s) => parsed.push(s),
            None => ok = false,
        }
    }
    let distinct = check_mach_values(&parsed, errors);
    (ok && distinct && count_ok).then_some(parsed)
}

fn one_sample(
    sample: RawSample,
    k: usize,
    parametric: bool,
    n_frequencies: Option<usize>,
    shape: &mut Option<(usize, usize)>,
    errors: &mut Errors,
) -> Option<Sample> {
    let prefix = format!("samples[{k}]");
    if sample.not_an_object {
        errors.push(prefix, "must be an object with `re` and `im`");
        return None;
    }
    let problems = !sample.problems.is_empty();
    for (field, message) in sample.problems {
        errors.push(field, message);
    }
    let mach = sample_mach(sample.mach, &prefix, parametric, errors);
    let mut parts: Vec<Array3> = Vec::with_capacity(2);
    for (part, array) in [("re", sample.re), ("im", sample.im)] {
        let field = format!("{prefix}.{part}");
        let Some(array) = array else {
            errors.push(
                field,
                "is required: an array [n_frequencies][n_outputs][n_inputs]",
            );
            return None;
        };
        if let Some(n) = n_frequencies {
            if array.count != n {
                errors.push(
                    field,
                    format!("expected {n} frequencies, found {}", array.count),
                );
                return None;
            }
        }
        match (array.shape, *shape) {
            (Some(found), Some(expected)) if found != expected => {
                errors.push(
                    field,
                    format!(
                        "expected {} outputs × {} inputs (as samples[0]), found {} × {}",
                        expected.0, expected.1, found.0, found.1
                    ),
                );
                return None;
            }
            (Some(found), None) => *shape = Some(found),
            _ => {}
        }
        // Without valid `frequencies` the count is checked against `re`'s instead.
        if let Some(first) = parts.first().filter(|_| n_frequencies.is_none()) {
            if array.count != first.count {
                errors.push(
                    field,
                    format!(
                        "expected {} frequencies (as {prefix}.re), found {}",
                        first.count, array.count
                    ),
                );
                return None;
            }
        }
        parts.push(array);
    }
    if problems || parts.iter().any(|a| !a.ok) {
        return None;
    }
    let (n_y, n_u) = (*shape)?;
    let (re, im) = (&parts[0].values, &parts[1].values);
    let values = (0..parts[0].count)
        .map(|f| {
            Mat::from_fn(n_y, n_u, |i, j| {
                let at = (f * n_y + i) * n_u + j;
                c64::new(re[at], im[at])
            })
        })
        .collect();
    mach.map(|mach| Sample { mach, values })
}

/// Some(mach) when the sample's Mach field is right for the dataset (Some(None) without one).
fn sample_mach(
    mach: Option<Number>,
    prefix: &str,
    parametric: bool,
    errors: &mut Errors,
) -> Option<Option<f64>> {
    let field = format!("{prefix}.mach");
    match (mach, parametric) {
        (None, false) => Some(None),
        (Some(_), false) => {
            errors.push(
                field,
                "only a parametric dataset (\"parameter\": \"mach\") has Mach values",
            );
            None
        }
        (None, true) => {
            errors.push(field, "is required in a parametric dataset");
            None
        }
        (Some(Number::Finite(m)), true) if (0.0..1.0).contains(&m) => Some(Some(m)),
        (Some(Number::Finite(_)), true) => {
            errors.push(field, "must lie in [0, 1)");
            None
        }
        (Some(other), true) => {
            errors.push(field, other.message());
            None
        }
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

/// A real system's response at s = 0 is real: above `REAL_AT_ZERO_TOLERANCE` of the sample's
/// largest |H|, the largest imaginary entry there is named; below, the engine zeroes it.
fn check_real_at_zero(frequencies: &[f64], samples: &[Sample], errors: &mut Errors) {
    let Some(k) = frequencies.iter().position(|&f| f == 0.0) else {
        return;
    };
    for (index, sample) in samples.iter().enumerate() {
        let Some(relative) = imaginary_at_zero(frequencies, &sample.values) else {
            continue;
        };
        if relative <= REAL_AT_ZERO_TOLERANCE {
            continue;
        }
        let h = &sample.values[k];
        let mut worst = (0, 0);
        for i in 0..h.nrows() {
            for j in 0..h.ncols() {
                if h[(i, j)].im.abs() > h[worst].im.abs() {
                    worst = (i, j);
                }
            }
        }
        errors.push(
            format!("samples[{index}].im[{k}][{}][{}]", worst.0, worst.1),
            format!(
                "frequency {k} is 0, where a real system's response is real; this imaginary \
                 part is {relative:.1e} of the sample's largest |H| (at most \
                 {REAL_AT_ZERO_TOLERANCE:.1e} is taken as rounding and set to zero)"
            ),
        );
    }
}

fn names(
    names: Option<Result<Vec<String>, ()>>,
    key: &str,
    expected: usize,
    shape_known: bool,
    errors: &mut Errors,
) -> Option<Vec<String>> {
    match names? {
        Err(()) => {
            errors.push(key, "must be an array of strings");
            None
        }
        Ok(names) => {
            if shape_known && names.len() != expected {
                errors.push(
                    key,
                    format!("has {} names but the data has {expected}", names.len()),
                );
            }
            Some(names)
        }
    }
}

// The documented shapes of a dataset body. The body is read by the streaming seed above
// (no tree of every number, every problem at its path); these types are what the document
// describes, what the OP4 reader writes, and a test checks that serde reads them alike.

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    Mach,
}

/// The one sample set of a dataset without a parameter: H at every frequency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SampleInput {
    /// `[n_frequencies][n_outputs][n_inputs]`
    pub re: Vec<Vec<Vec<f64>>>,
    /// Same shape as `re`.
    pub im: Vec<Vec<Vec<f64>>>,
}

/// One sample set of a parametric dataset: H at every frequency at one Mach number.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MachSampleInput {
    /// Distinct across the samples.
    #[schema(minimum = 0.0, exclusive_maximum = 1.0)]
    pub mach: f64,
    /// `[n_frequencies][n_outputs][n_inputs]`
    pub re: Vec<Vec<Vec<f64>>>,
    /// Same shape as `re`.
    pub im: Vec<Vec<Vec<f64>>>,
}

/// Body of `POST /v1/datasets` (and of `GET /v1/datasets/{id}/data`): one frequency response,
/// or a parametric dataset of one response per Mach number. Every sample has one entry per
/// frequency, of n_outputs rows of n_inputs numbers (the same for all samples), which JSON
/// Schema cannot say: a body with other lengths is a 422 naming the sample. The parametric
/// variant comes first and requires `parameter`, which the other does not have: a client that
/// tries the variants in order (as generated clients do) reads each body as its own kind.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum DatasetInput {
    Parametric(ParametricDataset),
    Response(ResponseDataset),
}

/// A dataset of one frequency response.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "name": "first-order lag", "description": "H(s) = 1/(s + 1) at three frequencies",
    "inputs": ["u"], "outputs": ["y"], "frequency_unit": "rad/s",
    "frequencies": [0.0, 1.0, 10.0],
    "samples": [{"re": [[[1.0]], [[0.5]], [[0.0099009901]]],
                 "im": [[[0.0]], [[-0.5]], [[-0.099009901]]]}]
}))]
pub struct ResponseDataset {
    #[schema(min_length = 1)]
    pub name: String,
    pub description: Option<String>,
    /// Optional input names; the length must be n_inputs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inputs: Option<Vec<String>>,
    /// Optional output names; the length must be n_outputs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outputs: Option<Vec<String>>,
    pub frequency_unit: UnitName,
    /// At least 2, finite, non-negative, strictly increasing.
    #[schema(min_items = 2)]
    pub frequencies: Vec<f64>,
    #[schema(min_items = 1, max_items = 1)]
    pub samples: Vec<SampleInput>,
}

/// A parametric dataset: one frequency response per Mach number, on common frequencies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "name": "lag over Mach", "frequency_unit": "reduced", "frequencies": [0.0, 1.0],
    "parameter": "mach",
    "samples": [
        {"mach": 0.3, "re": [[[1.0]], [[0.5]]], "im": [[[0.0]], [[-0.5]]]},
        {"mach": 0.6, "re": [[[1.2]], [[0.6]]], "im": [[[0.0]], [[-0.6]]]}
    ]
}))]
pub struct ParametricDataset {
    #[schema(min_length = 1)]
    pub name: String,
    pub description: Option<String>,
    /// Optional input names; the length must be n_inputs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inputs: Option<Vec<String>>,
    /// Optional output names; the length must be n_outputs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outputs: Option<Vec<String>>,
    pub frequency_unit: UnitName,
    /// At least 2, finite, non-negative, strictly increasing.
    #[schema(min_items = 2)]
    pub frequencies: Vec<f64>,
    pub parameter: Parameter,
    /// Two or more, with distinct Mach numbers.
    #[schema(min_items = 2)]
    pub samples: Vec<MachSampleInput>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused_fields(body: &str) -> Vec<String> {
        match parse_dataset(body.as_bytes(), DatasetLimits::default()) {
            Ok(_) => panic!("accepted: {body}"),
            Err(p) => p.errors.iter().map(|e| e.field.clone()).collect(),
        }
    }

    /// Found by schemathesis: with invalid `frequencies` the sample's `re` and `im` were
    /// not compared, and an `im` shorter than `re` indexed past its end.
    #[test]
    fn im_shorter_than_re_is_named_when_frequencies_are_invalid() {
        let body = r#"{"frequencies": [0.0, 0.0, 0.0], "frequency_unit": "hz", "name": "x",
            "parameter": "mach", "samples": [{"im": [], "mach": 0.0, "re": [[[0.0, 0.0]]]},
            {"im": [], "mach": 0.0, "re": [[]]}], "description": null}"#;
        let fields = refused_fields(body);
        assert!(fields.contains(&"frequencies[1]".to_string()), "{fields:?}");
        assert!(fields.contains(&"samples[0].im".to_string()), "{fields:?}");
    }

    /// Every pairing of short, empty and ragged `re`/`im` arrays, with valid and invalid
    /// frequencies, is refused with a field path and never panics.
    #[test]
    fn ragged_sample_arrays_are_refused_without_panicking() {
        let arrays = [
            "[]",
            "[[]]",
            "[[[]]]",
            "[[[1.0]]]",
            "[[[1.0, 2.0]]]",
            "[[[1.0]], [[2.0]]]",
        ];
        for frequencies in ["[1.0, 2.0]", "[2.0, 1.0]", "[1.0]"] {
            for re in arrays {
                for im in arrays {
                    let body = format!(
                        r#"{{"name": "x", "frequency_unit": "hz", "frequencies": {frequencies},
                        "samples": [{{"re": {re}, "im": {im}}}]}}"#
                    );
                    let Err(problem) = parse_dataset(body.as_bytes(), DatasetLimits::default())
                    else {
                        // Two frequencies, 1 × 1 each, is the one valid combination.
                        assert_eq!((frequencies, re, im), ("[1.0, 2.0]", arrays[5], arrays[5]));
                        continue;
                    };
                    assert!(!problem.errors.is_empty(), "{body}: {}", problem.detail);
                }
            }
        }
    }

    fn reference(name: &str) -> String {
        let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
    }

    /// The documented types read every dataset the seed accepts as the same variant, and
    /// what they write back, the seed reads into the same numbers.
    #[test]
    fn documented_types_and_the_seed_read_datasets_alike() {
        let small = r#"{"name": "lag", "description": null, "inputs": ["u"], "outputs": ["y"],
            "frequency_unit": "rad/s", "frequencies": [0.0, 1.0],
            "samples": [{"re": [[[1.0]], [[0.5]]], "im": [[[0.0]], [[-0.5]]]}]}"#;
        for text in [
            small.to_string(),
            reference("random40.json"),
            reference("possio_train.json"),
        ] {
            let seed = parse_dataset(text.as_bytes(), DatasetLimits::default()).unwrap();
            let typed: DatasetInput = serde_json::from_str(&text).unwrap();
            let parametric = matches!(typed, DatasetInput::Parametric(_));
            assert_eq!(parametric, seed.parameter.is_some());
            let written = serde_json::to_string(&typed).unwrap();
            let again = parse_dataset(written.as_bytes(), DatasetLimits::default()).unwrap();
            assert_eq!(again.mach, seed.mach);
            assert_eq!(again.inputs, seed.inputs);
            assert_eq!(again.data.frequencies, seed.data.frequencies);
            for (a, b) in again.data.samples.iter().zip(&seed.data.samples) {
                for (x, y) in a.values.iter().zip(&b.values) {
                    assert_eq!(x, y);
                }
            }
        }
    }

    /// A parametric body is never read as the other variant (generated clients try the
    /// variants in order), and an unknown field is refused by both readers.
    #[test]
    fn the_variants_are_told_apart_and_unknown_fields_refused() {
        let text = reference("possio_train.json");
        let mut v: Value = serde_json::from_str(&text).unwrap();
        assert!(serde_json::from_value::<ResponseDataset>(v.clone()).is_err());
        v["colour"] = Value::from("red");
        assert!(serde_json::from_value::<DatasetInput>(v.clone()).is_err());
        let body = serde_json::to_vec(&v).unwrap();
        assert!(parse_dataset(&body, DatasetLimits::default()).is_err());
    }
}
