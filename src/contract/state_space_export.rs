//! `GET /v1/models/{id}/state-space?format=mat|npz`: the instance's realization for MATLAB
//! (a v5 MAT-file that `load` and `scipy.io.loadmat` read) and for Python (a NumPy `.npz`).
//! Both hold the same variables, named as MATLAB's `ss` names them: A, B, C, D, E and D1, D2
//! when the model has them, Ts (the sampling time, 0 in continuous time, MATLAB's
//! convention), InputName and OutputName (cell arrays of char / arrays of str), and beside
//! them mach, time, frequency_unit, form and model_id. The numbers are the JSON body's, bit
//! for bit.

use faer::Mat;

use crate::contract::instance::Instance;
use crate::contract::Problem;
use crate::formats::mat5::write_mat5;
use crate::formats::npz::write_npz;
use crate::formats::Variable;
use crate::numerics::Form;

/// The file formats of the state-space endpoint besides JSON.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    Mat,
    Npz,
}

impl ExportFormat {
    /// `format=` of the query: None for JSON, or a 422 naming `format`.
    pub fn parse(text: Option<&str>) -> Result<Option<ExportFormat>, Problem> {
        match text {
            None | Some("json") => Ok(None),
            Some("mat") => Ok(Some(ExportFormat::Mat)),
            Some("npz") => Ok(Some(ExportFormat::Npz)),
            Some(other) => Err(Problem::invalid_field(
                "format",
                format!("{other:?} is not \"json\" (the default), \"mat\" or \"npz\""),
            )),
        }
    }

    pub fn content_type(self) -> &'static str {
        match self {
            ExportFormat::Mat => "application/x-matlab-data",
            ExportFormat::Npz => "application/octet-stream",
        }
    }

    pub fn extension(self) -> &'static str {
        match self {
            ExportFormat::Mat => "mat",
            ExportFormat::Npz => "npz",
        }
    }
}

/// The file's bytes.
pub fn export_state_space(
    instance: &Instance,
    model_id: &str,
    format: ExportFormat,
) -> Result<Vec<u8>, Problem> {
    let variables = variables(instance, model_id);
    let named: Vec<(&str, Variable)> = variables
        .iter()
        .map(|(n, v)| (n.as_str(), v.clone()))
        .collect();
    match format {
        ExportFormat::Mat => Ok(write_mat5(&named, &format!("aerorom model {model_id}"))),
        ExportFormat::Npz => write_npz(&named)
            .map_err(|e| Problem::new(500, "internal error", format!("npz encoding: {e}"))),
    }
}

/// A file name for Content-Disposition: the model id, and the Mach number of an instance.
pub fn export_file_name(model_id: &str, mach: Option<f64>, format: ExportFormat) -> String {
    let safe: String = model_id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    match mach {
        Some(m) => format!("{safe}_mach{m}.{}", format.extension()),
        None => format!("{safe}.{}", format.extension()),
    }
}

fn matrix(m: &Mat<f64>) -> Variable {
    Variable::Matrix {
        rows: m.nrows(),
        cols: m.ncols(),
        values: (0..m.ncols())
            .flat_map(|j| (0..m.nrows()).map(move |i| m[(i, j)]))
            .collect(),
    }
}

fn variables(instance: &Instance, model_id: &str) -> Vec<(String, Variable)> {
    let e = &instance.engine;
    let ss = &e.state_space;
    let mut out: Vec<(String, Variable)> = vec![
        ("A".into(), matrix(&ss.a)),
        ("B".into(), matrix(&ss.b)),
        ("C".into(), matrix(&ss.c)),
        ("D".into(), matrix(&ss.d)),
    ];
    if let Some(m) = &ss.e {
        out.push(("E".into(), matrix(m)));
    }
    if matches!(e.form, Form::Ode) {
        for (name, m) in [("D1", &ss.d1), ("D2", &ss.d2)] {
            if let Some(m) = m {
                out.push((name.into(), matrix(m)));
            }
        }
    }
    // MATLAB's default names are empty strings, one per channel
    let names = |names: &Option<Vec<String>>, n: usize| {
        Variable::Texts(names.clone().unwrap_or_else(|| vec![String::new(); n]))
    };
    out.extend([
        (
            "Ts".into(),
            Variable::scalar(e.time.sampling_time().unwrap_or(0.0)),
        ),
        ("InputName".into(), names(&instance.inputs, ss.b.ncols())),
        ("OutputName".into(), names(&instance.outputs, ss.c.nrows())),
        ("time".into(), Variable::Text(e.time.as_str().into())),
        (
            "frequency_unit".into(),
            Variable::Text(e.unit.as_str().into()),
        ),
        ("form".into(), Variable::Text(e.form.as_str().into())),
        ("model_id".into(), Variable::Text(model_id.into())),
    ]);
    if let Some(m) = e.mach {
        out.push(("mach".into(), Variable::scalar(m)));
    }
    out
}
