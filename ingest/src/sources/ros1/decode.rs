//! Reading a ROS 1 bag on every core with the result of reading it in file order.
//!
//! The units of the bag ([`bag::walk`]) are decoded in parallel, a window at a time, into batches that are
//! handed to a [`Sink`] in file order while the next window decodes. A worker cannot know which
//! connections the sequential reader would know at its unit's start, so it resolves a message's connection
//! from its own unit (a connection record before the message) or else from the index (the connection
//! records outside chunks). Before a batch is used, the merge checks that every such guess is the
//! connection the sequential reader would have used (the first record of that id in file order); a unit
//! where one is not (a damaged or unusual bag) is decoded again, in order, with what the sequential reader
//! knows. So the sink sees exactly what a reader going through the file record by record would give it,
//! including which error comes first.

use super::bag::{self, BagError, Connection, Inner, Unit};
use rayon::prelude::*;

/// Units decoded together; two windows are in memory at a time (one decoding, one merging).
pub const WINDOW: usize = 16;

/// Decodes the messages of one unit into a batch, on a worker thread.
pub trait Decoder: Sync {
    /// What decoding needs to know about a connection, worked out once per connection.
    type Conn: Clone + Send + Sync;
    /// The decoded messages of one unit, in file order.
    type Batch: Default + Send;
    /// Why a message does not decode.
    type Error: Send;
    /// Works out what decoding the messages of `connection` needs (e.g. whether to decode them at all).
    fn conn(&self, connection: &Connection) -> Self::Conn;
    /// A message on `conn` received at `time_ns`.
    fn message(
        &self,
        batch: &mut Self::Batch,
        conn: &Self::Conn,
        time_ns: u64,
        data: &[u8],
    ) -> Result<(), Self::Error>;
}

/// Receives, in file order, each connection (its first record) and each unit's batch.
pub trait Sink<D: Decoder>: Send {
    /// What stops the reading: a bag, decoding or sink error.
    type Error: From<BagError> + From<D::Error> + Send;
    /// A connection, at its first record; an error stops the reading.
    fn connection(&mut self, connection: &Connection) -> Result<(), Self::Error>;
    /// `messages` more messages on connection `conn` (decoded or not).
    fn count(&mut self, conn: u32, messages: u64);
    /// The decoded messages of the next unit.
    fn batch(&mut self, batch: D::Batch);
    /// The bytes in `span` (offsets in the bag) are not needed for now: read already, or touched by the
    /// walk only (a later read finds them in the file again).
    fn done_with(&mut self, span: std::ops::Range<u64>) {
        let _ = span;
    }
}

/// Reads the bag `data` into `sink`, decoding `window` units at a time (see [`WINDOW`]).
pub fn read<D: Decoder, S: Sink<D>>(
    data: &[u8],
    decoder: &D,
    sink: &mut S,
    window: usize,
) -> Result<(), S::Error> {
    // The walk touches every chunk's header (and the pages around it): none is needed before its window.
    let walk = bag::walk(data, |span| sink.done_with(span))?;
    sink.done_with(0..data.len() as u64);
    let index: Vec<(Connection, D::Conn)> = walk
        .index
        .iter()
        .map(|c| (c.clone(), decoder.conn(c)))
        .collect();
    let mut merge = Merge {
        decoder,
        sink,
        index: &index,
        known: Vec::new(),
        buf: Vec::new(),
    };
    let mut pending: Option<(&[Unit<'_>], Vec<Decoded<D>>)> = None;
    for units in walk.units.chunks(window.max(1)) {
        let (decoded, merged) = rayon::join(
            || {
                units
                    .par_iter()
                    .map_init(Vec::new, |buf, unit| decode(unit, decoder, &index, buf))
                    .collect::<Vec<_>>()
            },
            || pending.take().map_or(Ok(()), |(u, d)| merge.window(u, d)),
        );
        merged?;
        pending = Some((units, decoded));
    }
    if let Some((units, decoded)) = pending {
        merge.window(units, decoded)?;
    }
    walk.end.map_err(S::Error::from)
}

/// How a worker resolved a connection id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Via {
    /// A connection record earlier in the same unit.
    Unit,
    /// The index.
    Index,
}

/// The messages of one connection in a unit.
struct Use<C> {
    id: u32,
    messages: u64,
    via: Via,
    conn: C,
}

/// A connection record in a unit.
struct Declared {
    offset: u64,
    id: u32,
    connection: Result<Connection, BagError>,
}

/// Why a worker stopped before the end of its unit.
enum Stop<E> {
    Bag(BagError),
    Decode(E),
    /// A message on a connection neither the unit nor the index declares: left to the merge.
    Unresolved,
}

impl<E> From<BagError> for Stop<E> {
    fn from(e: BagError) -> Self {
        Self::Bag(e)
    }
}

/// What a worker made of one unit.
struct Decoded<D: Decoder> {
    declared: Vec<Declared>,
    uses: Vec<Use<D::Conn>>,
    batch: D::Batch,
    stop: Option<Stop<D::Error>>,
}

fn decode<D: Decoder>(
    unit: &Unit<'_>,
    decoder: &D,
    index: &[(Connection, D::Conn)],
    buf: &mut Vec<u8>,
) -> Decoded<D> {
    let (mut declared, mut uses) = (Vec::new(), Vec::<Use<D::Conn>>::new());
    let mut batch = D::Batch::default();
    let result = unit.for_each_record(buf, |record| -> Result<(), Stop<D::Error>> {
        match record {
            Inner::Connection {
                offset,
                id,
                connection,
            } => declared.push(Declared {
                offset,
                id,
                connection,
            }),
            Inner::Message {
                conn,
                time_ns,
                data,
                ..
            } => {
                let at = match uses.iter().position(|u| u.id == conn) {
                    Some(at) => at,
                    None => {
                        let local = declared.iter().find(|d| d.id == conn);
                        let (via, resolved) = match local.map(|d| &d.connection) {
                            Some(Ok(c)) => (Via::Unit, decoder.conn(c)),
                            Some(Err(_)) => return Err(Stop::Unresolved),
                            None => match index.iter().find(|(c, _)| c.id == conn) {
                                Some((_, resolved)) => (Via::Index, resolved.clone()),
                                None => return Err(Stop::Unresolved),
                            },
                        };
                        uses.push(Use {
                            id: conn,
                            messages: 0,
                            via,
                            conn: resolved,
                        });
                        uses.len() - 1
                    }
                };
                uses[at].messages += 1;
                decoder
                    .message(&mut batch, &uses[at].conn, time_ns, data)
                    .map_err(Stop::Decode)?;
            }
        }
        Ok(())
    });
    Decoded {
        declared,
        uses,
        batch,
        stop: result.err(),
    }
}

/// The sequential side: what is known so far, and the sink.
struct Merge<'s, D: Decoder, S> {
    decoder: &'s D,
    sink: &'s mut S,
    index: &'s [(Connection, D::Conn)],
    /// Connections by id, as first declared in file order.
    known: Vec<Option<(Connection, D::Conn)>>,
    buf: Vec<u8>,
}

impl<D: Decoder, S: Sink<D>> Merge<'_, D, S> {
    fn window(&mut self, units: &[Unit<'_>], decoded: Vec<Decoded<D>>) -> Result<(), S::Error> {
        for (unit, d) in units.iter().zip(decoded) {
            if self.guessed_right(&d) {
                self.apply(unit, d)?;
            } else {
                self.decode_in_order(unit)?;
            }
        }
        if let (Some(first), Some(last)) = (units.first(), units.last()) {
            self.sink.done_with(first.span().start..last.span().end);
        }
        Ok(())
    }

    fn known(&self, id: u32) -> Option<&(Connection, D::Conn)> {
        self.known.get(id as usize).and_then(Option::as_ref)
    }

    /// Whether every connection the worker resolved is the one reading in file order would use.
    fn guessed_right(&self, d: &Decoded<D>) -> bool {
        if matches!(d.stop, Some(Stop::Unresolved)) {
            return false;
        }
        // A connection record of a known id is ignored in file order, so the unit's own copy, which the
        // worker may have used, must be the same connection.
        let repeats_agree = d
            .declared
            .iter()
            .all(|x| match (self.known(x.id), &x.connection) {
                (Some((k, _)), Ok(c)) => k == c,
                _ => true,
            });
        // A message resolved from the index belongs to a connection declared before this unit, and the
        // index's copy of it must be that connection.
        let index_agrees = d.uses.iter().filter(|u| u.via == Via::Index).all(|u| {
            let indexed = self
                .index
                .iter()
                .find(|(c, _)| c.id == u.id)
                .map(|(c, _)| c);
            self.known(u.id).is_some_and(|(k, _)| Some(k) == indexed)
        });
        repeats_agree && index_agrees
    }

    /// Registers the unit's new connections, counts its messages and hands over its batch (or its error).
    fn apply(&mut self, unit: &Unit<'_>, d: Decoded<D>) -> Result<(), S::Error> {
        for x in d.declared {
            self.declare(unit, x.offset, x.id, x.connection)?;
        }
        for u in &d.uses {
            self.sink.count(u.id, u.messages);
        }
        match d.stop {
            Some(Stop::Bag(e)) => Err(e.into()),
            Some(Stop::Decode(e)) => Err(e.into()),
            Some(Stop::Unresolved) => unreachable!("such units are decoded again in order"),
            None => {
                self.sink.batch(d.batch);
                Ok(())
            }
        }
    }

    /// The first record of a connection registers it; later ones are ignored.
    fn declare(
        &mut self,
        unit: &Unit<'_>,
        offset: u64,
        id: u32,
        connection: Result<Connection, BagError>,
    ) -> Result<(), S::Error> {
        if self.known(id).is_some() {
            return Ok(());
        }
        let c = connection?;
        // Ids are dense in practice; a huge id is data corruption, not a reason to allocate.
        if id as usize > self.known.len() + 1_000_000 {
            return Err(unit
                .context(BagError::BadRecord {
                    offset,
                    detail: format!("connection id {id} is implausibly large"),
                })
                .into());
        }
        self.sink.connection(&c)?;
        if self.known.len() <= id as usize {
            self.known.resize_with(id as usize + 1, || None);
        }
        let resolved = self.decoder.conn(&c);
        self.known[id as usize] = Some((c, resolved));
        Ok(())
    }

    /// Reads `unit` record by record with what is known, as a sequential reader would.
    fn decode_in_order(&mut self, unit: &Unit<'_>) -> Result<(), S::Error> {
        let mut buf = std::mem::take(&mut self.buf);
        let mut batch = D::Batch::default();
        let mut counts: Vec<(u32, u64)> = Vec::new();
        let result = unit.for_each_record(&mut buf, |record| -> Result<(), S::Error> {
            match record {
                Inner::Connection {
                    offset,
                    id,
                    connection,
                } => self.declare(unit, offset, id, connection),
                Inner::Message {
                    offset,
                    conn,
                    time_ns,
                    data,
                } => {
                    let Some((_, resolved)) = self.known(conn) else {
                        return Err(unit
                            .context(BagError::BadRecord {
                                offset,
                                detail: format!(
                                    "message on connection {conn}, which was never declared"
                                ),
                            })
                            .into());
                    };
                    match counts.iter_mut().find(|(id, _)| *id == conn) {
                        Some((_, n)) => *n += 1,
                        None => counts.push((conn, 1)),
                    }
                    Ok(self.decoder.message(&mut batch, resolved, time_ns, data)?)
                }
            }
        });
        self.buf = buf;
        result?;
        for (id, n) in counts {
            self.sink.count(id, n);
        }
        self.sink.batch(batch);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::bag::build::*;
    use super::*;

    /// Decodes every message as its connection's topic and payload.
    struct Topics;

    impl Decoder for Topics {
        type Conn = String;
        type Batch = Vec<(String, Vec<u8>)>;
        type Error = BagError;
        fn conn(&self, c: &Connection) -> String {
            c.topic.clone()
        }
        fn message(
            &self,
            batch: &mut Self::Batch,
            topic: &String,
            _: u64,
            data: &[u8],
        ) -> Result<(), BagError> {
            batch.push((topic.clone(), data.to_vec()));
            Ok(())
        }
    }

    #[derive(Debug, Default, PartialEq)]
    struct Seen {
        connections: Vec<(u32, String)>,
        counts: Vec<(u32, u64)>,
        messages: Vec<(String, Vec<u8>)>,
    }

    impl Sink<Topics> for Seen {
        type Error = BagError;
        fn connection(&mut self, c: &Connection) -> Result<(), BagError> {
            self.connections.push((c.id, c.topic.clone()));
            Ok(())
        }
        fn count(&mut self, conn: u32, messages: u64) {
            self.counts.push((conn, messages));
        }
        fn batch(&mut self, batch: Vec<(String, Vec<u8>)>) {
            self.messages.extend(batch);
        }
    }

    /// What every window size gives (they must agree).
    fn read_all(bag: &[u8]) -> Result<Seen, BagError> {
        let results: Vec<Result<Seen, BagError>> = [1, 2, WINDOW]
            .iter()
            .map(|&window| {
                let mut seen = Seen::default();
                read(bag, &Topics, &mut seen, window).map(|()| seen)
            })
            .collect();
        assert!(results.windows(2).all(|w| w[0] == w[1]), "{results:?}");
        results.into_iter().next().unwrap()
    }

    #[test]
    fn reads_a_minimal_bag() {
        let seen = read_all(&tiny_bag()).unwrap();
        assert_eq!(seen.connections, vec![(0, "/tf".to_owned())]);
        assert_eq!(seen.messages, vec![("/tf".to_owned(), b"abc".to_vec())]);
    }

    #[test]
    fn an_empty_closed_bag_is_read() {
        let seen = read_all(&bag(&[], &[])).unwrap();
        assert_eq!(seen, Seen::default());
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bag = tiny_bag();
        for cut in 0..bag.len() {
            assert!(read_all(&bag[..cut]).is_err(), "cut at {cut}");
        }
    }

    #[test]
    fn huge_lengths_are_errors_not_allocations() {
        let bag = tiny_bag();
        // Overwrite every 4-byte window with u32::MAX in turn: never a panic, never a huge allocation.
        for at in 13..bag.len() - 4 {
            let mut b = bag.clone();
            b[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
            let _ = read_all(&b);
        }
    }

    /// Chunks each holding a message on connection 0, of which `declare` says which also hold its record.
    fn chunks(declare: &[bool], topic: &str) -> Vec<Vec<u8>> {
        let c = connection(0, topic, "std_msgs/String");
        declare
            .iter()
            .enumerate()
            .map(|(i, &d)| {
                let m = message(0, i as u32, &[i as u8]);
                chunk(&if d { vec![c.clone(), m] } else { vec![m] })
            })
            .collect()
    }

    #[test]
    fn the_first_record_of_a_connection_counts_even_where_the_index_differs() {
        // The chunks call connection 0 `/a`, the index `/b`: workers guess `/b` for chunks without a
        // record, and those guesses must be undone.
        let chunks = chunks(&[true, false, false, true, false], "/a");
        let index = [connection(0, "/b", "std_msgs/String")];
        let seen = read_all(&bag(&chunks, &index)).unwrap();
        assert_eq!(seen.connections, vec![(0, "/a".to_owned())]);
        assert_eq!(seen.messages.len(), 5);
        assert!(seen.messages.iter().all(|(t, _)| t == "/a"), "{seen:?}");
        assert_eq!(seen.counts.iter().map(|c| c.1).sum::<u64>(), 5);
    }

    #[test]
    fn repeated_connection_records_are_read_once() {
        // rosbag repeats a connection's record in every chunk that uses it.
        let chunks = chunks(&[true; 4], "/a");
        let index = [connection(0, "/a", "std_msgs/String")];
        let seen = read_all(&bag(&chunks, &index)).unwrap();
        assert_eq!(seen.connections, vec![(0, "/a".to_owned())]);
        let payloads: Vec<u8> = seen.messages.iter().map(|(_, d)| d[0]).collect();
        assert_eq!(payloads, vec![0, 1, 2, 3], "file order");
    }

    #[test]
    fn a_message_before_its_connection_record_is_an_error() {
        // Connection 0 is declared only in the index, after its messages: the index lets a worker decode
        // them, but a reader in file order has not seen the connection yet.
        let chunks = chunks(&[false, false], "/a");
        let index = [connection(0, "/a", "std_msgs/String")];
        let err = read_all(&bag(&chunks, &index)).unwrap_err();
        assert!(err.to_string().contains("never declared"), "{err}");
        // Declared in the second chunk, used in the first: the same.
        let err = read_all(&bag(&self::chunks(&[false, true], "/a"), &index)).unwrap_err();
        assert!(err.to_string().contains("never declared"), "{err}");
    }

    #[test]
    fn the_first_error_in_file_order_is_reported() {
        // Chunk 1 is damaged (an unknown record type), and so is the index after it.
        let c = connection(0, "/a", "std_msgs/String");
        let bad = record(&[field("op", &[0x7f])], &[]);
        let chunks = [
            chunk(&[c.clone(), message(0, 0, b"x")]),
            chunk(&[message(0, 1, b"y"), bad]),
        ];
        let mut bytes = bag(&chunks, &[c]);
        bytes.truncate(bytes.len() - 3);
        let err = read_all(&bytes).unwrap_err();
        assert!(err.to_string().contains("op 0x7f"), "{err}");
    }
}
