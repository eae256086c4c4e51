//! `visualization_msgs/msg/Marker` and `MarkerArray` (ROS 2 Humble layout): obstacles and goals in
//! replay outputs, drawn by Foxglove and by Rerun's MCAP importer.

use super::{Header, Pose, RosMessage};
use crate::cdr::{CdrError, CdrReader, CdrWriter};
use crate::msg_sep;

/// `std_msgs/msg/ColorRGBA`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ColorRgba {
    /// Red, 0 to 1.
    pub r: f32,
    /// Green, 0 to 1.
    pub g: f32,
    /// Blue, 0 to 1.
    pub b: f32,
    /// Opacity, 0 (transparent) to 1.
    pub a: f32,
}

impl ColorRgba {
    fn write(&self, w: &mut CdrWriter) {
        [self.r, self.g, self.b, self.a]
            .iter()
            .for_each(|&x| w.f32(x));
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            r: r.f32()?,
            g: r.f32()?,
            b: r.f32()?,
            a: r.f32()?,
        })
    }
}

/// Marker types (`Marker.type`).
pub mod marker_type {
    /// An arrow along the pose's x axis.
    pub const ARROW: i32 = 0;
    /// A box of size `scale`.
    pub const CUBE: i32 = 1;
    /// An ellipsoid of diameters `scale`.
    pub const SPHERE: i32 = 2;
    /// A cylinder along z, diameters `scale.x`, `scale.y`, height `scale.z`.
    pub const CYLINDER: i32 = 3;
    /// A polyline through `points`, `scale.x` wide.
    pub const LINE_STRIP: i32 = 4;
    /// A sphere of diameter `scale` at each of `points`.
    pub const SPHERE_LIST: i32 = 7;
    /// A square point of size `scale.x` × `scale.y` at each of `points`.
    pub const POINTS: i32 = 8;
    /// `text` at the pose, always facing the viewer, `scale.z` high.
    pub const TEXT_VIEW_FACING: i32 = 9;
}

/// Marker actions (`Marker.action`).
pub mod marker_action {
    /// Create or replace the marker `(ns, id)`.
    pub const ADD: i32 = 0;
    /// Remove the marker `(ns, id)`.
    pub const DELETE: i32 = 2;
    /// Remove every marker.
    pub const DELETEALL: i32 = 3;
}

/// `visualization_msgs/msg/Marker`. The texture, UV and mesh-file fields of the Humble definition
/// are written empty (cdsp never uses them); a reader skips whatever they hold.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Marker {
    /// Stamp and frame of the pose and points.
    pub header: Header,
    /// Namespace; with `id` it names the marker.
    pub ns: String,
    /// Identifier within `ns`.
    pub id: i32,
    /// What to draw, one of [`marker_type`].
    pub marker_type: i32,
    /// What to do, one of [`marker_action`].
    pub action: i32,
    /// Where the marker is, in `header.frame_id`.
    pub pose: Pose,
    /// Size along the marker's x, y, z; meaning depends on `marker_type`.
    pub scale: [f64; 3],
    /// Colour of the whole marker (used where `colors` is empty).
    pub color: ColorRgba,
    /// `builtin_interfaces/Duration` in nanoseconds; 0 = forever.
    pub lifetime_ns: u64,
    /// Whether the marker follows its frame when the frame moves after it was drawn.
    pub frame_locked: bool,
    /// Points of line strips, point and sphere lists, in the marker's frame.
    pub points: Vec<[f64; 3]>,
    /// Per-point colours, as many as `points` or none.
    pub colors: Vec<ColorRgba>,
    /// The text of a `TEXT_VIEW_FACING` marker.
    pub text: String,
    /// Mesh file of a mesh marker; cdsp writes it empty.
    pub mesh_resource: String,
    /// Whether a mesh marker uses its file's own materials.
    pub mesh_use_embedded_materials: bool,
}

/// The fields of `Marker.msg` (a macro so that both definitions can `concat!` it).
macro_rules! marker_fields {
    () => {
        concat!(
            "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\nint32 LINE_LIST=5\n",
            "int32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\n",
            "int32 TRIANGLE_LIST=11\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n",
            "std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\n",
            "geometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\nbool frame_locked\n",
            "geometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring texture_resource\n",
            "sensor_msgs/CompressedImage texture\nUVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\n",
            "MeshFile mesh_file\nbool mesh_use_embedded_materials\n",
        )
    };
}

/// The dependencies of `Marker`, each once, as rosbag2 writes them.
macro_rules! marker_dependencies {
    () => {
        concat!(
            crate::msg_dep!(header),
            crate::msg_dep!(time),
            crate::msg_dep!(pose),
            crate::msg_dep!(point),
            crate::msg_dep!(quaternion),
            crate::msg_dep!(vector3),
            msg_sep!(),
            "MSG: std_msgs/ColorRGBA\n",
            "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
            msg_sep!(),
            "MSG: builtin_interfaces/Duration\n",
            "int32 sec\nuint32 nanosec\n",
            msg_sep!(),
            "MSG: sensor_msgs/CompressedImage\n",
            "std_msgs/Header header\nstring format\nuint8[] data\n",
            msg_sep!(),
            "MSG: visualization_msgs/UVCoordinate\n",
            "float32 u\nfloat32 v\n",
            msg_sep!(),
            "MSG: visualization_msgs/MeshFile\n",
            "string filename\nuint8[] data\n",
        )
    };
}

impl Marker {
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.string(&self.ns);
        w.i32(self.id);
        w.i32(self.marker_type);
        w.i32(self.action);
        self.pose.write(w);
        self.scale.iter().for_each(|&x| w.f64(x));
        self.color.write(w);
        w.i32((self.lifetime_ns / 1_000_000_000) as i32);
        w.u32((self.lifetime_ns % 1_000_000_000) as u32);
        w.bool(self.frame_locked);
        w.seq_len(self.points.len());
        self.points
            .iter()
            .for_each(|p| p.iter().for_each(|&x| w.f64(x)));
        w.seq_len(self.colors.len());
        self.colors.iter().for_each(|c| c.write(w));
        w.string(""); // texture_resource
        Header::default().write(w); // texture.header
        w.string(""); // texture.format
        w.seq_len(0); // texture.data
        w.seq_len(0); // uv_coordinates
        w.string(&self.text);
        w.string(&self.mesh_resource);
        w.string(""); // mesh_file.filename
        w.seq_len(0); // mesh_file.data
        w.bool(self.mesh_use_embedded_materials);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        let header = Header::read(r)?;
        let ns = r.string()?;
        let (id, marker_type, action) = (r.i32()?, r.i32()?, r.i32()?);
        let pose = Pose::read(r)?;
        let scale = [r.f64()?, r.f64()?, r.f64()?];
        let color = ColorRgba::read(r)?;
        let (sec, nanosec) = (r.i32()?, r.u32()?);
        let lifetime_ns = u64::try_from(sec).unwrap_or(0) * 1_000_000_000 + nanosec as u64;
        let frame_locked = r.bool()?;
        let n = r.seq_len(24)?;
        let points = (0..n)
            .map(|_| Ok([r.f64()?, r.f64()?, r.f64()?]))
            .collect::<Result<_, CdrError>>()?;
        let n = r.seq_len(16)?;
        let colors = (0..n)
            .map(|_| ColorRgba::read(r))
            .collect::<Result<_, _>>()?;
        r.string()?; // texture_resource
        Header::read(r)?;
        r.string()?;
        let n = r.seq_len(1)?;
        (0..n).try_for_each(|_| r.u8().map(|_| ()))?;
        let n = r.seq_len(8)?;
        (0..n).try_for_each(|_| r.f32().and_then(|_| r.f32()).map(|_| ()))?;
        let text = r.string()?;
        let mesh_resource = r.string()?;
        r.string()?;
        let n = r.seq_len(1)?;
        (0..n).try_for_each(|_| r.u8().map(|_| ()))?;
        let mesh_use_embedded_materials = r.bool()?;
        Ok(Self {
            header,
            ns,
            id,
            marker_type,
            action,
            pose,
            scale,
            color,
            lifetime_ns,
            frame_locked,
            points,
            colors,
            text,
            mesh_resource,
            mesh_use_embedded_materials,
        })
    }
}

impl RosMessage for Marker {
    const TYPE_NAME: &'static str = "visualization_msgs/msg/Marker";
    const DEFINITION: &'static str = concat!(marker_fields!(), marker_dependencies!(),);
    fn write_cdr(&self, w: &mut CdrWriter) {
        self.write(w);
    }
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Self::read(r)
    }
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MarkerArray {
    /// The markers, handled in order.
    pub markers: Vec<Marker>,
}

impl RosMessage for MarkerArray {
    const TYPE_NAME: &'static str = "visualization_msgs/msg/MarkerArray";
    const DEFINITION: &'static str = concat!(
        "Marker[] markers\n",
        msg_sep!(),
        "MSG: visualization_msgs/Marker\n",
        marker_fields!(),
        marker_dependencies!(),
    );
    fn write_cdr(&self, w: &mut CdrWriter) {
        w.seq_len(self.markers.len());
        self.markers.iter().for_each(|m| m.write(w));
    }
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        // A marker is well over 100 bytes (header, pose, scale, color, empty sequences).
        let n = r.seq_len(100)?;
        Ok(Self {
            markers: (0..n).map(|_| Marker::read(r)).collect::<Result<_, _>>()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> MarkerArray {
        let m = Marker {
            header: Header::new(0, "openni_depth_frame"),
            ns: "obstacles".into(),
            id: 3,
            marker_type: marker_type::SPHERE,
            pose: Pose {
                position: [0.5, 0.0, 0.1],
                orientation: [0.0, 0.0, 0.0, 1.0],
            },
            scale: [0.1, 0.1, 0.1],
            color: ColorRgba {
                r: 1.0,
                g: 0.2,
                b: 0.2,
                a: 0.6,
            },
            points: vec![[1.0, 2.0, 3.0]],
            colors: vec![ColorRgba {
                r: 0.0,
                g: 1.0,
                b: 0.0,
                a: 1.0,
            }],
            text: "cup".into(),
            ..Default::default()
        };
        MarkerArray {
            markers: vec![
                m.clone(),
                Marker {
                    id: 4,
                    points: vec![],
                    colors: vec![],
                    ..m
                },
            ],
        }
    }

    #[test]
    fn marker_array_round_trips_and_rejects_truncation() {
        let a = sample();
        let bytes = a.to_cdr();
        assert_eq!(MarkerArray::from_cdr(&bytes).unwrap(), a);
        for cut in (0..bytes.len()).step_by(3) {
            assert!(
                MarkerArray::from_cdr(&bytes[..cut]).is_err(),
                "cut at {cut}"
            );
        }
    }

    #[test]
    fn definitions_name_every_dependency_once() {
        for def in [Marker::DEFINITION, MarkerArray::DEFINITION] {
            let deps: Vec<&str> = def.lines().filter(|l| l.starts_with("MSG: ")).collect();
            let mut unique = deps.clone();
            unique.sort();
            unique.dedup();
            assert_eq!(deps.len(), unique.len(), "{def}");
        }
        // The array embeds exactly the marker's definition after its own line.
        let (first, rest) = MarkerArray::DEFINITION.split_once('\n').unwrap();
        assert_eq!(first, "Marker[] markers");
        let marker = rest
            .split_once("MSG: visualization_msgs/Marker\n")
            .unwrap()
            .1;
        assert_eq!(marker, Marker::DEFINITION);
    }
}
