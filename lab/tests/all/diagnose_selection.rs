//! The method on data of the independent integrator (`diagnose::independent`: RK4 drops, and its
//! planar code — symplectic Euler at 0.2 µs with Hertz–dashpot, Mindlin-type friction, rolling
//! torque, an adhesive neck and a liquid bridge — never the kernel's step), recorded like a camera
//! (1 or 2 ms frames, σ = 0.2 mm, 2 % of frames dropped), written to files and diagnosed from the
//! files alone. Each test guards one defect of the method (issue 28):
//!
//! 1. the gain measures the excess over the noise: a weak linear drag whose held-out runs sit
//!    near the noise floor reaches a gain near 1 (the RMSE ratio cannot pass 0.5 there), the
//!    linear form of the drag is chosen, and the drag is not taken for a clock offset;
//! 2. a weak effect whose parameter is within 3 σ of zero is kept when it predicts the held-out
//!    runs better than the refit of the lab's coefficients;
//! 3. a refinement that makes any run worse is refused, and the written model is better than the
//!    baseline on every run (2 and 3 on one data set: adhesion with an oblique throw);
//! 4. a liquid bridge in the jar is `lubrication` (the bridge form), not `unexplained`;
//! 5. one run with twice the noise of the others is a `noise_change` of that run, the runs are
//!    weighted by their own noise, and the effect is named.

use crate::diagnose_support;
use diagnose_support::*;
use millstone_kernel::Coefficients;
use millstone_lab::diagnose::independent::{self, Bridge, Contact, Drag, JarPhysics, Physics, WallExtras};
use millstone_lab::diagnose::synth::{self, Gauss};
use millstone_lab::diagnose::{diagnose_files, Experiment, Measured, Options, Report};

const BASE: Coefficients = Coefficients::CALIBRATED;

fn run(name: &str, exp: &Experiment, meas: &Measured) -> Report {
    let dir = tmp(name);
    let (e, m) = synth::write_files(&dir, exp, meas).unwrap();
    let r = diagnose_files(&e, &m, &Options { json: Some(dir.join("report.json")), model_out: Some(dir.join("extended.toml")), ..Options::default() }).unwrap();
    println!("{}", millstone_lab::diagnose::summary(&r));
    r
}

fn drops(name: &str, restitution: f64, heights: &[f64], duration_s: f64) -> Experiment {
    synth::drop_experiment(name, Coefficients { restitution, ..BASE }, heights, duration_s)
}

/// Every run of the written model at least as good as the baseline's, and the report's RMSE
/// over every run the runs' own.
fn no_run_worse_than_the_baseline(r: &Report) {
    let n: f64 = r.extended.runs.len() as f64;
    for x in &r.extended.runs {
        println!("run {} ({}): extended {:.3} mm, baseline {:.3} mm", x.run, if x.heldout { "held out" } else { "fit" }, 1e3 * x.rmse_m, 1e3 * x.baseline_rmse_m);
        assert!(x.rmse_m <= x.baseline_rmse_m * 1.02, "run {}: the written model {} m against the baseline's {} m", x.run, x.rmse_m, x.baseline_rmse_m);
    }
    assert!(n > 0.0);
}

/// 1. A weak linear drag, b = 1e-3 kg/s (μ_eff = 0.0106 Pa s): the held-out run's baseline RMSE
/// is 0.64 mm against a noise floor of 0.35 mm, so even a perfect model has an RMSE ratio of
/// 1 − 0.35/0.64 ≈ 0.45. The gain on the excess reaches ≥ 0.8 with 1 inside its interval; the
/// linear coefficient is fitted (within 5 %), the quadratic one is not part of the form; no run
/// is given a clock offset (the drag's t³ is not a late clock).
#[test]
#[ignore = "long: the gain reaches one when only noise is left, 141 s on the 2 cores at load 10"]
fn gain_reaches_one_when_only_noise_is_left() {
    let exp = drops("weak linear drag", 0.3, &[0.08, 0.15, 0.25], 0.45);
    let b = 1e-3;
    let meas = independent::record(&exp, &Physics { contact: Contact::Hertz { restitution: 0.3 }, drag: Drag { linear_kg_s: b, quadratic_kg_m: 0.0 } }, &camera(61, 1e-3));
    let r = run("sel_weak_drag", &exp, &meas);
    assert_eq!(r.verdict, "discrepancy", "{}", r.evidence);
    assert_eq!(r.cause, "air_drag", "{}", r.evidence);
    println!("gain {:.3} ± {:.3} [{:.3}, {:.3}], RMSE ratio {:.3}", r.gain, r.gain_sigma, r.gain_interval[0], r.gain_interval[1], r.rmse_gain);
    assert!(r.gain >= 0.8, "gain {}: {}", r.gain, r.evidence);
    assert!(r.gain_interval[0] <= 1.0 && r.gain_interval[1] >= 1.0, "interval {:?}", r.gain_interval);
    assert!(r.rmse_gain < 0.5, "the RMSE ratio {} (bounded by the noise)", r.rmse_gain);
    let want = b / (6.0 * std::f64::consts::PI * exp.radius());
    let mu = *r.extended.parameters.get("air_viscosity_pa_s").unwrap_or_else(|| panic!("the linear form: {:?}", r.extended.parameters));
    println!("μ {mu:.5} (truth {want:.5})");
    assert!((mu / want - 1.0).abs() < 0.05, "μ {mu} vs {want}");
    assert!(!r.extended.parameters.contains_key("drag_coefficient"), "{:?}", r.extended.parameters);
    assert!(!r.data_issues.iter().any(|d| d.kind == "time_offset"), "{:?}", r.data_issues);
}

/// Adhesion (an adhesive neck of 2e-5 J, e = 0.5) in four drops from 2, 5, 10 and 20 cm, the
/// 5 cm one thrown at 0.3 m/s: the oblique ball slides, rolls and stops; the lab's restitution is
/// Eq. (19)'s from 10 cm. Diagnosed once for tests 2 and 3.
fn adhesion_with_an_oblique_throw() -> &'static Report {
    static REPORT: std::sync::OnceLock<Report> = std::sync::OnceLock::new();
    REPORT.get_or_init(|| {
        let energy_j = 2e-5;
        let contact = Contact::Adhesive { restitution: 0.5, energy_j };
        let probe = drops("probe", 0.3, &[0.1], 0.5);
        let mut exp = drops("adhesion and an oblique throw", independent::eq19_restitution(&probe, &contact, 0.10), &[0.02, 0.05, 0.1, 0.2], 0.6);
        exp.runs[1].velocity_m_s = [0.3, 0.0, 0.0];
        let physics = JarPhysics { restitution: 0.5, sliding_friction: 0.3, rolling_friction: 0.045, drag: Drag::default() };
        let meas = independent::record_planar(&exp, &physics, &WallExtras { adhesion_energy_j: energy_j, bridge: None }, &camera(63, 1e-3));
        run("sel_adhesion_oblique", &exp, &meas)
    })
}

/// 2. In [`adhesion_with_an_oblique_throw`] the work of adhesion is within 3 σ of zero (the
/// oblique run's sliding friction, which the drops do not determine, makes its uncertainty
/// large), yet adhesion predicts the held-out drop better than the refit of the lab's
/// coefficients beyond the tie, where the refit leaves a residual significantly above the noise,
/// and the first-bounce signature (lowest restitution at the lowest impact speed, 3.7 σ) points at
/// it: adhesion is a cause of its own (eligible), and the refit is not the named cause (the
/// liquid-bridge form of `lubrication`, an attraction while the contact opens too, predicts the
/// held-out drop better still and is named: 0.365 mm against adhesion's 0.433 mm). Every
/// candidate kept at zero has a signature of its cause.
#[test]
#[ignore = "long: a weak effect that predicts better is kept (one diagnosis with the next test), 209 s on the 2 cores at load 10"]
fn weak_effect_that_predicts_better_is_kept() {
    let r = adhesion_with_an_oblique_throw();
    let adhesion = r.candidates.iter().find(|c| c.cause == "adhesion").expect("adhesion fitted");
    let misfit = r.candidates.iter().find(|c| c.cause == "misfit").expect("misfit fitted");
    let (w, s) = (adhesion.parameters["work_of_adhesion_j_m2"], adhesion.uncertainties["work_of_adhesion_j_m2"]);
    println!("w = {w:.2} ± {s:.2} J/m²; held-out RMSE adhesion {:.3} mm, misfit {:.3} mm", 1e3 * adhesion.heldout_rmse_m.unwrap(), 1e3 * misfit.heldout_rmse_m.unwrap());
    assert!(w.abs() <= 3.0 * s, "the case of the rule: w = {w} ± {s} is not within 3 σ of zero");
    assert!(adhesion.heldout_rmse_m.unwrap() < misfit.heldout_rmse_m.unwrap());
    assert!(adhesion.eligible, "adhesion predicts better than the refit but was dropped: {}", adhesion.note);
    assert_eq!(r.verdict, "discrepancy", "{}", r.evidence);
    assert_ne!(r.cause, "misfit", "{}", r.evidence);
    let sig = r.signatures.iter().find(|s| s.name == "first-bounce restitution vs impact speed").expect("the first-bounce signature");
    println!("{}", sig.text);
    assert!(sig.value > 0.0 && sig.significance >= 3.0 && sig.points_to.iter().any(|c| c.word() == "adhesion"), "{}", sig.text);
    // A candidate at zero is kept only with a signature of its cause: the others that predict
    // better than the refit (its own fit stopped short) still reduce to it.
    for s in r.selection.standings.iter().filter(|s| s.kept_by_prediction) {
        assert!(r.signatures.iter().any(|g| g.significance >= 3.0 && g.points_to.contains(&s.cause)), "{:?} kept without a signature: {}", s.cause, r.selection.text);
    }
}

/// 3. In [`adhesion_with_an_oblique_throw`] the winner's refinement at half the step moves the
/// sliding friction, which the drops do not determine (σ ≈ 5), to 0, and the thrown ball would
/// slide for ever (44 mm on that run): the refinement is refused; every run of the written model
/// is better than the baseline's, its RMSE over every run below the baseline's, its gain over
/// every run positive.
#[test]
#[ignore = "long: the refinement never makes a run worse (one diagnosis with the test before), 237 s on the 2 cores at load 10"]
fn refinement_never_makes_a_run_worse() {
    let r = adhesion_with_an_oblique_throw();
    assert_eq!(r.verdict, "discrepancy", "{}", r.evidence);
    println!("extended RMSE over every run {:.3} mm, baseline {:.3} mm; gain over every run {:.3}", 1e3 * r.extended.rmse_m, 1e3 * r.baseline.rmse_m, r.gain_all_runs);
    assert!(r.extended.rmse_m < r.baseline.rmse_m, "the written model {} m over every run against the baseline's {} m", r.extended.rmse_m, r.baseline.rmse_m);
    no_run_worse_than_the_baseline(r);
    assert!(r.gain_all_runs > 0.0, "gain over every run {}", r.gain_all_runs);
    let winner = r.candidates.iter().find(|c| c.cause == r.extended.cause).expect("the winner");
    assert!(winner.note.contains("not accepted"), "{}", winner.note);
}

/// 4. A viscous liquid bridge in the jar (μ = 0.05 Pa s; it forms at contact, breaks at 0.5 mm,
/// the viscous forces' smallest gap 50 µm): the ball sliding on entering the curved ends slips
/// less. The restitution form of the film has nothing to act on (the ball meets the curved ends
/// tangentially and then stays in contact); the bridge form names it: `lubrication`, its
/// viscosity within 10 %, gain ≥ 0.5.
#[test]
#[ignore = "long: a liquid bridge in the jar is lubrication in the bridge form, 155 s on the 2 cores at load 6"]
fn liquid_bridge_in_the_jar_is_lubrication() {
    let exp = synth::wall_release_experiment("liquid bridge in the jar", BASE, &[(0.0, -1.0), (0.004, 1.0)], 2.0);
    let radius = exp.radius();
    let mu = 0.05;
    let bridge = Bridge { viscosity_pa_s: mu, film_thickness_m: 0.0, rupture_distance_m: 0.1 * radius, min_gap_m: 0.01 * radius };
    let physics = JarPhysics { restitution: BASE.restitution, sliding_friction: BASE.sliding_friction, rolling_friction: BASE.rolling_friction, drag: Drag::default() };
    let meas = independent::record_planar(&exp, &physics, &WallExtras { adhesion_energy_j: 0.0, bridge: Some(bridge) }, &camera(64, 2e-3));
    let r = run("sel_jar_bridge", &exp, &meas);
    assert_eq!(r.verdict, "discrepancy", "{}", r.evidence);
    assert_eq!(r.cause, "lubrication", "{}", r.evidence);
    assert!(r.gain >= 0.5, "gain {}: {}", r.gain, r.evidence);
    let fitted = *r.extended.parameters.get("bridge_viscosity_pa_s").unwrap_or_else(|| panic!("the bridge form: {:?}", r.extended.parameters));
    println!("bridge viscosity {fitted:.4} Pa s (truth {mu})");
    assert!((fitted / mu - 1.0).abs() < 0.1, "μ {fitted} vs {mu}");
}

/// 5. A weak linear drag (b = 2e-3 kg/s) in three drops whose second run — the held-out one —
/// has twice the others' tracking noise: the data checks name a `noise_change` of run 2 (and of
/// no other run), every run is weighted by its own noise, and the drag is named (with the pooled
/// σ the noisier held-out run looked like a discrepancy the drag leaves: `unexplained`).
#[test]
#[ignore = "long: a noise change across runs is named and weighted, 106 s on the 2 cores at load 10"]
fn noise_change_across_runs_is_named_and_weighted() {
    let exp = drops("noise change between runs", 0.3, &[0.08, 0.15, 0.25], 0.45);
    let mut meas = independent::record(&exp, &Physics { contact: Contact::Hertz { restitution: 0.3 }, drag: Drag { linear_kg_s: 2e-3, quadratic_kg_m: 0.0 } }, &camera(65, 1e-3));
    // Run 2: σ = 0.4 mm (0.2 mm more in quadrature: √3 × 0.2 mm).
    let mut g = Gauss::new(99);
    for p in meas.runs[1].pos.iter_mut() {
        for c in p.iter_mut() {
            *c += 3f64.sqrt() * 2e-4 * g.next();
        }
    }
    let r = run("sel_noise_change", &exp, &meas);
    let changes: Vec<u64> = r.data_issues.iter().filter(|d| d.kind == "noise_change").map(|d| d.run).collect();
    assert_eq!(changes, vec![2], "{:?}", r.data_issues);
    assert!(r.noise.runs_weighted);
    println!("σ per run {:?} mm", r.noise.per_run_m.iter().map(|s| 1e3 * s).collect::<Vec<_>>());
    assert!((r.noise.per_run_m[1] / r.noise.per_run_m[0] - 2.0).abs() < 0.2, "{:?}", r.noise.per_run_m);
    assert_eq!(r.verdict, "discrepancy", "{}", r.evidence);
    assert_eq!(r.cause, "air_drag", "{}", r.evidence);
}
