//! The OP4 reader on files written by an independent writer, pyNastran (tests/data/op4/,
//! written by make_op4.py from the values in the JSON beside each file, and fresh ones written
//! at test time from random values): every value equal to the written one to the last bit (the
//! single-precision files: equal to the value rounded to f32), and broken files refused with
//! the line that is wrong.

use crate::support;

use serde_json::Value;

use crate::support::python::run_python;
use aerorom::formats::op4::{read_op4, Op4Matrix};

fn fixture(name: &str) -> (Vec<u8>, Value) {
    let dir = support::data_path("op4");
    let op4 = std::fs::read(dir.join(format!("{name}.op4"))).expect("op4 fixture");
    let json = std::fs::read(dir.join(format!("{name}.json"))).expect("json fixture");
    (op4, serde_json::from_slice(&json).expect("fixture JSON"))
}

/// Every entry of `m` equals the JSON's (exactly; through f32 for single precision).
fn assert_same(m: &Op4Matrix, expected: &Value) {
    let name = expected["name"].as_str().expect("name");
    assert_eq!(m.name, name);
    let (rows, cols) = (
        expected["nrows"].as_u64().expect("nrows") as usize,
        expected["ncols"].as_u64().expect("ncols") as usize,
    );
    assert_eq!((m.nrows, m.ncols), (rows, cols), "{name} shape");
    assert_eq!(m.kind.is_complex(), expected["complex"] == true, "{name}");
    let single = expected["precision"] == "single";
    assert_eq!(m.kind.is_single(), single, "{name} precision");
    let exact = |x: f64| if single { f64::from(x as f32) } else { x };
    for i in 0..rows {
        for j in 0..cols {
            let re = exact(expected["re"][i][j].as_f64().expect("re"));
            let im = exact(expected["im"][i][j].as_f64().expect("im"));
            assert_eq!(m.get(i, j), (re, im), "{name}[{i}][{j}]");
        }
    }
}

#[test]
fn every_fixture_reads_back_exactly() {
    for name in [
        "qhh_dense_double",
        "qhh_dense_single",
        "qhh_sparse_double",
        "qhh_bigmat_double",
        "qhh_multi_mach",
        "several",
    ] {
        let (op4, expected) = fixture(name);
        let matrices = read_op4(&op4).unwrap_or_else(|e| panic!("{name}: {e}"));
        let expected = expected["matrices"].as_array().expect("matrices");
        assert_eq!(matrices.len(), expected.len(), "{name}: number of matrices");
        for (m, e) in matrices.iter().zip(expected) {
            assert_same(m, e);
        }
    }
}

#[test]
fn a_binary_op4_is_refused_on_line_1() {
    let (op4, _) = fixture("qhh_binary");
    let e = read_op4(&op4).unwrap_err();
    assert_eq!(e.line, 1, "{e}");
    assert!(e.message.contains("binary OP4"), "{e}");
}

#[test]
fn a_truncated_file_names_where_it_breaks() {
    let (op4, _) = fixture("qhh_dense_double");
    let text = String::from_utf8(op4).expect("text");
    let lines: Vec<&str> = text.lines().collect();
    // without the closing record: the matrix has no end
    let without_end = lines[..lines.len() - 2].join("\n");
    let e = read_op4(without_end.as_bytes()).unwrap_err();
    assert!(e.message.contains("closing record"), "{e}");
    // a column record whose numbers stop early (the last value line of column 1 cut off)
    let second_record = 1 + lines[1..]
        .iter()
        .position(|l| l.starts_with("       2"))
        .expect("column 2");
    let mut cut: Vec<&str> = lines.clone();
    cut.remove(second_record - 1);
    let e = read_op4(cut.join("\n").as_bytes()).unwrap_err();
    assert_eq!(e.line, 2, "the record of column 1 is on line 2: {e}");
    assert!(e.message.contains("NW"), "{e}");
    // a line cut in the middle of a number
    let mut broken: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    broken[2].truncate(23 + 20); // the second number ends in its exponent's "E"
    let e = read_op4(broken.join("\n").as_bytes()).unwrap_err();
    assert_eq!(e.line, 3, "{e}");
}

/// pyNastran writes, at test time, a file of random matrices (dense and sparse, real and
/// complex, single and double precision) and prints their values; the reader must agree.
#[test]
fn fresh_files_from_pynastran_read_back_exactly() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("fresh.op4");
    let script = r#"
import json, sys
import numpy as np, scipy.sparse as sp
from pyNastran.op4.op4 import OP4
rng = np.random.default_rng(int(sys.argv[2]))
def rand(shape):
    m = rng.normal(size=shape) * 10.0 ** rng.integers(-6, 6, size=shape)
    m[rng.random(size=shape) < 0.3] = 0.0
    m[:, 0] = rng.normal(size=shape[0])
    return m
a = rand((5, 7))
c = rand((4, 9)) + 1j * rand((4, 9))
s = rand((6, 6)) + 1j * rand((6, 6))
r = rand((7, 3)).astype(np.float32)
OP4().write_op4(sys.argv[1], {"A": (2, a), "C": (2, c), "S": (2, sp.coo_matrix(s)),
                              "R": (2, r)}, name_order=["A", "C", "S", "R"], is_binary=False)
def entry(name, m, precision):
    m = np.asarray(m)
    return {"name": name, "precision": precision, "complex": bool(np.iscomplexobj(m)),
            "nrows": m.shape[0], "ncols": m.shape[1],
            "re": [[float(x) for x in row] for row in np.real(m)],
            "im": [[float(x) for x in row] for row in np.imag(m)]}
print(json.dumps([entry("A", a, "double"), entry("C", c, "double"), entry("S", s, "double"),
                  entry("R", r.astype(np.float64), "single")]))
"#;
    for seed in ["1", "2", "3"] {
        let out = run_python(script, &[path.to_str().expect("path"), seed]);
        let expected: Value = serde_json::from_str(&out).expect("values JSON");
        let bytes = std::fs::read(&path).expect("fresh OP4");
        let matrices = read_op4(&bytes).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let expected = expected.as_array().expect("list");
        assert_eq!(matrices.len(), expected.len());
        for (m, e) in matrices.iter().zip(expected) {
            assert_same(m, e);
        }
    }
}
