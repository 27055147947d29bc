//! The structure of an aeroelastic or flutter job from NASTRAN's OUTPUT4 file (issue 22 item
//! 1): MHH, BHH and KHH, the generalized mass, damping and stiffness that SOL 145 writes
//! beside QHH, as the JSON `structure` the job options take.

use serde::Serialize;
use utoipa::ToSchema;

use crate::contract::Problem;
use crate::formats::op4::{read_op4, Op4Matrix};
use crate::numerics::aeroelastic::{Structure, StructureInput};

/// A complete file of a one-mode structure (M = 2, K = 400), for the API document's example.
pub const EXAMPLE_OP4: &str = "       1       1       6       2MHH     1P,3E23.16
       1       1       1
 2.0000000000000000E+00
       2       1       1
 1.0000000000000000E+00
       1       1       6       2KHH     1P,3E23.16
       1       1       1
 4.0000000000000000E+02
       2       1       1
 1.0000000000000000E+00
";

/// `EXAMPLE_OP4` as the API document's example value.
pub fn example_op4() -> serde_json::Value {
    serde_json::Value::String(EXAMPLE_OP4.to_string())
}

/// Which matrices of the file are M, C and K; `damping` None: BHH when the file has it.
#[derive(Debug, Clone)]
pub struct Op4StructureRequest {
    pub mass: String,
    pub stiffness: String,
    pub damping: Option<String>,
}

impl Op4StructureRequest {
    /// From the query (`mass`, `stiffness`, `damping`; defaults MHH, KHH and BHH when present).
    pub fn from_query<'a>(get: impl Fn(&str) -> Option<&'a str>) -> Op4StructureRequest {
        let name = |key: &str| {
            get(key)
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty())
        };
        Op4StructureRequest {
            mass: name("mass").unwrap_or_else(|| "MHH".into()),
            stiffness: name("stiffness").unwrap_or_else(|| "KHH".into()),
            damping: name("damping"),
        }
    }
}

/// The `structure` of the job options, read from the file.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct Op4Structure {
    /// M (array of rows), symmetric positive definite
    pub mass: Vec<Vec<f64>>,
    /// K (array of rows)
    pub stiffness: Vec<Vec<f64>>,
    /// C (array of rows), when the file has it
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping: Option<Vec<Vec<f64>>>,
}

fn rows(m: &Op4Matrix) -> Vec<Vec<f64>> {
    (0..m.nrows)
        .map(|i| (0..m.ncols).map(|j| m.get(i, j).0).collect())
        .collect()
}

/// One real n × n matrix of the file, n the mass matrix's size (None: the file lacks it).
fn square<'a>(
    matrices: &'a [Op4Matrix],
    name: &str,
    field: &str,
    size: Option<usize>,
) -> Result<Option<&'a Op4Matrix>, Problem> {
    let mut found = matrices.iter().filter(|m| m.name == name);
    let Some(m) = found.next() else {
        return Ok(None);
    };
    if found.next().is_some() {
        return Err(Problem::invalid_field(
            field,
            format!("the file holds several matrices named {name}: one is a structure's"),
        ));
    }
    let problem =
        |why: String| Problem::invalid_field(field, format!("{name} (OP4 line {}) {why}", m.line));
    if m.kind.is_complex() {
        return Err(problem("is complex: a structural matrix is real".into()));
    }
    if m.nrows != m.ncols {
        return Err(problem(format!("is {} × {}, not square", m.nrows, m.ncols)));
    }
    if let Some(n) = size.filter(|n| *n != m.nrows) {
        return Err(problem(format!(
            "is {0} × {0}, the mass matrix {1} × {1}",
            m.nrows, n
        )));
    }
    Ok(Some(m))
}

/// Reads the structure; M symmetric positive definite, K (and C) of M's size, real.
pub fn op4_structure(bytes: &[u8], request: &Op4StructureRequest) -> Result<Op4Structure, Problem> {
    let matrices =
        read_op4(bytes).map_err(|e| Problem::invalid_field("body", format!("OP4 {e}")))?;
    let names = || {
        matrices
            .iter()
            .map(|m| m.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let required = |name: &str, field: &str, size: Option<usize>| {
        square(&matrices, name, field, size)?.ok_or_else(|| {
            Problem::invalid_field(
                field,
                format!("no matrix {name:?} in the file; it holds {}", names()),
            )
        })
    };
    let mass = required(&request.mass, "mass", None)?;
    let n = Some(mass.nrows);
    let stiffness = required(&request.stiffness, "stiffness", n)?;
    let damping = match &request.damping {
        Some(name) => Some(required(name, "damping", n)?),
        None => square(&matrices, "BHH", "damping", n)?,
    };
    let structure = Op4Structure {
        mass: rows(mass),
        stiffness: rows(stiffness),
        damping: damping.map(rows),
    };
    check(&structure)?;
    Ok(structure)
}

/// The checks a job applies to its structure, here at once: M symmetric positive definite.
fn check(s: &Op4Structure) -> Result<(), Problem> {
    let matrix =
        |rows: &Vec<Vec<f64>>| faer::Mat::from_fn(rows.len(), rows.len(), |i, j| rows[i][j]);
    let input = StructureInput {
        mass: matrix(&s.mass),
        stiffness: matrix(&s.stiffness),
        damping: s.damping.as_ref().map(matrix),
        damping_ratios: None,
        output_scale: None,
    };
    let n = s.mass.len();
    Structure::new(input, n, n)
        .map(|_| ())
        .map_err(|e| match e {
            crate::numerics::Error::InvalidOption { option, message } => {
                let field = option.strip_prefix("structure.").unwrap_or(&option);
                let field = field.split(['.', '[']).next().unwrap_or(field);
                Problem::invalid_field(field, message)
            }
            other => Problem::invalid_field("mass", other.to_string()),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_example_reads_as_its_comment_says() {
        let request = Op4StructureRequest::from_query(|_| None);
        let s = op4_structure(EXAMPLE_OP4.as_bytes(), &request).unwrap();
        assert_eq!(
            (s.mass, s.stiffness, s.damping),
            (vec![vec![2.0]], vec![vec![400.0]], None)
        );
        let named = Op4StructureRequest::from_query(|k| (k == "damping").then_some("BHH"));
        let p = op4_structure(EXAMPLE_OP4.as_bytes(), &named).unwrap_err();
        assert_eq!(p.errors[0].field, "damping");
    }
}
