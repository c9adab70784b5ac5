//! The ROS 2 conventions a robotics user expects, checked by real rclpy peers (ROS 2 Kilted,
//! Fast DDS), each test in its own private network namespace, bounded in time:
//! (a) tf2 frames, JointState, the latched setpoint, /diagnostics, /rosout, one type on
//!     /clock, described and read-only parameters, a parameters file;
//! (b) two bridges in two namespaces of one domain (ROS_DOMAIN_ID): absolute /tf, /tf_static
//!     and /clock, frames prefixed by the namespace (tf2 lookups), one /clock, a warning when
//!     another node publishes /clock;
//! (c) a scenario too heavy for real time says so: status line, /diagnostics, /rosout.
//! Values are compared bit for bit with an independent replay of each bridge's command log.

use crate::common;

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
    for rc in ["peer.rc", "bridge.rc", "m1.rc", "m2.rc"] {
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
    assert_eq!(d["rpm"]["type"], 3, "rpm is DOUBLE (rcl_interfaces/ParameterType 3): {}", d["rpm"]);
    for name in ["dt_s", "ball_count", "scenario", "coefficients", "ball_diameter_m", "jar"] {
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
fn namespaced_bridges_share_tf_and_one_clock_with_their_own_frames() {
    let py = python();
    let dir = scratch("two-bridges");
    // No domain in the file: ROS_DOMAIN_ID decides. No shared memory (this test is about DDS).
    std::fs::write(dir.join("bridge.toml"), config("[ros.rates_hz]\njar_pose = 50\nclock = 50\ntf = 50\n[shm]\nenabled = false\n"))
        .unwrap();
    std::fs::write(
        dir.join("params.yaml"),
        "/m1/mill:\n  ros__parameters:\n    rpm: 600.0\n/m2/mill:\n  ros__parameters:\n    rpm: 1200.0\n",
    )
    .unwrap();
    // m1 first; m2 once m1 publishes /clock (m1 listens CLOCK_DISCOVERY for another one
    // first), so m2 leaves /clock to m1. Then the peer adds a /clock publisher of its own.
    let script = format!(
        r#"
source {env}
export ROS_DOMAIN_ID=5
(cd {interop} && timeout 110 {py} names_peer.py --bridge /m1/mill --bridge /m2/mill --rival --duration 3 \
    --out {dir}/peer.json > {dir}/peer.out 2>&1; echo $? > {dir}/peer.rc) &
P=$!
run() {{ exec {bridge} bridge.toml --out out-$1 --status-every 0 --ros-args -r __ns:=/$1 --params-file params.yaml 2> $1.err; }}
run m1 & B_m1=$!
for i in $(seq 300); do grep -q "ROS node" m1.err && break; sleep 0.1; done
sleep {wait}
run m2 & B_m2=$!
wait $P
kill -INT $B_m1 $B_m2; wait $B_m1; echo $? > m1.rc; wait $B_m2; echo $? > m2.rc
"#,
        env = peers().join("env.sh").display(),
        bridge = bridge_exe(),
        interop = interop_dir().display(),
        py = py.display(),
        dir = dir.display(),
        wait = millstone_bridge::ros::CLOCK_DISCOVERY.as_secs_f64() + 1.5,
    );
    run_netns(&dir, &script, 170, &["peer.out", "m1.err", "m2.err"]);
    let peer = read_json(&dir.join("peer.json"));
    let g = &peer["graph"];
    // Absolute names: one /tf, /tf_static and /clock for the graph, nothing under /m1 or /m2.
    let topics: Vec<&str> = g["topics"].as_array().unwrap().iter().map(|t| t.as_str().unwrap()).collect();
    for t in ["/m1/tf", "/m2/tf", "/m1/tf_static", "/m1/clock", "/m2/clock", "/m1/diagnostics"] {
        assert!(!topics.contains(&t), "{t} in {topics:?}");
    }
    for t in ["/tf", "/tf_static"] {
        assert_eq!(g["publishers"][t], serde_json::json!(["/m1/mill", "/m2/mill"]), "{t}");
    }
    // One /clock: m1's (the first); m2 said why it leaves it.
    assert_eq!(g["publishers"]["/clock"], serde_json::json!(["/m1/mill"]), "{g}");
    let rosout = peer["rosout"].as_array().unwrap();
    let said = |bridge: &str, level: u64, text: &str| {
        rosout.iter().any(|l| l["bridge"] == bridge && l["level"] == level && l["msg"].as_str().unwrap().contains(text))
    };
    assert!(said("/m2/mill", 20, "/clock is published by /m1/mill: this bridge leaves it"), "{rosout:?}");
    let clock: Vec<u64> = peer["clock"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    assert!(clock.len() > 10, "{} clock messages", clock.len());
    assert!(clock.windows(2).all(|w| w[0] < w[1]), "/clock is not one monotonic clock");
    // The rival /clock publisher: m1 warns, naming it.
    assert_eq!(peer["graph_with_rival"]["publishers"]["/clock"], serde_json::json!(["/m1/mill", "/millstone_clock_rival"]));
    assert!(said("/m1/mill", 30, "another node publishes /clock too (/millstone_clock_rival)"), "{rosout:?}");
    assert!(!said("/m2/mill", 30, "another node publishes /clock"), "m2 publishes no clock: {rosout:?}");
    // Frames: each bridge's with its namespace as prefix; the two trees are not connected.
    assert_eq!(peer["rotations_identity"], true);
    assert!(peer["cross_lookup"].as_str().unwrap().contains("not connected"), "{}", peer["cross_lookup"]);
    for (side, rpm) in [("m1", 600.0), ("m2", 1200.0)] {
        let node = format!("/{side}/mill");
        let results = read_json(&dir.join(format!("out-{side}/results.json")));
        assert_eq!(results["ros"]["node"], node);
        assert_eq!(results["ros"]["domain_id"], 5, "from ROS_DOMAIN_ID");
        assert_eq!(results["rpm_setpoint"], rpm, "the file's section for {node}");
        let f = |n: &str| format!("{side}/{n}");
        assert_eq!(peer["tf_static"][f("orbit_centre")]["parent"], f("world"), "{}", peer["tf_static"]);
        assert_eq!(peer["tf_children"][f("jar")]["parent"], f("orbit_centre"), "{}", peer["tf_children"]);
        // tf2 lookups world -> jar through /tf and /tf_static, and the jar poses, against a
        // replay of this bridge's command log.
        let poses = peer["poses"][&node].as_array().unwrap().clone();
        let lookups = peer["lookups"][&node].as_array().unwrap().clone();
        assert!(poses.len() > 10 && lookups.len() > 10, "{node}: {} poses, {} lookups", poses.len(), lookups.len());
        let stamp = |v: &Value| step_of_stamp(v["stamp_ns"].as_u64().unwrap(), DT);
        let steps: Vec<u64> = poses.iter().chain(&lookups).map(stamp).collect();
        let seen = Arc::new(Mutex::new(HashMap::new()));
        let s2 = seen.clone();
        let (log, hash) = replay_at(&dir.join(format!("out-{side}/commands.log")), steps, move |s, e| {
            let p = e.world.jar_position();
            s2.lock().unwrap().insert(s, [p.x, p.y, p.z]);
        });
        assert_eq!(format!("{hash:#018x}"), log.end.unwrap().state_hash);
        let seen = seen.lock().unwrap();
        for p in &poses {
            assert_eq!(p["frame_id"], f("world"));
            assert_eq!(f64s(&p["p"]).iter().map(|x| x.to_bits()).collect::<Vec<_>>(), seen[&stamp(p)].map(f64::to_bits).to_vec());
        }
        for l in &lookups {
            for (a, b) in f64s(&l["t"]).iter().zip(seen[&stamp(l)]) {
                assert!((a - b).abs() <= 1e-15, "{node}: lookup {} -> {} {a} vs jar pose {b}", f("world"), f("jar"));
            }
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
