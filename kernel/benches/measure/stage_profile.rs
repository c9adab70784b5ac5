//! The stage profile of the step: time per step of each stage, ns per open contact and per
//! ball, for the bench cases (a), (b), (c) in their driven steady state.
//!
//! Usage: `cargo run --release -p millstone-kernel --features measure --example stage_profile -- [CASES] [STEPS]
//! [mesh] [parts]` (CASES: any of `abc`, default all; STEPS default 20 000; `mesh`: the worlds
//! with the shipped 64-segment mesh wall; `parts`: the ball–ball stage also by part, block by
//! block: gathers and kinematics, laws, histories and scatter, each part timed adding the
//! printed cost per block). The driven states are cached in
//! /tmp (see `benches/common`). Stages are timed with the CPU's time-stamp counter, calibrated
//! against the wall clock; the timer's own cost (measured with empty stages) is reported and
//! the untimed step is timed too, so the sum can be checked against it.
#[path = "../common/mod.rs"]
mod common;
#[path = "../common/tsc.rs"]
mod tsc;
use millstone_kernel::profile::{PairPart, Stage, StageTimer};
use tsc::{ticks, ticks_per_ns, Tsc};
use std::time::Instant;

fn main() {
    std::thread::Builder::new()
        .stack_size(512 << 20)
        .spawn(|| {
            let args: Vec<String> = std::env::args().collect();
            let which = args.get(1).cloned().unwrap_or_else(|| "abc".into());
            let steps: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20_000);
            let mesh = args.iter().skip(3).any(|a| a == "mesh");
            let parts = args.iter().skip(3).any(|a| a == "parts");
            let tpn = ticks_per_ns();
            // The timer's own cost: one enter + one exit with nothing between.
            let mut t = Tsc::default();
            let c0 = ticks();
            for _ in 0..100_000 {
                t.enter(Stage::Drift);
                t.exit();
            }
            let pair_ns = (ticks() - c0) as f64 / tpn / 100_000.0;
            println!("timer: {pair_ns:.1} ns per stage timed (enter+exit)");
            if parts {
                let mut t = Tsc::with_parts();
                t.enter(Stage::BallBallLaws);
                let c0 = ticks();
                for _ in 0..100_000 {
                    t.part(PairPart::Gather);
                }
                let part_ns = (ticks() - c0) as f64 / tpn / 100_000.0;
                println!("timer: {part_ns:.1} ns per part timed (3 parts per block of contacts)");
            }
            let forced = std::env::var(millstone_kernel::simd::ENV).ok();
            let path = millstone_kernel::simd::select_from_env_value(forced.as_deref()).expect("MILLSTONE_SIMD");
            println!("SIMD path {}", millstone_kernel::simd::describe(path));
            for (k, case) in common::CASES.iter().enumerate() {
                let tag = ["a", "b", "c"][k];
                if !which.contains(tag) {
                    continue;
                }
                let mut w = if mesh { common::driven_mesh_cached(case, tag) } else { common::driven_cached(case, tag) };
                // Untimed steps first, then the same number timed stage by stage (steady state).
                let t0 = Instant::now();
                w.run(steps).unwrap();
                let plain_ns = t0.elapsed().as_secs_f64() * 1e9 / steps as f64;
                let mut t = if parts { Tsc::with_parts() } else { Tsc::default() };
                let (mut bb, mut bw, mut rebuilds) = (0u64, 0u64, w.counters().neighbour_rebuilds);
                for _ in 0..steps {
                    w.step_timed(&mut t).unwrap();
                    bb += w.counters().open_ball_ball;
                    bw += w.counters().open_ball_wall;
                }
                rebuilds = w.counters().neighbour_rebuilds - rebuilds;
                let n = w.balls().len as f64;
                let (bb, bw) = (bb as f64 / steps as f64, bw as f64 / steps as f64);
                let contacts = bb + bw;
                let total: u64 = t.sum.iter().sum();
                let total_ns = total as f64 / tpn / steps as f64;
                println!(
                    "\n{}: {} balls, {:.0} + {:.0} open contacts (ball-ball + ball-wall), {} candidate pairs, {} rebuilds in {} steps",
                    case.name,
                    n,
                    bb,
                    bw,
                    w.counters().candidate_pairs,
                    rebuilds,
                    steps
                );
                println!("{:<16} {:>10} {:>7} {:>14} {:>11}", "stage", "ns/step", "share", "ns/contact", "ns/ball");
                for s in Stage::ALL {
                    let ns = t.sum[s as usize] as f64 / tpn / steps as f64;
                    println!(
                        "{:<16} {:>10.1} {:>6.1}% {:>14.2} {:>11.2}",
                        s.name(),
                        ns,
                        100.0 * ns / total_ns,
                        ns / contacts,
                        ns / n
                    );
                    if parts && s == Stage::BallBallLaws {
                        let mut rest = ns;
                        for p in PairPart::ALL {
                            let pn = t.part_sum[p as usize] as f64 / tpn / steps as f64;
                            rest -= pn;
                            println!("  {:<20} {:>8.1} {:>6.1}% {:>8.2} per ball-ball contact", p.name(), pn, 100.0 * pn / total_ns, pn / bb);
                        }
                        println!("  {:<20} {:>8.1} {:>6.1}%", "rest of the stage", rest, 100.0 * rest / total_ns);
                    }
                }
                println!("{:<16} {:>10.1} {:>6.1}% {:>14.2} {:>11.2}", "sum of stages", total_ns, 100.0, total_ns / contacts, total_ns / n);
                println!(
                    "untimed step: {:.1} ns ({:.3} µs, real-time factor {:.2}); {:.1} ns per open contact",
                    plain_ns,
                    plain_ns / 1e3,
                    w.dt() * 1e9 / plain_ns,
                    plain_ns / contacts
                );
            }
        })
        .unwrap()
        .join()
        .unwrap();
}
