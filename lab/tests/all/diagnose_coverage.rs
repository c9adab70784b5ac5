//! Coverage of the stated uncertainties: over synthetic data sets with a known truth, made by
//! the independent integrator with a model-form difference (a linear contact spring: its
//! restitution is exact at every speed, its contact time differs from Hertz's), the 95 %
//! interval of the refitted restitution (1.96 × the reported σ) must cover the truth in at least
//! 85 % of them. The truth is drawn per set from [0.36, 0.46] with the lab's e at 0.3, so every
//! set is a `misfit`.
//!
//! `coverage_twenty_sets` (ignored: `-- --ignored`) is the requirement's 20 sets;
//! `coverage_small` (ignored) 6 smaller sets (two drops of 0.3 s), at least 5 covered;
//! `coverage_short` (ignored, in `.ci/run`'s long step) 4 of those, at least 3 covered.
//!
//! What the intervals hold (docs/diagnose.md, "Coverage"): the statistical σ with the
//! residuals' autocorrelation, and the kernel's own error at the fit's step — its first-order
//! mean and its dependence on where the touches fall on the step grid, measured over several
//! grids at dt and dt/2 (`fit::numerical_error`); the fit is refined at finer steps until the
//! numerical part is below the statistical one.

use crate::diagnose_support;
use diagnose_support::*;
use millstone_kernel::Coefficients;
use millstone_lab::diagnose::independent::{self, Contact, Drag, Physics};
use millstone_lab::diagnose::{diagnose_files, synth, Options};

/// (covered, sets); prints every set.
fn coverage(sets: u64, heights: &[f64], duration_s: f64) -> (usize, usize) {
    let mut covered = 0;
    for seed in 0..sets {
        let truth = draw(500 + seed, 0.36, 0.46);
        let exp = synth::drop_experiment("coverage", Coefficients { restitution: 0.3, ..Coefficients::CALIBRATED }, heights, duration_s);
        let physics = Physics { contact: Contact::Hooke { restitution: truth, v_match_m_s: 1.5 }, drag: Drag::default() };
        let meas = independent::record(&exp, &physics, &camera(600 + seed, 1e-3));
        let dir = tmp(&format!("coverage{seed}"));
        let (e, m) = synth::write_files(&dir, &exp, &meas).unwrap();
        let r = diagnose_files(&e, &m, &Options::default()).unwrap();
        let (v, s) = match (r.extended.parameters.get("restitution"), r.extended.uncertainties.get("restitution")) {
            (Some(v), Some(s)) => (*v, *s),
            _ => {
                println!("set {seed}: cause {} without a refitted restitution", r.cause);
                continue;
            }
        };
        let ok = (v - truth).abs() <= 1.96 * s;
        covered += ok as usize;
        let tau = r.candidates.iter().find(|c| c.cause == r.cause).and_then(|c| c.autocorrelation_time).unwrap_or(f64::NAN);
        let part = |m: &std::collections::BTreeMap<String, f64>| m.get("restitution").copied().unwrap_or(f64::NAN);
        println!(
            "set {seed}: cause {}, e = {v:.5} ± {s:.5} (stat {:.5}, num {:.5}, dt {:.3e} s, τ {tau:.1}), truth {truth:.5}: error {:.2} σ {}",
            r.cause,
            part(&r.extended.statistical_uncertainties),
            part(&r.extended.numerical_uncertainties),
            r.extended.time_step_s,
            (v - truth).abs() / s,
            if ok { "covered" } else { "NOT covered" }
        );
    }
    println!("covered {covered} of {sets}");
    (covered, sets as usize)
}

/// The short version: 4 sets of two 0.3 s drops (1 fit run, 1 held out each),
/// at least 3 covered. With honest 95 % intervals 3 of 4 fails with probability 1.4 %; with
/// σ_num left out (the fits at 1.9e-6 s with their σ_stat, 2026-12-17) it covers none of these
/// four (errors 2.7, 3.9, 3.9, 5.1 σ, from the logged fits). Measured 2026-12-17: 3 of 4 (set 1 at 1.98 σ), 31 s of CPU.
#[test]
#[ignore = "coverage: four sets, 147 s on the 2 cores at load 10"]
fn coverage_short() {
    let (c, n) = coverage(4, &[0.1, 0.2], 0.3);
    assert!(c >= 3, "the 95 % intervals covered the truth in {c} of {n} sets");
}

/// Six sets of `coverage_short`'s form, at least 5 covered (measured 2026-12-17 at commit
/// dc6346a: 5 of 6, 110 s on the shared 2 cores; set 1 at 2.06 σ).
#[test]
#[ignore = "coverage: six sets, about 2 min on 2 cores"]
fn coverage_small() {
    let (c, n) = coverage(6, &[0.1, 0.2], 0.3);
    assert!(c >= 5, "the 95 % intervals covered the truth in {c} of {n} sets");
}

/// The requirement: 20 sets of three drops (8, 15 and 25 cm, 0.45 s; 2 fit runs, 1 held out),
/// at least 85 % covered. Measured 2026-12-17 to its end (commit 91d75c4): 19 of 20 covered
/// (set 2 at 2.21 σ), 2 275 s wall at load 6–13.
#[test]
#[ignore = "coverage: twenty sets, about 40 min on 2 cores"]
fn coverage_twenty_sets() {
    let (c, n) = coverage(20, &[0.08, 0.15, 0.25], 0.45);
    assert!(c as f64 >= 0.85 * n as f64, "the 95 % intervals covered the truth in {c} of {n} sets");
}
