//! Files of other tools, read and written as bytes: NASTRAN OUTPUT4 matrices in, MATLAB v5
//! MAT-files and NumPy archives out. Parsing and encoding only: the contract layer turns them
//! into datasets and takes models apart for them; nothing here knows the engine or HTTP.

pub mod mat5;
pub mod npz;
pub mod op4;

/// A named variable of an exported file.
#[derive(Debug, Clone, PartialEq)]
pub enum Variable {
    /// rows × cols doubles, column-major
    Matrix {
        rows: usize,
        cols: usize,
        values: Vec<f64>,
    },
    Text(String),
    /// a list of names: a cell array of char in MATLAB, an array of str in NumPy
    Texts(Vec<String>),
}

impl Variable {
    pub fn scalar(x: f64) -> Variable {
        Variable::Matrix {
            rows: 1,
            cols: 1,
            values: vec![x],
        }
    }
}
