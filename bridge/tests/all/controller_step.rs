//! The closed loop's response to a target step (ignored by default: a 20 s simulated run, then
//! its replay; `cargo test --release -p millstone-bridge --test all controller_step:: --
//! --ignored --nocapture`). Bridge and controller run in a private network namespace. The
//! plant is the paper's reference charge (24 balls of 10 mm, 10 % fill, calibrated). A first
//! controller holds 8 W until it has been settled for 8 windows (`--exit-when-settled 8`); a
//! second one then asks for 12 W from that settled state: a step of +50 % in the target.
//!
//! Measured from the step (the second controller's first window), and printed: the convergence
//! time (until the rpm setpoint stays within ±2 % of its final value, and until the dissipated
//! power, from a replay of the bridge's command log in 1 s blocks, stays within ±10 % of the
//! target), the overshoot of the setpoint beyond its final value (in % of the step it made) and
//! of the power beyond the target, the number of commands. Asserted: the loop converges at least
//! [`HOLD_S`] before the end and holds the last [`HOLD_S`] within ±5 % of the target.
//!
//! The blocks and spans are as long as the plant's own noise asks. At a fixed 760 rpm (about
//! 12 W) the reference charge dissipates with a scatter of 3.1 % in 0.5 s blocks, 2.4 % in 1 s,
//! 1.8 % in 2 s and 1.4 % in 4 s (`millstone run` of `launch_configs/reference.toml` at 760 rpm,
//! 40 s driven), and the controller rests anywhere within its dead band (at least 3 %). So a
//! ±10 % band on 0.5 s blocks is crossed by the plant's noise alone in about one run in five
//! (seen: +13.7 % in one block 8.5 s after the step, the setpoint final), and ±5 % over 2 s at
//! the dead band's edge in about one run in eight. Over 1 s blocks and the last 6 s (scatter
//! about 1.1 %) the same bands are crossed by noise alone in about one run in 25 at the dead
//! band's edge and in under one in a hundred at a resting error of 2 % or less; a loop that has
//! not converged, oscillates or drifts still crosses them.

use crate::common;

use std::sync::{Arc, Mutex};

use common::*;
use millstone_bridge::engine::Sample;

const FIRST_W: f64 = 8.0;
const TARGET_W: f64 = 12.0;
const SETTLE_S: f64 = 0.2;
const DURATION_S: f64 = 20.0;
/// The span at the end that must hold the target [s].
const HOLD_S: f64 = 6.0;
const START_RPM: f64 = 600.0;

#[test]
#[ignore = "long: 20 s of closed-loop simulation with ROS 2 in a network namespace"]
fn target_step_convergence_and_overshoot() {
    let dir = scratch("controller-step");
    std::fs::write(dir.join("bridge.toml"), reference_charge_config(START_RPM, SETTLE_S, DURATION_S)).unwrap();
    let ctl = env!("CARGO_BIN_EXE_millstone-controller");
    let script = with_bridge(&format!(
        "{ctl} --target-power {FIRST_W} --exit-when-settled 8 --duration 600 > first.jsonl 2> first.err\n\
         {ctl} --target-power {TARGET_W} > controller.jsonl 2> controller.err &\nC=$!"
    ));
    let wall = std::time::Instant::now();
    let (ok, out) = in_netns(&dir, &script, 900);
    let wall_s = wall.elapsed().as_secs_f64();
    let file = |n: &str| std::fs::read_to_string(dir.join(n)).unwrap_or_default();
    let show = || format!("{out}\n--- controller:\n{}{}\n--- bridge:\n{}", file("controller.err"), file("controller.jsonl"), file("bridge.err"));
    assert!(ok, "{}", show());
    assert_eq!(file("bridge.rc").trim(), "0", "{}", show());

    // The setpoint after each window (the controller's decisions).
    let decisions: Vec<(f64, f64, Option<f64>)> = file("controller.jsonl")
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|v| {
            let d = v.get("decision")?;
            Some((d["time_end"].as_f64()?, d["rpm_setpoint"].as_f64()?, d["command"].as_f64()))
        })
        .collect();
    assert!(decisions.len() >= 10, "too few windows: {}", show());
    // The setpoint in force after each decision: its command if it sent one.
    let setpoints: Vec<(f64, f64)> = decisions.iter().map(|&(t, sp, c)| (t, c.unwrap_or(sp))).collect();
    let (t_step, start_rpm) = (decisions[0].0, decisions[0].1);
    let final_rpm = setpoints.last().unwrap().1;
    let commands = decisions.iter().filter(|d| d.2.is_some()).count();
    // In band from the decision after the last one that left the setpoint outside it.
    let rpm_settle_t = setpoints.iter().rposition(|&(_, r)| (r / final_rpm - 1.0).abs() > 0.02).map(|i| setpoints[(i + 1).min(setpoints.len() - 1)].0).unwrap_or(t_step);
    let rpm_peak = setpoints.iter().map(|s| s.1).fold(start_rpm, f64::max);
    let rpm_overshoot = (rpm_peak - final_rpm) / (final_rpm - start_rpm);

    // The dissipated power in 1 s blocks, from a replay of the command log.
    let dt = 9.5e-7;
    let block = 1.0;
    let edges: Vec<u64> = (0..).map(|k| t_step + k as f64 * block).take_while(|&t| t <= DURATION_S + 1e-9).map(|t| (t / dt).round() as u64).collect();
    let samples = Arc::new(Mutex::new(Vec::new()));
    let s2 = samples.clone();
    let (log, hash) = replay_at(&dir.join("out/commands.log"), edges.clone(), move |_, e| {
        let s = Sample::of(&mut e.world);
        s2.lock().unwrap().push((s.time_s, s.normal_damping + s.tangential_damping + s.sliding + s.rolling + s.cohesion + s.drag));
    });
    assert_eq!(format!("{hash:#018x}"), log.end.clone().unwrap().state_hash);
    let s = samples.lock().unwrap();
    let power: Vec<(f64, f64)> = s.windows(2).map(|w| (w[1].0, (w[1].1 - w[0].1) / (w[1].0 - w[0].0))).collect();
    let p_settle_t = power.iter().rposition(|&(_, p)| (p / TARGET_W - 1.0).abs() > 0.10).map(|i| power[i].0).unwrap_or(t_step);
    let first_reach = power.iter().position(|&(_, p)| p >= TARGET_W).unwrap_or(power.len());
    let p_peak = power[first_reach.min(power.len() - 1)..].iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let (e_a, e_b) = (s.iter().rev().find(|x| x.0 <= DURATION_S - HOLD_S + 1e-6).unwrap(), s.last().unwrap());
    let p_last = (e_b.1 - e_a.1) / (e_b.0 - e_a.0);

    println!("target step {FIRST_W} W ({start_rpm:.1} rpm, settled) -> {TARGET_W} W at t = {t_step:.2} s, {DURATION_S} s simulated, {wall_s:.0} s wall");
    for (t, p) in power.iter() {
        let sp = setpoints.iter().rev().find(|x| x.0 <= *t + 1e-9).map(|x| x.1).unwrap_or(start_rpm);
        println!("  t {t:5.2} s: power {p:6.2} W, setpoint {sp:7.1} rpm");
    }
    let after: Vec<f64> = power.iter().filter(|p| p.0 > t_step + block + 1e-9).map(|p| p.1).collect();
    let mean = after.iter().sum::<f64>() / after.len() as f64;
    let sd = (after.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / (after.len() - 1) as f64).sqrt();
    println!(
        "first block after the step {:.2} W ({:+.1} %); the later blocks {mean:.2} ± {sd:.2} W (mean ± sd, {} blocks)",
        power[0].1,
        100.0 * (power[0].1 / TARGET_W - 1.0),
        after.len()
    );
    println!(
        "convergence: setpoint within ±2 % of its final {final_rpm:.1} rpm from t = {rpm_settle_t:.2} s ({:.2} s after the step); \
         power within ±10 % of the target (1 s blocks) from t = {p_settle_t:.2} s ({:.2} s after the step)",
        rpm_settle_t - t_step,
        p_settle_t - t_step
    );
    println!(
        "overshoot: setpoint peak {rpm_peak:.1} rpm, {:.1} % of its step beyond the final; power peak {p_peak:.2} W after first reaching the target, {:+.1} %; \
         {commands} commands in {} windows; last {HOLD_S} s: {p_last:.3} W ({:+.2} %)",
        100.0 * rpm_overshoot,
        100.0 * (p_peak / TARGET_W - 1.0),
        decisions.len(),
        100.0 * (p_last / TARGET_W - 1.0)
    );
    assert!(rpm_settle_t <= DURATION_S - HOLD_S, "the setpoint did not settle {HOLD_S} s before the end: {rpm_settle_t} s\n{}", show());
    assert!(p_settle_t <= DURATION_S - HOLD_S, "the power did not settle within ±10 % {HOLD_S} s before the end: {p_settle_t} s\n{}", show());
    assert!((p_last / TARGET_W - 1.0).abs() <= 0.05, "last {HOLD_S} s: {p_last} W against {TARGET_W} W\n{}", show());
}
