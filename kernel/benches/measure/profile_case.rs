//! Profiling and timing aid: a driven bench case (cached in /tmp by `benches/common`), run for
//! STEPS steps; prints µs per step. For perf, callgrind and the LIGGGHTS comparison
//! (`kernel/benches/liggghts/time_both.sh`).
//!
//! Usage: `cargo run --release -p millstone-kernel --features measure --example profile_case -- CASE STEPS`
//! (CASE: a, b, c — the kernel cases — or lc, d — the LIGGGHTS set-up's other cases).
#[path = "../common/mod.rs"]
mod common;
#[path = "../common/spin.rs"]
mod spin;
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
            let threads = std::env::var("THREADS").ok().and_then(|s| s.parse::<usize>().ok()).unwrap_or(1);
            // THREADS=2: rayon's pool; SPIN=1 with it: a spinning second thread.
            let spin = std::env::var("SPIN").is_ok_and(|v| v == "1");
            let pair = (threads > 1 && spin).then(spin::SpinPair::new);
            let reps = std::env::var("REPS").ok().and_then(|s| s.parse::<usize>().ok()).unwrap_or(1).max(1);
            let skin: Option<f64> = std::env::var("SKIN").ok().and_then(|s| s.parse().ok());
            // Blocks of 50 steps, each run `reps` times from the same state (the trajectory is
            // the same bits every time): the best of the repetitions of each block, summed, is
            // robust to other processes taking the core on a shared machine.
            let block = 50u64.min(steps.max(1));
            let n_blocks = steps.div_ceil(block) as usize;
            let mut best = vec![f64::INFINITY; n_blocks];
            let mut total = 0.0;
            let mut last = None;
            for _ in 0..reps {
                let mut w = common::driven_cached(case, tag);
                if let Some(f) = skin {
                    w.set_skin_fraction(f).unwrap();
                }
                let t = Instant::now();
                for (k, b) in best.iter_mut().enumerate() {
                    let m = block.min(steps - k as u64 * block);
                    let tb = Instant::now();
                    if let Some(p) = &pair {
                        w.run_with(m, p).unwrap();
                    } else if threads > 1 {
                        w.run_with(m, &Pool).unwrap();
                    } else {
                        w.run(m).unwrap();
                    }
                    *b = b.min(tb.elapsed().as_secs_f64());
                }
                total += t.elapsed().as_secs_f64();
                last = Some(w);
            }
            let w = last.unwrap();
            let us = total * 1e6 / (reps as u64 * steps) as f64;
            let us_best = best.iter().sum::<f64>() * 1e6 / steps as f64;
            let k = w.counters();
            println!(
                "{}: {us:.3} µs/step over {steps} steps x {reps} (best of each 50-step block: {us_best:.3}; contacts {} + {}, pairs {})",
                case.name, k.open_ball_ball, k.open_ball_wall, k.candidate_pairs
            );
        })
        .unwrap()
        .join()
        .unwrap();
}
