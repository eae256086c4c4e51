//! Little-endian CDR (XCDR1), the ROS 2 wire format: a 4-byte encapsulation header `00 01 00 00`,
//! then fields aligned to their own size, counted from the end of the header.
//!
//! Hand-written rather than taken from a serde crate because readers must treat every length in the
//! data as untrusted: a sequence that claims more elements than bytes remain is an error, not an
//! allocation.

use thiserror::Error;

const HEADER_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a CDR message could not be decoded; offsets count bytes from the start of the message,
/// header included.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum CdrError {
    /// The message has fewer than 4 bytes.
    #[error("CDR message is shorter than its 4-byte encapsulation header")]
    MissingHeader,
    /// The header names another encapsulation (e.g. big-endian or XCDR2); holds its first two bytes.
    #[error("unsupported CDR encapsulation {0:02x?} (only little-endian plain CDR 00 01 is read)")]
    UnsupportedEncapsulation([u8; 2]),
    /// A field needs more bytes than the message has left.
    #[error("CDR message ends early: needed {needed} bytes at offset {offset}, {available} left")]
    UnexpectedEnd {
        /// Where the field (or its alignment padding) starts.
        offset: usize,
        /// Bytes the field needs.
        needed: usize,
        /// Bytes left in the message.
        available: usize,
    },
    /// A string's bytes lack the NUL terminator or are not UTF-8; holds the offset of its bytes.
    #[error("CDR string at offset {0} is not NUL-terminated UTF-8")]
    BadString(usize),
    /// A sequence's element count cannot fit in the bytes that remain (checked before allocating).
    #[error(
        "CDR sequence at offset {offset} claims {count} elements but only {available} bytes remain"
    )]
    SequenceTooLong {
        /// Where the sequence's elements start.
        offset: usize,
        /// The element count the data claims.
        count: u64,
        /// Bytes left in the message.
        available: usize,
    },
}

/// Serializes a message body into a buffer that already holds the encapsulation header.
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// An empty message: just the little-endian encapsulation header.
    pub fn new() -> Self {
        Self::reusing(Vec::new())
    }

    /// A writer into `buf`'s memory (its contents are dropped), so that a caller writing many messages
    /// allocates once.
    pub fn reusing(mut buf: Vec<u8>) -> Self {
        buf.clear();
        buf.extend_from_slice(&HEADER_LE);
        Self { buf }
    }

    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - HEADER_LE.len();
        let pad = (n - pos % n) % n;
        self.buf.extend(std::iter::repeat_n(0u8, pad));
    }

    /// Writes one byte.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// Writes a bool as one byte, 0 or 1.
    pub fn bool(&mut self, v: bool) {
        self.buf.push(v as u8);
    }
    /// Writes a 4-byte-aligned little-endian `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// Writes a 4-byte-aligned little-endian `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// Writes a 4-byte-aligned little-endian `float32`.
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// Writes an 8-byte-aligned little-endian `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// Writes a CDR string: `uint32` length including the NUL, the UTF-8 bytes, then NUL.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// Sequence length prefix; the caller writes the elements.
    pub fn seq_len(&mut self, n: usize) {
        self.u32(n as u32);
    }
    /// Writes a `float64[]`: its length, then the elements.
    pub fn f64_seq(&mut self, v: &[f64]) {
        self.seq_len(v.len());
        for &x in v {
            self.f64(x);
        }
    }
    /// The encoded message, header included.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads a CDR message, checking every length against the bytes that remain.
pub struct CdrReader<'a> {
    body: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// A reader over `data`, which must start with the little-endian plain CDR header.
    pub fn new(data: &'a [u8]) -> Result<Self, CdrError> {
        if data.len() < 4 {
            return Err(CdrError::MissingHeader);
        }
        if data[0..2] != HEADER_LE[0..2] {
            return Err(CdrError::UnsupportedEncapsulation([data[0], data[1]]));
        }
        Ok(Self {
            body: &data[4..],
            pos: 0,
        })
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], CdrError> {
        let available = self.body.len() - self.pos;
        if n > available {
            return Err(CdrError::UnexpectedEnd {
                offset: self.pos + 4,
                needed: n,
                available,
            });
        }
        let s = &self.body[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn align(&mut self, n: usize) -> Result<(), CdrError> {
        let pad = (n - self.pos % n) % n;
        self.take(pad).map(|_| ())
    }

    /// Bytes of the body not yet read.
    pub fn remaining(&self) -> usize {
        self.body.len() - self.pos
    }

    /// Reads one byte.
    pub fn u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take(1)?[0])
    }
    /// Reads a bool; any non-zero byte is `true`.
    pub fn bool(&mut self) -> Result<bool, CdrError> {
        Ok(self.u8()? != 0)
    }
    /// Reads a 4-byte-aligned little-endian `int32`.
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        self.align(4)?;
        Ok(i32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    /// Reads a 4-byte-aligned little-endian `uint32`.
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        self.align(4)?;
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    /// Reads a 4-byte-aligned little-endian `float32`.
    pub fn f32(&mut self) -> Result<f32, CdrError> {
        self.align(4)?;
        Ok(f32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    /// Reads an 8-byte-aligned little-endian `float64`.
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        self.align(8)?;
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    /// Reads a NUL-terminated UTF-8 string (length 0 is read as the empty string).
    pub fn string(&mut self) -> Result<String, CdrError> {
        let len = self.u32()? as usize;
        let offset = self.pos + 4;
        let bytes = self.take(len)?;
        match bytes.split_last() {
            Some((0, text)) => std::str::from_utf8(text)
                .map(str::to_owned)
                .map_err(|_| CdrError::BadString(offset)),
            // Some writers omit the terminator for empty strings (length 0).
            None => Ok(String::new()),
            _ => Err(CdrError::BadString(offset)),
        }
    }
    /// Reads a sequence length and checks that `min_elem_size * count` bytes could follow.
    pub fn seq_len(&mut self, min_elem_size: usize) -> Result<usize, CdrError> {
        let count = self.u32()? as u64;
        let available = self.remaining();
        if count.saturating_mul(min_elem_size.max(1) as u64) > available as u64 {
            return Err(CdrError::SequenceTooLong {
                offset: self.pos + 4,
                count,
                available,
            });
        }
        Ok(count as usize)
    }
    /// Reads a `float64[]`, checking its length against the bytes that remain.
    pub fn f64_seq(&mut self) -> Result<Vec<f64>, CdrError> {
        let n = self.seq_len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_end_of_header() {
        let mut w = CdrWriter::new();
        w.u8(7);
        w.f64(1.5);
        let bytes = w.finish();
        assert_eq!(bytes.len(), 4 + 8 + 8);
        let mut r = CdrReader::new(&bytes).unwrap();
        assert_eq!(r.u8().unwrap(), 7);
        assert_eq!(r.f64().unwrap(), 1.5);
    }

    #[test]
    fn absurd_sequence_length_is_an_error_not_an_allocation() {
        let mut w = CdrWriter::new();
        w.u32(u32::MAX);
        let bytes = w.finish();
        let mut r = CdrReader::new(&bytes).unwrap();
        assert!(matches!(r.f64_seq(), Err(CdrError::SequenceTooLong { .. })));
    }

    #[test]
    fn truncated_string_is_an_error() {
        let mut w = CdrWriter::new();
        w.string("right_hand_1");
        let mut bytes = w.finish();
        bytes.truncate(bytes.len() - 3);
        let mut r = CdrReader::new(&bytes).unwrap();
        assert!(matches!(r.string(), Err(CdrError::UnexpectedEnd { .. })));
    }
}
