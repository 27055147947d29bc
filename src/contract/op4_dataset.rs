//! `POST /v1/datasets` with an OP4 body (`application/x-nastran-op4`) and `aerorom realize
//! --op4`: the generalized aerodynamic matrix an aeroelastic solution writes (n_h rows,
//! n_h · N columns, block j = Q(i·k_j) for the j-th (Mach, k) pair of the MKAERO cards,
//! Mach-major) becomes a dataset in reduced frequency. OP4 carries no frequencies, so the
//! caller names them (`k`, `mach`); the dataset is then validated as a posted JSON dataset is,
//! and stored as that JSON text, so `GET /v1/datasets/{id}/data` returns what was read.
//!
//! MSC NASTRAN itself (SOL 145) writes QHH differently: one n_h × n_h record per (Mach, k)
//! pair, every record with the same name, in the order of the MKAERO1 cards (each card its
//! Mach numbers × its reduced frequencies, Mach-major). The caller then gives the cards
//! (`mkaero`) instead of `k` and `mach`.

use serde::Deserialize;

use crate::contract::dataset::{
    parse_dataset, Dataset, DatasetInput, DatasetLimits, MachSampleInput, Parameter,
    ParametricDataset, ResponseDataset, SampleInput,
};
use crate::contract::names::FrequencyUnit as UnitName;
use crate::contract::Problem;
use crate::formats::op4::{read_op4, Op4Matrix};

/// The content type of an OP4 body.
pub const OP4_CONTENT_TYPE: &str = "application/x-nastran-op4";

/// What the caller says about the file, and the names its errors use for each item (the query
/// parameters of the HTTP request, the options of the command line).
#[derive(Debug, Clone)]
pub struct Op4Request {
    pub matrix: String,
    pub layout: Op4Layout,
    pub name: Option<String>,
    pub fields: Op4Fields,
}

/// How the file's blocks map to (Mach, k).
#[derive(Debug, Clone)]
pub enum Op4Layout {
    /// one n_h × n_h·N matrix, its blocks Mach-major (pyNastran's layout)
    Wide {
        k: Vec<f64>,
        /// None: one Mach number (or none given): a non-parametric dataset
        mach: Option<Vec<f64>>,
    },
    /// NASTRAN's: one n_h × n_h record per (Mach, k), in the order of these cards
    Records { mkaero: Vec<MkaeroCard> },
}

/// One MKAERO1 card: its records are its Mach numbers × its reduced frequencies, Mach-major.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MkaeroCard {
    pub mach: Vec<f64>,
    pub k: Vec<f64>,
}

#[derive(Debug, Clone)]
pub struct Op4Fields {
    pub matrix: &'static str,
    pub k: &'static str,
    pub mach: &'static str,
    pub mkaero: &'static str,
    pub name: &'static str,
    pub body: &'static str,
}

impl Op4Fields {
    pub const QUERY: Op4Fields = Op4Fields {
        matrix: "matrix",
        k: "k",
        mach: "mach",
        mkaero: "mkaero",
        name: "name",
        body: "body",
    };
    pub const COMMAND_LINE: Op4Fields = Op4Fields {
        matrix: "--matrix",
        k: "--k",
        mach: "--mach",
        mkaero: "--mkaero",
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
    let records: Vec<&Op4Matrix> = matrices
        .iter()
        .filter(|m| m.name == request.matrix)
        .collect();
    let blocks = match &request.layout {
        Op4Layout::Wide { .. } if records.len() > 1 => {
            return Err(Problem::invalid_field(
                f.mkaero,
                format!(
                    "the file holds {} records named {}, NASTRAN's layout of one record per \
                     (Mach, k): give the MKAERO1 cards (mkaero) instead of {} and {}",
                    records.len(),
                    q.name,
                    f.k,
                    f.mach
                ),
            ))
        }
        Op4Layout::Wide { k, mach } => wide_blocks(q, k, mach.as_deref().unwrap_or_default(), f)?,
        Op4Layout::Records { mkaero } => record_blocks(&records, mkaero, f)?,
    };
    let body = dataset_body(q, &blocks, request.name.as_deref());
    let text = serde_json::to_string(&body)
        .map_err(|e| Problem::new(500, "internal error", e.to_string()))?;
    let (k_field, mach_field) = match request.layout {
        Op4Layout::Wide { .. } => (f.k, f.mach),
        Op4Layout::Records { .. } => (f.mkaero, f.mkaero),
    };
    let dataset =
        parse_dataset(text.as_bytes(), limits).map_err(|p| renamed(p, k_field, mach_field, f))?;
    Ok((dataset, text))
}

/// Where each (Mach, k) sample is in the file: `at[m][kk]` = (matrix, first column).
struct Blocks<'a> {
    k: Vec<f64>,
    machs: Vec<f64>,
    at: Vec<Vec<(&'a Op4Matrix, usize)>>,
    n_h: usize,
    records: usize,
}

fn wide_blocks<'a>(
    q: &'a Op4Matrix,
    k: &[f64],
    machs: &[f64],
    f: &Op4Fields,
) -> Result<Blocks<'a>, Problem> {
    check_shape(q, k.len(), machs.len(), f)?;
    let n_h = q.nrows;
    let at = (0..machs.len().max(1))
        .map(|b| {
            (0..k.len())
                .map(|kk| (q, (b * k.len() + kk) * n_h))
                .collect()
        })
        .collect();
    Ok(Blocks {
        k: k.to_vec(),
        machs: machs.to_vec(),
        at,
        n_h,
        records: 1,
    })
}

/// NASTRAN's layout: record r is the r-th (Mach, k) pair of the cards; the dataset takes the
/// Mach numbers in increasing order and, at each, the same reduced frequencies, increasing.
fn record_blocks<'a>(
    records: &[&'a Op4Matrix],
    mkaero: &[MkaeroCard],
    f: &Op4Fields,
) -> Result<Blocks<'a>, Problem> {
    let pairs = mkaero_pairs(mkaero, f)?;
    let first = records[0];
    let n_h = first.nrows;
    if pairs.len() != records.len() {
        return Err(Problem::invalid_field(
            f.mkaero,
            format!(
                "the cards name {} (Mach, k) pairs, but the file holds {} records named {}",
                pairs.len(),
                records.len(),
                first.name
            ),
        ));
    }
    if let Some(odd) = records.iter().find(|r| r.nrows != n_h || r.ncols != n_h) {
        return Err(Problem::invalid_field(
            f.body,
            format!(
                "record {} at line {} is {} × {}, where NASTRAN's layout has square records \
                 of the first one's size, {n_h} × {n_h}",
                odd.name, odd.line, odd.nrows, odd.ncols
            ),
        ));
    }
    let mut machs: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    machs.sort_by(f64::total_cmp);
    machs.dedup();
    let k_at = |m: f64| -> Vec<f64> {
        let mut k: Vec<f64> = pairs.iter().filter(|p| p.0 == m).map(|p| p.1).collect();
        k.sort_by(f64::total_cmp);
        k
    };
    let k = k_at(machs[0]);
    if let Some(&other) = machs.iter().find(|&&m| k_at(m) != k) {
        return Err(Problem::invalid_field(
            f.mkaero,
            format!(
                "Mach {other} has the reduced frequencies {:?}, Mach {} has {:?}: a dataset \
                 takes the same reduced frequencies at every Mach number",
                k_at(other),
                machs[0],
                k
            ),
        ));
    }
    let record_of = |m: f64, kk: f64| {
        let r = pairs
            .iter()
            .position(|p| p.0 == m && p.1 == kk)
            .unwrap_or(0);
        (records[r], 0)
    };
    let at = machs
        .iter()
        .map(|&m| k.iter().map(|&kk| record_of(m, kk)).collect())
        .collect();
    Ok(Blocks {
        k,
        machs,
        at,
        n_h,
        records: records.len(),
    })
}

/// The (Mach, k) of each record, in file order; a value that is not finite or a pair named
/// twice is a 422 naming the card's entry.
fn mkaero_pairs(mkaero: &[MkaeroCard], f: &Op4Fields) -> Result<Vec<(f64, f64)>, Problem> {
    if mkaero.is_empty() {
        return Err(Problem::invalid_field(f.mkaero, "names no MKAERO1 card"));
    }
    let mut pairs = Vec::new();
    for (c, card) in mkaero.iter().enumerate() {
        for (name, values) in [("mach", &card.mach), ("k", &card.k)] {
            if values.is_empty() {
                return Err(Problem::invalid_field(
                    format!("{}[{c}].{name}", f.mkaero),
                    "is empty: a card has at least one value of each",
                ));
            }
            if let Some(i) = values.iter().position(|v| !v.is_finite() || *v < 0.0) {
                return Err(Problem::invalid_field(
                    format!("{}[{c}].{name}[{i}]", f.mkaero),
                    "must be a finite number ≥ 0",
                ));
            }
        }
        for &m in &card.mach {
            for (i, &k) in card.k.iter().enumerate() {
                if pairs.contains(&(m, k)) {
                    return Err(Problem::invalid_field(
                        format!("{}[{c}].k[{i}]", f.mkaero),
                        format!("(Mach {m}, k {k}) is named by an earlier card too"),
                    ));
                }
                pairs.push((m, k));
            }
        }
    }
    Ok(pairs)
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

/// The dataset as `POST /v1/datasets` takes it.
fn dataset_body(q: &Op4Matrix, blocks: &Blocks, name: Option<&str>) -> DatasetInput {
    let n_h = blocks.n_h;
    let block = |b: usize, part: usize| -> Vec<Vec<Vec<f64>>> {
        blocks.at[b]
            .iter()
            .map(|&(matrix, first_column)| {
                (0..n_h)
                    .map(|i| {
                        (0..n_h)
                            .map(|j| {
                                let (re, im) = matrix.get(i, first_column + j);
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
    let name = name.map_or_else(|| q.name.clone(), str::to_string);
    let precision = if q.kind.is_single() {
        "single"
    } else {
        "double"
    };
    let mut description = if blocks.records > 1 {
        format!(
            "matrix {} of an OP4 file: {} records of {n_h} × {n_h} ({precision} precision)",
            q.name, blocks.records
        )
    } else {
        format!(
            "matrix {} of an OP4 file: {n_h} × {} ({precision} precision)",
            q.name, q.ncols
        )
    };
    let frequencies = blocks.k.clone();
    match blocks.machs.as_slice() {
        [_, _, ..] => DatasetInput::Parametric(ParametricDataset {
            name,
            description: Some(description),
            inputs: None,
            outputs: None,
            frequency_unit: UnitName::Reduced,
            frequencies,
            parameter: Parameter::Mach,
            samples: (0..blocks.machs.len())
                .map(|b| MachSampleInput {
                    mach: blocks.machs[b],
                    re: block(b, 0),
                    im: block(b, 1),
                })
                .collect(),
        }),
        machs => {
            if let Some(m) = machs.first() {
                description.push_str(&format!(", at Mach {m}"));
            }
            DatasetInput::Response(ResponseDataset {
                name,
                description: Some(description),
                inputs: None,
                outputs: None,
                frequency_unit: UnitName::Reduced,
                frequencies,
                samples: vec![SampleInput {
                    re: block(0, 0),
                    im: block(0, 1),
                }],
            })
        }
    }
}

/// The dataset's own field names in terms of the request: frequencies are `k`, Mach values
/// `mach`, values the body.
fn renamed(mut problem: Problem, k_field: &str, mach_field: &str, f: &Op4Fields) -> Problem {
    for e in &mut problem.errors {
        e.field = if let Some(rest) = e.field.strip_prefix("frequencies") {
            if k_field == f.k {
                format!("{k_field}{rest}")
            } else {
                format!("{k_field} (the reduced frequencies: frequencies{rest})")
            }
        } else if let Some(rest) = e.field.strip_prefix("samples[") {
            match rest.split_once("].mach") {
                Some((index, _)) if mach_field == f.mach => format!("{mach_field}[{index}]"),
                Some((index, _)) => format!("{mach_field} (the Mach numbers: samples[{index}])"),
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
    let layout =
        match (get(f.mkaero), get(f.k)) {
            (Some(cards), None) if get(f.mach).is_none() => Op4Layout::Records {
                mkaero: mkaero_cards(cards, f.mkaero)?,
            },
            (Some(_), _) => {
                return Err(Problem::invalid_field(
                    f.mkaero,
                    "goes without k and mach: the cards give the (Mach, k) of every record",
                ))
            }
            (None, Some(k)) => Op4Layout::Wide {
                k: number_list(k, f.k)?,
                mach: get(f.mach).map(|m| number_list(m, f.mach)).transpose()?,
            },
            (None, None) => return Err(Problem::invalid_field(
                f.k,
                "is required with an OP4 body: the reduced frequencies of the matrix's blocks, \
                 comma-separated (OP4 carries none); or give mkaero for NASTRAN's layout of one \
                 record per (Mach, k)",
            )),
        };
    let name = match get(f.name) {
        Some(n) if n.trim().is_empty() => {
            return Err(Problem::invalid_field(f.name, "must not be empty"))
        }
        n => n.map(str::to_string),
    };
    Ok(Op4Request {
        matrix,
        layout,
        name,
        fields: f,
    })
}

/// The MKAERO1 cards as JSON (`[{"mach": [0.5], "k": [0.1, 0.5]}, ...]`), or a 422 naming the
/// entry that is wrong.
pub fn mkaero_cards(text: &str, field: &str) -> Result<Vec<MkaeroCard>, Problem> {
    let deserializer = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let at = if path == "." {
            field.to_string()
        } else {
            format!("{field}{}", path_suffix(&path))
        };
        Problem::invalid_field(
            at,
            format!(
                "{}; expected one entry per MKAERO1 card in file order, e.g. \
                 [{{\"mach\": [0.5, 0.8], \"k\": [0.1, 0.5]}}]",
                e.inner()
            ),
        )
    })
}

/// serde_path_to_error writes `[0].mach`; the field is `mkaero[0].mach`.
fn path_suffix(path: &str) -> String {
    if path.starts_with('[') {
        path.to_string()
    } else {
        format!(".{path}")
    }
}
