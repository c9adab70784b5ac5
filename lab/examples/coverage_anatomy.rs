//! The refitted restitution of `coverage_small`'s sets (`lab/tests/all/diagnose_coverage.rs`) taken
//! apart: each set's truth recorded by the independent code with its linear spring (as the
//! coverage sets) and with the paper's Hertz law (no model-form difference, same noise), each
//! diagnosed from the time steps given (or diagnose's own choice). Prints fitted e − truth,
//! σ_stat, σ_num and the step of the parameters.
//!
//! `cargo run --release -p millstone-lab --features measure --example coverage_anatomy [SEEDS [DTS [LAWS]]]`,
//! e.g. `-- 0,5 1.9e-6,2.375e-7 Hertz`

use millstone_kernel::Coefficients;
use millstone_lab::diagnose::independent::{self, Contact, Drag, Physics};
use millstone_lab::diagnose::synth::{self, Camera, Gauss};
use millstone_lab::diagnose::{diagnose, Options};
use std::path::Path;

fn draw(seed: u64, lo: f64, hi: f64) -> f64 {
    let mut g = Gauss::new(seed ^ 0x9e37_79b9);
    lo + (hi - lo) * g.uniform()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seeds: Vec<u64> = args.get(1).map(|s| s.split(',').map(|x| x.parse().unwrap()).collect()).unwrap_or(vec![0, 1, 2, 3]);
    let dts: Vec<Option<f64>> = args.get(2).map(|s| s.split(',').map(|x| Some(x.parse().unwrap())).collect()).unwrap_or(vec![None, Some(2.375e-7)]);
    let laws: Vec<String> = args.get(3).map(|s| s.split(',').map(String::from).collect()).unwrap_or(vec!["Hooke".into(), "Hertz".into()]);
    let heights = [0.1, 0.2];
    println!("{:<4} {:<7} {:<26} {:>9} {:>9} {:>8} {:>8} {:>9}", "set", "truth", "data / diagnose dt", "e fit", "e−truth", "σ_stat", "σ_num", "dt");
    for &seed in &seeds {
        let truth = draw(500 + seed, 0.36, 0.46);
        let exp = synth::drop_experiment("coverage", Coefficients { restitution: 0.3, ..Coefficients::CALIBRATED }, &heights, 0.3);
        let cam = Camera { frame_dt_s: 1e-3, noise_m: 2e-4, drop_fraction: 0.02, seed: 600 + seed, sim_dt_s: 9.5e-7 };
        for (name, contact) in [("Hooke", Contact::Hooke { restitution: truth, v_match_m_s: 1.5 }), ("Hertz", Contact::Hertz { restitution: truth })] {
            if !laws.iter().any(|l| l == name) {
                continue;
            }
            let meas = independent::record(&exp, &Physics { contact, drag: Drag::default() }, &cam);
            for &dt in &dts {
                let opts = Options { time_step_s: dt, ..Options::default() };
                let r = diagnose(&exp, Path::new("<anatomy>"), &meas, &opts).unwrap();
                let get = |m: &std::collections::BTreeMap<String, f64>| m.get("restitution").copied().unwrap_or(f64::NAN);
                let v = get(&r.extended.parameters);
                println!(
                    "{seed:<4} {truth:<7.4} {:<26} {v:>9.5} {:>+9.5} {:>8.5} {:>8.5} {:>9.3e}  ({})",
                    format!("{name}, dt {}", dt.map(|d| format!("from {d:.3e}")).unwrap_or("auto".into())),
                    v - truth,
                    get(&r.extended.statistical_uncertainties),
                    get(&r.extended.numerical_uncertainties),
                    r.numerics.dt_s,
                    r.cause
                );
            }
        }
    }
}
