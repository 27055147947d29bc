//! NumPy `.npz` archive writer: a zip archive of one `.npy` file per variable (what
//! `numpy.savez` writes), doubles as `<f8` arrays in C order, text as `<U` strings. The
//! `.npy` encoding is npyz's and the archive the zip crate's (stored, uncompressed: the
//! matrices are small and `numpy.load` reads both).

use std::io::{Cursor, Write};

use npyz::{DType, TypeStr, WriterBuilder};
use zip::write::SimpleFileOptions;

use crate::formats::Variable;

/// The archive holding `variables`, or the I/O error of an encoder (writing to memory, so
/// only for a bug).
pub fn write_npz(variables: &[(&str, Variable)]) -> std::io::Result<Vec<u8>> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let options = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, variable) in variables {
        zip.start_file(format!("{name}.npy"), options)
            .map_err(std::io::Error::other)?;
        zip.write_all(&npy(variable)?)?;
    }
    let cursor = zip.finish().map_err(std::io::Error::other)?;
    Ok(cursor.into_inner())
}

fn npy(variable: &Variable) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    match variable {
        Variable::Matrix { rows, cols, values } => {
            let mut writer = npyz::WriteOptions::<f64>::new()
                .default_dtype()
                .shape(&[*rows as u64, *cols as u64])
                .writer(&mut out)
                .begin_nd()?;
            // column-major in, C order out
            for i in 0..*rows {
                for j in 0..*cols {
                    writer.push(&values[j * rows + i])?;
                }
            }
            writer.finish()?;
        }
        Variable::Text(text) => strings(&mut out, &[], std::slice::from_ref(text))?,
        Variable::Texts(list) => strings(&mut out, &[list.len() as u64], list)?,
    }
    Ok(out)
}

/// `<U n` strings (n: the longest, in code points, at least 1) of the given shape.
fn strings(out: &mut Vec<u8>, shape: &[u64], list: &[String]) -> std::io::Result<()> {
    let width = list
        .iter()
        .map(|s| s.chars().count())
        .max()
        .unwrap_or(0)
        .max(1);
    let type_str: TypeStr = format!("<U{width}")
        .parse()
        .map_err(std::io::Error::other)?;
    let mut writer = npyz::WriteOptions::<str>::new()
        .dtype(DType::Plain(type_str))
        .shape(shape)
        .writer(out)
        .begin_nd()?;
    for s in list {
        writer.push(s.as_str())?;
    }
    writer.finish()
}
