//! Little-endian CDR (XCDR1), the ROS 2 wire format: a 4-byte encapsulation header `00 01 00 00`,
//! then fields aligned to their own size, counted from the end of the header.
//!
//! Hand-written rather than taken from a serde crate because readers must treat every length in the
//! data as untrusted: a sequence that claims more elements than bytes remain is an error, not an
//! allocation.

use thiserror::Error;

const HEADER_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

#[derive(Debug, Error, PartialEq, Eq)]
pub enum CdrError {
    #[error("CDR message is shorter than its 4-byte encapsulation header")]
    MissingHeader,
    #[error("unsupported CDR encapsulation {0:02x?} (only little-endian plain CDR 00 01 is read)")]
    UnsupportedEncapsulation([u8; 2]),
    #[error("CDR message ends early: needed {needed} bytes at offset {offset}, {available} left")]
    UnexpectedEnd {
        offset: usize,
        needed: usize,
        available: usize,
    },
    #[error("CDR string at offset {0} is not NUL-terminated UTF-8")]
    BadString(usize),
    #[error(
        "CDR sequence at offset {offset} claims {count} elements but only {available} bytes remain"
    )]
    SequenceTooLong {
        offset: usize,
        count: u64,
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

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn bool(&mut self, v: bool) {
        self.buf.push(v as u8);
    }
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// Sequence length prefix; the caller writes the elements.
    pub fn seq_len(&mut self, n: usize) {
        self.u32(n as u32);
    }
    pub fn f64_seq(&mut self, v: &[f64]) {
        self.seq_len(v.len());
        for &x in v {
            self.f64(x);
        }
    }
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

    pub fn remaining(&self) -> usize {
        self.body.len() - self.pos
    }

    pub fn u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take(1)?[0])
    }
    pub fn bool(&mut self) -> Result<bool, CdrError> {
        Ok(self.u8()? != 0)
    }
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        self.align(4)?;
        Ok(i32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        self.align(4)?;
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    pub fn f32(&mut self) -> Result<f32, CdrError> {
        self.align(4)?;
        Ok(f32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        self.align(8)?;
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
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
