//! Reading cdsp's own MCAP files back: metadata records, attachments and typed messages.

use crate::msgs::RosMessage;
use crate::CdrError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The largest uncompressed chunk cdsp reads (256 MiB). MCAP writers chunk at about a megabyte
/// (`ros2 bag record` and cdsp's writer alike), so only a damaged file claims more.
pub const MAX_CHUNK_UNCOMPRESSED: u64 = 256 << 20;

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// Why a cdsp MCAP file could not be read; each variant names the file.
#[derive(Debug, Error)]
pub enum ReadError {
    /// The file could not be read from disk.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The `mcap` crate rejected the file (bad magic, a malformed record, …).
    #[error("{path} is not a readable MCAP file: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What `mcap` found wrong.
        source: mcap::McapError,
    },
    /// A record or summary index runs past the end of the file, or a chunk claims more than
    /// [`MAX_CHUNK_UNCOMPRESSED`] bytes uncompressed.
    #[error("{path} is a damaged MCAP file: {source}")]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What is out of bounds, with the numbers.
        source: Damage,
    },
    /// The file has no summary section, as when its writer was interrupted.
    #[error("{path} has no summary section (was it written completely?)")]
    NoSummary {
        /// The file.
        path: PathBuf,
    },
    /// The metadata record a stage needs is absent: usually the wrong kind of file.
    #[error("{path} has no metadata record named {name}; is it a file written by {writer}?")]
    MissingMetadata {
        /// The file.
        path: PathBuf,
        /// The record's name, e.g. `cdsp.ingest`.
        name: String,
        /// The tool that writes that record, named in the message.
        writer: String,
    },
    /// The attachment a stage needs (e.g. `cdsp-model.json`) is absent.
    #[error("{path} has no attachment named {name}")]
    MissingAttachment {
        /// The file.
        path: PathBuf,
        /// The attachment's name.
        name: String,
    },
    /// A message on a known topic is not valid CDR of its type.
    #[error("{path}: message on {topic} cannot be decoded: {source}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// The message's topic.
        topic: String,
        /// What the CDR reader found wrong.
        source: CdrError,
    },
    /// A topic is missing or carries another message type than the stage reads.
    #[error("{path}: topic {topic} has type {found}, expected {expected}")]
    WrongType {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The type recorded for the topic (empty when the topic is absent).
        found: String,
        /// The type the stage reads, e.g. `geometry_msgs/msg/PointStamped`.
        expected: String,
    },
}

/// What is out of bounds in a damaged MCAP file: its record framing ([`check_chunks`]) or the summary's
/// indexes. Positions are byte offsets in the file (`at`), or in a chunk's records (`offset`).
#[derive(Debug, Error)]
pub enum Damage {
    /// The file ends inside a record's opcode and length.
    #[error("record at byte {at} is cut off")]
    RecordCutOff {
        /// Where the record starts.
        at: usize,
    },
    /// A record's length runs past the end of the file.
    #[error("record at byte {at} claims {len} bytes, past the end of the file")]
    RecordPastEnd {
        /// Where the record starts.
        at: usize,
        /// The length it claims.
        len: u64,
    },
    /// A chunk ends inside its header (times, sizes, CRC, compression name, records length).
    #[error("chunk at byte {at}: its header is cut off")]
    ChunkHeaderCutOff {
        /// Where the chunk starts.
        at: usize,
    },
    /// A chunk claims to decompress to more than [`MAX_CHUNK_UNCOMPRESSED`].
    #[error("chunk at byte {at} claims to decompress to {claimed} bytes, more than the {MAX_CHUNK_UNCOMPRESSED} cdsp accepts")]
    ChunkTooLarge {
        /// Where the chunk starts.
        at: usize,
        /// The uncompressed size it claims.
        claimed: u64,
    },
    /// A chunk's records length runs past the chunk.
    #[error("chunk at byte {at} claims {len} record bytes, more than it holds")]
    ChunkRecordsPastEnd {
        /// Where the chunk starts.
        at: usize,
        /// The records length it claims.
        len: u64,
    },
    /// A compressed chunk does not decompress.
    #[error("{compression} chunk at byte {at}: {source}")]
    Decompress {
        /// Where the chunk starts.
        at: usize,
        /// `zstd` or `lz4`.
        compression: &'static str,
        /// The decompressor's error.
        source: std::io::Error,
    },
    /// The chunk's records end inside a record's opcode and length.
    #[error("chunk at byte {at}: record at offset {offset} is cut off")]
    InnerRecordCutOff {
        /// Where the chunk starts.
        at: usize,
        /// Where the record starts among the chunk's records.
        offset: usize,
    },
    /// A record inside a chunk runs past the chunk's records.
    #[error("chunk at byte {at}: record at offset {offset} claims {len} bytes, more than the chunk holds")]
    InnerRecordPastEnd {
        /// Where the chunk starts.
        at: usize,
        /// Where the record starts among the chunk's records.
        offset: usize,
        /// The length it claims.
        len: u64,
    },
    /// An index of the summary points past the end of the file.
    #[error("the summary's index of {name} points at bytes {offset}+{length}, past the end of the {file_len}-byte file")]
    IndexPastEnd {
        /// The indexed record's name (a metadata record or an attachment).
        name: String,
        /// The index's offset.
        offset: u64,
        /// The index's length.
        length: u64,
        /// The file's size.
        file_len: usize,
    },
}

/// An MCAP file held in memory, with its summary.
pub struct McapFile {
    path: PathBuf,
    data: Vec<u8>,
    summary: mcap::Summary,
}

impl McapFile {
    /// Reads the whole file into memory, checks its chunk headers, and reads its summary.
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        let data = std::fs::read(path).map_err(|source| ReadError::Io {
            path: path.into(),
            source,
        })?;
        // Not an MCAP file at all (a bag, an image): the mcap crate's "bad magic" says so better.
        if data.starts_with(MAGIC) {
            check_chunks(&data).map_err(|source| ReadError::Damaged {
                path: path.into(),
                source,
            })?;
        }
        let summary = mcap::Summary::read(&data)
            .map_err(|source| ReadError::Mcap {
                path: path.into(),
                source,
            })?
            .ok_or_else(|| ReadError::NoSummary { path: path.into() })?;
        Ok(Self {
            path: path.into(),
            data,
            summary,
        })
    }

    /// The path the file was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The SHA-256 of the whole file as read (lineage records it; no second read of the file).
    pub fn sha256(&self) -> String {
        crate::hash::sha256_hex(&self.data)
    }

    /// The file's summary section (schemas, channels, indexes, statistics).
    pub fn summary(&self) -> &mcap::Summary {
        &self.summary
    }

    /// The metadata record `name`; `writer` names the tool expected to have written it (for the error).
    pub fn metadata(
        &self,
        name: &str,
        writer: &str,
    ) -> Result<BTreeMap<String, String>, ReadError> {
        let index = self
            .summary
            .metadata_indexes
            .iter()
            .find(|m| m.name == name)
            .ok_or_else(|| ReadError::MissingMetadata {
                path: self.path.clone(),
                name: name.into(),
                writer: writer.into(),
            })?;
        self.check_index(name, index.offset, index.length)?;
        mcap::read::metadata(&self.data, index)
            .map(|m| m.metadata)
            .map_err(|source| ReadError::Mcap {
                path: self.path.clone(),
                source,
            })
    }

    /// mcap 0.26 adds an index's offset and length unchecked, so a hostile index wraps around and
    /// panics on the slice; it must lie inside the file.
    fn check_index(&self, name: &str, offset: u64, length: u64) -> Result<(), ReadError> {
        match offset.checked_add(length) {
            Some(end) if end <= self.data.len() as u64 => Ok(()),
            _ => Err(ReadError::Damaged {
                path: self.path.clone(),
                source: Damage::IndexPastEnd {
                    name: name.into(),
                    offset,
                    length,
                    file_len: self.data.len(),
                },
            }),
        }
    }

    /// The bytes of the attachment `name`.
    pub fn attachment(&self, name: &str) -> Result<Vec<u8>, ReadError> {
        let index = self
            .summary
            .attachment_indexes
            .iter()
            .find(|a| a.name == name)
            .ok_or_else(|| ReadError::MissingAttachment {
                path: self.path.clone(),
                name: name.into(),
            })?;
        self.check_index(name, index.offset, index.length)?;
        mcap::read::attachment(&self.data, index)
            .map(|a| a.data.into_owned())
            .map_err(|source| ReadError::Mcap {
                path: self.path.clone(),
                source,
            })
    }

    /// Topics and their schema names, sorted by topic.
    pub fn topics(&self) -> BTreeMap<String, String> {
        self.summary
            .channels
            .values()
            .map(|c| {
                (
                    c.topic.clone(),
                    c.schema
                        .as_ref()
                        .map(|s| s.name.clone())
                        .unwrap_or_default(),
                )
            })
            .collect()
    }

    /// Calls `f(topic, log_time, data)` for every message in file order.
    pub fn for_each_message(
        &self,
        mut f: impl FnMut(&str, u64, &[u8]) -> Result<(), ReadError>,
    ) -> Result<(), ReadError> {
        let stream = mcap::MessageStream::new(&self.data).map_err(|source| ReadError::Mcap {
            path: self.path.clone(),
            source,
        })?;
        for message in stream {
            let m = message.map_err(|source| ReadError::Mcap {
                path: self.path.clone(),
                source,
            })?;
            f(&m.channel.topic, m.log_time, &m.data)?;
        }
        Ok(())
    }

    /// Checks that `topic` exists and carries messages of type `M`.
    pub fn expect_type<M: RosMessage>(&self, topic: &str) -> Result<(), ReadError> {
        let found = self.topics().remove(topic).unwrap_or_default();
        if found != M::TYPE_NAME {
            return Err(ReadError::WrongType {
                path: self.path.clone(),
                topic: topic.into(),
                found,
                expected: M::TYPE_NAME.into(),
            });
        }
        Ok(())
    }

    /// Decodes the CDR message `data` received on `topic`.
    pub fn decode<M: RosMessage>(&self, topic: &str, data: &[u8]) -> Result<M, ReadError> {
        M::from_cdr(data).map_err(|source| ReadError::Decode {
            path: self.path.clone(),
            topic: topic.into(),
            source,
        })
    }
}

/// Checks an MCAP file's chunk framing before the `mcap` crate reads it: every record inside an
/// uncompressed chunk fits in its chunk, and no chunk claims to decompress to more than
/// [`MAX_CHUNK_UNCOMPRESSED`] bytes.
///
/// `mcap` 0.26 subtracts an inner record's length from the chunk's remaining bytes without checking,
/// which panics (debug) or wraps (release) on a damaged length. Compressed chunks are checked by the
/// crate itself, except for their claimed uncompressed size, which `mcap` 0.26 allocates before
/// decompressing (a damaged size aborted the process on an 8 EB allocation). Only the record framing is
/// walked here, nothing is decoded twice.
pub fn check_chunks(data: &[u8]) -> Result<(), Damage> {
    const MAGIC_LEN: usize = 8;
    const OP_CHUNK: u8 = 0x06;
    const OP_FOOTER: u8 = 0x02;
    let mut pos = MAGIC_LEN;
    while pos < data.len() {
        let Some(&op) = data.get(pos) else { break };
        let len = u64_at(data, pos + 1).ok_or(Damage::RecordCutOff { at: pos })?;
        let body_start = pos + 9;
        let body = usize::try_from(len)
            .ok()
            .and_then(|len| data.get(body_start..body_start.checked_add(len)?))
            .ok_or(Damage::RecordPastEnd { at: pos, len })?;
        if op == OP_FOOTER {
            break;
        }
        if op == OP_CHUNK {
            check_chunk(pos, body)?;
        }
        pos = body_start + body.len();
    }
    Ok(())
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    b.get(at..at.checked_add(8)?)
        .map(|s| u64::from_le_bytes(s.try_into().expect("8 bytes")))
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at.checked_add(4)?)
        .map(|s| u32::from_le_bytes(s.try_into().expect("4 bytes")))
}

/// The chunk at byte `at` of the file, whose record body is `body`: its claimed size, and the framing of
/// the records inside it (decompressed when it is compressed).
fn check_chunk(at: usize, body: &[u8]) -> Result<(), Damage> {
    let cut_off = || Damage::ChunkHeaderCutOff { at };
    // start time, end time, uncompressed size (u64 each), crc (u32), compression (string), records (u64 + bytes)
    let uncompressed = u64_at(body, 16).ok_or_else(cut_off)?;
    if uncompressed > MAX_CHUNK_UNCOMPRESSED {
        return Err(Damage::ChunkTooLarge {
            at,
            claimed: uncompressed,
        });
    }
    let clen = u32_at(body, 28).ok_or_else(cut_off)? as usize;
    let compression = body.get(32..32 + clen).ok_or_else(cut_off)?;
    let records_len = u64_at(body, 32 + clen).ok_or_else(cut_off)?;
    let records = usize::try_from(records_len)
        .ok()
        .and_then(|n| body.get(40 + clen..(40 + clen).checked_add(n)?))
        .ok_or(Damage::ChunkRecordsPastEnd {
            at,
            len: records_len,
        })?;
    let decompressed;
    let records: &[u8] = match compression {
        b"" => records,
        b"zstd" => {
            decompressed =
                zstd::bulk::decompress(records, uncompressed as usize).map_err(|source| {
                    Damage::Decompress {
                        at,
                        compression: "zstd",
                        source,
                    }
                })?;
            &decompressed
        }
        b"lz4" => {
            let lz4_error = |source| Damage::Decompress {
                at,
                compression: "lz4",
                source,
            };
            let mut out = Vec::new();
            let decoder = lz4::Decoder::new(records).map_err(lz4_error)?;
            // One byte more than claimed tells a chunk that decompresses to too much.
            std::io::Read::read_to_end(
                &mut std::io::Read::take(decoder, uncompressed + 1),
                &mut out,
            )
            .map_err(lz4_error)?;
            decompressed = out;
            &decompressed
        }
        // mcap reports unsupported compressions itself.
        _ => &[],
    };
    let mut offset = 0usize;
    while offset < records.len() {
        let len = u64_at(records, offset + 1).ok_or(Damage::InnerRecordCutOff { at, offset })?;
        offset = usize::try_from(len)
            .ok()
            .and_then(|n| (offset + 9).checked_add(n))
            .filter(|&end| end <= records.len())
            .ok_or(Damage::InnerRecordPastEnd { at, offset, len })?;
    }
    Ok(())
}
