//! `diagnose` against the speed requirements: a 6-run drop experiment (under a minute)
//! and a 2-run, 2.5 s wall-release experiment (under five minutes), each with a hidden effect so
//! that every candidate is fitted. The data are made once with the kernel; each iteration
//! reads the files and diagnoses them (candidates fitted in parallel on all cores).

use criterion::{criterion_group, criterion_main, Criterion};
use millstone_kernel::Coefficients;
use millstone_lab::diagnose::synth::{self, Camera};
use millstone_lab::diagnose::{diagnose_files, Cause, ModelSpec, Options};
use std::path::PathBuf;
use std::time::Duration;

fn files(name: &str, exp: &millstone_lab::diagnose::Experiment, truth: &ModelSpec, frame_dt_s: f64) -> (PathBuf, PathBuf) {
    let cam = Camera { frame_dt_s, seed: 5, ..Camera::default() };
    let meas = synth::record(exp, truth, &cam, None).unwrap();
    let dir = std::env::temp_dir().join(format!("millstone-bench-diagnose-{name}-{}", std::process::id()));
    synth::write_files(&dir, exp, &meas).unwrap()
}

fn bench(c: &mut Criterion) {
    let base = Coefficients::CALIBRATED;
    let drops = synth::drop_experiment("6 drops", base, &[0.05, 0.10, 0.15, 0.20, 0.25, 0.30], 0.7);
    let (de, dm) = files("drops", &drops, &ModelSpec::with(base, Cause::RestitutionVelocity, 3e-5), 1e-3);
    let wall = synth::wall_release_experiment("2 wall releases", base, &[(0.0, -1.0), (0.004, 1.0)], 2.5);
    let truth = ModelSpec::with(Coefficients { rolling_friction: 0.02, ..base }, Cause::RollingViscous, 0.3);
    let (we, wm) = files("wall", &wall, &truth, 2e-3);
    let opts = Options::default();
    let mut g = c.benchmark_group("diagnose");
    g.sample_size(10).warm_up_time(Duration::from_millis(1)).measurement_time(Duration::from_secs(1));
    g.bench_function("6-run drop experiment (0.7 s runs)", |b| b.iter(|| diagnose_files(&de, &dm, &opts).unwrap()));
    g.bench_function("2-run wall release (2.5 s runs)", |b| b.iter(|| diagnose_files(&we, &wm, &opts).unwrap()));
    g.finish();
}

// No plots: criterion's plotters backend needs a system font it cannot find here.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
