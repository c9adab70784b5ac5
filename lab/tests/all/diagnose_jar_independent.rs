//! The jar rig (wall release in the upright jar, gravity along −x) on data made by the
//! independent integrator's jar code (`independent::record_jar`: symplectic Euler at 0.2 µs,
//! its own Hertz–dashpot, Mindlin-type tangential spring with Coulomb cap, constant rolling
//! torque and drag; never the kernel's step). Two runs of 2 s, 2 ms frames, σ = 0.2 mm.
//!
//! - a mis-set rolling friction (0.030 where the lab has 0.045): `misfit`, the refitted μ_r
//!   within its 95 % interval of the truth; the same cause when the runs swap between the fit
//!   and the held-out set;
//! - a linear air drag b = 2e-3 kg/s (a ball in a viscous gas): `air_drag`, gain ≥ 0.5 (the
//!   candidate is fitted in the jar rig).

use crate::diagnose_support;
use diagnose_support::*;
use millstone_kernel::Coefficients;
use millstone_lab::diagnose::independent::{self, Drag, JarPhysics};
use millstone_lab::diagnose::{diagnose_files, synth, Experiment, Measured, Options, Report};

const BASE: Coefficients = Coefficients::CALIBRATED;

fn experiment(name: &str) -> Experiment {
    synth::wall_release_experiment(name, BASE, &[(0.0, -1.0), (0.004, 1.0)], 2.0)
}

fn run(name: &str, exp: &Experiment, meas: &Measured) -> Report {
    let dir = tmp(name);
    let (e, m) = synth::write_files(&dir, exp, meas).unwrap();
    let r = diagnose_files(&e, &m, &Options { json: Some(dir.join("report.json")), ..Options::default() }).unwrap();
    println!("{}", millstone_lab::diagnose::summary(&r));
    r
}

fn physics(rolling_friction: f64, drag: Drag) -> JarPhysics {
    JarPhysics { restitution: BASE.restitution, sliding_friction: BASE.sliding_friction, rolling_friction, drag }
}

#[test]
#[ignore = "long: a mis-set rolling friction in the jar is misfit, also with the runs swapped (two diagnoses), 390 s on the 2 cores at load 12"]
fn jar_misfit_rolling_friction_and_shuffled_split() {
    let exp = experiment("jar misfit");
    let truth = 0.030;
    let meas = independent::record_jar(&exp, &physics(truth, Drag::default()), &camera(41, 2e-3));
    let r = run("jar_misfit", &exp, &meas);
    assert_eq!(r.verdict, "discrepancy", "{}", r.evidence);
    assert_eq!(r.cause, "misfit", "{}", r.evidence);
    let (v, s) = (r.extended.parameters["rolling_friction"], r.extended.uncertainties["rolling_friction"]);
    println!("rolling friction {v:.5} ± {s:.5}, truth {truth}");
    assert!((v - truth).abs() <= 1.96 * s, "rolling friction {v} ± {s} vs {truth}");
    // The runs in the other order: the other run is held out.
    let mut swapped = exp.clone();
    swapped.runs.reverse();
    let mut meas2 = meas.clone();
    meas2.runs.reverse();
    let r2 = run("jar_misfit_swapped", &swapped, &meas2);
    assert_ne!(r.split.heldout_runs, r2.split.heldout_runs);
    assert_eq!(r2.cause, r.cause, "{}", r2.evidence);
}

#[test]
#[ignore = "long: a linear drag in the jar is air_drag, 397 s on the 2 cores at load 9"]
fn jar_air_drag() {
    let exp = experiment("jar drag");
    let meas = independent::record_jar(&exp, &physics(BASE.rolling_friction, Drag { linear_kg_s: 2e-3, quadratic_kg_m: 0.0 }), &camera(42, 2e-3));
    let r = run("jar_drag", &exp, &meas);
    assert_eq!(r.verdict, "discrepancy", "{}", r.evidence);
    assert_eq!(r.cause, "air_drag", "{}", r.evidence);
    assert!(r.gain >= 0.5, "gain {}: {}", r.gain, r.evidence);
    let c = r.candidates.iter().find(|c| c.cause == "air_drag").unwrap();
    assert!(c.heldout_rmse_m.is_some() && !c.parameters.is_empty(), "{}", c.note);
}
