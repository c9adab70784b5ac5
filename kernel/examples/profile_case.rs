//! Profiling and timing aid: a driven bench case (cached in /tmp by `benches/common`), run for
//! STEPS steps; prints µs per step. For perf, callgrind and the LIGGGHTS comparison
//! (`tests/liggghts/time_both.sh`).
//!
//! Usage: `cargo run --release -p millstone-kernel --example profile_case -- CASE STEPS`
//! (CASE: a, b, c — the kernel cases — or lc, d — the LIGGGHTS set-up's other cases).
#[path = "../benches/common/mod.rs"]
mod common;
use std::time::Instant;

/// The host's second thread (THREADS=2): rayon's pool.
struct Pool;
impl millstone_kernel::Fork for Pool {
    fn join<A: FnOnce() + Send, B: FnOnce() + Send>(&self, a: A, b: B) {
        rayon::join(a, b);
    }
}

fn main() {
    std::thread::Builder::new()
        .stack_size(512 << 20)
        .spawn(|| {
            let args: Vec<String> = std::env::args().collect();
            let tag = args.get(1).map(|s| s.as_str()).unwrap_or("c");
            let steps: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20000);
            let Some(case) = common::case_by_tag(tag) else {
                eprintln!("profile_case: unknown case {tag:?} (a, b, c, lc, d)");
                std::process::exit(2);
            };
            let mut w = common::driven_cached(case, tag);
            if let Some(f) = std::env::var("SKIN").ok().and_then(|s| s.parse().ok()) {
                w.set_skin_fraction(f).unwrap();
            }
            let threads = std::env::var("THREADS").ok().and_then(|s| s.parse::<usize>().ok()).unwrap_or(1);
            let t = Instant::now();
            if threads > 1 {
                w.run_with(steps, &Pool).unwrap();
            } else {
                w.run(steps).unwrap();
            }
            let us = t.elapsed().as_secs_f64() * 1e6 / steps as f64;
            let k = w.counters();
            println!(
                "{}: {us:.3} µs/step over {steps} steps (contacts {} + {}, pairs {})",
                case.name, k.open_ball_ball, k.open_ball_wall, k.candidate_pairs
            );
        })
        .unwrap()
        .join()
        .unwrap();
}
