//! What one simulation of `diagnose`'s plate rig costs: the six 0.7 s drops of the `diagnose`
//! bench (5–30 cm, the calibrated baseline), each run simulated at the frame times (1 ms) with
//! `rig::simulate`, at dt = 1.9e-6 s and its halves: steps taken (the run ends early once the
//! ball rests), ns of CPU per step (this thread's CPU time, not the wall clock), and the cost of building the world alone.
//!
//! `cargo run --release -p millstone-lab --features measure --example plate_sim_cost`

use millstone_kernel::Coefficients;
use millstone_lab::diagnose::rig::{self, SimSettings};
use millstone_lab::diagnose::{synth, ModelSpec};
use std::path::Path;

/// CPU time of this thread [s] (/proc/thread-self/schedstat: ns on the CPU), so that a loaded
/// machine does not inflate the figures; the wall clock where that is not readable.
struct Clock(std::time::Instant);
impl Clock {
    fn now() -> Clock {
        Clock(std::time::Instant::now())
    }
    fn cpu() -> Option<f64> {
        let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
        Some(s.split_whitespace().next()?.parse::<f64>().ok()? * 1e-9)
    }
    fn start() -> (Clock, Option<f64>) {
        (Clock::now(), Clock::cpu())
    }
}
fn elapsed(t: &(Clock, Option<f64>)) -> f64 {
    match (t.1, Clock::cpu()) {
        (Some(a), Some(b)) => b - a,
        _ => t.0 .0.elapsed().as_secs_f64(),
    }
}

fn main() {
    let base = Coefficients::CALIBRATED;
    let exp = synth::drop_experiment("6 drops", base, &[0.05, 0.10, 0.15, 0.20, 0.25, 0.30], 0.7);
    let model = ModelSpec::baseline(base);
    let times: Vec<f64> = (0..=700).map(|i| i as f64 * 1e-3).collect();
    let file = Path::new("bench");
    for dt in [1.9e-6, 9.5e-7, 4.75e-7] {
        let s = SimSettings::for_experiment(&exp, dt);
        let reps = 3;
        let t0 = Clock::start();
        for _ in 0..reps {
            for k in 0..exp.runs.len() {
                std::hint::black_box(rig::world(&exp, &model, &exp.runs[k], k, s, file).unwrap());
            }
        }
        let build = elapsed(&t0) / (reps * exp.runs.len()) as f64;
        let mut steps = 0u64;
        let t0 = Clock::start();
        for _ in 0..reps {
            for k in 0..exp.runs.len() {
                let tr = rig::simulate(&exp, &model, k, &times, s, None, file).unwrap();
                std::hint::black_box(&tr);
            }
        }
        let wall = elapsed(&t0) / reps as f64;
        // Steps: re-run with a counter of the simulated time (the world's own).
        for k in 0..exp.runs.len() {
            let mut w = rig::world(&exp, &model, &exp.runs[k], k, s, file).unwrap();
            let n = (0.7 / dt).round() as u64;
            let t1 = Clock::start();
            w.run(n).unwrap();
            let per = elapsed(&t1) / n as f64;
            steps += n;
            println!("  dt {dt:.3e} run {k}: {n} steps without the rest cut, {:.1} ns per step (World::run)", 1e9 * per);
        }
        println!(
            "dt {dt:.3e} s: six runs via rig::simulate {:.3} s ({:.1} ns per nominal step of {steps}); world construction {:.1} µs",
            wall,
            1e9 * wall / steps as f64,
            1e6 * build
        );
    }
}
