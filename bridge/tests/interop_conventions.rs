//! The ROS 2 conventions a robotics user expects, checked by real rclpy peers (ROS 2 Kilted,
//! Fast DDS), each test in its own private network namespace, bounded in time:
//! (a) tf2 frames, JointState, the latched setpoint, /diagnostics, /rosout, one type on
//!     /clock, described and read-only parameters, a parameters file;
//! (b) two bridges in two namespaces of one domain (ROS_DOMAIN_ID), side by side, unmixed;
//! (c) a scenario too heavy for real time says so: status line, /diagnostics, /rosout.
//! Values are compared bit for bit with an independent replay of each bridge's command log.

mod common;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use common::*;
use serde_json::Value;

const DT: f64 = 9.5e-7;

fn config(body: &str) -> String {
    format!(
        r#"
[scenario]
ball_diameter_m = 0.010
ball_count = 8
coefficients = "calibrated"
rpm = 600
settle_s = 0.01
[run]
realtime = true
{body}
"#
    )
}

fn text(dir: &std::path::Path, f: &str) -> String {
    std::fs::read_to_string(dir.join(f)).unwrap_or_default()
}

/// Runs `script` in a namespace; on failure shows the bridge's and the peer's output.
fn run_netns(dir: &std::path::Path, script: &str, timeout_s: u32, logs: &[&str]) {
    let (ok, out) = in_netns(dir, script, timeout_s);
    let show = || logs.iter().map(|f| format!("--- {f}:\n{}", text(dir, f))).collect::<Vec<_>>().join("\n");
    assert!(ok, "{out}\n{}", show());
    for rc in ["peer.rc", "bridge.rc", "left.rc", "right.rc"] {
        if dir.join(rc).exists() {
            assert_eq!(text(dir, rc).trim(), "0", "{rc}\n{out}\n{}", show());
        }
    }
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn rclpy_sees_tf_joint_states_diagnostics_rosout_and_described_parameters() {
    let py = python();
    let dir = scratch("conventions");
    std::fs::write(
        dir.join("bridge.toml"),
        config("[ros.rates_hz]\ntf = 50\njoint_states = 50\ndiagnostics = 2\njar_pose = 50\n[shm]\nenabled = false\n"),
    )
    .unwrap();
    // The parameters file sets the initial rpm for this node only.
    std::fs::write(
        dir.join("params.yaml"),
        "/mill:\n  ros__parameters:\n    rpm: 900.0\n/other:\n  ros__parameters:\n    rpm: 5.0\n",
    )
    .unwrap();
    let script = format!(
        r#"
source {env}
{bridge} bridge.toml --out out --status-every 0 --ros-args --params-file params.yaml 2> bridge.err &
B=$!
(cd {interop} && timeout 100 {py} conventions_peer.py --bad-rpm 5000 --duration 3 --out {dir}/peer.json) > peer.out 2>&1
echo $? > peer.rc
kill -INT $B; wait $B; echo $? > bridge.rc
"#,
        env = peers().join("env.sh").display(),
        bridge = bridge_exe(),
        interop = interop_dir().display(),
        py = py.display(),
        dir = dir.display(),
    );
    run_netns(&dir, &script, 150, &["peer.out", "bridge.err"]);
    let peer = read_json(&dir.join("peer.json"));
    let results = read_json(&dir.join("out/results.json"));
    assert_eq!(results["ros"]["dropped_by_kernel"], 0, "the joint-state torque check needs every message");

    // /clock: one type, rosgraph_msgs/msg/Clock, from every endpoint (ours and ros2-client's reader).
    let clock = peer["clock_endpoints"].as_array().unwrap();
    assert!(clock.iter().any(|e| e["node"] == "/mill" && e["kind"] == "pub"), "{clock:?}");
    assert!(clock.iter().all(|e| e["type"] == "rosgraph_msgs/msg/Clock"), "{clock:?}");
    assert_eq!(peer["graph"]["/clock"], serde_json::json!(["rosgraph_msgs/msg/Clock"]));

    // QoS: ball_states is best effort (sensor data, the default of [ros.qos]): a sensor-data
    // reader gets it; a reliable reader is incompatible, gets nothing and is told RELIABILITY.
    assert!(peer["ball_states_sensor"].as_u64().unwrap() > 3, "{}", peer["ball_states_sensor"]);
    assert_eq!(peer["ball_states_reliable"], 0);
    let inc = peer["incompatible"].as_array().unwrap();
    assert!(!inc.is_empty() && inc.iter().all(|e| e["last_policy_kind"] == "RELIABILITY"), "{inc:?}");

    // Parameters: rpm described with its range; the scenario's are read-only and refuse a set.
    let d: HashMap<String, Value> =
        peer["describe"].as_array().unwrap().iter().map(|d| (d["name"].as_str().unwrap().to_string(), d.clone())).collect();
    assert_eq!(d["rpm"]["floating_point_range"], serde_json::json!([[0.0, 2000.0, 0.0]]));
    assert!(d["rpm"]["description"].as_str().unwrap().contains("[rpm]"), "{}", d["rpm"]);
    assert_eq!(d["rpm"]["read_only"], false);
    for name in ["dt_s", "ball_count", "scenario", "coefficients", "ball_diameter_m"] {
        assert_eq!(d[name]["read_only"], true, "{name}: {}", d[name]);
        assert!(!d[name]["description"].as_str().unwrap().is_empty(), "{name}");
    }
    assert_eq!(peer["set_dt"]["successful"], false);
    assert!(peer["set_dt"]["reason"].as_str().unwrap().contains("read-only"), "{}", peer["set_dt"]);

    // The parameters file set the initial setpoint (only its /mill section), echoed latched.
    assert_eq!(results["rpm_setpoint"], 900.0);
    assert_eq!(peer["setpoints"][0], 900.0, "{}", peer["setpoints"]);

    // The bad command: refused, counted on /diagnostics, said on /rosout (WARN).
    let rosout = peer["rosout"].as_array().unwrap();
    assert!(
        rosout.iter().any(|l| l["level"] == 30 && l["msg"].as_str().unwrap().contains("refused rpm command 5000")),
        "{rosout:?}"
    );
    let diags = peer["diagnostics"].as_array().unwrap();
    assert!(diags.len() >= 3, "{diags:?}");
    let last = &diags.last().unwrap()["values"];
    assert_eq!(last["commands_refused"], "1", "{last}");
    assert_eq!(last["balls"], "8");
    for key in ["real_time_factor", "lag_s", "ledger_residual_j", "step", "real_time_factor_last_second"] {
        let v: f64 = last[key].as_str().unwrap().parse().unwrap();
        assert!(v.is_finite(), "{key} = {v}");
    }
    let step: u64 = last["step"].as_str().unwrap().parse().unwrap();
    assert!(step > 0 && step <= results["steps"].as_u64().unwrap());
    for s in diags {
        let lag: f64 = s["values"]["lag_s"].as_str().unwrap().parse().unwrap();
        assert_eq!(s["level"] == 1, lag >= 0.1, "WARN exactly while behind by 0.1 s or more: {s}");
    }

    // tf: the static world -> orbit_centre, and orbit_centre -> jar at every stamp; composed
    // world -> jar is the jar pose. Exact values against the replay.
    let statics = peer["tf_static"].as_array().unwrap();
    assert_eq!(statics.len(), 1, "{statics:?}");
    assert_eq!((statics[0]["parent"].as_str().unwrap(), statics[0]["child"].as_str().unwrap()), ("world", "orbit_centre"));
    let tfs = peer["tf"].as_array().unwrap().clone();
    let joints = peer["joints"].as_array().unwrap().clone();
    let poses = peer["poses"].as_array().unwrap().clone();
    assert!(tfs.len() > 20 && joints.len() > 20 && poses.len() > 20);
    let stamp = |v: &Value| step_of_stamp(v["stamp_ns"].as_u64().unwrap(), DT);
    let mut steps: Vec<u64> = tfs.iter().chain(&joints).chain(&poses).map(stamp).collect();
    steps.sort_unstable();
    steps.dedup();
    let seen = Arc::new(Mutex::new(HashMap::new()));
    let s2 = seen.clone();
    let (log, hash) = replay_at(&dir.join("out/commands.log"), steps, move |s, e| {
        let w = &e.world;
        let (p, c, j, d) = (w.jar_position(), w.jar().orbit_centre, w.jar(), *w.drive());
        s2.lock().unwrap().insert(
            s,
            ([p.x, p.y, p.z], [p.x - c.x, p.y - c.y, p.z - c.z], j.phase, j.omega, d.torque_drive_z_dt, d.time),
        );
    });
    assert_eq!(format!("{hash:#018x}"), log.end.unwrap().state_hash);
    let seen = seen.lock().unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for t in &tfs {
        assert_eq!((t["parent"].as_str().unwrap(), t["child"].as_str().unwrap()), ("orbit_centre", "jar"));
        assert_eq!(f64s(&t["q"]), vec![0.0, 0.0, 0.0, 1.0], "the jar does not turn");
        assert_eq!(bits(&f64s(&t["t"])), bits(&seen[&stamp(t)].1), "tf orbit_centre -> jar at step {}", stamp(t));
    }
    let composed = peer["world_to_jar"].as_array().unwrap();
    assert_eq!(composed.len(), tfs.len());
    for t in composed {
        let want = seen[&stamp(t)].0;
        for (a, b) in f64s(&t["t"]).iter().zip(want) {
            assert!((a - b).abs() <= 1e-15, "world -> jar {a} vs jar pose {b}");
        }
    }
    for p in &poses {
        assert_eq!(p["frame_id"], "world");
        assert_eq!(bits(&f64s(&p["p"])), bits(&seen[&stamp(p)].0));
    }
    // JointState: the orbit's angle and speed at the stamp; the effort is the mean drive torque
    // since the previous message (checked across the settle reset too).
    for (k, m) in joints.iter().enumerate() {
        let (_, _, phase, omega, tz, tt) = seen[&stamp(m)];
        assert_eq!(m["name"], serde_json::json!(["orbit"]));
        assert_eq!(f64s(&m["position"]), vec![phase]);
        assert_eq!(f64s(&m["velocity"]), vec![omega]);
        if k > 0 {
            let (_, _, _, _, tz0, tt0) = seen[&stamp(&joints[k - 1])];
            let want = if tt < tt0 { tz / tt } else { (tz - tz0) / (tt - tt0) };
            assert_eq!(f64s(&m["effort"]), vec![want], "drive torque at step {}", stamp(m));
        }
    }
}

#[test]
fn two_bridges_in_two_namespaces_share_a_domain_without_mixing() {
    let py = python();
    let dir = scratch("two-bridges");
    // No domain in the file: ROS_DOMAIN_ID decides. No shared memory (one prefix per namespace
    // would do, but this test is about DDS).
    std::fs::write(dir.join("bridge.toml"), config("[ros.rates_hz]\njar_pose = 50\nclock = 50\n[shm]\nenabled = false\n"))
        .unwrap();
    std::fs::write(
        dir.join("params.yaml"),
        "/left/mill:\n  ros__parameters:\n    rpm: 600.0\n/right/mill:\n  ros__parameters:\n    rpm: 1200.0\n",
    )
    .unwrap();
    let script = format!(
        r#"
source {env}
export ROS_DOMAIN_ID=5
for s in left right; do
  {bridge} bridge.toml --out out-$s --status-every 0 --ros-args -r __ns:=/$s --params-file params.yaml 2> $s.err &
  eval "B_$s=\$!"
done
(cd {interop} && timeout 100 {py} two_bridges_peer.py --ns /left --ns /right --duration 3 --out {dir}/peer.json) > peer.out 2>&1
echo $? > peer.rc
kill -INT $B_left $B_right; wait $B_left; echo $? > left.rc; wait $B_right; echo $? > right.rc
"#,
        env = peers().join("env.sh").display(),
        bridge = bridge_exe(),
        interop = interop_dir().display(),
        py = py.display(),
        dir = dir.display(),
    );
    run_netns(&dir, &script, 150, &["peer.out", "left.err", "right.err"]);
    let peer = read_json(&dir.join("peer.json"));
    assert!(peer["root_clock"].as_array().unwrap().is_empty(), "nothing on /clock: {}", peer["root_clock"]);
    for (side, rpm) in [("left", 600.0), ("right", 1200.0)] {
        let ns = format!("/{side}");
        let results = read_json(&dir.join(format!("out-{side}/results.json")));
        assert_eq!(results["ros"]["node"], format!("{ns}/mill"));
        assert_eq!(results["ros"]["domain_id"], 5, "from ROS_DOMAIN_ID");
        assert_eq!(results["rpm_setpoint"], rpm, "the file's section for {ns}/mill");
        assert!(peer["nodes"].as_array().unwrap().iter().any(|n| *n == format!("{ns}/mill")), "{}", peer["nodes"]);
        for t in ["clock", "mill/jar_pose", "tf"] {
            assert_eq!(peer["publishers"][format!("{ns}/{t}")], serde_json::json!([format!("{ns}/mill")]), "{ns}/{t}");
        }
        // Each clock is its own bridge's: strictly increasing.
        let clock: Vec<u64> = peer["clock"][&ns].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
        assert!(clock.len() > 10, "{ns}: {} clock messages", clock.len());
        assert!(clock.windows(2).all(|w| w[0] < w[1]), "{ns}/clock is not monotonic");
        assert!(!peer["tf"][&ns].as_array().unwrap().is_empty());
        // Every pose on <ns>/mill/jar_pose is this bridge's jar at that step, bit for bit.
        let poses = peer["poses"][&ns].as_array().unwrap().clone();
        assert!(poses.len() > 10);
        let steps: Vec<u64> = poses.iter().map(|p| step_of_stamp(p["stamp_ns"].as_u64().unwrap(), DT)).collect();
        let seen = Arc::new(Mutex::new(HashMap::new()));
        let s2 = seen.clone();
        let (log, hash) = replay_at(&dir.join(format!("out-{side}/commands.log")), steps.clone(), move |s, e| {
            let p = e.world.jar_position();
            s2.lock().unwrap().insert(s, [p.x, p.y, p.z]);
        });
        assert_eq!(format!("{hash:#018x}"), log.end.unwrap().state_hash);
        let seen = seen.lock().unwrap();
        for (p, s) in poses.iter().zip(&steps) {
            let have = [p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap(), p["z"].as_f64().unwrap()];
            assert_eq!(have.map(f64::to_bits), seen[s].map(f64::to_bits), "{ns} jar pose at step {s}");
        }
    }
}

#[test]
fn a_scenario_too_heavy_for_real_time_says_so() {
    let py = python();
    let dir = scratch("too-heavy");
    // 5 mm balls at 30 % fill: about 570 balls, tens of microseconds per 0.95 us step, far
    // below real time on any machine this runs on.
    std::fs::write(
        dir.join("bridge.toml"),
        config("[ros.rates_hz]\ndiagnostics = 2\n[shm]\nenabled = false\n")
            .replace("ball_diameter_m = 0.010", "ball_diameter_m = 0.005")
            .replace("ball_count = 8", "fill_ratio = 0.3"),
    )
    .unwrap();
    let script = format!(
        r#"
source {env}
# The peer first: it is listening on /rosout when the bridge's first warning comes.
(cd {interop} && timeout 100 {py} conventions_peer.py --duration 4 --out {dir}/peer.json > {dir}/peer.out 2>&1; echo $? > {dir}/peer.rc) &
P=$!
sleep 3
{bridge} bridge.toml --out out --status-every 1 2> bridge.err &
B=$!
wait $P
kill -INT $B; wait $B; echo $? > bridge.rc
"#,
        env = peers().join("env.sh").display(),
        bridge = bridge_exe(),
        interop = interop_dir().display(),
        py = py.display(),
        dir = dir.display(),
    );
    run_netns(&dir, &script, 150, &["peer.out", "bridge.err"]);
    let peer = read_json(&dir.join("peer.json"));
    let results = read_json(&dir.join("out/results.json"));
    let err = text(&dir, "bridge.err");
    // The status line says it, and the warning too (stderr).
    assert!(err.contains("BEHIND real time"), "{err}");
    assert!(err.contains("falling behind real time"), "{err}");
    // /rosout: the warning, at WARN.
    let rosout = peer["rosout"].as_array().unwrap();
    assert!(
        rosout.iter().any(|l| l["level"] == 30 && l["msg"].as_str().unwrap().contains("falling behind real time")),
        "{rosout:?}\n{err}"
    );
    // /diagnostics: WARN, with a lag that grew and a real-time factor far below 1.
    let warn: Vec<&Value> = peer["diagnostics"].as_array().unwrap().iter().filter(|s| s["level"] == 1).collect();
    assert!(warn.len() >= 2, "{}", peer["diagnostics"]);
    let num = |s: &Value, k: &str| -> f64 { s["values"][k].as_str().unwrap().parse().unwrap() };
    let (first, last) = (warn[0], warn[warn.len() - 1]);
    assert!(num(last, "lag_s") > num(first, "lag_s") && num(last, "lag_s") > 1.0, "{first}\n{last}");
    assert!(num(last, "real_time_factor") < 0.5 && num(last, "lag_growth_s_per_s") > 0.5, "{last}");
    assert!(last["message"].as_str().unwrap().starts_with("behind real time"), "{last}");
    assert!(results["max_lag_s"].as_f64().unwrap() > 1.0 && results["real_time_factor"].as_f64().unwrap() < 0.5);
}
