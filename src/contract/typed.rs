//! Typed parsing of request objects: serde decides what a field may hold (unknown names
//! refused by `deny_unknown_fields`), serde_path_to_error says where it went wrong.
//!
//! serde stops at the first error; a 422 lists every one, so a failed object is parsed again
//! one field at a time. Each single-field object is a complete input for types whose fields
//! are optional, and a required field's absence is reported once, by the whole parse.

use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

use crate::contract::problem::Errors;

/// `object` as a `T`; with every wrong field in `errors`, each at `prefix.<path>`, the `T` of
/// the other fields (so that the rules between them are checked too), None if even that fails.
pub fn parse_object<T: DeserializeOwned>(
    object: &Map<String, Value>,
    prefix: &str,
    errors: &mut Errors,
) -> Option<T> {
    let whole = match parse_at::<T>(object.clone(), prefix, None) {
        Ok(value) => return Some(value),
        Err(error) => error,
    };
    let mut found = vec![whole];
    let mut valid = Map::new();
    for (key, value) in object {
        let single = Map::from_iter([(key.clone(), value.clone())]);
        match parse_at::<T>(single, prefix, Some(key)) {
            Err(error) if error.1.starts_with("missing field") => {
                valid.insert(key.clone(), value.clone());
            }
            Err(error) => {
                if !found.contains(&error) {
                    found.push(error);
                }
            }
            Ok(_) => {
                valid.insert(key.clone(), value.clone());
            }
        }
    }
    // what the valid fields lack (a required one) is the last error to report, unless it is
    // a field that was given and is already reported as wrong
    let partial = parse_at::<T>(valid, prefix, None);
    if let Err(error) = &partial {
        if !found.iter().any(|(field, _)| *field == error.0) {
            found.push(error.clone());
        }
    }
    for (field, message) in found {
        errors.push(field, message);
    }
    partial.ok()
}

/// One parse; an error at the object itself (an unknown name) is placed at `key` when the
/// object has only that one.
fn parse_at<T: DeserializeOwned>(
    object: Map<String, Value>,
    prefix: &str,
    key: Option<&str>,
) -> Result<T, (String, String)> {
    serde_path_to_error::deserialize(Value::Object(object)).map_err(|e| {
        let path = e.path().to_string();
        let message = e.into_inner().to_string();
        // serde names a missing or unknown field in its message only
        let named = ["missing field `", "unknown field `"]
            .iter()
            .find_map(|p| message.strip_prefix(p))
            .and_then(|m| m.split('`').next());
        let field = match (path.as_str(), key.or(named)) {
            (".", Some(key)) => join(prefix, key),
            (".", None) => prefix.to_string(),
            (p, _) if p.starts_with('[') => format!("{prefix}{p}"),
            (p, _) => join(prefix, p),
        };
        (field, message)
    })
}

/// `value` if it is finite and `ok` holds for it, else None and `message` at `field`: the
/// rules on a typed number that its type cannot say (ranges).
pub fn checked(
    value: Option<f64>,
    field: &str,
    ok: impl Fn(f64) -> bool,
    message: &str,
    errors: &mut Errors,
) -> Option<f64> {
    let v = value?;
    let fine = v.is_finite() && ok(v);
    if !fine {
        errors.push(field, message);
    }
    fine.then_some(v)
}

/// A count at `field`: an integer ≥ 1 (the type says ≥ 0).
pub fn count(value: Option<u64>, field: &str, errors: &mut Errors) -> Option<usize> {
    match value? {
        0 => {
            errors.push(field, "must be an integer ≥ 1");
            None
        }
        n => Some(n as usize),
    }
}

/// A real matrix as its rows (JSON has no NaN: a non-finite entry, which a valid model never
/// has, is written as null).
pub fn rows(m: &faer::Mat<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn join(prefix: &str, path: &str) -> String {
    if prefix.is_empty() {
        path.to_string()
    } else {
        format!("{prefix}.{path}")
    }
}

/// `Option<Option<T>>` fields: absent is `None`, `null` is `Some(None)` — for options where
/// null means something other than the default (e.g. no bound).
pub fn nullable<'de, T, D>(deserializer: D) -> Result<Option<Option<T>>, D::Error>
where
    T: serde::Deserialize<'de>,
    D: serde::Deserializer<'de>,
{
    serde::Deserialize::deserialize(deserializer).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;
    use serde_json::json;

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        count: Option<u64>,
    }

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Outer {
        required: f64,
        flag: Option<bool>,
        inner: Option<Inner>,
        list: Option<Vec<u64>>,
        #[serde(default, deserialize_with = "nullable")]
        bound: Option<Option<f64>>,
    }

    fn errors_of(v: Value) -> Vec<(String, String)> {
        let mut errors = Errors::default();
        let _ = parse_object::<Outer>(v.as_object().unwrap(), "options", &mut errors);
        errors.into_list()
    }

    #[test]
    fn every_wrong_field_is_named_once() {
        let errors = errors_of(json!({
            "flag": 3, "typo": 1, "inner": {"count": -1}, "list": [1, "x"]
        }));
        let mut fields: Vec<&str> = errors.iter().map(|(f, _)| f.as_str()).collect();
        fields.sort_unstable();
        // the whole parse stops at the first, the others come from the field-by-field pass,
        // the missing required field once
        assert_eq!(
            fields,
            [
                "options.flag",
                "options.inner.count",
                "options.list[1]",
                "options.required",
                "options.typo"
            ],
            "{errors:?}"
        );
        let typo = errors.iter().find(|(f, _)| f == "options.typo").unwrap();
        assert!(typo.1.contains("unknown field"), "{errors:?}");
        assert!(
            !fields.contains(&"options"),
            "no error at the object itself"
        );
    }

    #[test]
    fn the_valid_fields_are_returned_beside_the_errors() {
        let mut errors = Errors::default();
        let object = json!({"required": 2.0, "flag": 3, "list": [4]});
        let partial: Outer = parse_object(object.as_object().unwrap(), "o", &mut errors).unwrap();
        assert_eq!((partial.required, partial.flag), (2.0, None));
        assert_eq!(partial.list, Some(vec![4]));
        assert_eq!(errors.into_list().len(), 1);
    }

    #[test]
    fn a_missing_required_field_is_reported_by_the_whole_parse() {
        let errors = errors_of(json!({"flag": true}));
        assert_eq!(errors.len(), 1);
        assert_eq!(errors[0].0, "options.required");
        assert!(errors[0].1.contains("missing field `required`"));
    }

    #[test]
    fn null_and_absent_differ_where_asked() {
        let mut errors = Errors::default();
        let absent: Outer = parse_object(
            json!({"required": 1.0}).as_object().unwrap(),
            "o",
            &mut errors,
        )
        .unwrap();
        let null: Outer = parse_object(
            json!({"required": 1.0, "bound": null}).as_object().unwrap(),
            "o",
            &mut errors,
        )
        .unwrap();
        assert_eq!((absent.bound, null.bound), (None, Some(None)));
    }
}
