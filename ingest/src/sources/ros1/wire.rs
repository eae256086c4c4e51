//! ROS 1 message serialization of the types cdsp reads: little endian, no alignment, string = `u32`
//! length + bytes, array = `u32` count + items, time = `u32` sec + `u32` nsec, `Header` = seq, stamp,
//! frame_id. Every count is checked against the bytes that remain; frame names are borrowed, not copied,
//! or handed to a [`FrameNames`] that numbers them.

use crate::sources::joint_state::JointStateMessage;
use crate::sources::ros_topics::{FrameTable, StampedPoint, StampedTransform, Transform};
use thiserror::Error;

/// Why a message's bytes do not decode as the type its connection names.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum WireError {
    /// A field or count asks for more bytes than the message has left.
    #[error("message ends early: {what} at byte {offset} needs {needed} bytes, {available} left")]
    UnexpectedEnd {
        /// The field being read.
        what: &'static str,
        /// Where it starts in the message.
        offset: usize,
        /// The bytes it needs.
        needed: usize,
        /// The bytes left.
        available: usize,
    },
    /// A string field (a frame name) is not UTF-8; the byte offset where it starts.
    #[error("string at byte {0} is not UTF-8")]
    BadString(usize),
    /// Bytes remain after the last field: the message is probably of another type.
    #[error("message has {0} bytes left over after the last field (is the type right?)")]
    TrailingBytes(usize),
}

/// What a decoder keeps of a frame name: the name itself, or a number standing for it.
pub trait FrameNames<'a> {
    /// What stands for a name.
    type Id: Copy;
    /// The name found in `field`; `None` when it is not UTF-8.
    fn id(&mut self, name: &'a [u8], field: Field) -> Option<Self::Id>;
}

/// Where a frame name stands in a transform.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    /// The header's `frame_id` (a transform's parent).
    Header,
    /// A transform's `child_frame_id`.
    Child,
}

/// Frame names as `&str` borrowed from the message.
pub struct Borrowed;

impl<'a> FrameNames<'a> for Borrowed {
    type Id = &'a str;
    fn id(&mut self, name: &'a [u8], _: Field) -> Option<&'a str> {
        std::str::from_utf8(name).ok()
    }
}

/// Frame names numbered in a table: a name seen before costs a comparison or a lookup, not a UTF-8
/// check.
impl FrameNames<'_> for FrameTable {
    type Id = u32;
    fn id(&mut self, name: &[u8], field: Field) -> Option<u32> {
        self.id_in(name, field as usize)
    }
}

/// The smallest serialized `geometry_msgs/TransformStamped`: seq, stamp, two empty strings, 7 doubles.
const MIN_TRANSFORM_LEN: usize = 4 + 8 + 4 + 4 + 7 * 8;

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], WireError> {
        let available = self.data.len() - self.pos;
        if n > available {
            return Err(WireError::UnexpectedEnd {
                what,
                offset: self.pos,
                needed: n,
                available,
            });
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u32(&mut self, what: &'static str) -> Result<u32, WireError> {
        Ok(u32::from_le_bytes(
            self.take(4, what)?.try_into().expect("4 bytes"),
        ))
    }
    fn f64s<const N: usize>(&mut self, what: &'static str) -> Result<[f64; N], WireError> {
        let bytes = self.take(8 * N, what)?;
        Ok(std::array::from_fn(|i| {
            f64::from_le_bytes(bytes[8 * i..8 * i + 8].try_into().expect("8 bytes"))
        }))
    }
    fn name<N: FrameNames<'a>>(
        &mut self,
        names: &mut N,
        field: Field,
        what: &'static str,
    ) -> Result<N::Id, WireError> {
        let len = self.u32(what)? as usize;
        let offset = self.pos;
        names
            .id(self.take(len, what)?, field)
            .ok_or(WireError::BadString(offset))
    }
    /// `std_msgs/Header`: (stamp in ns, frame_id).
    fn header<N: FrameNames<'a>>(&mut self, names: &mut N) -> Result<(u64, N::Id), WireError> {
        let _seq = self.u32("header.seq")?;
        let sec = self.u32("header.stamp")? as u64;
        let nsec = self.u32("header.stamp")? as u64;
        Ok((
            sec * 1_000_000_000 + nsec,
            self.name(names, Field::Header, "header.frame_id")?,
        ))
    }
    fn transform<N: FrameNames<'a>>(
        &mut self,
        names: &mut N,
    ) -> Result<Transform<N::Id>, WireError> {
        let (stamp_ns, parent) = self.header(names)?;
        let child = self.name(names, Field::Child, "child_frame_id")?;
        let translation = self.f64s("transform.translation")?;
        let rotation = self.f64s("transform.rotation")?;
        Ok(Transform {
            stamp_ns,
            parent,
            child,
            translation,
            rotation,
        })
    }
    fn finish(&self) -> Result<(), WireError> {
        match self.data.len() - self.pos {
            0 => Ok(()),
            n => Err(WireError::TrailingBytes(n)),
        }
    }
}

/// Calls `f` for each transform of a `tf/tfMessage` or `tf2_msgs/TFMessage` (same layout).
pub fn for_each_transform<'a>(
    data: &'a [u8],
    mut f: impl FnMut(&StampedTransform<'a>),
) -> Result<(), WireError> {
    transforms(data, &mut Borrowed, |_, t| f(&t))
}

/// Calls `f` for each transform of a TF message, with its frame names as `names` keeps them (and
/// `names` itself, to look them up).
pub fn transforms<'a, N: FrameNames<'a>>(
    data: &'a [u8],
    names: &mut N,
    mut f: impl FnMut(&mut N, Transform<N::Id>),
) -> Result<(), WireError> {
    let mut r = Reader { data, pos: 0 };
    let count = r.u32("transforms count")? as usize;
    let available = data.len() - r.pos;
    if count.saturating_mul(MIN_TRANSFORM_LEN) > available {
        return Err(WireError::UnexpectedEnd {
            what: "transforms",
            offset: r.pos,
            needed: count.saturating_mul(MIN_TRANSFORM_LEN),
            available,
        });
    }
    for _ in 0..count {
        let t = r.transform(names)?;
        f(names, t);
    }
    r.finish()
}

/// `geometry_msgs/TransformStamped`.
pub fn transform_stamped(data: &[u8]) -> Result<StampedTransform<'_>, WireError> {
    let mut r = Reader { data, pos: 0 };
    let t = r.transform(&mut Borrowed)?;
    r.finish().map(|()| t)
}

/// `geometry_msgs/PointStamped`.
pub fn point_stamped(data: &[u8]) -> Result<StampedPoint<'_>, WireError> {
    let mut r = Reader { data, pos: 0 };
    let (stamp_ns, frame) = r.header(&mut Borrowed)?;
    let position = r.f64s("point")?;
    r.finish().map(|()| StampedPoint {
        stamp_ns,
        frame,
        position,
    })
}

/// `geometry_msgs/PoseStamped`, keeping the position.
pub fn pose_stamped(data: &[u8]) -> Result<StampedPoint<'_>, WireError> {
    let mut r = Reader { data, pos: 0 };
    let (stamp_ns, frame) = r.header(&mut Borrowed)?;
    let position = r.f64s("pose.position")?;
    let _orientation: [f64; 4] = r.f64s("pose.orientation")?;
    r.finish().map(|()| StampedPoint {
        stamp_ns,
        frame,
        position,
    })
}

impl<'a> Reader<'a> {
    /// A `u32` count of items of at least `item_len` bytes each, checked against the bytes left.
    fn count(&mut self, item_len: usize, what: &'static str) -> Result<usize, WireError> {
        let count = self.u32(what)? as usize;
        let available = self.data.len() - self.pos;
        if count.saturating_mul(item_len) > available {
            return Err(WireError::UnexpectedEnd {
                what,
                offset: self.pos,
                needed: count.saturating_mul(item_len),
                available,
            });
        }
        Ok(count)
    }
    fn f64_array(&mut self, what: &'static str) -> Result<Vec<f64>, WireError> {
        let n = self.count(8, what)?;
        let bytes = self.take(8 * n, what)?;
        Ok(bytes
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
            .collect())
    }
}

/// `sensor_msgs/JointState`: header, `string[] name`, `float64[] position`, velocity, effort (the last two
/// are checked and skipped).
pub fn joint_state(data: &[u8]) -> Result<JointStateMessage<'_>, WireError> {
    let mut r = Reader { data, pos: 0 };
    let (stamp_ns, frame) = r.header(&mut Borrowed)?;
    let n = r.count(4, "name count")?;
    let names = (0..n)
        .map(|_| r.name(&mut Borrowed, Field::Header, "name"))
        .collect::<Result<Vec<&str>, _>>()?;
    let positions = r.f64_array("position")?;
    let _velocity = r
        .count(8, "velocity count")
        .and_then(|n| r.take(8 * n, "velocity"))?;
    let _effort = r
        .count(8, "effort count")
        .and_then(|n| r.take(8 * n, "effort"))?;
    r.finish().map(|()| JointStateMessage {
        stamp_ns,
        frame,
        names,
        positions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_joint_states_and_rejects_every_truncation() {
        let mut b = Vec::new();
        b.extend(1u32.to_le_bytes()); // seq
        b.extend(4u32.to_le_bytes());
        b.extend(7u32.to_le_bytes());
        b.extend(4u32.to_le_bytes());
        b.extend(b"base");
        b.extend(2u32.to_le_bytes());
        for name in ["j1", "joint_2"] {
            b.extend((name.len() as u32).to_le_bytes());
            b.extend(name.as_bytes());
        }
        b.extend(2u32.to_le_bytes());
        b.extend(0.5f64.to_le_bytes());
        b.extend(f64::NAN.to_le_bytes());
        b.extend(0u32.to_le_bytes());
        b.extend(1u32.to_le_bytes());
        b.extend(2.0f64.to_le_bytes());
        let m = joint_state(&b).unwrap();
        assert_eq!((m.stamp_ns, m.frame), (4_000_000_007, "base"));
        assert_eq!(m.names, ["j1", "joint_2"]);
        assert_eq!(m.positions[0], 0.5);
        assert!(m.positions[1].is_nan());
        for cut in 0..b.len() {
            assert!(joint_state(&b[..cut]).is_err(), "cut at {cut}");
        }
        assert!(point_stamped(&b).is_err());
    }

    fn tf_message(n: u32) -> Vec<u8> {
        let mut b = n.to_le_bytes().to_vec();
        for i in 0..n {
            b.extend(7u32.to_le_bytes()); // seq
            b.extend(3u32.to_le_bytes());
            b.extend(500u32.to_le_bytes());
            b.extend(18u32.to_le_bytes());
            b.extend(b"openni_depth_frame");
            b.extend(12u32.to_le_bytes());
            b.extend(b"right_hand_1");
            for x in [1.0 + i as f64, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0f64] {
                b.extend(x.to_le_bytes());
            }
        }
        b
    }

    #[test]
    fn decodes_transforms_and_rejects_every_truncation() {
        let bytes = tf_message(2);
        let mut seen = Vec::new();
        for_each_transform(&bytes, |t| {
            seen.push((
                t.stamp_ns,
                t.parent.to_owned(),
                t.child.to_owned(),
                t.translation,
            ))
        })
        .unwrap();
        assert_eq!(seen.len(), 2);
        assert_eq!(
            seen[1],
            (
                3_000_000_500,
                "openni_depth_frame".into(),
                "right_hand_1".into(),
                [2.0, 2.0, 3.0]
            )
        );
        for cut in 0..bytes.len() {
            assert!(
                for_each_transform(&bytes[..cut], |_| ()).is_err(),
                "cut at {cut}"
            );
        }
    }

    #[test]
    fn absurd_count_is_an_error_before_any_work() {
        let mut bytes = tf_message(1);
        bytes[..4].copy_from_slice(&u32::MAX.to_le_bytes());
        let mut calls = 0;
        assert!(matches!(
            for_each_transform(&bytes, |_| calls += 1),
            Err(WireError::UnexpectedEnd { .. })
        ));
        assert_eq!(calls, 0);
    }

    #[test]
    fn wrong_type_shows_as_trailing_bytes() {
        let bytes = tf_message(1);
        assert!(point_stamped(&bytes[4..]).is_err());
    }
}
