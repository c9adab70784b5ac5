//! A/B timing of the contact stages on fixed sets of contacts: the driven state of a bench
//! case at a few instants, and each contact stage (narrow phase, ball–ball laws, wall tests,
//! wall laws, ledger pass) run REPS times on each (`World::repeat_contact_stages`). The best
//! of ROUNDS rounds per stage, ns per call and per open contact. Steadier than timing whole
//! steps on a shared machine: the work is the same in every repetition.
//!
//! Usage: `cargo run --release -p millstone-kernel --features measure --example stage_repeat -- [CASES] [REPS] [ROUNDS]`
//! (CASES: any of `abc`, default `abc`; REPS default 200; ROUNDS default 3). Best run pinned and
//! at real-time priority on a loaded machine: `chrt -f 50 taskset -c 1 …`.
#[path = "../common/mod.rs"]
mod common;
#[path = "../common/tsc.rs"]
mod tsc;
use millstone_kernel::profile::Stage;
use tsc::{ticks_per_ns, Tsc};

const STAGES: [Stage; 5] = [Stage::NarrowPhase, Stage::BallBallLaws, Stage::WallTests, Stage::WallLaws, Stage::Ledger];
/// The instants: steps run after the cached driven state.
const OFFSETS: [u64; 4] = [0, 1500, 3000, 4500];

fn main() {
    std::thread::Builder::new()
        .stack_size(512 << 20)
        .spawn(|| {
            let args: Vec<String> = std::env::args().collect();
            let which = args.get(1).cloned().unwrap_or_else(|| "abc".into());
            let reps: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
            let rounds: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3);
            let tpn = ticks_per_ns();
            for (k, case) in common::CASES.iter().enumerate() {
                let tag = ["a", "b", "c"][k];
                if !which.contains(tag) {
                    continue;
                }
                let mut best = [f64::INFINITY; STAGES.len()];
                let (mut bb, mut bw, mut pairs, mut balls) = (0u64, 0u64, 0u64, 0usize);
                for _ in 0..rounds {
                    let mut sum = [0u64; Stage::COUNT];
                    (bb, bw, pairs) = (0, 0, 0);
                    for &off in &OFFSETS {
                        let mut w = common::driven_cached(case, tag);
                        w.run(off).unwrap();
                        bb += w.counters().open_ball_ball;
                        bw += w.counters().open_ball_wall;
                        pairs += w.counters().candidate_pairs;
                        balls = w.balls().len;
                        let mut t = Tsc::default();
                        w.repeat_contact_stages(reps, &mut t).unwrap();
                        for s in STAGES {
                            sum[s as usize] += t.sum[s as usize];
                        }
                    }
                    for (b, s) in best.iter_mut().zip(STAGES) {
                        *b = b.min(sum[s as usize] as f64 / tpn / (reps as f64 * OFFSETS.len() as f64));
                    }
                }
                let per = OFFSETS.len() as f64;
                let (bb, bw, pairs) = (bb as f64 / per, bw as f64 / per, pairs as f64 / per);
                println!("\n{}: {balls} balls, {bb:.1} + {bw:.1} open contacts, {pairs:.0} candidate pairs (mean of {} instants); best of {rounds} rounds of {reps}", case.name, OFFSETS.len());
                println!("{:<16} {:>10} {:>12}", "stage", "ns/call", "ns/unit");
                for (b, s) in best.iter().zip(STAGES) {
                    let (unit, what) = match s {
                        Stage::NarrowPhase => (pairs, "pair"),
                        Stage::BallBallLaws => (bb, "contact"),
                        Stage::WallTests => (balls as f64, "ball"),
                        Stage::WallLaws => (bw, "contact"),
                        _ => (bb + bw, "contact"),
                    };
                    println!("{:<16} {:>10.1} {:>9.2} per {what}", s.name(), b, b / unit);
                }
                println!("{:<16} {:>10.1}", "sum", best.iter().sum::<f64>());
            }
        })
        .unwrap()
        .join()
        .unwrap();
}
