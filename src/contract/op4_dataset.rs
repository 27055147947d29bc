//! `POST /v1/datasets` with an OP4 body (`application/x-nastran-op4`) and `aerorom realize
//! --op4`: the generalized aerodynamic matrix an aeroelastic solution writes (n_h rows,
//! n_h · N columns, block j = Q(i·k_j) for the j-th (Mach, k) pair of the MKAERO cards,
//! Mach-major) becomes a dataset in reduced frequency. OP4 carries no frequencies, so the
//! caller names them (`k`, `mach`); the dataset is then validated as a posted JSON dataset is,
//! and stored as that JSON text, so `GET /v1/datasets/{id}/data` returns what was read.

use serde_json::{json, Value};

use crate::contract::dataset::{parse_dataset, Dataset, DatasetLimits};
use crate::contract::Problem;
use crate::formats::op4::{read_op4, Op4Matrix};

/// The content type of an OP4 body.
pub const OP4_CONTENT_TYPE: &str = "application/x-nastran-op4";

/// What the caller says about the file, and the names its errors use for each item (the query
/// parameters of the HTTP request, the options of the command line).
#[derive(Debug, Clone)]
pub struct Op4Request {
    pub matrix: String,
    pub k: Vec<f64>,
    /// None: one Mach number (or none given): a non-parametric dataset
    pub mach: Option<Vec<f64>>,
    pub name: Option<String>,
    pub fields: Op4Fields,
}

#[derive(Debug, Clone)]
pub struct Op4Fields {
    pub matrix: &'static str,
    pub k: &'static str,
    pub mach: &'static str,
    pub name: &'static str,
    pub body: &'static str,
}

impl Op4Fields {
    pub const QUERY: Op4Fields = Op4Fields {
        matrix: "matrix",
        k: "k",
        mach: "mach",
        name: "name",
        body: "body",
    };
    pub const COMMAND_LINE: Op4Fields = Op4Fields {
        matrix: "--matrix",
        k: "--k",
        mach: "--mach",
        name: "--name",
        body: "--op4",
    };
}

/// A comma-separated list of numbers (`k=0.001,0.01`), or a 422 naming `field`.
pub fn number_list(text: &str, field: &str) -> Result<Vec<f64>, Problem> {
    text.split(',')
        .enumerate()
        .map(|(i, t)| match t.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(Problem::invalid_field(
                format!("{field}[{i}]"),
                format!(
                    "{:?} is not a finite number (a comma-separated list)",
                    t.trim()
                ),
            )),
        })
        .collect()
}

/// The dataset in `bytes` and its JSON text (what is stored).
pub fn op4_dataset(
    bytes: &[u8],
    request: &Op4Request,
    limits: DatasetLimits,
) -> Result<(Dataset, String), Problem> {
    let f = &request.fields;
    let matrices =
        read_op4(bytes).map_err(|e| Problem::invalid_field(f.body, format!("OP4 {e}")))?;
    let Some(q) = matrices.iter().find(|m| m.name == request.matrix) else {
        let names: Vec<&str> = matrices.iter().map(|m| m.name.as_str()).collect();
        return Err(Problem::invalid_field(
            f.matrix,
            format!(
                "no matrix {:?} in the file; it holds {}",
                request.matrix,
                names.join(", ")
            ),
        ));
    };
    let machs = request.mach.clone().unwrap_or_default();
    check_shape(q, request.k.len(), machs.len(), f)?;
    let body = dataset_json(q, request, &machs);
    let text = serde_json::to_string(&body)
        .map_err(|e| Problem::new(500, "internal error", e.to_string()))?;
    let dataset = parse_dataset(text.as_bytes(), limits).map_err(|p| renamed(p, f))?;
    Ok((dataset, text))
}

/// n_h × n_h·N with N = (number of k) · (number of Mach numbers).
fn check_shape(q: &Op4Matrix, n_k: usize, n_mach: usize, f: &Op4Fields) -> Result<(), Problem> {
    let n_h = q.nrows;
    let blocks = n_k * n_mach.max(1);
    if q.ncols == n_h * blocks {
        return Ok(());
    }
    let what = if n_mach > 1 {
        format!("{n_k} values of {} × {n_mach} of {}", f.k, f.mach)
    } else {
        format!("{n_k} values of {}", f.k)
    };
    let field = if n_mach > 1 && q.ncols % n_h == 0 && (q.ncols / n_h) % n_k == 0 {
        f.mach
    } else {
        f.k
    };
    Err(Problem::invalid_field(
        field,
        format!(
            "matrix {} (line {}) is {} × {}: {} blocks of {n_h} columns, but {what} make \
             {blocks} blocks",
            q.name,
            q.line,
            n_h,
            q.ncols,
            if q.ncols % n_h == 0 {
                (q.ncols / n_h).to_string()
            } else {
                format!("not a whole number of ({:.2})", q.ncols as f64 / n_h as f64)
            },
        ),
    ))
}

/// The dataset as `POST /v1/datasets` takes it: block j = (Mach index) · n_k + (k index).
fn dataset_json(q: &Op4Matrix, request: &Op4Request, machs: &[f64]) -> Value {
    let n_h = q.nrows;
    let n_k = request.k.len();
    let block = |b: usize, part: usize| -> Vec<Vec<Vec<f64>>> {
        (0..n_k)
            .map(|kk| {
                (0..n_h)
                    .map(|i| {
                        (0..n_h)
                            .map(|j| {
                                let (re, im) = q.get(i, (b * n_k + kk) * n_h + j);
                                if part == 0 {
                                    re
                                } else {
                                    im
                                }
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect()
    };
    let name = request.name.clone().unwrap_or_else(|| q.name.clone());
    let mut description = format!(
        "matrix {} of an OP4 file: {n_h} × {} ({} precision)",
        q.name,
        q.ncols,
        if q.kind.is_single() {
            "single"
        } else {
            "double"
        }
    );
    let mut body = json!({
        "name": name,
        "frequency_unit": "reduced",
        "frequencies": request.k,
    });
    if machs.len() > 1 {
        body["parameter"] = json!("mach");
        body["samples"] = machs
            .iter()
            .enumerate()
            .map(|(b, &m)| json!({"mach": m, "re": block(b, 0), "im": block(b, 1)}))
            .collect();
    } else {
        if let Some(m) = machs.first() {
            description.push_str(&format!(", at Mach {m}"));
        }
        body["samples"] = json!([{"re": block(0, 0), "im": block(0, 1)}]);
    }
    body["description"] = json!(description);
    body
}

/// The dataset's own field names in terms of the request: frequencies are `k`, Mach values
/// `mach`, values the body.
fn renamed(mut problem: Problem, f: &Op4Fields) -> Problem {
    for e in &mut problem.errors {
        e.field = if let Some(rest) = e.field.strip_prefix("frequencies") {
            format!("{}{rest}", f.k)
        } else if let Some(rest) = e.field.strip_prefix("samples[") {
            match rest.split_once("].mach") {
                Some((index, _)) => format!("{}[{index}]", f.mach),
                None => format!("{} (the matrix values: samples[{rest})", f.body),
            }
        } else if e.field == "name" {
            f.name.to_string()
        } else {
            e.field.clone()
        };
    }
    problem
}

/// The request from the query parameters of `POST /v1/datasets` (`matrix`, `k`, `mach`,
/// `name`); each error names its parameter.
pub fn op4_request_from_query<'a>(
    get: impl Fn(&str) -> Option<&'a str>,
) -> Result<Op4Request, Problem> {
    let f = Op4Fields::QUERY;
    let matrix = match get(f.matrix).map(str::trim) {
        Some(m) if !m.is_empty() => m.to_string(),
        _ => {
            return Err(Problem::invalid_field(
                f.matrix,
                "is required with an OP4 body: the name of the matrix in the file, e.g. QHH",
            ))
        }
    };
    let Some(k) = get(f.k) else {
        return Err(Problem::invalid_field(
            f.k,
            "is required with an OP4 body: the reduced frequencies of the matrix's blocks, \
             comma-separated (OP4 carries none)",
        ));
    };
    let k = number_list(k, f.k)?;
    let mach = get(f.mach).map(|m| number_list(m, f.mach)).transpose()?;
    let name = match get(f.name) {
        Some(n) if n.trim().is_empty() => {
            return Err(Problem::invalid_field(f.name, "must not be empty"))
        }
        n => n.map(str::to_string),
    };
    Ok(Op4Request {
        matrix,
        k,
        mach,
        name,
        fields: f,
    })
}
