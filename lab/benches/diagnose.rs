//! `diagnose` against the speed requirements (issue 12, requirement 8): a diagnose of six
//! plate runs (six 0.7 s drops, under a minute on the 2 cores) and a 2-run, 2.5 s wall-release
//! experiment (under five minutes), each with a hidden effect so that every candidate is fitted.
//! The data are made once with the kernel; each iteration reads the files and diagnoses them
//! (candidates fitted in parallel on all cores).
//!
//! The first diagnose of each experiment (criterion's warm-up) prints where its time goes: per
//! candidate its simulations of the fit runs and its wall time (the winner's with its
//! refinement), and the total.
//!
//! `cargo bench -p millstone-lab --bench diagnose` (both); `-- six` for the six plate runs only.

use criterion::{criterion_group, criterion_main, Criterion};
use millstone_kernel::Coefficients;
use millstone_lab::diagnose::synth::{self, Camera};
use millstone_lab::diagnose::{diagnose_files, Cause, ModelSpec, Options, Report};
use std::path::PathBuf;
use std::time::Duration;

fn files(name: &str, exp: &millstone_lab::diagnose::Experiment, truth: &ModelSpec, frame_dt_s: f64) -> (PathBuf, PathBuf) {
    let cam = Camera { frame_dt_s, seed: 5, ..Camera::default() };
    let meas = synth::record(exp, truth, &cam, None).unwrap();
    let dir = std::env::temp_dir().join(format!("millstone-bench-diagnose-{name}-{}", std::process::id()));
    synth::write_files(&dir, exp, &meas).unwrap()
}

/// CPU time of this process so far (user + system) [s], from /proc/self/stat (clock ticks of
/// 1/100 s); NaN where that is not readable.
fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit_once(')').map(|(_, a)| a).unwrap_or("");
    // Fields 14 and 15 of the file (utime, stime) are the 12th and 13th after the command name
    // (the first is the state letter).
    let f: Vec<&str> = after.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(f64::NAN);
    (tick(11) + tick(12)) / 100.0
}

/// Where one diagnose spends its time.
fn profile(name: &str, r: &Report, cpu_s: f64) {
    eprintln!(
        "profile {name}: {:.1} s wall, {cpu_s:.1} s CPU on {} threads, dt {:.3e} s, cause {} (gain {:.3}); the winner's parameters at dt {:.3e} s",
        r.wall_time_s, r.numerics.threads, r.numerics.dt_s, r.cause, r.gain, r.extended.time_step_s
    );
    let mut sims = 0;
    for c in &r.candidates {
        sims += c.evaluations;
        eprintln!("  {:<22} {:>4} simulations of the fit runs, {:>6.1} s, {} starts: {}", c.cause, c.evaluations, c.wall_time_s, c.starts, c.note);
        let by: Vec<String> = c.evaluations_by_stage.iter().map(|(k, v)| format!("{k} {v}")).collect();
        eprintln!("  {:<22} by stage: {}", "", by.join(", "));
    }
    eprintln!("  {sims} simulations of the fit runs in all (dt/2 runs count twice)");
}

fn bench(c: &mut Criterion) {
    let base = Coefficients::CALIBRATED;
    let drops = synth::drop_experiment("6 drops", base, &[0.05, 0.10, 0.15, 0.20, 0.25, 0.30], 0.7);
    let (de, dm) = files("drops", &drops, &ModelSpec::with(base, Cause::RestitutionVelocity, 3e-5), 1e-3);
    let wall = synth::wall_release_experiment("2 wall releases", base, &[(0.0, -1.0), (0.004, 1.0)], 2.5);
    let truth = ModelSpec::with(Coefficients { rolling_friction: 0.02, ..base }, Cause::RollingViscous, 0.3);
    let (we, wm) = files("wall", &wall, &truth, 2e-3);
    let opts = Options::default();
    let filter: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    let wanted = |id: &str| filter.is_empty() || filter.iter().any(|f| id.contains(f.as_str()));
    let six = "six plate runs (0.7 s drops)";
    let two = "2-run wall release (2.5 s runs)";
    let mut g = c.benchmark_group("diagnose");
    // Criterion's least sample count; one iteration per sample (each is tens of seconds).
    g.sample_size(10).warm_up_time(Duration::from_millis(1)).measurement_time(Duration::from_secs(1));
    for (id, e, m) in [(six, &de, &dm), (two, &we, &wm)] {
        if !wanted(id) {
            continue;
        }
        let mut first = true;
        g.bench_function(id, |b| {
            b.iter(|| {
                let c0 = cpu_s();
                let r = diagnose_files(e, m, &opts).unwrap();
                if first {
                    profile(id, &r, cpu_s() - c0);
                    first = false;
                }
                r
            })
        });
    }
    g.finish();
}

// No plots: criterion's plotters backend needs a system font it cannot find here.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
