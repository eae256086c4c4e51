//! The ROS 2 message types cdsp reads and writes, with their `ros2msg` schema text (the message
//! definition followed by each dependency after a `====` line and `MSG: pkg/Type`, as rosbag2 writes it).
//!
//! Further types (e.g. `visualization_msgs/msg/MarkerArray`, cdsp's own `cdsp_msgs`) live in their own
//! submodules.

use crate::cdr::{CdrError, CdrReader, CdrWriter};

pub mod cdsp;
pub mod visualization;

/// A ROS 2 message that can be written to and read from CDR.
pub trait RosMessage: Sized {
    /// Full type name as rosbag2 records it, e.g. `geometry_msgs/msg/PointStamped`.
    const TYPE_NAME: &'static str;
    /// `ros2msg` schema text including dependencies.
    const DEFINITION: &'static str;
    /// Appends the message's fields to `w` (the header is already there).
    fn write_cdr(&self, w: &mut CdrWriter);
    /// Reads the message's fields from `r`, checking every length against the bytes left.
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError>;

    /// The message as a complete CDR payload, header included.
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.write_cdr(&mut w);
        w.finish()
    }
    /// Decodes a complete CDR payload (header included).
    fn from_cdr(data: &[u8]) -> Result<Self, CdrError> {
        Self::read_cdr(&mut CdrReader::new(data)?)
    }
}

/// Separator line between a definition and its dependencies in `ros2msg` schemas.
#[macro_export]
macro_rules! msg_sep {
    () => {
        "================================================================================\n"
    };
}

/// One dependency block of a `ros2msg` schema (separator, `MSG:` line, fields), written once here and
/// reused by every definition that needs it.
#[macro_export]
macro_rules! msg_dep {
    (header) => {
        concat!(
            $crate::msg_sep!(),
            "MSG: std_msgs/Header\n",
            "builtin_interfaces/Time stamp\nstring frame_id\n"
        )
    };
    (time) => {
        concat!(
            $crate::msg_sep!(),
            "MSG: builtin_interfaces/Time\n",
            "int32 sec\nuint32 nanosec\n"
        )
    };
    (point) => {
        concat!(
            $crate::msg_sep!(),
            "MSG: geometry_msgs/Point\n",
            "float64 x\nfloat64 y\nfloat64 z\n"
        )
    };
    (vector3) => {
        concat!(
            $crate::msg_sep!(),
            "MSG: geometry_msgs/Vector3\n",
            "float64 x\nfloat64 y\nfloat64 z\n"
        )
    };
    (quaternion) => {
        concat!(
            $crate::msg_sep!(),
            "MSG: geometry_msgs/Quaternion\n",
            "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
        )
    };
    (pose) => {
        concat!(
            $crate::msg_sep!(),
            "MSG: geometry_msgs/Pose\n",
            "Point position\nQuaternion orientation\n"
        )
    };
    (transform) => {
        concat!(
            $crate::msg_sep!(),
            "MSG: geometry_msgs/Transform\n",
            "Vector3 translation\nQuaternion rotation\n"
        )
    };
    (transform_stamped) => {
        concat!(
            $crate::msg_sep!(),
            "MSG: geometry_msgs/TransformStamped\n",
            "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"
        )
    };
}

/// ROS time: nanoseconds since the epoch (or since the start of a recording without wall time).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds added to `sec` (below 10⁹ as cdsp writes it).
    pub nanosec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after the epoch.
    pub fn from_nanos(ns: u64) -> Self {
        Self {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
    /// Nanoseconds, or `None` for a negative time.
    pub fn nanos(&self) -> Option<u64> {
        u64::try_from(self.sec)
            .ok()
            .map(|s| s * 1_000_000_000 + self.nanosec as u64)
    }
    fn write(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            sec: r.i32()?,
            nanosec: r.u32()?,
        })
    }
}

/// `std_msgs/msg/Header`: when a sample was taken and in which frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Header {
    /// When the sample was taken.
    pub stamp: Time,
    /// The coordinate frame the message's geometry is expressed in (e.g. `openni_depth_frame`).
    pub frame_id: String,
}

impl Header {
    /// A header stamped `stamp_ns` nanoseconds after the epoch, in `frame_id`.
    pub fn new(stamp_ns: u64, frame_id: &str) -> Self {
        Self {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: frame_id.to_owned(),
        }
    }
    fn write(&self, w: &mut CdrWriter) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            stamp: Time::read(r)?,
            frame_id: r.string()?,
        })
    }
}

fn write_xyz(w: &mut CdrWriter, v: &[f64; 3]) {
    v.iter().for_each(|&x| w.f64(x));
}
fn read_xyz(r: &mut CdrReader<'_>) -> Result<[f64; 3], CdrError> {
    Ok([r.f64()?, r.f64()?, r.f64()?])
}

/// `geometry_msgs/msg/PointStamped`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointStamped {
    /// Stamp and frame of the point.
    pub header: Header,
    /// The point (x, y, z) in `header.frame_id`'s units.
    pub point: [f64; 3],
}

impl RosMessage for PointStamped {
    const TYPE_NAME: &'static str = "geometry_msgs/msg/PointStamped";
    const DEFINITION: &'static str = concat!(
        "std_msgs/Header header\ngeometry_msgs/Point point\n",
        msg_dep!(header),
        msg_dep!(time),
        msg_dep!(point),
    );
    fn write_cdr(&self, w: &mut CdrWriter) {
        self.header.write(w);
        write_xyz(w, &self.point);
    }
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            point: read_xyz(r)?,
        })
    }
}

/// `geometry_msgs/msg/Vector3Stamped`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Vector3Stamped {
    /// Stamp and frame of the vector.
    pub header: Header,
    /// The vector (x, y, z) in `header.frame_id`'s axes.
    pub vector: [f64; 3],
}

impl RosMessage for Vector3Stamped {
    const TYPE_NAME: &'static str = "geometry_msgs/msg/Vector3Stamped";
    const DEFINITION: &'static str = concat!(
        "std_msgs/Header header\ngeometry_msgs/Vector3 vector\n",
        msg_dep!(header),
        msg_dep!(time),
        msg_dep!(vector3),
    );
    fn write_cdr(&self, w: &mut CdrWriter) {
        self.header.write(w);
        write_xyz(w, &self.vector);
    }
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            vector: read_xyz(r)?,
        })
    }
}

/// `geometry_msgs/msg/Pose` (position, orientation as x, y, z, w).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position (x, y, z).
    pub position: [f64; 3],
    /// Orientation as a unit quaternion (x, y, z, w); identity by default.
    pub orientation: [f64; 4],
}

impl Default for Pose {
    fn default() -> Self {
        Self {
            position: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
        }
    }
}

impl Pose {
    pub(crate) fn write(&self, w: &mut CdrWriter) {
        write_xyz(w, &self.position);
        self.orientation.iter().for_each(|&x| w.f64(x));
    }
    pub(crate) fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            position: read_xyz(r)?,
            orientation: [r.f64()?, r.f64()?, r.f64()?, r.f64()?],
        })
    }
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PoseStamped {
    /// Stamp and frame the pose is expressed in.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

impl RosMessage for PoseStamped {
    const TYPE_NAME: &'static str = "geometry_msgs/msg/PoseStamped";
    const DEFINITION: &'static str = concat!(
        "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
        msg_dep!(header),
        msg_dep!(time),
        msg_dep!(pose),
        msg_dep!(point),
        msg_dep!(quaternion),
    );
    fn write_cdr(&self, w: &mut CdrWriter) {
        self.header.write(w);
        self.pose.write(w);
    }
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            pose: Pose::read(r)?,
        })
    }
}

/// `geometry_msgs/msg/TransformStamped`: the pose of `child_frame_id` in `header.frame_id`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TransformStamped {
    /// Stamp and the parent frame.
    pub header: Header,
    /// The frame whose pose this transform gives.
    pub child_frame_id: String,
    /// Position of the child frame's origin (x, y, z) in the parent frame.
    pub translation: [f64; 3],
    /// x, y, z, w
    pub rotation: [f64; 4],
}

impl TransformStamped {
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.string(&self.child_frame_id);
        write_xyz(w, &self.translation);
        self.rotation.iter().for_each(|&x| w.f64(x));
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            child_frame_id: r.string()?,
            translation: read_xyz(r)?,
            rotation: [r.f64()?, r.f64()?, r.f64()?, r.f64()?],
        })
    }
}

impl RosMessage for TransformStamped {
    const TYPE_NAME: &'static str = "geometry_msgs/msg/TransformStamped";
    const DEFINITION: &'static str = concat!(
        "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
        msg_dep!(header),
        msg_dep!(time),
        msg_dep!(transform),
        msg_dep!(vector3),
        msg_dep!(quaternion),
    );
    fn write_cdr(&self, w: &mut CdrWriter) {
        self.write(w);
    }
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Self::read(r)
    }
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TfMessage {
    /// The transforms, each with its own stamp.
    pub transforms: Vec<TransformStamped>,
}

impl RosMessage for TfMessage {
    const TYPE_NAME: &'static str = "tf2_msgs/msg/TFMessage";
    const DEFINITION: &'static str = concat!(
        "geometry_msgs/TransformStamped[] transforms\n",
        msg_dep!(transform_stamped),
        msg_dep!(header),
        msg_dep!(time),
        msg_dep!(transform),
        msg_dep!(vector3),
        msg_dep!(quaternion),
    );
    fn write_cdr(&self, w: &mut CdrWriter) {
        w.seq_len(self.transforms.len());
        self.transforms.iter().for_each(|t| t.write(w));
    }
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        // A transform is at least 8 (stamp) + 4 + 4 (strings) + 56 (7 doubles) bytes.
        let n = r.seq_len(72)?;
        Ok(Self {
            transforms: (0..n)
                .map(|_| TransformStamped::read(r))
                .collect::<Result<_, _>>()?,
        })
    }
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointState {
    /// Stamp and frame of the joint readings.
    pub header: Header,
    /// Joint names; `position`, `velocity`, `effort` are indexed alike (or empty).
    pub name: Vec<String>,
    /// Joint positions (rad for revolute, m for prismatic joints).
    pub position: Vec<f64>,
    /// Joint velocities (rad/s or m/s), or empty.
    pub velocity: Vec<f64>,
    /// Joint efforts (N·m or N), or empty.
    pub effort: Vec<f64>,
}

impl RosMessage for JointState {
    const TYPE_NAME: &'static str = "sensor_msgs/msg/JointState";
    const DEFINITION: &'static str = concat!(
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        msg_dep!(header),
        msg_dep!(time),
    );
    fn write_cdr(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.seq_len(self.name.len());
        self.name.iter().for_each(|n| w.string(n));
        w.f64_seq(&self.position);
        w.f64_seq(&self.velocity);
        w.f64_seq(&self.effort);
    }
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        let header = Header::read(r)?;
        let n = r.seq_len(4)?;
        let name = (0..n).map(|_| r.string()).collect::<Result<_, _>>()?;
        Ok(Self {
            header,
            name,
            position: r.f64_seq()?,
            velocity: r.f64_seq()?,
            effort: r.f64_seq()?,
        })
    }
}

/// `std_msgs/msg/String` (used for `/robot_description`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}

impl RosMessage for StringMsg {
    const TYPE_NAME: &'static str = "std_msgs/msg/String";
    const DEFINITION: &'static str = "string data\n";
    fn write_cdr(&self, w: &mut CdrWriter) {
        w.string(&self.data);
    }
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self { data: r.string()? })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_stamped_round_trips() {
        let m = PointStamped {
            header: Header::new(1_700_000_000_123_456_789, "openni_depth_frame"),
            point: [0.1, -0.2, 1.3],
        };
        assert_eq!(PointStamped::from_cdr(&m.to_cdr()).unwrap(), m);
    }

    #[test]
    fn tf_message_round_trips_and_rejects_truncation() {
        let t = TransformStamped {
            header: Header::new(5, "openni_depth_frame"),
            child_frame_id: "right_hand_1".into(),
            translation: [1.0, 2.0, 3.0],
            rotation: [0.0, 0.0, 0.0, 1.0],
        };
        let m = TfMessage {
            transforms: vec![t.clone(), t],
        };
        let bytes = m.to_cdr();
        assert_eq!(TfMessage::from_cdr(&bytes).unwrap(), m);
        for cut in 0..bytes.len() {
            assert!(TfMessage::from_cdr(&bytes[..cut]).is_err(), "cut at {cut}");
        }
    }

    #[test]
    fn definitions_name_every_dependency_once() {
        for def in [
            PointStamped::DEFINITION,
            TfMessage::DEFINITION,
            PoseStamped::DEFINITION,
            JointState::DEFINITION,
        ] {
            let deps: Vec<&str> = def.lines().filter(|l| l.starts_with("MSG: ")).collect();
            let mut unique = deps.clone();
            unique.sort();
            unique.dedup();
            assert_eq!(deps.len(), unique.len(), "{def}");
        }
    }
}
