//! MATLAB Level 5 MAT-file writer (The MathWorks, "MAT-File Format", version 5 layout): a
//! 128-byte header, then one miMATRIX element per variable — doubles, char arrays (UTF-16 code
//! units) and cell arrays of char. Uncompressed, little-endian, readable by MATLAB's `load`,
//! Octave and `scipy.io.loadmat`.
//!
//! Written here because no maintained Rust crate writes MAT-files without a C library
//! (matio-rs binds libmatio; `matfile` only reads): the subset needed is short.

use crate::formats::Variable;

const MI_INT8: u32 = 1;
const MI_UTF8: u32 = 16;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_DOUBLE: u32 = 9;
const MI_MATRIX: u32 = 14;

const MX_CELL_CLASS: u32 = 1;
const MX_CHAR_CLASS: u32 = 4;
const MX_DOUBLE_CLASS: u32 = 6;

/// The file holding `variables` in order.
pub fn write_mat5(variables: &[(&str, Variable)], description: &str) -> Vec<u8> {
    let mut out = header(description);
    for (name, variable) in variables {
        out.extend(matrix_element(name, variable));
    }
    out
}

/// 116 bytes of text, 8 bytes of subsystem offset (none), version 0x0100, endian "IM".
fn header(description: &str) -> Vec<u8> {
    let mut text: Vec<u8> = format!("MATLAB 5.0 MAT-file, {description}")
        .bytes()
        .filter(u8::is_ascii)
        .take(116)
        .collect();
    text.resize(116, b' ');
    text.extend([0u8; 8]);
    text.extend(0x0100u16.to_le_bytes());
    text.extend(*b"IM");
    text
}

/// A data element: tag (type, byte count), data, zero padding to a multiple of 8 bytes.
fn element(kind: u32, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(8 + data.len() + 7);
    out.extend(kind.to_le_bytes());
    out.extend((data.len() as u32).to_le_bytes());
    out.extend(data);
    out.resize(out.len().next_multiple_of(8), 0);
    out
}

fn matrix_element(name: &str, variable: &Variable) -> Vec<u8> {
    let (class, dims, body) = match variable {
        Variable::Matrix { rows, cols, values } => {
            let data: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
            (MX_DOUBLE_CLASS, [*rows, *cols], element(MI_DOUBLE, &data))
        }
        Variable::Text(text) => char_parts(text),
        Variable::Texts(list) => {
            let cells: Vec<u8> = list
                .iter()
                .flat_map(|t| matrix_element("", &Variable::Text(t.clone())))
                .collect();
            (MX_CELL_CLASS, [list.len(), 1], cells)
        }
    };
    let mut content = element(MI_UINT32, &flags(class));
    let dims: Vec<u8> = dims
        .iter()
        .flat_map(|&d| (d as u32).to_le_bytes())
        .collect();
    content.extend(element(MI_INT32, &dims));
    content.extend(element(MI_INT8, name.as_bytes()));
    content.extend(body);
    element(MI_MATRIX, &content)
}

/// Array flags: the class in the low byte (not complex, global or logical), nzmax 0.
fn flags(class: u32) -> [u8; 8] {
    let mut f = [0u8; 8];
    f[..4].copy_from_slice(&class.to_le_bytes());
    f
}

/// A 1 × n char array (0 × 0 when empty), n counted in UTF-16 code units as MATLAB's char
/// counts them, its data as miUTF8: MATLAB reads UTF-8 char data, and scipy's loadmat decodes
/// it exactly, where it would truncate miUINT16 units to bytes under its default codec (so a
/// name such as "δ elevator" would not come back).
fn char_parts(text: &str) -> (u32, [usize; 2], Vec<u8>) {
    let length = text.encode_utf16().count();
    let dims = if length == 0 { [0, 0] } else { [1, length] };
    (MX_CHAR_CLASS, dims, element(MI_UTF8, text.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_of_a_scalar() {
        let bytes = write_mat5(&[("x", Variable::scalar(2.5))], "test");
        assert_eq!(bytes.len() % 8, 0);
        assert_eq!(&bytes[126..128], b"IM");
        assert_eq!(&bytes[124..126], &[0x00, 0x01]);
        // miMATRIX tag, then the flags (class 6), dims 1 × 1, name "x", one double
        assert_eq!(
            u32::from_le_bytes(bytes[128..132].try_into().unwrap()),
            MI_MATRIX
        );
        let size = u32::from_le_bytes(bytes[132..136].try_into().unwrap()) as usize;
        assert_eq!(size, 16 + 16 + 16 + 16);
        assert_eq!(bytes[144], MX_DOUBLE_CLASS as u8);
        let value = f64::from_le_bytes(bytes[bytes.len() - 8..].try_into().unwrap());
        assert_eq!(value, 2.5);
    }
}
