//! Long versions of the hidden-effect tests (`cargo test --release -p millstone-lab --test
//! diagnose_long -- --ignored`): six drops of 0.7 s from 5–30 cm and three seeds per cause, the
//! wall release at 2.5 s with `none`, `misfit` (both frictions off) and `rolling_viscous`, and
//! the README's worked example (now the plastic form). Same assertions and tolerances as `diagnose_causes`.

use crate::diagnose_support;
use diagnose_support::*;
use millstone_kernel::Coefficients;
use millstone_lab::diagnose::{diagnose_files, synth, Cause, ModelSpec, Options};

const BASE: Coefficients = Coefficients::CALIBRATED;
const SEEDS: [u64; 3] = [11, 12, 13];

fn six_drops(name: &str, c: Coefficients) -> millstone_lab::diagnose::Experiment {
    synth::drop_experiment(name, c, &[0.05, 0.10, 0.15, 0.20, 0.25, 0.30], 0.7)
}

fn named(r: &millstone_lab::diagnose::Report, cause: Cause) {
    assert_eq!(r.cause, cause.word(), "{}", r.evidence);
    assert!(r.gain >= 0.5, "gain {}: {}", r.gain, r.evidence);
}

#[test]
#[ignore = "long: every cause fitted on three seeds of long drops"]
fn long_drops_every_cause_three_seeds() {
    for seed in SEEDS {
        let (r, _) = hidden("long_none", &six_drops("none", BASE), &ModelSpec::baseline(BASE), &camera(seed, 1e-3), None);
        assert_eq!(r.verdict, "consistent", "seed {seed}: {}", r.evidence);

        let e = 0.3 * draw(seed, 1.15, 1.35);
        let (r, _) = hidden("long_misfit", &six_drops("misfit", BASE), &ModelSpec::baseline(Coefficients { restitution: e, ..BASE }), &camera(seed, 1e-3), None);
        named(&r, Cause::Misfit);
        assert_param(&r, "restitution", e, 0.02);

        for (cause, key, lo, hi, tol) in [
            (Cause::RestitutionVelocity, "dissipative_constant_s", 2e-5, 5e-5, 0.05),
            (Cause::Adhesion, "work_of_adhesion_j_m2", 300.0, 600.0, 0.10),
            (Cause::Lubrication, "film_viscosity_pa_s", 0.15, 0.3, 0.10),
        ] {
            let v = draw(seed + 100, lo, hi);
            let truth = ModelSpec::with(BASE, cause, v);
            let lab = Coefficients { restitution: eq19_restitution(&truth, 0.10), ..BASE };
            let (r, _) = hidden(&format!("long_{cause}"), &six_drops(cause.word(), lab), &truth, &camera(seed, 1e-3), None);
            named(&r, cause);
            assert_param(&r, key, v, tol);
        }
        let cd = draw(seed + 200, 30.0, 60.0);
        let (r, _) = hidden("long_drag", &six_drops("drag", BASE), &ModelSpec::with(BASE, Cause::AirDrag, cd), &camera(seed, 1e-3), None);
        named(&r, Cause::AirDrag);
        assert_param(&r, "drag_coefficient", cd, 0.10);
    }
}

#[test]
#[ignore = "long: the wall-release rig fitted for every cause"]
fn long_wall_release() {
    let exp = synth::wall_release_experiment("wall", BASE, &[(0.0, -1.0), (0.004, 1.0)], 2.5);
    for seed in SEEDS {
        let (r, _) = hidden("long_wall_none", &exp, &ModelSpec::baseline(BASE), &camera(seed, 2e-3), None);
        assert_eq!(r.verdict, "consistent", "{}", r.evidence);

        let (mu_r, mu_s) = (draw(seed, 0.025, 0.035), draw(seed + 1, 0.22, 0.28));
        let truth = ModelSpec::baseline(Coefficients { rolling_friction: mu_r, sliding_friction: mu_s, ..BASE });
        let (r, _) = hidden("long_wall_misfit", &exp, &truth, &camera(seed, 2e-3), None);
        named(&r, Cause::Misfit);
        assert_param(&r, "rolling_friction", mu_r, 0.05);
        assert_param(&r, "sliding_friction", mu_s, 0.05);

        let (mu_r, eta) = (draw(seed + 2, 0.01, 0.03), draw(seed + 3, 0.2, 0.4));
        let truth = ModelSpec::with(Coefficients { rolling_friction: mu_r, ..BASE }, Cause::RollingViscous, eta);
        let (r, _) = hidden("long_wall_rv", &exp, &truth, &camera(seed, 2e-3), None);
        named(&r, Cause::RollingViscous);
        assert_param(&r, "rolling_viscosity_s_m", eta, 0.10);
    }
}

/// The README's worked example (docs/diagnose.md): Thornton elastic–plastic drops from an
/// independent Python integrator.
#[test]
#[ignore = "long: the worked example, about 2 min of fits on 2 cores"]
fn worked_example_thornton() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/examples/thornton_drops");
    let r = diagnose_files(&dir.join("experiment.toml"), &dir.join("measured.csv"), &Options::default()).unwrap();
    println!("{}", millstone_lab::diagnose::summary(&r));
    assert_eq!(r.verdict, "discrepancy");
    assert_eq!(r.cause, "restitution_velocity");
    assert!(r.gain > 0.75, "gain {}", r.gain);
    // The plastic form stands for the cause, with the script's limiting pressure 1.8e7 Pa, and
    // leaves nothing significant on the held-out runs (the viscoelastic form did).
    let py = r.extended.parameters.get("yield_pressure_pa").copied().unwrap_or(f64::NAN);
    assert!((py / 1.8e7 - 1.0).abs() < 0.05, "p_y {py}");
    assert!(r.extended.heldout_test.as_ref().unwrap().consistent, "{}", r.evidence);
}
