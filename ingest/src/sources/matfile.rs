//! A reader for MATLAB level-5 MAT-files (the format of `save -v7` and `scipy.io.savemat`): the 128-byte
//! header, `miCOMPRESSED` (zlib) and `miMATRIX` elements, with numeric, char, cell and struct arrays.
//!
//! The reader never trusts a length field on its own: every size is checked against the bytes that remain
//! (in the file, or in the decompressed element) before it is used, and buffers only grow with data that
//! actually exists, so a corrupt or hostile file gives an error instead of a panic or a huge allocation.
//! Sparse arrays, objects and function handles are reported as [`MatValue::Unsupported`] (skipped, not
//! parsed); MAT-file 7.3 (HDF5) is refused with a message saying so.

use flate2::read::ZlibDecoder;
use std::io::Read;
use thiserror::Error;

/// Why bytes are not a MAT-file this reader can parse.
#[derive(Debug, Error, PartialEq)]
pub enum MatError {
    /// The header is not that of a level-5 MAT-file (no text header, a bad endian indicator, ...); says
    /// why.
    #[error("not a MATLAB level-5 MAT-file: {0}")]
    NotMat5(String),
    /// The file is a MAT-file of another version: 7.3 (HDF5, reported as 0x0200) or a version field
    /// other than 0x0100.
    #[error("MAT-file version 0x{0:04x} is not supported (only level 5, version 0x0100; save with `-v7` or `-v6`, not `-v7.3`)")]
    UnsupportedVersion(u16),
    #[error("truncated at byte {offset}: {what} needs {needed} bytes but only {available} remain")]
    /// A length field asks for more bytes than remain.
    Truncated {
        /// Byte offset in the file (inside a compressed element: the element's start plus the offset in its
        /// decompressed bytes).
        offset: usize,
        /// What was being read.
        what: &'static str,
        /// The bytes it needs.
        needed: usize,
        /// The bytes that remain.
        available: usize,
    },
    /// An element's content is inconsistent (wrong tag, sizes that do not match its dimensions, ...).
    #[error("malformed element at byte {offset}: {detail}")]
    Malformed {
        /// Byte offset, as for [`MatError::Truncated`].
        offset: usize,
        /// What is wrong.
        detail: String,
    },
    /// A `miCOMPRESSED` element's zlib stream is broken.
    #[error("compressed element at byte {offset} does not decompress: {detail}")]
    Decompress {
        /// Byte offset of the element in the file.
        offset: usize,
        /// What zlib said.
        detail: String,
    },
}

/// One named array (a top-level variable, a struct field or a cell element, whose name is empty).
#[derive(Debug, Clone, PartialEq)]
pub struct MatArray {
    /// The variable or field name; empty for cell elements.
    pub name: String,
    /// Dimensions as MATLAB reports them (at least two).
    pub dims: Vec<usize>,
    /// The data.
    pub value: MatValue,
}

/// The data of a [`MatArray`], by MATLAB class.
#[derive(Debug, Clone, PartialEq)]
pub enum MatValue {
    /// Any numeric class, converted to `f64`, in column-major order.
    Numeric {
        /// The real parts.
        real: Vec<f64>,
        /// The imaginary parts of a complex array.
        imag: Option<Vec<f64>>,
    },
    /// A char array as text.
    Char(String),
    /// Cell elements in column-major order.
    Cell(Vec<MatArray>),
    /// Field names and, per struct element (column-major), one array per field in field order
    /// (no elements when there are no fields).
    Struct {
        /// The field names.
        fields: Vec<String>,
        /// Per element, its fields' arrays.
        elements: Vec<Vec<MatArray>>,
    },
    /// A class this reader does not decode (sparse, object, function handle, ...): its MATLAB class number.
    Unsupported {
        /// The MATLAB class number (`mxCLASS`).
        class: u8,
    },
}

impl MatArray {
    /// Number of elements (product of the dimensions).
    pub fn numel(&self) -> usize {
        self.dims.iter().product()
    }

    /// Field `name` of struct element `index`.
    pub fn field(&self, index: usize, name: &str) -> Option<&MatArray> {
        match &self.value {
            MatValue::Struct { fields, elements } => {
                let f = fields.iter().position(|f| f == name)?;
                elements.get(index)?.get(f)
            }
            _ => None,
        }
    }

    /// A short description of the array's kind and size, e.g. `double 2x1000`, for messages.
    pub fn describe(&self) -> String {
        let dims = self
            .dims
            .iter()
            .map(|d| d.to_string())
            .collect::<Vec<_>>()
            .join("x");
        let kind = match &self.value {
            MatValue::Numeric { .. } => "numeric".to_string(),
            MatValue::Char(_) => "char".to_string(),
            MatValue::Cell(_) => "cell".to_string(),
            MatValue::Struct { fields, .. } => format!("struct({})", fields.join(", ")),
            MatValue::Unsupported { class } => format!("unsupported class {class}"),
        };
        format!("{kind} {dims}")
    }
}

// Data types of element tags (MATLAB "MAT-File Format", table 1-1).
const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MI_UTF8: u32 = 16;
const MI_UTF16: u32 = 17;
const MI_UTF32: u32 = 18;

// Array classes (table 1-3).
const MX_CELL: u8 = 1;
const MX_STRUCT: u8 = 2;
const MX_CHAR: u8 = 4;
const MX_DOUBLE: u8 = 6;
const MX_UINT64: u8 = 15;
const COMPLEX_FLAG: u32 = 0x0800;

const HEADER_LEN: usize = 128;

/// Parses a whole MAT-file and returns its top-level variables in file order.
pub fn parse(bytes: &[u8]) -> Result<Vec<MatArray>, MatError> {
    let big_endian = check_header(bytes)?;
    let mut reader = Reader {
        buf: bytes,
        pos: HEADER_LEN,
        base: 0,
        big_endian,
        depth: 0,
    };
    let mut variables = Vec::new();
    while reader.remaining() > 0 {
        if let Some(array) = reader.top_level_element()? {
            variables.push(array);
        }
    }
    Ok(variables)
}

/// Checks the 128-byte header; returns whether the file is big-endian.
fn check_header(bytes: &[u8]) -> Result<bool, MatError> {
    // Level-4 files have no text header; their first four bytes are a small binary type code.
    if bytes.iter().take(4).any(|&b| b == 0) {
        return Err(MatError::NotMat5(
            "the file has no text header (a level-4 MAT-file or not a MAT-file)".into(),
        ));
    }
    if bytes.starts_with(b"MATLAB 7.3") {
        return Err(MatError::UnsupportedVersion(0x0200));
    }
    if bytes.len() < HEADER_LEN {
        return Err(MatError::Truncated {
            offset: 0,
            what: "the 128-byte header",
            needed: HEADER_LEN,
            available: bytes.len(),
        });
    }
    let big_endian = match &bytes[126..128] {
        b"IM" => false,
        b"MI" => true,
        other => {
            return Err(MatError::NotMat5(format!(
                "endian indicator is {other:?}, expected \"IM\" or \"MI\""
            )))
        }
    };
    let v = [bytes[124], bytes[125]];
    let version = if big_endian {
        u16::from_be_bytes(v)
    } else {
        u16::from_le_bytes(v)
    };
    if version != 0x0100 {
        return Err(MatError::UnsupportedVersion(version));
    }
    Ok(big_endian)
}

/// A position in one buffer (the file, or one decompressed element). `base` is added to offsets in
/// messages so they refer to the file for uncompressed data; inside a decompressed element they refer to
/// the compressed element's start plus the offset within its decompressed bytes.
struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    base: usize,
    big_endian: bool,
    /// Nesting level of arrays (cells of structs of ...), bounded so a crafted file cannot overflow the stack.
    depth: usize,
}

/// Deeper nesting than any real data uses; MATLAB itself limits recursion far below this.
const MAX_DEPTH: usize = 64;

/// An element's tag and data.
struct Element<'a> {
    offset: usize,
    data_type: u32,
    data: &'a [u8],
}

impl<'a> Reader<'a> {
    fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// A reader for the contents of one element, one nesting level deeper.
    fn inner<'b>(&self, buf: &'b [u8], base: usize) -> Result<Reader<'b>, MatError> {
        if self.depth >= MAX_DEPTH {
            return Err(MatError::Malformed {
                offset: base,
                detail: format!("arrays nested deeper than {MAX_DEPTH} levels"),
            });
        }
        Ok(Reader {
            buf,
            pos: 0,
            base,
            big_endian: self.big_endian,
            depth: self.depth + 1,
        })
    }

    fn offset(&self) -> usize {
        self.base + self.pos
    }

    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], MatError> {
        if n > self.remaining() {
            return Err(MatError::Truncated {
                offset: self.offset(),
                what,
                needed: n,
                available: self.remaining(),
            });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn u32(&self, b: &[u8]) -> u32 {
        let a = [b[0], b[1], b[2], b[3]];
        if self.big_endian {
            u32::from_be_bytes(a)
        } else {
            u32::from_le_bytes(a)
        }
    }

    /// Reads one element (tag, data, padding to 8 bytes). Compressed elements are not padded.
    fn element(&mut self, what: &'static str) -> Result<Element<'a>, MatError> {
        let offset = self.offset();
        let tag = self.take(4, what)?;
        let word = self.u32(tag);
        // Small data element: type in the low half, byte count in the high half, data in the next 4 bytes.
        if word >> 16 != 0 {
            let (data_type, n) = (word & 0xffff, (word >> 16) as usize);
            let packed = self.take(4, what)?;
            if n > 4 {
                return Err(MatError::Malformed {
                    offset,
                    detail: format!("small element claims {n} bytes (at most 4)"),
                });
            }
            return Ok(Element {
                offset,
                data_type,
                data: &packed[..n],
            });
        }
        let len_bytes = self.take(4, what)?;
        let n = self.u32(len_bytes) as usize;
        let data = self.take(n, what)?;
        if word != MI_COMPRESSED {
            let pad = (8 - n % 8) % 8;
            // The last element of a buffer may omit its padding.
            let pad = pad.min(self.remaining());
            self.pos += pad;
        }
        Ok(Element {
            offset,
            data_type: word,
            data,
        })
    }

    fn top_level_element(&mut self) -> Result<Option<MatArray>, MatError> {
        let el = self.element("a top-level element")?;
        match el.data_type {
            MI_MATRIX => {
                let mut inner = self.inner(el.data, el.offset + 8)?;
                inner.matrix_body(el.offset).map(Some)
            }
            MI_COMPRESSED => {
                let bytes = decompress(el.data, el.offset, self.big_endian)?;
                let mut inner = self.inner(&bytes, el.offset)?;
                let array = inner.top_level_element()?;
                Ok(array)
            }
            // Anything else at top level (MATLAB writes nothing else) carries no variable.
            _ => Ok(None),
        }
    }

    /// Reads a nested `miMATRIX` element (struct field or cell element).
    fn nested_matrix(&mut self) -> Result<MatArray, MatError> {
        let el = self.element("a nested array")?;
        if el.data_type != MI_MATRIX {
            return Err(MatError::Malformed {
                offset: el.offset,
                detail: format!(
                    "expected a matrix element (type 14), found type {}",
                    el.data_type
                ),
            });
        }
        let mut inner = self.inner(el.data, el.offset + 8)?;
        inner.matrix_body(el.offset)
    }

    /// Parses the contents of an `miMATRIX` element: flags, dimensions, name, then class-specific data.
    fn matrix_body(&mut self, offset: usize) -> Result<MatArray, MatError> {
        // An empty matrix element stands for an empty array (e.g. an unset cell).
        if self.remaining() == 0 {
            return Ok(MatArray {
                name: String::new(),
                dims: vec![0, 0],
                value: MatValue::Numeric {
                    real: vec![],
                    imag: None,
                },
            });
        }
        let flags = self.element("array flags")?;
        if flags.data.len() < 8 {
            return Err(MatError::Malformed {
                offset: flags.offset,
                detail: "array flags shorter than 8 bytes".into(),
            });
        }
        let flag_word = self.u32(&flags.data[..4]);
        let class = (flag_word & 0xff) as u8;
        let complex = flag_word & COMPLEX_FLAG != 0;

        let dims_el = self.element("dimensions")?;
        let dims = self.int32s(&dims_el)?;
        if dims.len() < 2 || dims.iter().any(|&d| d < 0) {
            return Err(MatError::Malformed {
                offset: dims_el.offset,
                detail: format!("bad dimensions {dims:?}"),
            });
        }
        let dims: Vec<usize> = dims.into_iter().map(|d| d as usize).collect();
        let numel = dims
            .iter()
            .try_fold(1usize, |acc, &d| acc.checked_mul(d))
            .ok_or_else(|| MatError::Malformed {
                offset: dims_el.offset,
                detail: format!("dimensions {dims:?} overflow"),
            })?;

        let name_el = self.element("array name")?;
        let name = String::from_utf8_lossy(name_el.data)
            .trim_end_matches('\0')
            .to_string();

        let value = match class {
            MX_CELL => {
                // Each cell element takes at least an 8-byte tag, so the count is bounded by the data.
                if numel > self.remaining() / 8 {
                    return Err(self.truncated_count(offset, "cell elements", numel));
                }
                let cells = (0..numel)
                    .map(|_| self.nested_matrix())
                    .collect::<Result<Vec<_>, _>>()?;
                MatValue::Cell(cells)
            }
            MX_STRUCT => self.struct_body(offset, numel)?,
            MX_CHAR => {
                let el = self.element("char data")?;
                MatValue::Char(self.text(&el)?)
            }
            MX_DOUBLE..=MX_UINT64 => {
                let real = self.numbers(numel)?;
                let imag = if complex {
                    Some(self.numbers(numel)?)
                } else {
                    None
                };
                MatValue::Numeric { real, imag }
            }
            other => MatValue::Unsupported { class: other },
        };
        Ok(MatArray { name, dims, value })
    }

    fn truncated_count(&self, offset: usize, what: &'static str, count: usize) -> MatError {
        MatError::Truncated {
            offset,
            what,
            needed: count.saturating_mul(8),
            available: self.remaining(),
        }
    }

    fn struct_body(&mut self, offset: usize, numel: usize) -> Result<MatValue, MatError> {
        let len_el = self.element("field name length")?;
        let name_len = *self
            .int32s(&len_el)?
            .first()
            .ok_or_else(|| MatError::Malformed {
                offset: len_el.offset,
                detail: "empty field name length".into(),
            })?;
        let names_el = self.element("field names")?;
        if name_len <= 0 {
            return Err(MatError::Malformed {
                offset: len_el.offset,
                detail: format!("field name length {name_len}"),
            });
        }
        let fields: Vec<String> = names_el
            .data
            .chunks_exact(name_len as usize)
            .map(|c| {
                String::from_utf8_lossy(c)
                    .split('\0')
                    .next()
                    .unwrap_or_default()
                    .to_string()
            })
            .collect();
        // A struct without fields holds no data whatever its size, so its elements are not listed
        // (a huge size with no bytes behind it must cost nothing).
        if fields.is_empty() {
            return Ok(MatValue::Struct {
                fields,
                elements: Vec::new(),
            });
        }
        let values = numel.saturating_mul(fields.len());
        if values > self.remaining() / 8 {
            return Err(self.truncated_count(offset, "struct fields", values));
        }
        let mut elements = Vec::with_capacity(numel);
        for _ in 0..numel {
            let row = (0..fields.len())
                .map(|_| self.nested_matrix())
                .collect::<Result<Vec<_>, _>>()?;
            elements.push(row);
        }
        Ok(MatValue::Struct { fields, elements })
    }

    fn int32s(&self, el: &Element) -> Result<Vec<i32>, MatError> {
        if el.data_type != MI_INT32 || !el.data.len().is_multiple_of(4) {
            return Err(MatError::Malformed {
                offset: el.offset,
                detail: format!(
                    "expected int32 data, found type {} with {} bytes",
                    el.data_type,
                    el.data.len()
                ),
            });
        }
        Ok(el
            .data
            .chunks_exact(4)
            .map(|c| self.u32(c) as i32)
            .collect())
    }

    /// Reads a numeric data element of any storage type (MATLAB stores doubles in the smallest integer
    /// type that holds them) and converts it to `f64`; it must hold exactly `numel` values.
    fn numbers(&mut self, numel: usize) -> Result<Vec<f64>, MatError> {
        let el = self.element("numeric data")?;
        let width = match el.data_type {
            MI_INT8 | MI_UINT8 => 1,
            MI_INT16 | MI_UINT16 => 2,
            MI_INT32 | MI_UINT32 | MI_SINGLE => 4,
            MI_DOUBLE | MI_INT64 | MI_UINT64 => 8,
            other => {
                return Err(MatError::Malformed {
                    offset: el.offset,
                    detail: format!("type {other} is not numeric data"),
                })
            }
        };
        if el.data.len() != numel.saturating_mul(width) {
            return Err(MatError::Malformed {
                offset: el.offset,
                detail: format!(
                    "{} bytes of data for {numel} values of {width} bytes",
                    el.data.len()
                ),
            });
        }
        let be = self.big_endian;
        let values = el.data.chunks_exact(width).map(|c| {
            let mut a = [0u8; 8];
            if be {
                a[..width].copy_from_slice(c);
                a[..width].reverse();
            } else {
                a[..width].copy_from_slice(c);
            }
            let u = u64::from_le_bytes(a);
            match el.data_type {
                MI_INT8 => u as u8 as i8 as f64,
                MI_UINT8 => u as u8 as f64,
                MI_INT16 => u as u16 as i16 as f64,
                MI_UINT16 => u as u16 as f64,
                MI_INT32 => u as u32 as i32 as f64,
                MI_UINT32 => u as u32 as f64,
                MI_SINGLE => f32::from_bits(u as u32) as f64,
                MI_DOUBLE => f64::from_bits(u),
                MI_INT64 => u as i64 as f64,
                _ => u as f64,
            }
        });
        Ok(values.collect())
    }

    fn text(&self, el: &Element) -> Result<String, MatError> {
        let bad = |detail: String| MatError::Malformed {
            offset: el.offset,
            detail,
        };
        match el.data_type {
            MI_UTF8 | MI_INT8 | MI_UINT8 => Ok(String::from_utf8_lossy(el.data).into_owned()),
            MI_UTF16 | MI_UINT16 => {
                let units: Vec<u16> = el
                    .data
                    .chunks_exact(2)
                    .map(|c| {
                        if self.big_endian {
                            u16::from_be_bytes([c[0], c[1]])
                        } else {
                            u16::from_le_bytes([c[0], c[1]])
                        }
                    })
                    .collect();
                Ok(String::from_utf16_lossy(&units))
            }
            MI_UTF32 | MI_UINT32 | MI_INT32 => el
                .data
                .chunks_exact(4)
                .map(|c| char::from_u32(self.u32(c)).ok_or_else(|| bad("invalid character".into())))
                .collect(),
            other => Err(bad(format!("type {other} is not character data"))),
        }
    }
}

/// Decompresses one `miCOMPRESSED` element. The inner element's tag bounds how much is read, and the
/// buffer grows only with bytes the stream really produces.
fn decompress(data: &[u8], offset: usize, big_endian: bool) -> Result<Vec<u8>, MatError> {
    let err = |e: std::io::Error| MatError::Decompress {
        offset,
        detail: e.to_string(),
    };
    let mut decoder = ZlibDecoder::new(data);
    let mut tag = [0u8; 8];
    decoder.read_exact(&mut tag).map_err(err)?;
    let word = |b: [u8; 4]| {
        if big_endian {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        }
    };
    // A small element (non-zero high half of the first word) has all its data in the tag.
    let declared = if word([tag[0], tag[1], tag[2], tag[3]]) >> 16 != 0 {
        0
    } else {
        word([tag[4], tag[5], tag[6], tag[7]])
    };
    let mut out = tag.to_vec();
    (&mut decoder)
        .take(u64::from(declared))
        .read_to_end(&mut out)
        .map_err(err)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> Vec<u8> {
        let mut h = b"MATLAB 5.0 MAT-file, written by a cdsp unit test".to_vec();
        h.resize(124, b' ');
        h.extend_from_slice(&[0x00, 0x01, b'I', b'M']);
        h
    }

    fn element(data_type: u32, data: &[u8]) -> Vec<u8> {
        let mut e = data_type.to_le_bytes().to_vec();
        e.extend_from_slice(&(data.len() as u32).to_le_bytes());
        e.extend_from_slice(data);
        e.resize(e.len().div_ceil(8) * 8, 0);
        e
    }

    fn matrix(class: u8, dims: &[i32], rest: &[u8]) -> Vec<u8> {
        let mut body = element(MI_UINT32, &[class, 0, 0, 0, 0, 0, 0, 0]);
        let dims: Vec<u8> = dims.iter().flat_map(|d| d.to_le_bytes()).collect();
        body.extend(element(MI_INT32, &dims));
        body.extend(element(MI_INT8, b"x"));
        body.extend_from_slice(rest);
        element(MI_MATRIX, &body)
    }

    #[test]
    fn a_huge_cell_with_no_data_is_an_error_not_an_allocation() {
        let mut file = header();
        file.extend(matrix(MX_CELL, &[i32::MAX, i32::MAX], &[]));
        let err = parse(&file).unwrap_err();
        assert!(
            matches!(
                err,
                MatError::Truncated {
                    what: "cell elements",
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn a_huge_numeric_array_must_have_its_bytes() {
        let mut file = header();
        file.extend(matrix(
            MX_DOUBLE,
            &[1 << 20, 1 << 20],
            &element(MI_DOUBLE, &1.5f64.to_le_bytes()),
        ));
        let err = parse(&file).unwrap_err();
        assert!(err.to_string().contains("8 bytes of data for"), "{err}");
    }

    #[test]
    fn a_huge_struct_without_fields_costs_nothing() {
        let mut rest = element(MI_INT32, &32i32.to_le_bytes());
        rest.extend(element(MI_INT8, &[]));
        let mut file = header();
        file.extend(matrix(MX_STRUCT, &[i32::MAX, i32::MAX], &rest));
        let vars = parse(&file).unwrap();
        assert_eq!(
            vars[0].value,
            MatValue::Struct {
                fields: vec![],
                elements: vec![]
            }
        );
    }

    #[test]
    fn deep_nesting_is_refused_before_the_stack_runs_out() {
        let mut inner = matrix(MX_DOUBLE, &[0, 0], &element(MI_DOUBLE, &[]));
        for _ in 0..200 {
            inner = matrix(MX_CELL, &[1, 1], &inner);
        }
        let mut file = header();
        file.extend(inner);
        let err = parse(&file).unwrap_err();
        assert!(err.to_string().contains("nested deeper than 64"), "{err}");
    }

    #[test]
    fn big_endian_files_read_too() {
        // A 1x2 double [1.5, -2] written big-endian by hand.
        let mut h = header();
        h[124..128].copy_from_slice(&[0x01, 0x00, b'M', b'I']);
        let be = |t: u32, d: &[u8]| {
            let mut e = t.to_be_bytes().to_vec();
            e.extend_from_slice(&(d.len() as u32).to_be_bytes());
            e.extend_from_slice(d);
            e.resize(e.len().div_ceil(8) * 8, 0);
            e
        };
        let mut body = be(MI_UINT32, &[0, 0, 0, MX_DOUBLE, 0, 0, 0, 0]);
        body.extend(be(MI_INT32, &[0, 0, 0, 1, 0, 0, 0, 2]));
        body.extend(be(MI_INT8, b"v"));
        let data: Vec<u8> = [1.5f64, -2.0]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        body.extend(be(MI_DOUBLE, &data));
        h.extend(be(MI_MATRIX, &body));
        let vars = parse(&h).unwrap();
        assert_eq!(vars[0].name, "v");
        assert_eq!(vars[0].dims, vec![1, 2]);
        assert_eq!(
            vars[0].value,
            MatValue::Numeric {
                real: vec![1.5, -2.0],
                imag: None
            }
        );
    }
}
