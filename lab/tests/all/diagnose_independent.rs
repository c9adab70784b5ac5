//! `diagnose` on drop data made by an independent integrator (`diagnose::independent`, RK4
//! flights with drag and RK4 contacts in its own laws, never the kernel's step), recorded like
//! a camera (1 ms frames, σ = 0.2 mm, 2 % of frames dropped), written to files and diagnosed
//! from the files alone.
//!
//! - controls with a model-form difference (a linear spring with the same restitution and the
//!   Hertz contact time at 1.5 m/s): `consistent`, also with a third of the frames dropped;
//! - the same control with ten frames off by 20 mm and the clock 3 ms late: data issues with
//!   those frames and that offset, and still `consistent`;
//! - causes: misfit (restitution off), restitution_velocity (Thornton's plastic law), air drag
//!   (a linear drag 2000 times still air's), adhesion, lubrication: each named, gain ≥ 0.5.
//!
//! Drops from 8, 15 and 25 cm, 0.45 s each (the second is held out).

use crate::diagnose_support;
use diagnose_support::*;
use millstone_kernel::Coefficients;
use millstone_lab::diagnose::independent::{self, Contact, Drag, Physics};
use millstone_lab::diagnose::synth::{self, Camera};
use millstone_lab::diagnose::{diagnose_files, Experiment, Measured, Options, Report};

const HEIGHTS: [f64; 3] = [0.08, 0.15, 0.25];

fn experiment(name: &str, restitution: f64) -> Experiment {
    synth::drop_experiment(name, Coefficients { restitution, ..Coefficients::CALIBRATED }, &HEIGHTS, 0.45)
}

fn run(name: &str, exp: &Experiment, meas: &Measured) -> Report {
    let dir = tmp(name);
    let (e, m) = synth::write_files(&dir, exp, meas).unwrap();
    let opts = Options { json: Some(dir.join("report.json")), ..Options::default() };
    let r = diagnose_files(&e, &m, &opts).unwrap();
    println!("{}", millstone_lab::diagnose::summary(&r));
    r
}

fn hertz(e: f64) -> Physics {
    Physics { contact: Contact::Hertz { restitution: e }, drag: Drag::default() }
}

fn control() -> Physics {
    Physics { contact: Contact::Hooke { restitution: 0.3, v_match_m_s: 1.5 }, drag: Drag::default() }
}

/// Drops under the contact law `c` with the lab's restitution calibrated by Eq. (19) from a
/// 10 cm drop (what the baseline misses is the law's speed dependence, not an offset).
fn contact_effect(name: &str, c: Contact, seed: u64) -> Report {
    let probe = experiment("probe", 0.3);
    let exp = experiment(name, independent::eq19_restitution(&probe, &c, 0.10));
    let meas = independent::record(&exp, &Physics { contact: c, drag: Drag::default() }, &camera(seed, 1e-3));
    run(&format!("ind_{name}"), &exp, &meas)
}

fn named(r: &Report, cause: &str) {
    assert_eq!(r.verdict, "discrepancy", "{}", r.evidence);
    assert_eq!(r.cause, cause, "{}", r.evidence);
    assert!(r.gain >= 0.5, "gain {}: {}", r.gain, r.evidence);
}

/// A code with a linear contact spring (same restitution): consistent, and still consistent
/// with a third of its frames dropped; no data issue.
#[test]
#[ignore = "long: a model-form difference alone is consistent, also with a third of the frames dropped, 201 s on the 2 cores at load 15"]
fn control_with_a_model_form_difference_is_consistent() {
    let exp = experiment("control", 0.3);
    let meas = independent::record(&exp, &control(), &camera(31, 1e-3));
    let r = run("ind_control", &exp, &meas);
    assert_eq!(r.verdict, "consistent", "{}", r.evidence);
    assert_eq!(r.cause, "none");
    assert!(r.data_issues.is_empty(), "{:?}", r.data_issues);
    let thinned = independent::record(&exp, &control(), &Camera { drop_fraction: 0.33, ..camera(31, 1e-3) });
    let r2 = run("ind_control_thinned", &exp, &thinned);
    assert_eq!(r2.verdict, "consistent", "{}", r2.evidence);
    println!("excess {:.4} mm (all frames) vs {:.4} mm (a third dropped)", 1e3 * r.baseline.test.excess_rms_m, 1e3 * r2.baseline.test.excess_rms_m);
}

/// Ten frames off by 20 mm and the clock 3 ms late in the control: data issues naming those
/// frames and that offset; the verdict stays `consistent` (bad data is not physics).
#[test]
#[ignore = "long: outliers and a clock offset are data issues, 147 s on the 2 cores at load 10"]
fn outliers_and_clock_offset_are_data_issues() {
    let exp = experiment("bad data", 0.3);
    let mut meas = independent::record(&exp, &control(), &camera(32, 1e-3));
    // Run 1 (index 0): ten scattered frames 20 mm off along z or x.
    let bad: Vec<usize> = vec![40, 77, 120, 121, 190, 230, 260, 300, 350, 390];
    for (j, &i) in bad.iter().enumerate() {
        meas.runs[0].pos[i][if j % 3 == 2 { 0 } else { 2 }] += if j % 2 == 0 { 0.02 } else { -0.02 };
    }
    // Run 3 (index 2): its clock starts 3 ms after the release (t_data = t + 3 ms).
    let tau = 0.003;
    for t in &mut meas.runs[2].t {
        *t += tau;
    }
    let n = meas.runs[2].t.partition_point(|&t| t <= exp.runs[2].duration_s);
    meas.runs[2].t.truncate(n);
    meas.runs[2].pos.truncate(n);
    meas.runs[2].lines.truncate(n);
    let r = run("ind_bad_data", &exp, &meas);
    let out = r.data_issues.iter().find(|d| d.kind == "outliers" && d.run == 1).unwrap_or_else(|| panic!("no outliers: {:?}", r.data_issues));
    assert_eq!(out.frames, bad, "{}", out.detail);
    assert!(!r.data_issues.iter().any(|d| d.kind == "outliers" && d.run != 1), "{:?}", r.data_issues);
    let off = r.data_issues.iter().find(|d| d.kind == "time_offset").unwrap_or_else(|| panic!("no time offset: {:?}", r.data_issues));
    assert_eq!(off.run, 3);
    let (v, s) = (off.value_s.unwrap(), off.uncertainty_s.unwrap());
    println!("offset {v:.6} ± {s:.6} s");
    assert!((v - tau).abs() < 4.0 * s.max(2e-5), "offset {v} ± {s} vs {tau}");
    assert!(off.handling.starts_with("fitted"), "{}", off.handling);
    assert_eq!(r.data_issues.iter().filter(|d| d.kind == "time_offset").count(), 1, "{:?}", r.data_issues);
    assert_eq!(r.verdict, "consistent", "{}", r.evidence);
    assert_eq!(r.cause, "none");
}

/// The lab's restitution 0.3 where the ball's is 0.4: misfit, the refitted e near 0.4.
#[test]
#[ignore = "long: a mis-set restitution in independent drops is misfit, 154 s on the 2 cores at load 10"]
fn misfit_restitution() {
    let exp = experiment("misfit", 0.3);
    let meas = independent::record(&exp, &hertz(0.4), &camera(33, 1e-3));
    let r = run("ind_misfit", &exp, &meas);
    named(&r, "misfit");
    let e = r.extended.parameters["restitution"];
    let s = r.extended.uncertainties["restitution"];
    println!("restitution {e:.4} ± {s:.4}");
    assert!((e - 0.4).abs() < 0.01 && (e - 0.4).abs() <= 4.0 * s, "restitution {e} ± {s}");
}

/// Thornton's elastic–plastic contact (p_y = 1.8e7 Pa, e ∝ v^−1/4), the lab's e by Eq. (19)
/// from 10 cm: restitution_velocity.
#[test]
#[ignore = "long: a plastic contact is restitution_velocity, 141 s on the 2 cores at load 10"]
fn plastic_restitution_is_restitution_velocity() {
    let r = contact_effect("thornton", Contact::Thornton { yield_pressure_pa: 1.8e7 }, 34);
    named(&r, "restitution_velocity");
}

/// A linear drag of b = 0.01 kg/s (μ_eff = 0.106 Pa s, about 6 000 times still air's): air_drag,
/// with the linear coefficient fitted.
#[test]
#[ignore = "long: a linear drag in independent drops is air_drag, 107 s on the 2 cores at load 10"]
fn linear_air_drag() {
    let exp = experiment("linear drag", 0.3);
    let b = 0.01;
    let meas = independent::record(&exp, &Physics { contact: Contact::Hertz { restitution: 0.3 }, drag: Drag { linear_kg_s: b, quadratic_kg_m: 0.0 } }, &camera(35, 1e-3));
    let r = run("ind_linear_drag", &exp, &meas);
    named(&r, "air_drag");
    let mu = r.extended.parameters.get("air_viscosity_pa_s").copied().unwrap_or(0.0);
    let want = b / (6.0 * std::f64::consts::PI * exp.radius());
    println!("μ {mu:.4e} (truth {want:.4e})");
    assert!((mu / want - 1.0).abs() < 0.1, "μ {mu} vs {want}");
}

/// An adhesive neck costing 1e-4 J per separation (sticking speed 0.22 m/s), e = 0.5: adhesion.
#[test]
#[ignore = "long: an adhesive neck is adhesion, 159 s on the 2 cores at load 18"]
fn adhesion() {
    let r = contact_effect("adhesion", Contact::Adhesive { restitution: 0.5, energy_j: 1e-4 }, 36);
    named(&r, "adhesion");
}

/// A viscous film, μ_f = 0.2 Pa s at St_c = 10 (critical speed 0.32 m/s), e_dry = 0.6: lubrication.
#[test]
#[ignore = "long: a viscous film is lubrication, 240 s on the 2 cores at load 14"]
fn lubrication() {
    let r = contact_effect("lubrication", Contact::Film { dry_restitution: 0.6, viscosity_pa_s: 0.2, critical_stokes: 10.0 }, 37);
    named(&r, "lubrication");
}
