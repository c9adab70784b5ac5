//! Interop against DDS peers we did not write, each test in its own private network namespace
//! (loopback only), bounded in time:
//! (a) a real ROS 2 node (rclpy, Fast DDS, ROS 2 Kilted from PyPI);
//! (b) an Eclipse Cyclone DDS peer (plain DDS, our types declared as IDL).
//! Values the peers received are compared bit for bit with an independent replay of the
//! bridge's command log.

use crate::common;

use std::sync::{Arc, Mutex};

use common::*;
use millstone_bridge::cmdlog::Source;

fn config(prefix: &str, rpm: f64) -> String {
    config_ns(prefix, rpm, "/mill", 0)
}

fn config_ns(prefix: &str, rpm: f64, ns: &str, domain: u16) -> String {
    format!(
        r#"
[scenario]
ball_diameter_m = 0.010
ball_count = 8
coefficients = "calibrated"
rpm = {rpm}
settle_s = 0.01
[run]
realtime = true
[ros]
namespace = "{ns}"
domain_id = {domain}
[ros.rates_hz]
jar_pose = 200
dissipation = 20
balls = 10
ball_states = 5
[dissipation]
window_s = 0.02
samples_per_window = 4
[shm]
service_prefix = "{prefix}"
"#
    )
}

#[test]
fn rclpy_node_sees_the_graph_receives_exact_values_and_steers_rpm() {
    let py = python();
    let dir = scratch("rclpy");
    std::fs::write(dir.join("bridge.toml"), config(&prefix("rclpy"), 600.0)).unwrap();
    let script = format!(
        r#"
source {env}
{bridge} bridge.toml --out out --status-every 0 2> bridge.err &
B=$!
(cd {interop} && timeout 170 {py} rclpy_peer.py --initial-rpm 600 --out {dir}/peer.json) > peer.out 2>&1
echo $? > peer.rc
kill -INT $B; wait $B; echo $? > bridge.rc
"#,
        bridge = bridge_exe(),
        interop = interop_dir().display(),
        py = py.display(),
        dir = dir.display(),
        env = peers().join("env.sh").display(),
    );
    let (ok, out) = in_netns(&dir, &script, 200);
    let show = || {
        format!(
            "{out}\n--- peer:\n{}\n--- bridge:\n{}",
            std::fs::read_to_string(dir.join("peer.out")).unwrap_or_default(),
            std::fs::read_to_string(dir.join("bridge.err")).unwrap_or_default()
        )
    };
    assert!(ok, "{}", show());
    assert_eq!(std::fs::read_to_string(dir.join("bridge.rc")).unwrap().trim(), "0", "bridge exit code\n{}", show());
    let peer = read_json(&dir.join("peer.json"));
    assert_eq!(std::fs::read_to_string(dir.join("peer.rc")).unwrap().trim(), "0", "{peer:#}\n{}", show());

    // The graph: our node, each topic published by it with its type, cmd/rpm subscribed.
    assert!(peer["nodes"].as_array().unwrap().iter().any(|n| n == "/mill"), "{}", peer["nodes"]);
    for (topic, ty) in [
        ("/clock", "rosgraph_msgs/msg/Clock"),
        ("/mill/jar_pose", "geometry_msgs/msg/PoseStamped"),
        ("/mill/balls", "visualization_msgs/msg/MarkerArray"),
        ("/mill/ball_states", "millstone_msgs/msg/BallStates"),
        ("/mill/dissipation", "millstone_msgs/msg/Dissipation"),
    ] {
        let pubs = peer["publishers"][topic].as_array().unwrap();
        assert!(pubs.iter().any(|p| p["node"] == "/mill" && p["type"] == ty), "{topic}: {pubs:?}");
    }
    let subs = peer["subscriptions_cmd"].as_array().unwrap();
    assert!(subs.iter().any(|p| p["node"] == "/mill" && p["type"] == "std_msgs/msg/Float64"), "{subs:?}");

    // Parameters: double and integer accepted, bad values refused with a reason.
    assert_eq!(peer["param_initial"]["double"], 600.0);
    assert_eq!(peer["set_900"]["successful"], true);
    assert_eq!(peer["set_1200"]["successful"], true);
    // Set as INTEGER 1200 (what `ros2 param set /mill rpm 1200` sends), it stays DOUBLE.
    assert_eq!(peer["param_after_integer"], serde_json::json!({"type": 3, "double": 1200.0, "integer": 0}));
    assert_eq!(peer["param_after_topic"]["double"], 700.0, "the parameter mirrors the topic command");
    for b in peer["bad_params"].as_array().unwrap() {
        assert_eq!(b["successful"], false, "{b}");
        let reason = b["reason"].as_str().unwrap();
        assert!(reason.contains("rpm"), "{b}");
    }
    assert_eq!(peer["param_after_bad"]["double"], 700.0);
    for s in peer["steps"].as_array().unwrap() {
        assert_eq!(s["ok"], true, "{s}");
    }

    // Exactly the three good commands were applied, in order; the bad ones were refused.
    let results = read_json(&dir.join("out/results.json"));
    assert_eq!(results["commands"]["applied"], 3, "{results:#}");
    assert_eq!(results["commands"]["refused"], 4, "NaN, 3000, -1, inf on cmd/rpm: {results:#}");
    assert!(dir.join("out/checkpoint.bin").exists());

    // Every pose the peer got is the kernel's jar position at that step, bit for bit.
    let poses = peer["poses"].as_array().unwrap().clone();
    assert!(poses.len() > 100, "{}", poses.len());
    let dt = 9.5e-7;
    let windows = peer["windows"].as_array().unwrap().clone();
    let states = peer["ball_states"].as_array().unwrap().clone();
    assert!(!windows.is_empty() && !states.is_empty());
    let steps: Vec<u64> = poses.iter().map(|p| step_of_stamp(p["stamp_ns"].as_u64().unwrap(), dt)).collect();
    let mut all = steps.clone();
    all.extend(windows.iter().map(|w| w["step_end"].as_u64().unwrap()));
    all.extend(states.iter().map(|b| b["step"].as_u64().unwrap()));
    let expected = Arc::new(Mutex::new(std::collections::HashMap::new()));
    let e2 = expected.clone();
    let (log, hash) = replay_at(&dir.join("out/commands.log"), all, move |s, e| {
        let p = e.world.jar_position();
        let b = e.world.balls();
        let ball0 = [
            b.position.x[0],
            b.position.y[0],
            b.position.z[0],
            b.velocity.x[0],
            b.velocity.y[0],
            b.velocity.z[0],
            b.angular_velocity.x[0],
            b.angular_velocity.y[0],
            b.angular_velocity.z[0],
            b.radius[0],
        ];
        e2.lock().unwrap().insert(s, ([p.x, p.y, p.z], ball0, e.latest_window(), e.world.time()));
    });
    let got: Vec<(f64, Source)> = log.commands.iter().map(|c| (c.rpm, c.source)).collect();
    assert_eq!(got, vec![(900.0, Source::RosParam), (1200.0, Source::RosParam), (700.0, Source::RosTopic)]);
    assert_eq!(format!("{hash:#018x}"), log.end.unwrap().state_hash, "replay reproduces the run");
    let expected = expected.lock().unwrap();
    // Dissipation windows (our message, through the colcon-built millstone_msgs): every field.
    for w in &windows {
        let s = w["step_end"].as_u64().unwrap();
        let k = expected[&s].2.expect("a window at that step");
        let ros = serde_json::to_value(millstone_msgs::ros::Dissipation::from_window(&k, "mill")).unwrap();
        for (name, v) in ros.as_object().unwrap() {
            if name != "header" {
                assert_eq!(&w[name], v, "dissipation.{name} at step {s}");
            }
        }
        assert_eq!(w["frame_id"], "world");
    }
    // Ball states: ball 0's full state at the message's step, and the stamp is that step's time.
    for b in &states {
        let s = b["step"].as_u64().unwrap();
        assert_eq!(b["n"], 8);
        assert_eq!(step_of_stamp(b["stamp_ns"].as_u64().unwrap(), dt), s);
        let f = |k: &str| -> Vec<f64> { b[k].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect() };
        let mut have = f("position0");
        have.extend(f("velocity0"));
        have.extend(f("angular_velocity0"));
        have.push(b["radius0"].as_f64().unwrap());
        assert_eq!(have, expected[&s].1.to_vec(), "ball 0 in ball_states at step {s}");
    }
    for (p, s) in poses.iter().zip(&steps) {
        let want = expected[s].0;
        let have = [p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap(), p["z"].as_f64().unwrap()];
        assert_eq!(have.map(f64::to_bits), want.map(f64::to_bits), "jar pose at step {s}");
        assert_eq!(p["frame_id"], "world");
    }
}

#[test]
fn cyclone_dds_peer_receives_exact_poses_markers_and_windows_and_sends_rpm() {
    let py = python();
    let dir = scratch("cyclone");
    // Another namespace and domain than the defaults: both must be honoured.
    std::fs::write(dir.join("bridge.toml"), config_ns(&prefix("cyclone"), 600.0, "/lab/mill", 7)).unwrap();
    let script = format!(
        r#"
{bridge} bridge.toml --out out --status-every 0 2> bridge.err &
B=$!
cd {interop}
# A first peer that crashes (kill -9) while subscribed: the bridge must go on.
{py} cyclone_peer.py --ns lab/mill --domain 7 --rpm 1000 --timeout 30 --out {dir}/crashed.json > {dir}/crashed.out 2>&1 &
K=$!
sleep 2; kill -9 $K
cd {dir}
(cd {interop} && timeout 90 {py} cyclone_peer.py --ns lab/mill --domain 7 --rpm 1000 --out {dir}/peer.json) > peer.out 2>&1
echo $? > peer.rc
kill -TERM $B; wait $B; echo $? > bridge.rc
"#,
        bridge = bridge_exe(),
        interop = interop_dir().display(),
        py = py.display(),
        dir = dir.display()
    );
    let (ok, out) = in_netns(&dir, &script, 120);
    let show = || {
        format!(
            "{out}\n--- peer:\n{}\n--- bridge:\n{}",
            std::fs::read_to_string(dir.join("peer.out")).unwrap_or_default(),
            std::fs::read_to_string(dir.join("bridge.err")).unwrap_or_default()
        )
    };
    assert!(ok, "{}", show());
    assert_eq!(std::fs::read_to_string(dir.join("peer.rc")).unwrap().trim(), "0", "{}", show());
    assert_eq!(std::fs::read_to_string(dir.join("bridge.rc")).unwrap().trim(), "0", "{}", show());
    let peer = read_json(&dir.join("peer.json"));
    let dt = 9.5e-7;

    let poses = peer["poses"].as_array().unwrap().clone();
    let balls = peer["balls"].as_array().unwrap().clone();
    let windows = peer["windows"].as_array().unwrap().clone();
    assert!(poses.len() >= 10 && balls.len() >= 2 && windows.len() >= 2);
    for b in &balls {
        let m = b["markers"].as_array().unwrap();
        assert_eq!(m.len(), 2);
        assert_eq!((m[0]["ns"].as_str().unwrap(), m[0]["type"].as_i64().unwrap()), ("jar", 5));
        assert_eq!((m[1]["ns"].as_str().unwrap(), m[1]["type"].as_i64().unwrap()), ("balls", 7));
        assert_eq!(m[1]["n_points"], 8);
        assert_eq!(m[1]["scale_x"], 0.010);
    }
    let mut steps: Vec<u64> = poses.iter().map(|p| step_of_stamp(p["stamp_ns"].as_u64().unwrap(), dt)).collect();
    steps.extend(balls.iter().map(|b| step_of_stamp(b["stamp_ns"][1].as_u64().unwrap(), dt)));
    steps.extend(windows.iter().map(|w| w["step_end"].as_u64().unwrap()));
    let seen = Arc::new(Mutex::new(std::collections::HashMap::new()));
    let s2 = seen.clone();
    let (log, hash) = replay_at(&dir.join("out/commands.log"), steps, move |s, e| {
        let p = e.world.jar_position();
        let b = e.world.balls();
        let ball0 = [b.position.x[0], b.position.y[0], b.position.z[0]];
        s2.lock().unwrap().insert(s, ([p.x, p.y, p.z], ball0, e.latest_window()));
    });
    assert!(!log.commands.is_empty() && log.commands.iter().all(|c| c.rpm == 1000.0 && c.source == Source::RosTopic));
    assert_eq!(format!("{hash:#018x}"), log.end.unwrap().state_hash);
    let seen = seen.lock().unwrap();
    for p in &poses {
        let s = step_of_stamp(p["stamp_ns"].as_u64().unwrap(), dt);
        let have = [p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap(), p["z"].as_f64().unwrap()];
        assert_eq!(have.map(f64::to_bits), seen[&s].0.map(f64::to_bits), "jar pose at step {s}");
    }
    for b in &balls {
        let s = step_of_stamp(b["stamp_ns"][1].as_u64().unwrap(), dt);
        let fp: Vec<f64> =
            b["markers"][1]["first_point"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert_eq!(fp, seen[&s].1.to_vec(), "ball 0 in the marker at step {s}");
    }
    for w in &windows {
        let s = w["step_end"].as_u64().unwrap();
        let k = seen[&s].2.expect("a window at that step");
        let ros = serde_json::to_value(millstone_msgs::ros::Dissipation::from_window(&k, "mill")).unwrap();
        for (name, v) in ros.as_object().unwrap() {
            if name != "header" {
                assert_eq!(&w[name], v, "dissipation.{name} at step {s}");
            }
        }
    }
    let results = read_json(&dir.join("out/results.json"));
    assert_eq!(results["ros"]["node"], "/lab/mill");
    let last = windows.last().unwrap();
    assert!((last["rpm"].as_f64().unwrap() - 1000.0).abs() < 1e-6, "{last}");
}
