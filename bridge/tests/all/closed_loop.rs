//! The closed loop: bridge + millstone-controller over ROS 2 in a private network namespace,
//! on the domain of `ROS_DOMAIN_ID` (7) for both, with an rclpy peer on that domain recording
//! `/rosout`. The controller holds the total dissipated power at a target; the test checks, on
//! an independent replay of the bridge's command log, that the power over the last 2.5 s of
//! simulated time is within ±5 % of the target, and that the controller, started with the
//! bridge, waited for a driven, stationary window before its first command and said so.

use crate::common;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use common::*;
use millstone_bridge::engine::Sample;

const TARGET_W: f64 = 12.0;

#[test]
fn controller_holds_dissipated_power_within_5_percent() {
    let dir = scratch("closed-loop");
    // The paper's reference charge (24 balls of 10 mm, 10 % fill, calibrated): at 600 rpm it
    // dissipates about 6 W, so the controller must find the speed (about 755 rpm) itself.
    std::fs::write(dir.join("bridge.toml"), reference_charge_config(600.0, 0.2, 5.2)).unwrap();
    let ctl = env!("CARGO_BIN_EXE_millstone-controller");
    // No --domain and no domain in the file: both take ROS_DOMAIN_ID. The controller's node is
    // renamed by --ros-args, as for any ROS 2 node.
    let script = format!(
        r#"
source {env}
export ROS_DOMAIN_ID=7
(cd {interop} && timeout 200 {py} controller_peer.py --stop-file {dir}/bridge.rc --out {dir}/peer.json \
    > {dir}/peer.out 2>&1; echo $? > {dir}/peer.rc) &
P=$!
sleep 2
{bridges}
wait $P
"#,
        env = peers().join("env.sh").display(),
        interop = interop_dir().display(),
        py = python().display(),
        dir = dir.display(),
        bridges = with_bridge(&format!(
            "{ctl} --target-power {TARGET_W} --ros-args -r __node:=mill_controller > controller.jsonl 2> controller.err &\nC=$!"
        )),
    );
    let (ok, out) = in_netns(&dir, &script, 240);
    let file = |n: &str| std::fs::read_to_string(dir.join(n)).unwrap_or_default();
    let show = || {
        format!(
            "{out}\n--- controller:\n{}{}\n--- bridge:\n{}\n--- peer:\n{}",
            file("controller.err"),
            file("controller.jsonl"),
            file("bridge.err"),
            file("peer.out")
        )
    };
    assert!(ok, "{}", show());
    assert_eq!(file("bridge.rc").trim(), "0", "{}", show());
    assert_eq!(file("controller.rc").trim(), "0", "{}", show());
    assert_eq!(file("peer.rc").trim(), "0", "{}", show());
    assert!(file("controller.err").contains("node /mill_controller on domain 7, bridge /mill"), "{}", show());

    // The controller's decisions; the first that sent a command.
    let decisions: Vec<serde_json::Value> = file("controller.jsonl")
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok()?.get("decision").cloned())
        .collect();
    let first = decisions.iter().find(|d| d["command"].is_number()).unwrap_or_else(|| panic!("no command\n{}", show()));
    let (first_start, first_rpm) = (first["step_start"].as_u64().unwrap(), first["command"].as_f64().unwrap());

    let dt = 9.5e-7;
    let end = (5.2f64 / dt).round() as u64;
    let from = end - (2.5f64 / dt).round() as u64;
    let samples = Arc::new(Mutex::new(HashMap::new()));
    let s2 = samples.clone();
    let (log, hash) = replay_at(&dir.join("out/commands.log"), vec![first_start, from, end], move |s, e| {
        s2.lock().unwrap().insert(s, (Sample::of(&mut e.world), e.rpm()));
    });
    assert_eq!(format!("{hash:#018x}"), log.end.clone().unwrap().state_hash);
    // It steered (by cmd/rpm). One command may do: started before driving, it no longer
    // jumps to the rate limit and back (600 -> 900 -> 747 rpm before it waited).
    assert!(!log.commands.is_empty(), "the controller steered: {:?}", log.commands);
    assert!(log.commands.iter().all(|c| c.source == millstone_bridge::cmdlog::Source::RosTopic), "{:?}", log.commands);
    let s = samples.lock().unwrap();
    let ((a, _), (b, (_, rpm_end))) = (s[&from], s[&end]);
    let p = (b.normal_damping + b.tangential_damping + b.sliding + b.rolling + b.cohesion + b.drag
        - (a.normal_damping + a.tangential_damping + a.sliding + a.rolling + a.cohesion + a.drag))
        / (b.time_s - a.time_s);
    eprintln!(
        "closed loop: {p:.3} W over the last 2.5 s (target {TARGET_W} W), setpoint {rpm_end:.1} rpm; first command \
         {first_rpm:.1} rpm on the window from step {first_start} (t = {:.3} s)",
        first_start as f64 * dt
    );
    assert!(
        (p / TARGET_W - 1.0).abs() <= 0.05,
        "dissipated power over the last 2.5 s: {p} W, target {TARGET_W} W\n{}",
        show()
    );
    assert!((rpm_end - 600.0).abs() > 60.0, "the speed moved away from the start: {rpm_end}");

    // The first command: on a window that started with the jar driven at its setpoint (the
    // ramp over), after the settle reset, and not at the rate limit (600 x 1.5) but near the
    // speed the loop ends at.
    let (rpm_at_start, set_at_start) = s[&first_start].1;
    assert!(rpm_at_start == set_at_start && set_at_start == 600.0, "the window began at {rpm_at_start} of {set_at_start} rpm");
    assert!(first_start >= (0.2f64 / dt).round() as u64, "first command on a settling window (step {first_start})");
    assert_eq!(log.commands[0].rpm, first_rpm);
    assert!((first_rpm / rpm_end - 1.0).abs() < 0.1, "first command {first_rpm} rpm, final {rpm_end} rpm\n{}", show());

    // /rosout (an rclpy node on domain 7 from the environment): the controller said it waits,
    // then that it acts, before its first command reached the bridge.
    let peer = read_json(&dir.join("peer.json"));
    assert_eq!(peer["domain_id"], 7);
    let nodes = peer["nodes"].as_array().unwrap();
    assert!(nodes.contains(&"/mill".into()) && nodes.contains(&"/mill_controller".into()), "{nodes:?}");
    let said: Vec<&str> = peer["rosout"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|l| l["name"] == "mill_controller")
        .map(|l| l["msg"].as_str().unwrap())
        .collect();
    let wait = said.iter().position(|m| m.starts_with("waiting for a driven, stationary window before the first command"));
    let ready = said.iter().position(|m| m.starts_with("driven and stationary at 600.0 rpm"));
    assert!(wait.is_some() && ready.is_some() && wait < ready, "{said:#?}");
    assert_eq!(peer["commands"][0].as_f64(), Some(first_rpm), "{}", peer["commands"]);
}
