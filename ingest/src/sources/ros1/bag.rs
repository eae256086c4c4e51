//! The ROS 1 bag v2.0 container: records (`u32` header length, header of `u32`-prefixed `name=value`
//! fields, `u32` data length, data), chunks of records (uncompressed, bz2, or lz4 frames as `roslz4`
//! writes them) and the index at the end.
//!
//! Written here rather than taken from the `rosbag` crate (0.6.3), which panics on truncated bags and on
//! an index position past the end of the file. Every length read from the file is checked against the
//! bytes that remain before it is used, and no buffer is sized from a length the file claims: a chunk
//! decompresses into a reused buffer that grows only with data actually produced.
//!
//! [`walk`] finds the top-level records without decompressing or decoding chunks: the bag becomes a list of
//! [`Unit`]s in file order (the order the recorder wrote them), each of which [`Unit::for_each_record`]
//! decodes on its own, so that units can be decoded on several cores ([`super::decode`]).

use std::io::Read;
use thiserror::Error;

const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

const OP_MESSAGE: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_INDEX_DATA: u8 = 0x04;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

/// Bytes reserved up front for a decompressed chunk, whatever size its header claims (rosbag's default
/// chunk is 768 KiB; larger chunks grow the buffer as they decompress).
const CHUNK_RESERVE: usize = 4 << 20;

/// Why bytes are not a ROS 1 bag this reader can read.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum BagError {
    /// The file does not start with the bag v2.0 magic line.
    #[error("not a ROS 1 bag v2.0 (the file does not start with `#ROSBAG V2.0`)")]
    NotABag,
    /// A length read from the file asks for more bytes than remain.
    #[error("truncated: {what} at byte {offset} needs {needed} bytes but only {available} remain")]
    Truncated {
        /// What was being read.
        what: &'static str,
        /// Where it starts (in the file, or in the decompressed chunk).
        offset: u64,
        /// The bytes it needs.
        needed: u64,
        /// The bytes that remain.
        available: u64,
    },
    /// A record's header is malformed or lacks a field its type needs, or a record is of a type not
    /// expected where it is.
    #[error("corrupt record at byte {offset}: {detail}")]
    BadRecord {
        /// Where the record starts.
        offset: u64,
        /// What is wrong.
        detail: String,
    },
    /// A chunk is compressed with something other than none, bz2 or lz4.
    #[error(
        "chunk at byte {offset} uses compression `{compression}`; cdsp reads none, bz2 and lz4"
    )]
    UnknownCompression {
        /// Where the chunk starts in the file.
        offset: u64,
        /// The chunk's `compression` field.
        compression: String,
    },
    /// A chunk does not decompress to its announced size, or a record inside it is broken.
    #[error("corrupt {compression} chunk at byte {offset}: {detail}")]
    BadChunk {
        /// Where the chunk starts in the file.
        offset: u64,
        /// The chunk's compression.
        compression: String,
        /// What is wrong (with offsets inside the decompressed chunk).
        detail: String,
    },
    /// The bag header has no index position: the recorder did not close the bag.
    #[error("the bag was not closed (its header has no index position); `rosbag reindex` repairs such bags")]
    Unindexed,
    /// The bag header's index position lies beyond the end of the file (a truncated copy).
    #[error("truncated: the bag header puts the index at byte {index_pos} but the file ends at byte {len}")]
    IndexPastEnd {
        /// The index position the header gives.
        index_pos: u64,
        /// The file's length.
        len: u64,
    },
    /// The file holds another number of chunks, chunk index records or index connections than the bag
    /// header announces.
    #[error("incomplete: the bag header announces {expected} {what} but the file holds {found}")]
    Incomplete {
        /// What was counted.
        what: &'static str,
        /// The count the header announces.
        expected: u64,
        /// The count found.
        found: u64,
    },
}

/// A connection: one publisher's topic with its message type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connection {
    /// The connection id message records refer to.
    pub id: u32,
    /// The topic.
    pub topic: String,
    /// ROS 1 spelling, e.g. `tf2_msgs/TFMessage`.
    pub type_name: String,
    /// The message type's MD5 sum (how ROS checks that both ends agree on the type).
    pub md5sum: String,
    /// The full message definition text.
    pub message_definition: String,
}

/// One record: its offset (in the file, or in the decompressed chunk), header fields and data.
pub struct Record<'a> {
    offset: u64,
    header: &'a [u8],
    data: &'a [u8],
}

impl<'a> Record<'a> {
    /// The header's fields as `(name, value)`.
    fn fields(&self) -> Fields<'a> {
        Fields {
            rest: self.header,
            offset: self.offset + 4,
        }
    }

    fn field(&self, name: &[u8]) -> Result<Option<&'a [u8]>, BagError> {
        for f in self.fields() {
            let (n, v) = f?;
            if n == name {
                return Ok(Some(v));
            }
        }
        Ok(None)
    }

    fn require(&self, name: &'static str) -> Result<&'a [u8], BagError> {
        self.field(name.as_bytes())?
            .ok_or_else(|| BagError::BadRecord {
                offset: self.offset,
                detail: format!("header has no `{name}` field"),
            })
    }

    fn u32_field(&self, name: &'static str) -> Result<u32, BagError> {
        fixed(self.require(name)?, name, self.offset).map(u32::from_le_bytes)
    }

    fn u64_field(&self, name: &'static str) -> Result<u64, BagError> {
        fixed(self.require(name)?, name, self.offset).map(u64::from_le_bytes)
    }

    fn string_field(&self, name: &'static str) -> Result<String, BagError> {
        let v = self.require(name)?;
        String::from_utf8(v.to_vec()).map_err(|_| BagError::BadRecord {
            offset: self.offset,
            detail: format!("`{name}` is not UTF-8"),
        })
    }

    fn op(&self) -> Result<u8, BagError> {
        let v = self.require("op")?;
        match v {
            [op] => Ok(*op),
            _ => Err(BagError::BadRecord {
                offset: self.offset,
                detail: format!("`op` has {} bytes, expected 1", v.len()),
            }),
        }
    }
}

fn fixed<const N: usize>(v: &[u8], name: &str, offset: u64) -> Result<[u8; N], BagError> {
    v.try_into().map_err(|_| BagError::BadRecord {
        offset,
        detail: format!("`{name}` has {} bytes, expected {N}", v.len()),
    })
}

/// ROS time (`u32` seconds, `u32` nanoseconds) as nanoseconds.
fn time_ns(v: [u8; 8]) -> u64 {
    let sec = u32::from_le_bytes([v[0], v[1], v[2], v[3]]) as u64;
    let nsec = u32::from_le_bytes([v[4], v[5], v[6], v[7]]) as u64;
    sec * 1_000_000_000 + nsec
}

struct Fields<'a> {
    rest: &'a [u8],
    offset: u64,
}

impl<'a> Iterator for Fields<'a> {
    type Item = Result<(&'a [u8], &'a [u8]), BagError>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.rest.is_empty() {
            return None;
        }
        let item = (|| {
            let (len, field) = split_prefixed(self.rest, "header field", self.offset)?;
            let eq = field
                .iter()
                .position(|&b| b == b'=')
                .ok_or_else(|| BagError::BadRecord {
                    offset: self.offset,
                    detail: "header field without `=`".to_owned(),
                })?;
            self.rest = &self.rest[4 + len..];
            self.offset += 4 + len as u64;
            Ok((&field[..eq], &field[eq + 1..]))
        })();
        if item.is_err() {
            self.rest = &[];
        }
        Some(item)
    }
}

/// Splits `u32 length` + that many bytes off the front of `bytes` (at `offset`), checking the length.
fn split_prefixed<'a>(
    bytes: &'a [u8],
    what: &'static str,
    offset: u64,
) -> Result<(usize, &'a [u8]), BagError> {
    let available = bytes.len() as u64;
    let Some(len) = bytes.get(..4) else {
        return Err(BagError::Truncated {
            what,
            offset,
            needed: 4,
            available,
        });
    };
    let len = u32::from_le_bytes(len.try_into().expect("4 bytes")) as usize;
    bytes
        .get(4..4 + len)
        .map(|b| (len, b))
        .ok_or(BagError::Truncated {
            what,
            offset,
            needed: 4 + len as u64,
            available,
        })
}

/// Iterates the records in `bytes`; `base` is the offset of `bytes[0]` for error messages.
struct Records<'a> {
    bytes: &'a [u8],
    pos: usize,
    base: u64,
}

impl<'a> Records<'a> {
    fn new(bytes: &'a [u8], base: u64) -> Self {
        Self {
            bytes,
            pos: 0,
            base,
        }
    }
}

impl<'a> Iterator for Records<'a> {
    type Item = Result<Record<'a>, BagError>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.pos == self.bytes.len() {
            return None;
        }
        let offset = self.base + self.pos as u64;
        let rest = &self.bytes[self.pos..];
        let item = split_prefixed(rest, "record header", offset).and_then(|(hlen, header)| {
            let (dlen, data) =
                split_prefixed(&rest[4 + hlen..], "record data", offset + 4 + hlen as u64)?;
            self.pos += 8 + hlen + dlen;
            Ok(Record {
                offset,
                header,
                data,
            })
        });
        if item.is_err() {
            self.pos = self.bytes.len();
        }
        Some(item)
    }
}

/// One piece of decoding work, in file order: a chunk, or a connection or message record outside chunks.
pub enum Unit<'a> {
    /// A chunk record, its records still compressed.
    Chunk(Record<'a>),
    /// A connection or message record outside any chunk.
    Plain(Record<'a>),
}

/// A record inside a unit, its header parsed.
#[derive(Debug, PartialEq)]
pub enum Inner<'a> {
    /// A message record.
    Message {
        /// The record's offset, for errors.
        offset: u64,
        /// The connection it was published on.
        conn: u32,
        /// The time the recorder received it, nanoseconds.
        time_ns: u64,
        /// The serialized message.
        data: &'a [u8],
    },
    /// A connection record. Only its id is checked here: a record repeating a known connection is not
    /// read further (the first record of a connection is the one that counts).
    Connection {
        /// The record's offset, for errors.
        offset: u64,
        /// The connection id.
        id: u32,
        /// The connection, or why it could not be read.
        connection: Result<Connection, BagError>,
    },
}

impl<'a> Unit<'a> {
    /// Calls `f` for each record of the unit in order, decompressing a chunk into `buf`. Errors of the
    /// unit's own structure carry the chunk's context; `f`'s errors are passed through.
    pub fn for_each_record<E: From<BagError>>(
        &self,
        buf: &mut Vec<u8>,
        mut f: impl FnMut(Inner<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        match self {
            Self::Plain(record) => f(inner(record)?),
            Self::Chunk(chunk) => {
                let (bytes, base) = decompress(chunk, buf)?;
                for record in Records::new(bytes, base) {
                    f(record
                        .and_then(|r| inner(&r))
                        .map_err(|e| in_chunk(chunk, e))?)?;
                }
                Ok(())
            }
        }
    }

    /// `e`, found while reading this unit, with the unit's context.
    pub fn context(&self, e: BagError) -> BagError {
        match self {
            Self::Plain(_) => e,
            Self::Chunk(chunk) => in_chunk(chunk, e),
        }
    }

    /// The unit's bytes in the file.
    pub fn span(&self) -> std::ops::Range<u64> {
        let (Self::Plain(r) | Self::Chunk(r)) = self;
        r.offset..r.offset + 8 + r.header.len() as u64 + r.data.len() as u64
    }
}

/// A record inside a unit: a message or a connection; nothing else belongs in a chunk.
fn inner<'b>(record: &Record<'b>) -> Result<Inner<'b>, BagError> {
    if let Some(message) = plain_message(record) {
        return Ok(message);
    }
    match record.op()? {
        OP_MESSAGE => message_header(record),
        OP_CONNECTION => Ok(Inner::Connection {
            offset: record.offset,
            id: record.u32_field("conn")?,
            connection: connection(record),
        }),
        op => Err(unexpected(record, op)),
    }
}

/// The hot path: a message record whose header is exactly `op`, `conn` and `time`, laid out as
/// recorders write them (rosbags: `op` first; rosbag: sorted by name, so `conn` first), read by
/// comparing bytes. Anything else is `None`, for the general path to read or report.
fn plain_message<'b>(record: &Record<'b>) -> Option<Inner<'b>> {
    const OP: &[u8] = b"\x04\0\0\0op=\x02";
    const CONN: &[u8] = b"\x09\0\0\0conn=";
    const TIME: &[u8] = b"\x0d\0\0\0time=";
    let h = record.header;
    if h.len() != OP.len() + CONN.len() + 4 + TIME.len() + 8 {
        return None;
    }
    let conn_at = match (&h[..8], &h[13..21]) {
        (OP, _) => 8,
        (_, OP) => 0,
        _ => return None,
    };
    let (conn, time) = (&h[conn_at..conn_at + 13], &h[21..]);
    if &conn[..9] != CONN || &time[..9] != TIME {
        return None;
    }
    Some(Inner::Message {
        offset: record.offset,
        conn: u32::from_le_bytes(conn[9..].try_into().ok()?),
        time_ns: time_ns(time[9..].try_into().ok()?),
        data: record.data,
    })
}

fn message_header<'b>(record: &Record<'b>) -> Result<Inner<'b>, BagError> {
    let (mut conn, mut time) = (None, None);
    for field in record.fields() {
        match field? {
            (b"conn", v) => conn = Some(u32::from_le_bytes(fixed(v, "conn", record.offset)?)),
            (b"time", v) => time = Some(time_ns(fixed(v, "time", record.offset)?)),
            _ => {}
        }
    }
    let missing = |name: &str| BagError::BadRecord {
        offset: record.offset,
        detail: format!("message header has no `{name}` field"),
    };
    Ok(Inner::Message {
        offset: record.offset,
        conn: conn.ok_or_else(|| missing("conn"))?,
        time_ns: time.ok_or_else(|| missing("time"))?,
        data: record.data,
    })
}

/// A connection record: id and topic in the header, type and definition in the data (a second header).
fn connection(record: &Record<'_>) -> Result<Connection, BagError> {
    let detail = Record {
        offset: record.offset + 4 + record.header.len() as u64 + 4,
        header: record.data,
        data: &[],
    };
    Ok(Connection {
        id: record.u32_field("conn")?,
        topic: record.string_field("topic")?,
        type_name: detail.string_field("type")?,
        md5sum: detail.string_field("md5sum")?,
        message_definition: detail.string_field("message_definition")?,
    })
}

/// The top-level structure of a bag.
pub struct Walk<'a> {
    /// Every chunk and every connection or message record outside chunks, in file order.
    pub units: Vec<Unit<'a>>,
    /// The connection records outside chunks (the index at the end repeats every connection), the
    /// first record of each id: what the messages of a chunk most likely belong to.
    pub index: Vec<Connection>,
    /// What comes after the last unit: the first structural error the walk met (a reader reports it
    /// after the errors of the units before it), or the checks of the index against the bag header.
    pub end: Result<(), BagError>,
}

/// Bytes walked between two calls of [`walk`]'s `passed`.
const WALK_STRIDE: u64 = 64 << 20;

/// Finds the units of the bag `data` by reading record headers only; fails only if the bag header is bad.
/// `passed` is told, every 64 MiB or so, the bytes walked past since its last call (a memory-mapped
/// reader hands their pages back: the walk touches a page of every chunk).
pub fn walk<'a>(
    data: &'a [u8],
    mut passed: impl FnMut(std::ops::Range<u64>),
) -> Result<Walk<'a>, BagError> {
    let body = data.strip_prefix(MAGIC).ok_or(BagError::NotABag)?;
    let len = data.len() as u64;
    let mut records = Records::new(body, MAGIC.len() as u64);
    let header = records.next().ok_or(BagError::Truncated {
        what: "bag header record",
        offset: MAGIC.len() as u64,
        needed: 4,
        available: 0,
    })??;
    if header.op()? != OP_BAG_HEADER {
        return Err(BagError::BadRecord {
            offset: header.offset,
            detail: "the first record is not the bag header".into(),
        });
    }
    let index_pos = header.u64_field("index_pos")?;
    let conn_count = header.u32_field("conn_count")? as u64;
    let chunk_count = header.u32_field("chunk_count")? as u64;
    if index_pos == 0 {
        return Err(BagError::Unindexed);
    }
    // A bag cut right after its last chunk ends exactly where the index should start; only a bag
    // without connections and chunks has an empty index there.
    let empty = conn_count == 0 && chunk_count == 0 && index_pos == len;
    if index_pos >= len && !empty {
        return Err(BagError::IndexPastEnd { index_pos, len });
    }

    let mut walk = Walk {
        units: Vec::new(),
        index: Vec::new(),
        end: Ok(()),
    };
    let (mut chunks, mut chunk_infos, mut index_connections, mut index_found) =
        (0u64, 0u64, 0u64, false);
    let mut passed_to = 0;
    let mut step = |record: Result<Record<'a>, BagError>| -> Result<(), BagError> {
        let record = record?;
        if record.offset - passed_to >= WALK_STRIDE {
            passed(passed_to..record.offset);
            passed_to = record.offset;
        }
        index_found |= record.offset == index_pos;
        match record.op()? {
            OP_CHUNK => {
                chunks += 1;
                walk.units.push(Unit::Chunk(record));
            }
            OP_CONNECTION => {
                if record.offset >= index_pos {
                    index_connections += 1;
                }
                // A bad record here is reported when its unit is read, in file order.
                if let Ok(c) = connection(&record) {
                    if !walk.index.iter().any(|k| k.id == c.id) {
                        walk.index.push(c);
                    }
                }
                walk.units.push(Unit::Plain(record));
            }
            OP_MESSAGE => walk.units.push(Unit::Plain(record)),
            OP_INDEX_DATA => {}
            OP_CHUNK_INFO => chunk_infos += 1,
            op => return Err(unexpected(&record, op)),
        }
        Ok(())
    };
    if let Some(e) = records.find_map(|r| step(r).err()) {
        walk.end = Err(e);
        return Ok(walk);
    }
    walk.end = check_index(
        index_found || empty,
        index_pos,
        [
            ("chunks", chunk_count, chunks),
            ("chunk index records", chunk_count, chunk_infos),
            ("index connections", conn_count, index_connections),
        ],
    );
    Ok(walk)
}

/// The index checks: `index_pos` starts a record, and the counts the bag header announces are there.
fn check_index(
    index_found: bool,
    index_pos: u64,
    counts: [(&'static str, u64, u64); 3],
) -> Result<(), BagError> {
    if !index_found {
        return Err(BagError::BadRecord {
            offset: index_pos,
            detail: "the bag header's index position is not the start of a record".into(),
        });
    }
    for (what, expected, found) in counts {
        if expected != found {
            return Err(BagError::Incomplete {
                what,
                expected,
                found,
            });
        }
    }
    Ok(())
}

fn unexpected(record: &Record<'_>, op: u8) -> BagError {
    BagError::BadRecord {
        offset: record.offset,
        detail: format!("unexpected record type (op {op:#04x})"),
    }
}

/// Errors inside a decompressed chunk carry the chunk's file offset; inner offsets are within the chunk.
fn in_chunk(chunk: &Record<'_>, e: BagError) -> BagError {
    match e {
        BagError::BadChunk { .. } | BagError::UnknownCompression { .. } => e,
        other => BagError::BadChunk {
            offset: chunk.offset,
            compression: chunk
                .field(b"compression")
                .ok()
                .flatten()
                .map(|c| String::from_utf8_lossy(c).into_owned())
                .unwrap_or_default(),
            detail: format!("{other} (offset within the decompressed chunk)"),
        },
    }
}

/// The chunk's records as bytes, and the offset they are reported at (the file offset of the data for
/// uncompressed chunks; 0 = start of the decompressed data otherwise).
fn decompress<'a>(chunk: &Record<'a>, buf: &'a mut Vec<u8>) -> Result<(&'a [u8], u64), BagError> {
    let compression = chunk.string_field("compression")?;
    let size = chunk.u32_field("size")? as usize;
    let data_offset = chunk.offset + 4 + chunk.header.len() as u64 + 4;
    let bad = |detail: String| BagError::BadChunk {
        offset: chunk.offset,
        compression: compression.clone(),
        detail,
    };
    let decoded = match compression.as_str() {
        "none" => {
            if chunk.data.len() != size {
                return Err(bad(format!(
                    "holds {} bytes but its header says {size}",
                    chunk.data.len()
                )));
            }
            return Ok((chunk.data, data_offset));
        }
        "bz2" => read_limited(bzip2::read::BzDecoder::new(chunk.data), size, buf),
        "lz4" => read_limited(lz4_flex::frame::FrameDecoder::new(chunk.data), size, buf),
        _ => {
            return Err(BagError::UnknownCompression {
                offset: chunk.offset,
                compression,
            })
        }
    };
    match decoded {
        Err(e) => Err(bad(e.to_string())),
        Ok(()) if buf.len() != size => Err(bad(format!(
            "decompresses to {}{} bytes but its header says {size}",
            if buf.len() > size { "more than " } else { "" },
            buf.len().min(size + 1)
        ))),
        Ok(()) => Ok((&buf[..], 0)),
    }
}

/// Decompresses into `buf` (cleared), reading at most one byte more than `size` so that a chunk that
/// is longer than announced is detected without decompressing all of it.
fn read_limited(reader: impl Read, size: usize, buf: &mut Vec<u8>) -> std::io::Result<()> {
    buf.clear();
    buf.reserve(size.min(CHUNK_RESERVE));
    reader.take(size as u64 + 1).read_to_end(buf).map(|_| ())
}

/// Bags built record by record, for the tests of this module and of [`super::decode`].
#[cfg(test)]
pub(super) mod build {
    use super::*;

    pub fn field(name: &str, value: &[u8]) -> Vec<u8> {
        let mut f = ((name.len() + 1 + value.len()) as u32)
            .to_le_bytes()
            .to_vec();
        f.extend_from_slice(name.as_bytes());
        f.push(b'=');
        f.extend_from_slice(value);
        f
    }

    pub fn record(fields: &[Vec<u8>], data: &[u8]) -> Vec<u8> {
        let header: Vec<u8> = fields.concat();
        let mut r = (header.len() as u32).to_le_bytes().to_vec();
        r.extend(header);
        r.extend((data.len() as u32).to_le_bytes());
        r.extend_from_slice(data);
        r
    }

    pub fn connection(id: u32, topic: &str, type_name: &str) -> Vec<u8> {
        let detail = [
            field("topic", topic.as_bytes()),
            field("type", type_name.as_bytes()),
            field("md5sum", b"x"),
            field("message_definition", b""),
        ]
        .concat();
        record(
            &[
                field("op", &[OP_CONNECTION]),
                field("conn", &id.to_le_bytes()),
                field("topic", topic.as_bytes()),
            ],
            &detail,
        )
    }

    pub fn message(conn: u32, sec: u32, data: &[u8]) -> Vec<u8> {
        let mut time = sec.to_le_bytes().to_vec();
        time.extend(2u32.to_le_bytes());
        record(
            &[
                field("op", &[OP_MESSAGE]),
                field("conn", &conn.to_le_bytes()),
                field("time", &time),
            ],
            data,
        )
    }

    /// An uncompressed chunk of `records`.
    pub fn chunk(records: &[Vec<u8>]) -> Vec<u8> {
        let inner = records.concat();
        record(
            &[
                field("op", &[OP_CHUNK]),
                field("compression", b"none"),
                field("size", &(inner.len() as u32).to_le_bytes()),
            ],
            &inner,
        )
    }

    /// A closed bag: header, `chunks`, then the index (`index` connection records and a chunk info
    /// record per chunk).
    pub fn bag(chunks: &[Vec<u8>], index: &[Vec<u8>]) -> Vec<u8> {
        let header = |index_pos: u64| {
            record(
                &[
                    field("op", &[OP_BAG_HEADER]),
                    field("index_pos", &index_pos.to_le_bytes()),
                    field("conn_count", &(index.len() as u32).to_le_bytes()),
                    field("chunk_count", &(chunks.len() as u32).to_le_bytes()),
                ],
                &[],
            )
        };
        let body = chunks.concat();
        let index_pos = (MAGIC.len() + header(0).len() + body.len()) as u64;
        let infos: Vec<Vec<u8>> = chunks
            .iter()
            .map(|_| record(&[field("op", &[OP_CHUNK_INFO])], &[]))
            .collect();
        [
            MAGIC.to_vec(),
            header(index_pos),
            body,
            index.concat(),
            infos.concat(),
        ]
        .concat()
    }

    /// Header, one chunk with a connection and a message, then the index.
    pub fn tiny_bag() -> Vec<u8> {
        let c = connection(0, "/tf", "tf2_msgs/TFMessage");
        bag(&[chunk(&[c.clone(), message(0, 1, b"abc")])], &[c])
    }
}

#[cfg(test)]
mod tests {
    use super::build::*;
    use super::*;

    #[test]
    fn the_walk_finds_chunks_and_index_connections_without_reading_chunks() {
        let bag = tiny_bag();
        let walk = walk(&bag, |_| ()).unwrap();
        assert_eq!(walk.units.len(), 2, "the chunk and the index's connection");
        assert!(matches!(walk.units[0], Unit::Chunk(_)));
        assert_eq!(walk.index.len(), 1);
        assert_eq!(walk.index[0].type_name, "tf2_msgs/TFMessage");
        assert_eq!(walk.end, Ok(()));
    }

    #[test]
    fn the_hot_path_reads_message_headers_as_the_general_path_does() {
        let time = [1, 0, 0, 0, 2, 0, 0, 0];
        let (op, conn, t) = (
            field("op", &[OP_MESSAGE]),
            field("conn", &7u32.to_le_bytes()),
            field("time", &time),
        );
        let record = |fields: &[&Vec<u8>]| {
            let fields: Vec<Vec<u8>> = fields.iter().map(|f| f.to_vec()).collect();
            build::record(&fields, b"payload")
        };
        fn parse(bytes: &[u8]) -> (Option<Inner<'_>>, Option<Inner<'_>>) {
            let r = Records::new(bytes, 0).next().unwrap().unwrap();
            (plain_message(&r), message_header(&r).ok())
        }
        // rosbags writes op, conn, time; rosbag sorts the names.
        for layout in [[&op, &conn, &t], [&conn, &op, &t]] {
            let bytes = record(&layout);
            let (fast, general) = parse(&bytes);
            assert!(
                fast.is_some(),
                "the layouts recorders write take the hot path"
            );
            assert_eq!(fast, general);
        }
        // Other orders, extra or repeated fields and other sizes are left to the general path.
        let extra = field("x", b"1");
        let short = field("time", &time[..7]);
        let other = field("op", &[OP_CONNECTION]);
        for layout in [
            vec![&t, &op, &conn],
            vec![&op, &conn, &t, &extra],
            vec![&op, &conn, &conn],
            vec![&op, &conn, &short],
            vec![&other, &conn, &t],
        ] {
            let bytes = record(&layout);
            assert_eq!(parse(&bytes).0, None);
        }
    }

    #[test]
    fn a_walk_cut_short_keeps_the_units_before_the_damage() {
        let mut bag = tiny_bag();
        let index_pos = bag.len() - record(&[field("op", &[OP_CHUNK_INFO])], &[]).len();
        bag.truncate(index_pos + 6);
        let walk = walk(&bag, |_| ()).unwrap();
        assert_eq!(walk.units.len(), 2);
        assert!(
            matches!(walk.end, Err(BagError::Truncated { .. })),
            "{:?}",
            walk.end
        );
    }
}
