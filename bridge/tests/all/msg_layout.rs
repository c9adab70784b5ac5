//! Our serde structs of ROS messages must list the fields of the `.msg` files, in their order
//! (CDR has no field names: the order is the wire format). Checked against ROS 2 Kilted's own
//! interface files (from the interop venv) and against msgs/ros/millstone_msgs/msg/.

use crate::common;

use common::*;
use millstone_msgs::ros::*;

/// Field names of a .msg file, in order (constants and comments skipped).
fn msg_fields(path: &std::path::Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .map(|l| l.split('#').next().unwrap().trim())
        .filter(|l| !l.is_empty() && !l.contains('='))
        .map(|l| l.split_whitespace().nth(1).unwrap().to_string())
        .collect()
}

/// Field names of a struct as serde writes them, in order.
fn struct_fields<T: serde::Serialize>(v: &T) -> Vec<String> {
    let s = serde_json::to_string(v).unwrap();
    // Top-level keys only: walk the JSON text, tracking depth.
    let (mut depth, mut keys, mut i) = (0, Vec::new(), 0);
    let b = s.as_bytes();
    while i < b.len() {
        match b[i] {
            b'{' | b'[' => depth += 1,
            b'}' | b']' => depth -= 1,
            b'"' => {
                let end = i + 1 + s[i + 1..].find('"').unwrap();
                if depth == 1 && b[end + 1] == b':' {
                    keys.push(s[i + 1..end].to_string());
                }
                i = end;
            }
            _ => {}
        }
        i += 1;
    }
    keys
}

fn header() -> Header {
    Header { stamp: Time::ZERO, frame_id: String::new() }
}

fn transform_stamped() -> TransformStamped {
    TransformStamped { header: header(), child_frame_id: String::new(), transform: Transform::default() }
}

fn diagnostic_status() -> DiagnosticStatus {
    DiagnosticStatus { level: 0, name: String::new(), message: String::new(), hardware_id: String::new(), values: vec![] }
}

#[test]
fn ros_structs_match_the_kilted_interface_files() {
    let share = peers().join("venv/share");
    let h = header();
    let marker = Marker::new(h.clone(), "", 0, Marker::SPHERE_LIST);
    let cases: Vec<(&str, Vec<String>)> = vec![
        ("std_msgs/msg/Header.msg", struct_fields(&h)),
        ("std_msgs/msg/Float64.msg", struct_fields(&Float64 { data: 0.0 })),
        ("std_msgs/msg/ColorRGBA.msg", struct_fields(&marker.color)),
        ("geometry_msgs/msg/Point.msg", struct_fields(&Point::default())),
        ("geometry_msgs/msg/Vector3.msg", struct_fields(&Vector3::default())),
        ("geometry_msgs/msg/Quaternion.msg", struct_fields(&Quaternion::default())),
        ("geometry_msgs/msg/Pose.msg", struct_fields(&Pose::default())),
        ("geometry_msgs/msg/PoseStamped.msg", struct_fields(&PoseStamped { header: h.clone(), pose: Pose::default() })),
        ("rosgraph_msgs/msg/Clock.msg", struct_fields(&Clock { clock: Time::ZERO })),
        (
            "visualization_msgs/msg/Marker.msg",
            struct_fields(&marker).into_iter().map(|k| k.replace("r#", "")).collect(),
        ),
        ("visualization_msgs/msg/MarkerArray.msg", struct_fields(&MarkerArray { markers: vec![] })),
        ("visualization_msgs/msg/UVCoordinate.msg", struct_fields(&UVCoordinate { u: 0.0, v: 0.0 })),
        ("visualization_msgs/msg/MeshFile.msg", struct_fields(&MeshFile::default())),
        ("sensor_msgs/msg/CompressedImage.msg", struct_fields(&marker.texture)),
        ("builtin_interfaces/msg/Time.msg", struct_fields(&Time::ZERO)),
        ("geometry_msgs/msg/Transform.msg", struct_fields(&Transform::default())),
        ("geometry_msgs/msg/TransformStamped.msg", struct_fields(&transform_stamped())),
        (
            "sensor_msgs/msg/JointState.msg",
            struct_fields(&JointState {
                header: h.clone(),
                name: vec![],
                position: vec![],
                velocity: vec![],
                effort: vec![],
            }),
        ),
        ("diagnostic_msgs/msg/KeyValue.msg", struct_fields(&KeyValue { key: String::new(), value: String::new() })),
        ("diagnostic_msgs/msg/DiagnosticStatus.msg", struct_fields(&diagnostic_status())),
        ("diagnostic_msgs/msg/DiagnosticArray.msg", struct_fields(&DiagnosticArray { header: h.clone(), status: vec![] })),
        ("builtin_interfaces/msg/Duration.msg", struct_fields(&Duration::zero())),
    ];
    for (file, ours) in cases {
        assert_eq!(ours, msg_fields(&share.join(file)), "{file}");
    }
}

#[test]
fn millstone_msgs_match_their_interface_files() {
    let dir = repo().join("msgs/ros/millstone_msgs/msg");
    let w = millstone_msgs::shm::DissipationWindow::default();
    assert_eq!(struct_fields(&Dissipation::from_window(&w, "")), msg_fields(&dir.join("Dissipation.msg")));
    let b = BallStates {
        header: header(),
        step: 0,
        radius: vec![],
        position: vec![],
        velocity: vec![],
        angular_velocity: vec![],
    };
    assert_eq!(struct_fields(&b), msg_fields(&dir.join("BallStates.msg")));
}

#[test]
fn tf2_msgs_match_the_interface_file_we_build() {
    // msgs/ros/tf2_msgs is built with colcon (setup.sh); its definition is ROS 2's.
    let file = repo().join("msgs/ros/tf2_msgs/msg/TFMessage.msg");
    assert_eq!(struct_fields(&TFMessage { transforms: vec![transform_stamped()] }), msg_fields(&file));
    let built = peers().join("ws/install/tf2_msgs/share/tf2_msgs/msg/TFMessage.msg");
    assert_eq!(msg_fields(&built), msg_fields(&file), "the colcon-built tf2_msgs is ours");
}
