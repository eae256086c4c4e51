//! [`McapOut`]: MCAP files laid out exactly as `mcap` 0.26's `Writer` lays them out with cdsp's options
//! (zstd chunks of 1 MiB, message indexes, the summary with every schema and channel repeated, statistics,
//! chunk, attachment and metadata indexes, summary offsets, CRCs everywhere), byte for byte (the tests write
//! the same records with both and compare), but faster: `mcap` writes each field of each message into its
//! zstd stream on the caller's thread, while here a chunk is built in memory and compressed on a second
//! thread as the next one fills. The file itself is written on the caller's thread, in order.
//!
//! The records themselves are `mcap::records` types serialized by the same `binrw` code `mcap` uses;
//! what this module repeats of `mcap` is when chunks start and end, and what the indexes and the summary
//! hold.

use binrw::BinWrite;
use mcap::records::{
    AttachmentHeader, AttachmentIndex, Channel, ChunkHeader, ChunkIndex, MessageIndex,
    MessageIndexEntry, Metadata, MetadataIndex, SchemaHeader, Statistics, SummaryOffset,
};
use std::collections::BTreeMap;
use std::io::{self, Cursor, Write};
use std::sync::mpsc::{self, Receiver, Sender};
use std::thread::JoinHandle;
use zstd::stream::raw::{CParameter, Encoder, Operation};
use zstd::stream::zio;

const MAGIC: &[u8] = b"\x89MCAP0\r\n";
/// A chunk is finished before a message when it holds more than this (uncompressed), as in `mcap`.
const CHUNK_SIZE: usize = 1024 * 1024;
/// Message header: channel id, sequence, log time, publish time.
const MESSAGE_HEADER_LEN: usize = 2 + 4 + 8 + 8;

mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// Appends a record: opcode, length, then what `body` writes.
fn record(out: &mut Vec<u8>, op: u8, body: impl FnOnce(&mut Vec<u8>)) {
    out.push(op);
    let len_at = out.len();
    out.extend_from_slice(&[0; 8]);
    body(out);
    let len = (out.len() - len_at - 8) as u64;
    out[len_at..len_at + 8].copy_from_slice(&len.to_le_bytes());
}

/// Appends `value` as `binrw` (and so `mcap`) serializes it.
fn binary<T: for<'a> BinWrite<Args<'a> = ()>>(out: &mut Vec<u8>, value: &T) {
    let mut cursor = Cursor::new(std::mem::take(out));
    cursor.set_position(cursor.get_ref().len() as u64);
    value
        .write_le(&mut cursor)
        .expect("writing to memory does not fail");
    *out = cursor.into_inner();
}

/// Appends a record holding one `binrw` value.
fn binary_record<T: for<'a> BinWrite<Args<'a> = ()>>(out: &mut Vec<u8>, op: u8, value: &T) {
    record(out, op, |out| binary(out, value));
}

/// A chunk being filled.
struct OpenChunk {
    records: Vec<u8>,
    /// (earliest, latest) log time of its messages.
    bounds: Option<(u64, u64)>,
    /// Per channel id: (log time, offset in `records`) of its messages.
    indexes: Vec<Vec<MessageIndexEntry>>,
}

/// A chunk handed to the compressor, to be written when its compressed bytes come back.
struct Pending {
    bounds: Option<(u64, u64)>,
    indexes: Vec<Vec<MessageIndexEntry>>,
    uncompressed_size: u64,
    uncompressed_crc: u32,
}

/// The second thread: compresses chunks as `mcap`'s zstd stream does (level 0, the default; one frame
/// per chunk; zstd's multithreaded mode, whose output is the same for any number of workers but not that
/// of its single-threaded mode), handing back the chunk's buffer with the compressed bytes.
struct Compressor {
    chunks: Option<Sender<(Vec<u8>, Vec<u8>)>>,
    compressed: Receiver<io::Result<(Vec<u8>, Vec<u8>)>>,
    thread: Option<JoinHandle<()>>,
}

impl Compressor {
    fn start() -> io::Result<Self> {
        let (chunks, work) = mpsc::channel::<(Vec<u8>, Vec<u8>)>();
        let (done, compressed) = mpsc::channel();
        let mut encoder = Encoder::with_dictionary(0, &[])?;
        encoder.set_parameter(CParameter::NbWorkers(1))?;
        let thread = std::thread::Builder::new()
            .name("mcap-zstd".into())
            .spawn(move || {
                // One context for every chunk, reset between them, as mcap does: its worker stays.
                let mut encoder = Some(encoder);
                for (records, out) in work {
                    let result = compress(&mut encoder, &records, out);
                    if done.send(result.map(|out| (records, out))).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Self {
            chunks: Some(chunks),
            compressed,
            thread: Some(thread),
        })
    }

    fn submit(&self, records: Vec<u8>, out: Vec<u8>) -> io::Result<()> {
        self.chunks
            .as_ref()
            .and_then(|c| c.send((records, out)).ok())
            .ok_or_else(|| io::Error::other("the MCAP compressor stopped"))
    }

    fn receive(&self) -> io::Result<(Vec<u8>, Vec<u8>)> {
        self.compressed
            .recv()
            .map_err(|_| io::Error::other("the MCAP compressor stopped"))?
    }
}

/// One zstd frame of `records` into `out` (cleared), with the context in `encoder` (taken and put back).
fn compress(
    encoder: &mut Option<Encoder<'static>>,
    records: &[u8],
    mut out: Vec<u8>,
) -> io::Result<Vec<u8>> {
    let mut context = encoder
        .take()
        .ok_or_else(|| io::Error::other("an earlier chunk failed to compress"))?;
    out.clear();
    context.reinit()?;
    let mut writer = zio::Writer::new(out, context);
    let written = writer.write_all(records).and_then(|()| writer.finish());
    let (out, context) = writer.into_inner();
    written?;
    *encoder = Some(context);
    Ok(out)
}

impl Drop for Compressor {
    fn drop(&mut self) {
        drop(self.chunks.take());
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Writes an MCAP file (see the module documentation).
pub struct McapOut<W: Write> {
    writer: W,
    /// Bytes written so far.
    position: u64,
    /// CRC of the data section so far.
    crc: crc32fast::Hasher,
    compressor: Compressor,
    pending: Option<Pending>,
    chunk: Option<OpenChunk>,
    /// Buffers back from the compressor, for the next chunks.
    spare_records: Vec<Vec<u8>>,
    spare_compressed: Vec<u8>,
    /// By id: schema header and data; channel records.
    schemas: BTreeMap<u16, (SchemaHeader, Vec<u8>)>,
    channels: BTreeMap<u16, Channel>,
    /// Per channel id: messages written.
    message_counts: Vec<u64>,
    bounds: Option<(u64, u64)>,
    chunk_indexes: Vec<ChunkIndex>,
    attachment_indexes: Vec<AttachmentIndex>,
    metadata_indexes: Vec<MetadataIndex>,
}

impl<W: Write> McapOut<W> {
    /// Starts the file (magic and header record) with this profile and library.
    pub fn new(writer: W, profile: &str, library: &str) -> io::Result<Self> {
        let mut out = Self {
            writer,
            position: 0,
            crc: crc32fast::Hasher::new(),
            compressor: Compressor::start()?,
            pending: None,
            chunk: None,
            spare_records: Vec::new(),
            spare_compressed: Vec::new(),
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            message_counts: Vec::new(),
            bounds: None,
            chunk_indexes: Vec::new(),
            attachment_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
        };
        let mut start = MAGIC.to_vec();
        binary_record(
            &mut start,
            op::HEADER,
            &mcap::records::Header {
                profile: profile.into(),
                library: library.into(),
            },
        );
        out.data(&start)?;
        Ok(out)
    }

    /// Adds a schema (ids from 1, in order), written into the current chunk.
    pub fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> u16 {
        let id = self.schemas.len() as u16 + 1;
        let header = SchemaHeader {
            id,
            name: name.into(),
            encoding: encoding.into(),
        };
        schema_record(&mut self.open_chunk().records, &header, data);
        self.schemas.insert(id, (header, data.to_vec()));
        id
    }

    /// Adds a channel (ids from 1, in order) without metadata, written into the current chunk.
    pub fn add_channel(&mut self, schema_id: u16, topic: &str, message_encoding: &str) -> u16 {
        let id = self.channels.len() as u16 + 1;
        let channel = Channel {
            id,
            schema_id,
            topic: topic.into(),
            message_encoding: message_encoding.into(),
            metadata: BTreeMap::new(),
        };
        binary_record(&mut self.open_chunk().records, op::CHANNEL, &channel);
        self.channels.insert(id, channel);
        id
    }

    /// Writes a message; its publish time is its log time.
    pub fn write_message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        data: &[u8],
    ) -> io::Result<()> {
        let ch = channel_id as usize;
        if self.message_counts.len() <= ch {
            self.message_counts.resize(ch + 1, 0);
        }
        self.message_counts[ch] += 1;
        self.bounds = Some(widen(self.bounds, log_time));
        if self
            .chunk
            .as_ref()
            .is_some_and(|c| c.records.len() > CHUNK_SIZE)
        {
            self.finish_chunk()?;
        }
        let chunk = self.open_chunk();
        chunk.bounds = Some(widen(chunk.bounds, log_time));
        if chunk.indexes.len() <= ch {
            chunk.indexes.resize_with(ch + 1, Vec::new);
        }
        chunk.indexes[ch].push(MessageIndexEntry {
            log_time,
            offset: chunk.records.len() as u64,
        });
        let r = &mut chunk.records;
        r.push(op::MESSAGE);
        r.extend_from_slice(&((MESSAGE_HEADER_LEN + data.len()) as u64).to_le_bytes());
        r.extend_from_slice(&channel_id.to_le_bytes());
        r.extend_from_slice(&sequence.to_le_bytes());
        r.extend_from_slice(&log_time.to_le_bytes());
        r.extend_from_slice(&log_time.to_le_bytes());
        r.extend_from_slice(data);
        Ok(())
    }

    /// Writes a metadata record (after finishing the current chunk).
    pub fn write_metadata(&mut self, metadata: &Metadata) -> io::Result<()> {
        self.finish_chunk()?;
        self.write_pending()?;
        let mut record = Vec::new();
        binary_record(&mut record, op::METADATA, metadata);
        self.metadata_indexes.push(MetadataIndex {
            offset: self.position,
            length: record.len() as u64,
            name: metadata.name.clone(),
        });
        self.data(&record)
    }

    /// Writes an attachment record (after finishing the current chunk).
    pub fn attach(&mut self, header: AttachmentHeader, data: &[u8]) -> io::Result<()> {
        self.finish_chunk()?;
        self.write_pending()?;
        let mut record = Vec::new();
        self::record(&mut record, op::ATTACHMENT, |out| {
            let start = out.len();
            binary(out, &header);
            out.extend_from_slice(&(data.len() as u64).to_le_bytes());
            out.extend_from_slice(data);
            let crc = crc32fast::hash(&out[start..]);
            out.extend_from_slice(&crc.to_le_bytes());
        });
        self.attachment_indexes.push(AttachmentIndex {
            offset: self.position,
            length: record.len() as u64,
            log_time: header.log_time,
            create_time: header.create_time,
            data_size: data.len() as u64,
            name: header.name,
            media_type: header.media_type,
        });
        self.data(&record)
    }

    /// Finishes the data section, writes the summary (in `mcap`'s order, each group with its summary
    /// offset) and the footer, and hands back the writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.finish_chunk()?;
        self.write_pending()?;
        let crc = std::mem::replace(&mut self.crc, crc32fast::Hasher::new()).finalize();
        let mut data_end = Vec::new();
        binary_record(
            &mut data_end,
            op::DATA_END,
            &mcap::records::DataEnd {
                data_section_crc: crc,
            },
        );
        self.raw(&data_end)?;

        let mut groups: Vec<(u8, Vec<u8>)> = Vec::new();
        for (header, data) in self.schemas.values() {
            let mut r = Vec::new();
            schema_record(&mut r, header, data);
            groups.push((op::SCHEMA, r));
        }
        for channel in self.channels.values() {
            groups.push(framed(op::CHANNEL, channel));
        }
        groups.push(framed(op::STATISTICS, &self.statistics()));
        groups.extend(
            self.chunk_indexes
                .iter()
                .map(|i| framed(op::CHUNK_INDEX, i)),
        );
        groups.extend((self.attachment_indexes.iter()).map(|i| framed(op::ATTACHMENT_INDEX, i)));
        groups.extend((self.metadata_indexes.iter()).map(|i| framed(op::METADATA_INDEX, i)));

        let summary_start = self.position;
        let mut section = Vec::new();
        let mut offsets: Vec<SummaryOffset> = Vec::new();
        for (group_opcode, bytes) in groups {
            let at = summary_start + section.len() as u64;
            match offsets.last_mut() {
                Some(o) if o.group_opcode == group_opcode => o.group_length += bytes.len() as u64,
                _ => offsets.push(SummaryOffset {
                    group_opcode,
                    group_start: at,
                    group_length: bytes.len() as u64,
                }),
            }
            section.extend_from_slice(&bytes);
        }
        let summary_offset_start = summary_start + section.len() as u64;
        for offset in &offsets {
            binary_record(&mut section, op::SUMMARY_OFFSET, offset);
        }
        // The footer's CRC covers the summary up to the footer's own CRC field.
        section.push(op::FOOTER);
        section.extend_from_slice(&20u64.to_le_bytes());
        section.extend_from_slice(&summary_start.to_le_bytes());
        section.extend_from_slice(&summary_offset_start.to_le_bytes());
        let summary_crc = crc32fast::hash(&section);
        section.extend_from_slice(&summary_crc.to_le_bytes());
        section.extend_from_slice(MAGIC);
        self.raw(&section)?;
        self.writer.flush()?;
        let Self { writer, .. } = self;
        Ok(writer)
    }

    fn statistics(&self) -> Statistics {
        let channel_message_counts: BTreeMap<u16, u64> = (self.message_counts.iter().enumerate())
            .filter(|(_, &n)| n > 0)
            .map(|(id, &n)| (id as u16, n))
            .collect();
        let (start, end) = self.bounds.unwrap_or((0, 0));
        Statistics {
            message_count: channel_message_counts.values().sum(),
            schema_count: self.schemas.len() as u16,
            channel_count: self.channels.len() as u32,
            attachment_count: self.attachment_indexes.len() as u32,
            metadata_count: self.metadata_indexes.len() as u32,
            chunk_count: self.chunk_indexes.len() as u32,
            message_start_time: start,
            message_end_time: end,
            channel_message_counts,
        }
    }

    fn open_chunk(&mut self) -> &mut OpenChunk {
        let spare = &mut self.spare_records;
        self.chunk.get_or_insert_with(|| OpenChunk {
            records: spare
                .pop()
                .unwrap_or_else(|| Vec::with_capacity(CHUNK_SIZE + (64 << 10))),
            bounds: None,
            indexes: Vec::new(),
        })
    }

    /// Hands the open chunk to the compressor, once the one before it is written.
    fn finish_chunk(&mut self) -> io::Result<()> {
        let Some(chunk) = self.chunk.take() else {
            return Ok(());
        };
        self.write_pending()?;
        self.pending = Some(Pending {
            bounds: chunk.bounds,
            indexes: chunk.indexes,
            uncompressed_size: chunk.records.len() as u64,
            uncompressed_crc: crc32fast::hash(&chunk.records),
        });
        let out = std::mem::take(&mut self.spare_compressed);
        self.compressor.submit(chunk.records, out)
    }

    /// Writes the chunk at the compressor, if any, then its message indexes.
    fn write_pending(&mut self) -> io::Result<()> {
        let Some(pending) = self.pending.take() else {
            return Ok(());
        };
        let (mut records, compressed) = self.compressor.receive()?;
        let (start, end) = pending.bounds.unwrap_or((0, 0));
        let header = ChunkHeader {
            message_start_time: start,
            message_end_time: end,
            uncompressed_size: pending.uncompressed_size,
            uncompressed_crc: pending.uncompressed_crc,
            compression: "zstd".into(),
            compressed_size: compressed.len() as u64,
        };
        let chunk_start_offset = self.position;
        let mut head = Vec::new();
        record(&mut head, op::CHUNK, |out| binary(out, &header));
        // The record's length also counts the compressed bytes that follow the header.
        let len = (head.len() - 9 + compressed.len()) as u64;
        head[1..9].copy_from_slice(&len.to_le_bytes());
        self.data(&head)?;
        self.data(&compressed)?;
        let chunk_length = self.position - chunk_start_offset;
        let indexes_start = self.position;
        let mut indexes = Vec::new();
        let mut message_index_offsets = BTreeMap::new();
        for (channel_id, entries) in pending.indexes.into_iter().enumerate() {
            if entries.is_empty() {
                continue;
            }
            let channel_id = channel_id as u16;
            message_index_offsets.insert(channel_id, indexes_start + indexes.len() as u64);
            binary_record(
                &mut indexes,
                op::MESSAGE_INDEX,
                &MessageIndex {
                    channel_id,
                    records: entries,
                },
            );
        }
        self.data(&indexes)?;
        self.chunk_indexes.push(ChunkIndex {
            message_start_time: start,
            message_end_time: end,
            chunk_start_offset,
            chunk_length,
            message_index_offsets,
            message_index_length: indexes.len() as u64,
            compression: header.compression,
            compressed_size: header.compressed_size,
            uncompressed_size: header.uncompressed_size,
        });
        records.clear();
        self.spare_records.push(records);
        self.spare_compressed = compressed;
        Ok(())
    }

    /// Writes bytes of the data section.
    fn data(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.crc.update(bytes);
        self.raw(bytes)
    }

    fn raw(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.writer.write_all(bytes)?;
        self.position += bytes.len() as u64;
        Ok(())
    }
}

/// A schema record: its header, then its data with a `u32` length (not a `binrw` value in `mcap`).
fn schema_record(out: &mut Vec<u8>, header: &SchemaHeader, data: &[u8]) {
    record(out, op::SCHEMA, |out| {
        binary(out, header);
        out.extend_from_slice(&(data.len() as u32).to_le_bytes());
        out.extend_from_slice(data);
    });
}

/// `(op, the record)` of one `binrw` value.
fn framed<T: for<'a> BinWrite<Args<'a> = ()>>(op: u8, value: &T) -> (u8, Vec<u8>) {
    let mut r = Vec::new();
    binary_record(&mut r, op, value);
    (op, r)
}

fn widen(bounds: Option<(u64, u64)>, t: u64) -> (u64, u64) {
    match bounds {
        None => (t, t),
        Some((a, b)) => (a.min(t), b.max(t)),
    }
}
