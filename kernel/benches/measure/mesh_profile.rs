//! The wall stage with the mesh wall against the analytic wall: ns per step of the wall tests
//! and the wall laws, and ns per open ball–wall contact of both together, for the bench cases in
//! their driven steady state, analytic and mesh runs interleaved (medians over rounds).
//!
//! Usage: `cargo run --release -p millstone-kernel --features measure --example mesh_profile -- [CASES] [STEPS] [ROUNDS]`
//! (CASES: any of `abc`, default `ab`; STEPS per round default 20 000; ROUNDS default 5). The
//! mesh is the shipped 64-segment stadium (`benches/common::jar_mesh`), or with
//! `MILLSTONE_BENCH_MESH=paper` the paper's 12-facet jar. Stages are timed with the wall clock
//! at each stage boundary (`StageTimer`); then the whole step, untimed inside, in rounds of
//! both worlds in turn, each the best of 10 blocks of STEPS/10 steps. With a 4th argument
//! `mesh` or `analytic` only that world runs, untimed, and prints the open wall contacts summed
//! over the steps and a checksum of the whole state after them (the same bits, the same sum):
//! the contacts to divide `tools/stage-callgrind/wall_contact.sh`'s instructions by. The
//! per-contact figures are printed as timed and less the timer's own cost in each stage
//! (measured by the program: both stages entered with nothing between them).
#[path = "../common/mod.rs"]
mod common;
use millstone_kernel::profile::{Stage, StageTimer};
use std::time::Instant;

#[derive(Default)]
struct Wall {
    tests: f64,
    laws: f64,
    current: Option<(Stage, Instant)>,
}
impl StageTimer for Wall {
    #[inline(always)]
    fn enter(&mut self, stage: Stage) {
        let now = Instant::now();
        if let Some((s, t)) = self.current.take() {
            let d = (now - t).as_secs_f64();
            match s {
                Stage::WallTests => self.tests += d,
                Stage::WallLaws => self.laws += d,
                _ => {}
            }
        }
        if matches!(stage, Stage::WallTests | Stage::WallLaws) {
            self.current = Some((stage, now));
        }
    }
    #[inline(always)]
    fn exit(&mut self) {
        self.enter(Stage::Drift);
    }
}

/// The timer's own cost [ns] in each of the two stages: both entered with nothing between,
/// the least of 20 runs of 100 000 (what a stage's time carries besides its work).
fn timer_cost() -> [f64; 2] {
    let mut best = [f64::INFINITY; 2];
    for _ in 0..20 {
        let mut t = Wall::default();
        for _ in 0..100_000 {
            t.enter(Stage::WallTests);
            t.enter(Stage::WallLaws);
            t.exit();
        }
        best = [best[0].min(t.tests * 1e4), best[1].min(t.laws * 1e4)];
    }
    best
}

/// One round: (wall tests ns/step, wall laws ns/step, open wall contacts per step, step ns).
fn round(w: &mut common::Mill, steps: u64) -> [f64; 4] {
    let mut t = Wall::default();
    let mut bw = 0u64;
    let t0 = Instant::now();
    for _ in 0..steps {
        w.step_timed(&mut t).unwrap();
        bw += w.counters().open_ball_wall;
    }
    let total = t0.elapsed().as_secs_f64();
    let s = steps as f64;
    [t.tests * 1e9 / s, t.laws * 1e9 / s, bw as f64 / s, total * 1e9 / s]
}

/// FNV-1a over the bits of the world's whole state (`visit_state`): two builds that give the
/// same checksum after the same steps from the same state computed the same bits.
fn checksum(w: &mut common::Mill) -> u64 {
    struct Fnv(u64);
    impl millstone_kernel::snapshot::StateVisitor for Fnv {
        fn f64(&mut self, x: &mut f64) {
            self.u64(&mut x.to_bits());
        }
        fn u64(&mut self, x: &mut u64) {
            for b in x.to_le_bytes() {
                self.0 = (self.0 ^ b as u64).wrapping_mul(0x100_0000_01b3);
            }
        }
    }
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    w.visit_state(&mut h).unwrap();
    h.0
}

/// Blocks per round of the whole-step timing.
const BLOCKS: u64 = 10;

/// Seconds per step of `w.run` over `steps` steps in BLOCKS blocks: the fastest block's.
fn best_block(w: &mut common::Mill, steps: u64) -> f64 {
    let block = (steps / BLOCKS).max(1);
    (0..BLOCKS)
        .map(|_| {
            let t = Instant::now();
            w.run(block).unwrap();
            t.elapsed().as_secs_f64() / block as f64
        })
        .fold(f64::INFINITY, f64::min)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    std::thread::Builder::new()
        .stack_size(512 << 20)
        .spawn(|| {
            let args: Vec<String> = std::env::args().collect();
            let which = args.get(1).cloned().unwrap_or_else(|| "ab".into());
            let steps: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20_000);
            let rounds: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(5);
            // `mesh` or `analytic` as a 4th argument: only run that world (for callgrind).
            let count_only = args.get(4).cloned();
            let clock = timer_cost();
            if count_only.is_none() {
                println!("timer: {:.1} ns in the wall tests, {:.1} in the wall laws, per step (the least of 20 runs)", clock[0], clock[1]);
            }
            for (k, case) in common::CASES.iter().enumerate() {
                let tag = ["a", "b", "c"][k];
                if !which.contains(tag) {
                    continue;
                }
                let mut a = common::driven_cached(case, tag);
                let mut m = common::driven_mesh_cached(case, tag);
                if let Some(kind) = &count_only {
                    // For callgrind: run one world, untimed (instruction counts per function).
                    let w = if kind == "mesh" { &mut m } else { &mut a };
                    let mut bw = 0u64;
                    for _ in 0..steps {
                        w.step().unwrap();
                        bw += w.counters().open_ball_wall;
                    }
                    println!(
                        "{}: {steps} steps of the {kind} world, {bw} open wall contacts summed over the steps, state checksum {:016x}",
                        case.name,
                        checksum(w)
                    );
                    continue;
                }
                let (mut ra, mut rm) = (Vec::new(), Vec::new());
                for _ in 0..rounds {
                    ra.push(round(&mut a, steps));
                    rm.push(round(&mut m, steps));
                }
                println!("\n{}: {} balls; medians of {rounds} interleaved rounds of {steps} steps", case.name, a.balls().len);
                println!("{:<9} {:>12} {:>12} {:>12} {:>16} {:>12}", "wall", "tests ns", "laws ns", "contacts", "ns/wall contact", "step ns");
                let mut per = [0.0; 2];
                for (j, (name, r)) in [("analytic", &ra), ("mesh", &rm)].into_iter().enumerate() {
                    let col = |i: usize| median(r.iter().map(|x| x[i]).collect());
                    let pc = median(r.iter().map(|x| (x[0] + x[1]) / x[2]).collect());
                    per[j] = pc;
                    println!("{:<9} {:>12.1} {:>12.1} {:>12.2} {:>16.1} {:>12.1}", name, col(0), col(1), col(2), pc, col(3));
                }
                let ratios = median(ra.iter().zip(&rm).map(|(x, y)| ((y[0] + y[1]) / y[2]) / ((x[0] + x[1]) / x[2])).collect());
                println!("mesh / analytic per wall contact (tests + laws): {:.2} (median of per-round ratios)", ratios);
                // The same less the timer's own cost in each stage (a fixed cost per step, which
                // weighs more per contact in the world with fewer contacts).
                let work = |x: &[f64; 4]| (x[0] - clock[0] + x[1] - clock[1]) / x[2];
                let (wa, wm) = (median(ra.iter().map(work).collect()), median(rm.iter().map(work).collect()));
                let ratios = median(ra.iter().zip(&rm).map(|(x, y)| work(y) / work(x)).collect());
                println!("less the timer: ns per wall contact analytic {wa:.1}, mesh {wm:.1}, mesh / analytic {ratios:.2} (median of per-round ratios)");
                // The whole step, untimed inside: per round the best of BLOCKS blocks of
                // steps / BLOCKS steps, analytic and mesh in turn.
                let (mut sa, mut sm) = (Vec::new(), Vec::new());
                for _ in 0..rounds {
                    sa.push(best_block(&mut a, steps));
                    sm.push(best_block(&mut m, steps));
                }
                let ratio = median(sa.iter().zip(&sm).map(|(x, y)| y / x).collect());
                println!(
                    "whole step, µs (median over rounds of the best of {BLOCKS} blocks of {} steps): analytic {:.3}, mesh {:.3}, mesh / analytic {:.2}",
                    steps / BLOCKS,
                    median(sa) * 1e6,
                    median(sm) * 1e6,
                    ratio
                );
            }
        })
        .unwrap()
        .join()
        .unwrap();
}
