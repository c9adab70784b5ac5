//! Every cause of the vocabulary, hidden in data made with the kernel: a test draws the
//! effect's parameters from a seed, simulates the rig with the effect on (at the mill's time
//! step), records it like a camera (1 ms frames, σ = 0.2 mm tracking noise, 2 % of frames
//! dropped), writes experiment.toml (the baseline the lab believes) and measured.csv, and runs
//! diagnose on the files. It asserts the named cause, the fitted parameter within a stated
//! tolerance of the truth (and within 4 of its stated σ), and a gain ≥ 0.5 on the held-out runs
//! (`none`: the verdict is `consistent`). A further test hides an effect outside the
//! vocabulary (a tilted plate) and requires `unexplained` or a confidence below 0.5.
//!
//! Drops: four runs from 6, 12, 20 and 30 cm, 0.6 s each (the third is held out). Where the
//! hidden effect changes the restitution, the baseline's restitution is what the lab would have
//! calibrated by Eq. (19) from one 10 cm drop under the truth, so what the baseline misses is
//! the effect's speed dependence, not an offset. Wall release: two runs of 2 s in the upright
//! jar (the second is held out). Parameter ranges are chosen so the effect is visible through
//! 0.2 mm of noise (the gain is bounded by 1 − noise/baseline error); they are stated at each
//! test.

use crate::diagnose_support;
use diagnose_support::*;
use millstone_kernel::Coefficients;
use millstone_lab::diagnose::{synth, Cause, Experiment, ModelSpec};

const BASE: Coefficients = Coefficients::CALIBRATED;

fn assert_named(r: &millstone_lab::diagnose::Report, cause: Cause) {
    assert_eq!(r.verdict, "discrepancy", "{}", r.evidence);
    assert_eq!(r.cause, cause.word(), "{}", r.evidence);
    assert!(r.gain >= 0.5, "gain {} on the held-out runs: {}", r.gain, r.evidence);
}

/// `none`: the data are the baseline's own: the verdict is `consistent`.
#[test]
#[ignore = "long: no hidden effect is consistent, 78 s on the 2 cores at load 10"]
fn hidden_none_is_consistent() {
    let (r, _) = hidden("none", &drops("none", BASE), &ModelSpec::baseline(BASE), &camera(101, 1e-3), None);
    assert_eq!(r.verdict, "consistent", "{}", r.evidence);
    assert_eq!(r.cause, "none");
    assert!(r.baseline.test.p_value >= 1e-3);
}

/// `misfit`: the true restitution is 15–35 % above the lab's 0.3. Tolerance 2 %.
#[test]
#[ignore = "long: a mis-set restitution hidden in drops is misfit, 111 s on the 2 cores at load 10"]
fn hidden_misfit_restitution() {
    let e = 0.3 * draw(202, 1.15, 1.35);
    let truth = ModelSpec::baseline(Coefficients { restitution: e, ..BASE });
    let (r, _) = hidden("misfit", &drops("misfit", BASE), &truth, &camera(202, 1e-3), None);
    assert_named(&r, Cause::Misfit);
    assert_param(&r, "restitution", e, 0.02);
}

/// `restitution_velocity`: viscoelastic dissipative constant A in [2e-5, 5e-5] s (at 3e-5, e
/// falls from 0.63 at 0.1 m/s to 0.44 at 2 m/s). Tolerance 5 %.
#[test]
#[ignore = "long: a speed-dependent restitution is restitution_velocity, 203 s on the 2 cores at load 10"]
fn hidden_restitution_velocity() {
    let a = draw(303, 2e-5, 5e-5);
    let truth = ModelSpec::with(BASE, Cause::RestitutionVelocity, a);
    let lab = Coefficients { restitution: eq19_restitution(&truth, 0.10), ..BASE };
    println!("the lab's Eq. (19) restitution: {:.4}", lab.restitution);
    let (r, _) = hidden("restitution_velocity", &drops("rv", lab), &truth, &camera(303, 1e-3), None);
    assert_named(&r, Cause::RestitutionVelocity);
    assert_param(&r, "dissipative_constant_s", a, 0.05);
}

/// `adhesion`: effective work of adhesion w in [300, 600] J/m² (sticking speed 0.35–0.65 m/s
/// for this soft steel). Tolerance 10 %.
#[test]
#[ignore = "long: an adhesive neck hidden in drops is adhesion, 190 s on the 2 cores at load 10"]
fn hidden_adhesion() {
    let w = draw(404, 300.0, 600.0);
    let truth = ModelSpec::with(BASE, Cause::Adhesion, w);
    let lab = Coefficients { restitution: eq19_restitution(&truth, 0.10), ..BASE };
    println!("the lab's Eq. (19) restitution: {:.4}", lab.restitution);
    let (r, _) = hidden("adhesion", &drops("adhesion", lab), &truth, &camera(404, 1e-3), None);
    assert_named(&r, Cause::Adhesion);
    assert_param(&r, "work_of_adhesion_j_m2", w, 0.10);
}

/// `lubrication`: film viscosity μ_f in [0.15, 0.3] Pa s at St_c = 10 (critical impact speed
/// 0.24–0.48 m/s). Tolerance 10 %.
#[test]
#[ignore = "long: a viscous film hidden in drops is lubrication, 111 s on the 2 cores at load 10"]
fn hidden_lubrication() {
    let mu = draw(505, 0.15, 0.3);
    let truth = ModelSpec::with(BASE, Cause::Lubrication, mu);
    let lab = Coefficients { restitution: eq19_restitution(&truth, 0.10), ..BASE };
    println!("the lab's Eq. (19) restitution: {:.4}", lab.restitution);
    let (r, _) = hidden("lubrication", &drops("lubrication", lab), &truth, &camera(505, 1e-3), None);
    assert_named(&r, Cause::Lubrication);
    assert_param(&r, "film_viscosity_pa_s", mu, 0.10);
}

/// `air_drag`: quadratic drag coefficient C_d in [30, 60] with air's density (60–130 times a
/// smooth sphere's: a ball in a much denser gas, or a fluffy coating; air's own drag on a 10 mm
/// steel ball moves a 30 cm drop by 0.2 mm, the noise level). Tolerance 10 %.
#[test]
#[ignore = "long: a drag hidden in drops is air_drag, 86 s on the 2 cores at load 10"]
fn hidden_air_drag() {
    let cd = draw(606, 30.0, 60.0);
    let truth = ModelSpec::with(BASE, Cause::AirDrag, cd);
    let (r, _) = hidden("air_drag", &drops("air_drag", BASE), &truth, &camera(606, 1e-3), None);
    assert_named(&r, Cause::AirDrag);
    assert_param(&r, "drag_coefficient", cd, 0.10);
}

/// `rolling_viscous`, in the upright jar: μ_r in [0.01, 0.03] plus a viscous part η_r in
/// [0.2, 0.4] s/m. Tolerance 10 % on η_r.
#[test]
#[ignore = "long: a viscous rolling resistance hidden in the jar is rolling_viscous, 198 s on the 2 cores at load 7"]
fn hidden_rolling_viscous() {
    let mu_r = draw(707, 0.01, 0.03);
    let eta = draw(708, 0.2, 0.4);
    let truth = ModelSpec::with(Coefficients { rolling_friction: mu_r, ..BASE }, Cause::RollingViscous, eta);
    let exp = synth::wall_release_experiment("rolling_viscous", BASE, &[(0.0, -1.0), (0.004, 1.0)], 2.0);
    let (r, _) = hidden("rolling_viscous", &exp, &truth, &camera(707, 2e-3), None);
    assert_named(&r, Cause::RollingViscous);
    assert_param(&r, "rolling_viscosity_s_m", eta, 0.10);
    assert_param(&r, "rolling_friction", mu_r, 0.15);
}

/// Outside the vocabulary: the plate is tilted by 2–4° against the frame the lab assumed (the
/// true gravity has a component along the plate). Nothing can explain the sideways drift:
/// `unexplained`, or a confidence below 0.5.
#[test]
#[ignore = "long: a tilted plate (outside the vocabulary) is not named confidently, 59 s on the 2 cores at load 10"]
fn hidden_tilt_is_not_named_confidently() {
    let tilt = draw(909, 2.0, 4.0).to_radians();
    let world = move |e: &mut Experiment| e.gravity_m_s2 = [9.81 * tilt.sin(), 0.0, -9.81 * tilt.cos()];
    let (r, _) = hidden("tilt", &drops("tilt", BASE), &ModelSpec::baseline(BASE), &camera(909, 1e-3), Some(&world));
    assert_eq!(r.verdict, "discrepancy");
    assert!(r.cause == "unexplained" || r.confidence < 0.5, "cause {} with confidence {}: {}", r.cause, r.confidence, r.evidence);
}
