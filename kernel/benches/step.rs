//! Speed of the kernel in the driven steady state: µs per step and real-time factor
//! (simulated seconds per wall second) for the three cases of the kernel issue; (a) and (b)
//! also with the jar's walls the shipped triangle mesh (`driven_step_mesh`).

mod common;
use common::{driven, CASES};
use criterion::{criterion_group, Criterion, Throughput};
use std::time::Instant;

const STEPS: u64 = 2000;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("driven_step");
    g.sample_size(20);
    g.throughput(Throughput::Elements(STEPS));
    for case in CASES.iter() {
        let mut w = driven(case);
        let dt = w.dt();
        // Our own median over batches, to print µs/step and real-time factor.
        let mut per_step: Vec<f64> = (0..15)
            .map(|_| {
                let t = Instant::now();
                w.run(STEPS).unwrap();
                t.elapsed().as_secs_f64() / STEPS as f64
            })
            .collect();
        per_step.sort_by(f64::total_cmp);
        let med = per_step[per_step.len() / 2];
        eprintln!(
            "{}: {} balls, median {:.3} µs/step, real-time factor {:.3} (open contacts {} ball-ball, {} ball-wall, {} candidate pairs)",
            case.name,
            w.balls().len,
            med * 1e6,
            dt / med,
            w.counters().open_ball_ball,
            w.counters().open_ball_wall,
            w.counters().candidate_pairs
        );
        g.bench_function(case.name, |b| b.iter(|| w.run(STEPS).unwrap()));
    }
    g.finish();

    // Cases (a) and (b) with the jar's walls the shipped 64-segment mesh (524 triangles).
    let mut g = c.benchmark_group("driven_step_mesh");
    g.sample_size(20);
    g.throughput(Throughput::Elements(STEPS));
    for case in CASES[..2].iter() {
        let mut w = common::driven_mesh(case);
        g.bench_function(case.name, |b| b.iter(|| w.run(STEPS).unwrap()));
    }
    g.finish();

    // Case (c) with a second thread from a pool (rayon): the same bits, the laws in two halves.
    let mut g = c.benchmark_group("driven_step_two_threads");
    g.sample_size(20);
    g.throughput(Throughput::Elements(STEPS));
    let case = &CASES[2];
    let mut w = driven(case);
    let mut per_step: Vec<f64> = (0..15)
        .map(|_| {
            let t = Instant::now();
            w.run_with(STEPS, &Pool).unwrap();
            t.elapsed().as_secs_f64() / STEPS as f64
        })
        .collect();
    per_step.sort_by(f64::total_cmp);
    let med = per_step[per_step.len() / 2];
    eprintln!("{} on two threads: median {:.3} µs/step, real-time factor {:.3}", case.name, med * 1e6, w.dt() / med);
    g.bench_function(case.name, |b| b.iter(|| w.run_with(STEPS, &Pool).unwrap()));
    g.finish();
}

/// The host's second thread: rayon's pool.
struct Pool;
impl millstone_kernel::Fork for Pool {
    fn join<A: FnOnce() + Send, B: FnOnce() + Send>(&self, a: A, b: B) {
        rayon::join(a, b);
    }
}

criterion_group!(benches, bench);

// Worlds of this capacity are ~10 MB values: run on a thread with room for them.
fn main() {
    std::thread::Builder::new()
        .stack_size(512 << 20)
        .spawn(|| {
            benches();
            Criterion::default().configure_from_args().final_summary();
        })
        .unwrap()
        .join()
        .unwrap();
}
