//! Shared by the diagnose tests: hidden-effect experiments made with the kernel, written to
//! files, diagnosed from the files alone.
#![allow(dead_code)]

use millstone_lab::diagnose::synth::{self, Camera, Gauss};
use millstone_lab::diagnose::{diagnose_files, Experiment, ModelSpec, Options, Report};
use std::path::{Path, PathBuf};

/// A fresh folder under the target dir.
pub fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("diagnose").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Uniform draw in [lo, hi) from a seed.
pub fn draw(seed: u64, lo: f64, hi: f64) -> f64 {
    let mut g = Gauss::new(seed ^ 0x9e37_79b9);
    lo + (hi - lo) * g.uniform()
}

/// The contract's camera: 1 ms frames, σ = 0.2 mm, 2 % of frames dropped; the truth is
/// simulated at the mill's time step 9.5e-7 s (diagnose picks its own).
pub fn camera(seed: u64, frame_dt_s: f64) -> Camera {
    Camera { frame_dt_s, noise_m: 2e-4, drop_fraction: 0.02, seed, sim_dt_s: 9.5e-7 }
}

/// Makes measured data of `exp` under the hidden `truth` (and `world`, an effect beyond the
/// model), writes experiment.toml and measured.csv, and diagnoses the files. Only the files
/// reach diagnose.
pub fn hidden(name: &str, exp: &Experiment, truth: &ModelSpec, cam: &Camera, world: Option<&dyn Fn(&mut Experiment)>) -> (Report, PathBuf) {
    let meas = synth::record(exp, truth, cam, world).unwrap();
    let dir = tmp(name);
    let (e, m) = synth::write_files(&dir, exp, &meas).unwrap();
    let opts = Options { json: Some(dir.join("report.json")), threads: 0, verbose: false, ..Options::default() };
    let r = diagnose_files(&e, &m, &opts).unwrap();
    println!("{}", millstone_lab::diagnose::summary(&r));
    (r, dir)
}

/// Asserts the fitted `key` is within `rel` of `truth` and within 4 of its reported σ.
pub fn assert_param(r: &Report, key: &str, truth: f64, rel: f64) {
    let got = *r.extended.parameters.get(key).unwrap_or_else(|| panic!("no fitted `{key}` in {:?}", r.extended.parameters));
    let sigma = r.extended.uncertainties[key];
    let err = (got - truth).abs();
    println!("{key}: fitted {got:.5e} ± {sigma:.2e}, truth {truth:.5e} ({:+.2} %, {:.1} σ)", 100.0 * (got / truth - 1.0), err / sigma);
    assert!(err <= rel * truth.abs(), "{key}: fitted {got} vs truth {truth}: off by more than {} %", 100.0 * rel);
    assert!(err <= 4.0 * sigma, "{key}: fitted {got} ± {sigma} vs truth {truth}: the stated uncertainty is too small");
}

pub fn drops(name: &str, baseline: millstone_kernel::Coefficients) -> Experiment {
    synth::drop_experiment(name, baseline, &[0.06, 0.12, 0.2, 0.3], 0.6)
}

/// The restitution a lab calibrates by Eq. (19), e = √(h_bounce/h_drop), from one drop from
/// height `h` under the hidden `truth` (noise-free, 20 kHz frames).
pub fn eq19_restitution(truth: &ModelSpec, h: f64) -> f64 {
    use millstone_lab::diagnose::rig::{simulate, SimSettings};
    let exp = synth::drop_experiment("eq19", truth.coefficients, &[h], 0.6);
    let times: Vec<f64> = (0..12_000).map(|i| i as f64 * 5e-5).collect();
    let s = SimSettings { dt: 9.5e-7, max_impact_speed: exp.max_impact_speed() };
    let z: Vec<f64> = simulate(&exp, truth, 0, &times, s, None, Path::new("eq19")).unwrap().at_frames.iter().map(|p| p[2]).collect();
    let r = exp.radius();
    let impact = (1..z.len() - 1).find(|&k| z[k] <= z[k - 1] && z[k] < z[k + 1]).expect("an impact");
    let apex = z[impact..].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    ((apex - r) / h).sqrt()
}
