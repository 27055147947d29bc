//! Reader of NASTRAN OUTPUT4 (OP4) matrix files in their formatted (ASCII) form, the files a
//! NASTRAN or ZAERO aeroelastic run writes its generalized aerodynamic matrices (QHH) to.
//!
//! Layout, per the DMAP OUTPUT4 description and pyNastran's reader and writer:
//! - a header line per matrix: ncols, nrows, form, type (four I8 fields), the name (A8) and a
//!   Fortran format such as `1P,3E23.16` (values per line and field width). A negative nrows
//!   (or more than 65535 rows) marks the BIGMAT sparse layout. Types: 1 real single, 2 real
//!   double, 3 complex single, 4 complex double precision.
//! - column records `ICOL IROW NW` (three I8 fields). IROW > 0: a dense record, NW numbers
//!   (re, im interleaved for complex) from row IROW down. IROW = 0: a sparse column made of
//!   strings, each a header (one integer IS = IROW + 65536·(L+1), or in BIGMAT two, L and IROW)
//!   followed by the string's numbers.
//! - a closing record `ncols+1 1 1` and one number ends the matrix; several matrices follow
//!   one another.
//!
//! A string's length L and a sparse column's NW are not checked: pyNastran's writer counts them
//! differently from NASTRAN (in words of its own), and the numbers that follow are unambiguous
//! because every record starts on a line of its own. Dense NW is checked. Anything else that
//! does not fit — a binary file, a bad field, rows or columns out of range, a file that ends
//! inside a matrix — is an error naming the line.

use std::fmt;

/// NASTRAN's precision and field of a matrix (the header's type).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op4Type {
    RealSingle,
    RealDouble,
    ComplexSingle,
    ComplexDouble,
}

impl Op4Type {
    fn from_code(code: i64) -> Option<Op4Type> {
        match code {
            1 => Some(Op4Type::RealSingle),
            2 => Some(Op4Type::RealDouble),
            3 => Some(Op4Type::ComplexSingle),
            4 => Some(Op4Type::ComplexDouble),
            _ => None,
        }
    }

    pub fn is_complex(self) -> bool {
        matches!(self, Op4Type::ComplexSingle | Op4Type::ComplexDouble)
    }

    pub fn is_single(self) -> bool {
        matches!(self, Op4Type::RealSingle | Op4Type::ComplexSingle)
    }
}

/// One matrix of an OP4 file, dense, column-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Op4Matrix {
    pub name: String,
    pub nrows: usize,
    pub ncols: usize,
    /// NASTRAN's matrix form (1 square, 2 rectangular, 6 symmetric, …), as written
    pub form: i64,
    pub kind: Op4Type,
    /// the line of the matrix's header
    pub line: usize,
    re: Vec<f64>,
    im: Vec<f64>,
}

impl Op4Matrix {
    /// Entry (i, j), zero-based: (re, im); im is 0 for a real matrix.
    pub fn get(&self, i: usize, j: usize) -> (f64, f64) {
        let at = j * self.nrows + i;
        (self.re[at], self.im[at])
    }
}

/// What is wrong, and on which line (one-based) of the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Op4Error {
    pub line: usize,
    pub message: String,
}

impl fmt::Display for Op4Error {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.message)
    }
}

impl std::error::Error for Op4Error {}

fn error(line: usize, message: impl Into<String>) -> Op4Error {
    Op4Error {
        line,
        message: message.into(),
    }
}

/// Every matrix of a formatted OP4 file, in file order.
pub fn read_op4(bytes: &[u8]) -> Result<Vec<Op4Matrix>, Op4Error> {
    let text = ascii_text(bytes)?;
    let lines: Vec<&str> = text.lines().map(|l| l.trim_end()).collect();
    let mut reader = Lines {
        lines: &lines,
        next: 0,
    };
    let mut matrices = Vec::new();
    while reader.skip_blank() {
        matrices.push(read_matrix(&mut reader)?);
    }
    if matrices.is_empty() {
        return Err(error(1, "the file holds no matrix"));
    }
    Ok(matrices)
}

/// The file as text, or an error saying it is binary (binary OP4 starts with a Fortran record
/// length: NUL bytes).
fn ascii_text(bytes: &[u8]) -> Result<&str, Op4Error> {
    let bad = bytes.iter().position(|&b| {
        !(b.is_ascii_graphic() || b == b' ' || b == b'\n' || b == b'\r' || b == b'\t')
    });
    if let Some(at) = bad {
        let line = 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count();
        return Err(error(
            line,
            format!(
                "byte {at} (0x{:02x}) is not text: this is not a formatted OP4 file; binary OP4 \
                 is not read — write the matrix with OUTPUT4 in formatted form (a negative unit \
                 number, or pyNastran's write_op4(..., is_binary=False))",
                bytes[at]
            ),
        ));
    }
    std::str::from_utf8(bytes).map_err(|e| error(1, format!("not text: {e}")))
}

struct Lines<'a> {
    lines: &'a [&'a str],
    next: usize,
}

impl<'a> Lines<'a> {
    /// true when a non-blank line remains.
    fn skip_blank(&mut self) -> bool {
        while self.next < self.lines.len() && self.lines[self.next].trim().is_empty() {
            self.next += 1;
        }
        self.next < self.lines.len()
    }

    /// The next line and its one-based number.
    fn peek(&self) -> Option<(usize, &'a str)> {
        self.lines.get(self.next).map(|l| (self.next + 1, *l))
    }

    fn advance(&mut self) {
        self.next += 1;
    }
}

/// The header's format: numbers per line and field width, from e.g. `1P,3E23.16`.
fn number_format(text: &str, line: usize) -> Result<(usize, usize), Op4Error> {
    let bad = || {
        error(
            line,
            format!("the format {text:?} is not a Fortran E format such as 1P,3E23.16"),
        )
    };
    let spec = text
        .trim()
        .trim_start_matches("1P,")
        .trim_start_matches("1p,");
    let at = spec.find(['E', 'e', 'D', 'd']).ok_or_else(bad)?;
    let count: usize = spec[..at].parse().map_err(|_| bad())?;
    let width_text = spec[at + 1..].split('.').next().unwrap_or("");
    let width: usize = width_text.parse().map_err(|_| bad())?;
    if count == 0 || width < 8 {
        return Err(bad());
    }
    Ok((count, width))
}

/// Integers in I8 fields; None when the line is not made of them.
fn integers(text: &str) -> Option<Vec<i64>> {
    if text.contains('.') || text.trim().is_empty() || !text.is_ascii() {
        return None;
    }
    text.as_bytes()
        .chunks(8)
        .map(|field| std::str::from_utf8(field).ok()?.trim().parse().ok())
        .collect()
}

/// A line of numbers in fields of `width` characters.
fn numbers(text: &str, width: usize, per_line: usize, line: usize) -> Result<Vec<f64>, Op4Error> {
    let fields: Vec<&[u8]> = text.as_bytes().chunks(width).collect();
    if fields.len() > per_line {
        return Err(error(
            line,
            format!(
                "{} numbers on the line; the header's format has {per_line} per line",
                fields.len()
            ),
        ));
    }
    fields
        .iter()
        .enumerate()
        .map(|(k, field)| {
            let word = String::from_utf8_lossy(field)
                .trim()
                .replace(['D', 'd'], "E");
            match word.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(error(
                    line,
                    format!("number {} ({word:?}) is not a finite number", k + 1),
                )),
            }
        })
        .collect()
}

struct Header {
    name: String,
    nrows: usize,
    ncols: usize,
    form: i64,
    kind: Op4Type,
    bigmat: bool,
    per_line: usize,
    width: usize,
    line: usize,
}

fn read_header(reader: &mut Lines) -> Result<Header, Op4Error> {
    let Some((line, text)) = reader.peek() else {
        return Err(error(reader.next + 1, "a matrix header is missing"));
    };
    reader.advance();
    let field = |k: usize| text.get(8 * k..8 * k + 8).map(str::trim);
    let int = |k: usize, what: &str| -> Result<i64, Op4Error> {
        field(k).and_then(|f| f.parse().ok()).ok_or_else(|| {
            error(
                line,
                format!(
                    "a matrix header has ncols, nrows, form and type in four 8-character integer \
                     fields, then the name and the format; field {} ({what}) is {:?}",
                    k + 1,
                    field(k).unwrap_or("")
                ),
            )
        })
    };
    let (ncols, nrows, form, code) = (
        int(0, "ncols")?,
        int(1, "nrows")?,
        int(2, "form")?,
        int(3, "type")?,
    );
    let name = text
        .get(32..40.min(text.len()))
        .unwrap_or("")
        .trim()
        .to_string();
    if name.is_empty() {
        return Err(error(line, "the matrix header has no name (columns 33–40)"));
    }
    let kind = Op4Type::from_code(code).ok_or_else(|| {
        error(
            line,
            format!(
                "matrix {name}: type {code} is not 1, 2, 3 or 4 (real or complex, single or \
                 double precision)"
            ),
        )
    })?;
    if ncols <= 0 || nrows == 0 {
        return Err(error(
            line,
            format!("matrix {name}: {ncols} columns and {nrows} rows: an empty matrix"),
        ));
    }
    let (per_line, width) = number_format(text.get(40..).unwrap_or(""), line)?;
    Ok(Header {
        name,
        nrows: nrows.unsigned_abs() as usize,
        ncols: ncols as usize,
        form,
        kind,
        bigmat: !(0..=65535).contains(&nrows),
        per_line,
        width,
        line,
    })
}

fn read_matrix(reader: &mut Lines) -> Result<Op4Matrix, Op4Error> {
    let header = read_header(reader)?;
    let size = header
        .nrows
        .checked_mul(header.ncols)
        .filter(|&n| n <= 1 << 28);
    let size = size.ok_or_else(|| {
        error(
            header.line,
            format!(
                "matrix {}: {} × {} is too large to read",
                header.name, header.nrows, header.ncols
            ),
        )
    })?;
    let mut matrix = Op4Matrix {
        name: header.name.clone(),
        nrows: header.nrows,
        ncols: header.ncols,
        form: header.form,
        kind: header.kind,
        line: header.line,
        re: vec![0.0; size],
        im: vec![0.0; size],
    };
    loop {
        let Some((line, text)) = reader.peek() else {
            return Err(error(
                reader.next,
                format!(
                    "the file ends inside matrix {} (header on line {}): its closing record \
                     (column {}) is missing",
                    header.name,
                    header.line,
                    header.ncols + 1
                ),
            ));
        };
        reader.advance();
        let record = match integers(text).as_deref() {
            Some(&[icol, irow, nw]) => (icol, irow, nw),
            _ => {
                return Err(error(
                    line,
                    format!(
                        "matrix {}: expected a column record ICOL IROW NW (three 8-character \
                         integers), found {text:?}",
                        header.name
                    ),
                ))
            }
        };
        let (icol, irow, nw) = record;
        if icol == header.ncols as i64 + 1 {
            read_closing(reader, &header, line)?;
            return Ok(matrix);
        }
        // any column order: pyNastran's sparse writer does not sort its columns
        if icol < 1 || icol > header.ncols as i64 {
            return Err(error(
                line,
                format!(
                    "matrix {}: column {icol} is outside 1..={}",
                    header.name, header.ncols
                ),
            ));
        }
        let column = (icol - 1) as usize;
        if irow > 0 {
            read_dense(
                reader,
                &header,
                &mut matrix,
                column,
                irow as usize,
                nw,
                line,
            )?;
        } else if irow == 0 {
            read_sparse(reader, &header, &mut matrix, column)?;
        } else {
            return Err(error(
                line,
                format!("matrix {}: IROW {irow} is negative", header.name),
            ));
        }
    }
}

/// The number line after the closing record.
fn read_closing(reader: &mut Lines, header: &Header, record_line: usize) -> Result<(), Op4Error> {
    match reader.peek() {
        Some((line, text)) if integers(text).is_none() && !text.trim().is_empty() => {
            numbers(text, header.width, header.per_line, line)?;
            reader.advance();
            Ok(())
        }
        _ => Err(error(
            record_line + 1,
            format!(
                "matrix {}: the closing record (line {record_line}) must be followed by a line \
                 with one number",
                header.name
            ),
        )),
    }
}

/// The numbers that follow a record, up to the next line of integers or the end of the file.
fn read_numbers(reader: &mut Lines, header: &Header) -> Result<Vec<f64>, Op4Error> {
    let mut values = Vec::new();
    while let Some((line, text)) = reader.peek() {
        if integers(text).is_some() || text.trim().is_empty() {
            break;
        }
        values.extend(numbers(text, header.width, header.per_line, line)?);
        reader.advance();
    }
    Ok(values)
}

/// Stores `values` (interleaved re, im for a complex matrix) from row `first` (one-based) down.
fn store(
    matrix: &mut Op4Matrix,
    header: &Header,
    column: usize,
    first: usize,
    values: &[f64],
    line: usize,
) -> Result<(), Op4Error> {
    let per_value = if header.kind.is_complex() { 2 } else { 1 };
    if values.is_empty() || values.len() % per_value != 0 {
        return Err(error(
            line,
            format!(
                "matrix {}: {} numbers follow; a complex matrix needs pairs (re, im) and a \
                 record at least one value",
                header.name,
                values.len()
            ),
        ));
    }
    let count = values.len() / per_value;
    if first == 0 || first - 1 + count > header.nrows {
        return Err(error(
            line,
            format!(
                "matrix {}: rows {first} to {} of column {} are outside its {} rows",
                header.name,
                first + count - 1,
                column + 1,
                header.nrows
            ),
        ));
    }
    let round = |x: f64| {
        if header.kind.is_single() {
            f64::from(x as f32)
        } else {
            x
        }
    };
    for (k, value) in values.chunks(per_value).enumerate() {
        let at = column * header.nrows + first - 1 + k;
        matrix.re[at] = round(value[0]);
        matrix.im[at] = value.get(1).copied().map_or(0.0, round);
    }
    Ok(())
}

fn read_dense(
    reader: &mut Lines,
    header: &Header,
    matrix: &mut Op4Matrix,
    column: usize,
    first: usize,
    nw: i64,
    line: usize,
) -> Result<(), Op4Error> {
    let values = read_numbers(reader, header)?;
    // NW counts numbers in formatted files; NASTRAN's binary convention (two words for a
    // double) is accepted as well.
    let words = if header.kind.is_single() { 1 } else { 2 };
    let n = values.len() as i64;
    // a complex record holds (re, im) pairs: an odd count is a cut record whatever NW says
    let whole = n % if header.kind.is_complex() { 2 } else { 1 } == 0;
    if !whole || (nw != n && nw != n * words) {
        return Err(error(
            line,
            format!(
                "matrix {}: the record of column {} announces NW = {nw} numbers, {n} follow \
                 (a truncated or corrupted record)",
                header.name,
                column + 1
            ),
        ));
    }
    store(matrix, header, column, first, &values, line)
}

fn read_sparse(
    reader: &mut Lines,
    header: &Header,
    matrix: &mut Op4Matrix,
    column: usize,
) -> Result<(), Op4Error> {
    let mut strings = 0;
    while let Some((line, text)) = reader.peek() {
        let first = match (integers(text).as_deref(), header.bigmat) {
            (Some(&[_, _, _]), _) => break,
            (Some(&[is]), false) if is > 65536 => (is % 65536) as usize,
            (Some(&[_length, irow]), true) if irow > 0 => irow as usize,
            _ => {
                let layout = if header.bigmat {
                    "two integers L IROW (BIGMAT)"
                } else {
                    "one integer IS = IROW + 65536·(L+1)"
                };
                return Err(error(
                    line,
                    format!(
                        "matrix {}: a string of sparse column {} starts with {layout}, found \
                         {text:?}",
                        header.name,
                        column + 1
                    ),
                ));
            }
        };
        reader.advance();
        let values = read_numbers(reader, header)?;
        store(matrix, header, column, first, &values, line)?;
        strings += 1;
    }
    if strings == 0 {
        return Err(error(
            reader.next,
            format!(
                "matrix {}: sparse column {} has no string",
                header.name,
                column + 1
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    // A 2 × 2 complex double matrix in NASTRAN's own five-per-line layout (the QHH of
    // pyNastran's bah_plane example has this shape of header), [[1+2i, 0], [0.5, -3i]].
    const DENSE: &str = concat!(
        "       2       2       1       4QHH     1P,5E16.9\n",
        "       1       1       4\n",
        " 1.000000000E+00 2.000000000E+00 5.000000000E-01 0.000000000E+00\n",
        "       2       2       2\n",
        " 0.000000000E+00-3.000000000E+00\n",
        "       3       1       1\n",
        " 1.000000000E+00\n",
    );

    #[test]
    fn dense_complex_in_five_per_line_format() {
        let m = read_op4(DENSE.as_bytes()).unwrap();
        assert_eq!(m.len(), 1);
        let q = &m[0];
        assert_eq!((q.name.as_str(), q.nrows, q.ncols), ("QHH", 2, 2));
        assert_eq!(q.get(0, 0), (1.0, 2.0));
        assert_eq!(q.get(1, 0), (0.5, 0.0));
        assert_eq!(q.get(0, 1), (0.0, 0.0));
        assert_eq!(q.get(1, 1), (0.0, -3.0));
    }

    #[test]
    fn small_sparse_row_from_is() {
        // IS = 65536·(L+1) + IROW with L = 2 words (one double), IROW = 2
        let text = concat!(
            "       1       3       2       2EYE     1P,3E23.16\n",
            "       1       0       3\n",
            "  196610\n",
            " 2.5000000000000000E+00\n",
            "       2       1       1\n",
            " 1.0000000000000000E+00\n",
        );
        let m = read_op4(text.as_bytes()).unwrap();
        assert_eq!(m[0].get(1, 0), (2.5, 0.0));
        assert_eq!(m[0].get(0, 0), (0.0, 0.0));
    }

    #[test]
    fn errors_name_the_line() {
        let truncated = &DENSE[..DENSE.find("       3       1").unwrap()];
        let e = read_op4(truncated.as_bytes()).unwrap_err();
        assert!(e.message.contains("closing record"), "{e}");
        let bad_count = DENSE.replace("       1       1       4", "       1       1       6");
        let e = read_op4(bad_count.as_bytes()).unwrap_err();
        assert_eq!(e.line, 2, "{e}");
        let binary = [24u8, 0, 0, 0, 2, 0, 0, 0];
        let e = read_op4(&binary).unwrap_err();
        assert!(e.message.contains("binary"), "{e}");
        let bad_type = DENSE.replace("       4QHH", "       5QHH");
        assert_eq!(read_op4(bad_type.as_bytes()).unwrap_err().line, 1);
    }
}
