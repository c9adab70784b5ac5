//! ROS 2 messages as serde structs, field for field in `.msg` order (CDR serialises fields in
//! declaration order, so the order *is* the wire format). Each struct names its `.msg`.
//!
//! `builtin_interfaces/Time` and `Duration` are ros2-client's own types.

use alloc::string::String;
use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

pub use ros2_client::builtin_interfaces::{Duration, Time};

/// A ROS package name and message name, for `MessageTypeName::new(package, name)`.
pub trait RosType {
    const PACKAGE: &'static str;
    const NAME: &'static str;
}

macro_rules! ros_type {
    ($t:ty, $pkg:literal, $name:literal) => {
        impl RosType for $t {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
        }
        impl ros2_client::Message for $t {}
    };
}

/// std_msgs/msg/Header.msg
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// std_msgs/msg/Float64.msg
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Float64 {
    pub data: f64,
}

/// std_msgs/msg/ColorRGBA.msg
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ColorRGBA {
    pub r: f32,
    pub g: f32,
    pub b: f32,
    pub a: f32,
}

/// geometry_msgs/msg/Point.msg
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// geometry_msgs/msg/Vector3.msg
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// geometry_msgs/msg/Quaternion.msg (the identity by default, as in the `.msg`)
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
}

/// geometry_msgs/msg/Pose.msg
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// geometry_msgs/msg/PoseStamped.msg
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}

/// geometry_msgs/msg/Transform.msg
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// geometry_msgs/msg/TransformStamped.msg
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}

/// tf2_msgs/msg/TFMessage.msg (on `/tf` and `/tf_static`)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    pub transforms: Vec<TransformStamped>,
}

/// sensor_msgs/msg/JointState.msg
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

/// diagnostic_msgs/msg/KeyValue.msg
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

/// diagnostic_msgs/msg/DiagnosticStatus.msg
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const STALE: u8 = 3;
}

/// diagnostic_msgs/msg/DiagnosticArray.msg
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}

/// rosgraph_msgs/msg/Clock.msg
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}

/// sensor_msgs/msg/CompressedImage.msg (a field of Marker; sent empty)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    pub header: Header,
    pub format: String,
    pub data: Vec<u8>,
}

/// visualization_msgs/msg/UVCoordinate.msg
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct UVCoordinate {
    pub u: f32,
    pub v: f32,
}

/// visualization_msgs/msg/MeshFile.msg
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    pub filename: String,
    pub data: Vec<u8>,
}

/// visualization_msgs/msg/Marker.msg (ROS 2 Jazzy/Kilted layout)
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Marker {
    pub header: Header,
    pub ns: String,
    pub id: i32,
    pub r#type: i32,
    pub action: i32,
    pub pose: Pose,
    pub scale: Vector3,
    pub color: ColorRGBA,
    pub lifetime: Duration,
    pub frame_locked: bool,
    pub points: Vec<Point>,
    pub colors: Vec<ColorRGBA>,
    pub texture_resource: String,
    pub texture: CompressedImage,
    pub uv_coordinates: Vec<UVCoordinate>,
    pub text: String,
    pub mesh_resource: String,
    pub mesh_file: MeshFile,
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    pub const ARROW: i32 = 0;
    pub const CUBE: i32 = 1;
    pub const SPHERE: i32 = 2;
    pub const CYLINDER: i32 = 3;
    pub const LINE_STRIP: i32 = 4;
    pub const LINE_LIST: i32 = 5;
    pub const CUBE_LIST: i32 = 6;
    pub const SPHERE_LIST: i32 = 7;
    pub const POINTS: i32 = 8;
    pub const ADD: i32 = 0;
    pub const DELETE: i32 = 2;
    pub const DELETEALL: i32 = 3;

    /// A marker of this type with everything else empty (identity pose, zero scale).
    pub fn new(header: Header, ns: &str, id: i32, r#type: i32) -> Marker {
        Marker {
            header: header.clone(),
            ns: ns.into(),
            id,
            r#type,
            action: Marker::ADD,
            pose: Pose::default(),
            scale: Vector3::default(),
            color: ColorRGBA { r: 1.0, g: 1.0, b: 1.0, a: 1.0 },
            lifetime: Duration::zero(),
            frame_locked: false,
            points: Vec::new(),
            colors: Vec::new(),
            texture_resource: String::new(),
            texture: CompressedImage { header, format: String::new(), data: Vec::new() },
            uv_coordinates: Vec::new(),
            text: String::new(),
            mesh_resource: String::new(),
            mesh_file: MeshFile::default(),
            mesh_use_embedded_materials: false,
        }
    }
}

/// visualization_msgs/msg/MarkerArray.msg
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MarkerArray {
    pub markers: Vec<Marker>,
}

/// millstone_msgs/msg/BallStates.msg
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BallStates {
    pub header: Header,
    pub step: u64,
    pub radius: Vec<f64>,
    pub position: Vec<Point>,
    pub velocity: Vec<Vector3>,
    pub angular_velocity: Vec<Vector3>,
}

/// millstone_msgs/msg/Dissipation.msg — the fields of [`crate::shm::DissipationWindow`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dissipation {
    pub header: Header,
    pub step_start: u64,
    pub step_end: u64,
    pub time_start: f64,
    pub window: f64,
    pub collisions_ball_ball: u64,
    pub collisions_ball_wall: u64,
    pub mean_e_n: f64,
    pub mean_e_t: f64,
    pub p_n: f64,
    pub p_t: f64,
    pub collision_frequency: f64,
    pub drive_power: f64,
    pub p_normal_damping: f64,
    pub p_tangential_damping: f64,
    pub p_sliding: f64,
    pub p_rolling: f64,
    pub p_cohesion: f64,
    pub p_drag: f64,
    pub p_dissipated: f64,
    pub granular_temperature: f64,
    pub rpm: f64,
    pub rpm_setpoint: f64,
}

impl Dissipation {
    /// The ROS message of a shared-memory window (header stamped with its end time).
    pub fn from_window(w: &crate::shm::DissipationWindow, frame_id: &str) -> Dissipation {
        Dissipation {
            header: Header { stamp: sim_time(w.time_end_s), frame_id: frame_id.into() },
            step_start: w.step_start,
            step_end: w.step_end,
            time_start: w.time_start_s,
            window: w.time_end_s - w.time_start_s,
            collisions_ball_ball: w.collisions_ball_ball,
            collisions_ball_wall: w.collisions_ball_wall,
            mean_e_n: w.mean_e_n_j,
            mean_e_t: w.mean_e_t_j,
            p_n: w.p_n_w,
            p_t: w.p_t_w,
            collision_frequency: w.collision_frequency_hz,
            drive_power: w.drive_power_w,
            p_normal_damping: w.p_normal_damping_w,
            p_tangential_damping: w.p_tangential_damping_w,
            p_sliding: w.p_sliding_w,
            p_rolling: w.p_rolling_w,
            p_cohesion: w.p_cohesion_w,
            p_drag: w.p_drag_w,
            p_dissipated: w.p_dissipated_w,
            granular_temperature: w.granular_temperature_m2_s2,
            rpm: w.rpm,
            rpm_setpoint: w.rpm_setpoint,
        }
    }
}

/// Simulated time [s] as a ROS time stamp (nanoseconds, rounded).
pub fn sim_time(t_s: f64) -> Time {
    Time::from_nanos(libm_round(t_s * 1e9) as i64)
}

fn libm_round(x: f64) -> f64 {
    // no_std: f64::round needs std; x is ≥ 0 and far below 2^52 here.
    let t = x as i64 as f64;
    if x - t >= 0.5 { t + 1.0 } else { t }
}

ros_type!(Header, "std_msgs", "Header");
ros_type!(Float64, "std_msgs", "Float64");
ros_type!(ColorRGBA, "std_msgs", "ColorRGBA");
ros_type!(Point, "geometry_msgs", "Point");
ros_type!(Vector3, "geometry_msgs", "Vector3");
ros_type!(Quaternion, "geometry_msgs", "Quaternion");
ros_type!(Pose, "geometry_msgs", "Pose");
ros_type!(PoseStamped, "geometry_msgs", "PoseStamped");
ros_type!(Clock, "rosgraph_msgs", "Clock");
ros_type!(Transform, "geometry_msgs", "Transform");
ros_type!(TransformStamped, "geometry_msgs", "TransformStamped");
ros_type!(TFMessage, "tf2_msgs", "TFMessage");
ros_type!(JointState, "sensor_msgs", "JointState");
ros_type!(KeyValue, "diagnostic_msgs", "KeyValue");
ros_type!(DiagnosticStatus, "diagnostic_msgs", "DiagnosticStatus");
ros_type!(DiagnosticArray, "diagnostic_msgs", "DiagnosticArray");
ros_type!(Marker, "visualization_msgs", "Marker");
ros_type!(MarkerArray, "visualization_msgs", "MarkerArray");
ros_type!(BallStates, "millstone_msgs", "BallStates");
ros_type!(Dissipation, "millstone_msgs", "Dissipation");
