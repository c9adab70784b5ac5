//! The closed loop: bridge + millstone-controller over ROS 2 in a private network namespace.
//! The controller holds the total dissipated power at a target; the test checks, on an
//! independent replay of the bridge's command log, that the power over the last 2.5 s of
//! simulated time is within ±5 % of the target.

mod common;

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
    let script = closed_loop_script(ctl, TARGET_W);
    let (ok, out) = in_netns(&dir, &script, 240);
    let file = |n: &str| std::fs::read_to_string(dir.join(n)).unwrap_or_default();
    let show = || {
        format!(
            "{out}\n--- controller:\n{}{}\n--- bridge:\n{}",
            file("controller.err"),
            file("controller.jsonl"),
            file("bridge.err")
        )
    };
    assert!(ok, "{}", show());
    assert_eq!(file("bridge.rc").trim(), "0", "{}", show());
    assert_eq!(file("controller.rc").trim(), "0", "{}", show());

    let dt = 9.5e-7;
    let end = (5.2f64 / dt).round() as u64;
    let from = end - (2.5f64 / dt).round() as u64;
    let samples = Arc::new(Mutex::new(Vec::new()));
    let s2 = samples.clone();
    let (log, hash) = replay_at(&dir.join("out/commands.log"), vec![from, end], move |_, e| {
        s2.lock().unwrap().push((Sample::of(&mut e.world), e.rpm().1));
    });
    assert_eq!(format!("{hash:#018x}"), log.end.clone().unwrap().state_hash);
    assert!(log.commands.len() >= 2, "the controller steered: {:?}", log.commands);
    let s = samples.lock().unwrap();
    let ((a, _), (b, rpm_end)) = (s[0], s[1]);
    let p = (b.normal_damping + b.tangential_damping + b.sliding + b.rolling + b.cohesion + b.drag
        - (a.normal_damping + a.tangential_damping + a.sliding + a.rolling + a.cohesion + a.drag))
        / (b.time_s - a.time_s);
    eprintln!("closed loop: {p:.3} W over the last 2.5 s (target {TARGET_W} W), setpoint {rpm_end:.1} rpm");
    assert!(
        (p / TARGET_W - 1.0).abs() <= 0.05,
        "dissipated power over the last 2.5 s: {p} W, target {TARGET_W} W\n{}",
        show()
    );
    assert!((rpm_end - 600.0).abs() > 60.0, "the speed moved away from the start: {rpm_end}");
}
