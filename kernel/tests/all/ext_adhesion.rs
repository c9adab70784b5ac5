//! The adhesive Hertz law (`adhesion`) against JKR theory: the hysteresis energy against a
//! quadrature of the JKR curve, the rebound of an otherwise elastic contact
//! e² = 1 − 2ΔE_JKR/(m* v²), sticking below √(2ΔE_JKR/m*).

use crate::ext_support;
use ext_support::*;
use millstone_kernel::law::adhesion::{jkr_hysteresis_energy, jkr_pull_off_force};
use millstone_kernel::law::dynamic::NormalModel;
use millstone_kernel::law::{AdhesiveHertz, DynLaw};
use millstone_kernel::material::effective_youngs;
use millstone_kernel::{Coefficients, Laws, Material, WorldConfig};
use std::f64::consts::PI;

fn laws(cfg: &WorldConfig, e: f64, w: f64) -> Laws<DynLaw> {
    let c = Coefficients { restitution: e, sliding_friction: 0.0, rolling_friction: 0.0 };
    laws_of(cfg, c, |p| dyn_with(p, Some(NormalModel::Adhesive(AdhesiveHertz::from_props(p, w))), None))
}

/// ΔE_JKR in closed form equals −∫ P dδ along the JKR curve between pull-off and δ = 0
/// (midpoint quadrature in the contact radius), and is 0.9355 F_c |δ_f| for every w and R.
#[test]
fn jkr_energy_matches_quadrature() {
    let y = effective_youngs(&Material::STEEL_SOFT, &Material::STEEL_SOFT);
    for (w, r) in [(0.1, R), (100.0, R), (800.0, 0.5 * R)] {
        let s = (2.0 * PI * w / y).sqrt();
        let aj = (2.0 * PI * w * r * r / y).cbrt();
        let af = aj / 16f64.cbrt();
        let p = |a: f64| 4.0 * y * a.powi(3) / (3.0 * r) - 2.0 * y * s * a.powf(1.5);
        let delta = |a: f64| a * a / r - s * a.sqrt();
        let n = 400_000;
        let mut q = 0.0;
        for k in 0..n {
            let (a0, a1) = (af + (aj - af) * k as f64 / n as f64, af + (aj - af) * (k + 1) as f64 / n as f64);
            q += 0.5 * (p(a0) + p(a1)) * (delta(a1) - delta(a0));
        }
        let de = jkr_hysteresis_energy(w, r, y);
        let ratio = de / (jkr_pull_off_force(w, r) * delta(af).abs());
        println!("w {w} R {r}: ΔE {de:.6e}, quadrature {:.6e}, ΔE/(F_c|δ_f|) {ratio:.5}", -q);
        assert!((de / -q - 1.0).abs() < 1e-6);
        assert!((ratio - 0.9355).abs() < 1e-3);
        assert!(delta(aj).abs() < 1e-12 * r, "the contact forms at δ = 0");
    }
}

/// An otherwise elastic contact (e = 1) loses exactly ΔE_JKR: e² = 1 − 2ΔE/(m* v²) within
/// 0.2 % for impacts from 1.5 to 10 times the sticking speed, ball–wall and ball–ball.
#[test]
fn elastic_contact_loses_the_jkr_energy() {
    let cfg = plate(9.5e-8, 0.0);
    let y = effective_youngs(&Material::STEEL_SOFT, &Material::STEEL_SOFT);
    let w = 300.0;
    let m = mass(R);
    for (what, m_eff, r_eff) in [("ball-wall", m, R), ("ball-ball", 0.5 * m, 0.5 * R)] {
        let de = jkr_hysteresis_energy(w, r_eff, y);
        let v_s = (2.0 * de / m_eff).sqrt();
        for f in [1.5, 3.0, 10.0] {
            let v = f * v_s;
            let imp = if what == "ball-wall" { wall_impact(cfg, laws(&cfg, 1.0, w), v, 0.0, 0.0) } else { pair_impact(cfg, laws(&cfg, 1.0, w), v, 0.0, 0.0) };
            let theory = (1.0 - 2.0 * de / (m_eff * v * v)).sqrt();
            println!("{what} v = {v:.4} ({f} v_s): e = {:.5}, JKR {theory:.5}, residual {:.1e}", imp.e_n, imp.residual);
            assert!((imp.e_n / theory - 1.0).abs() < 2e-3, "{what} v {v}: {} vs {theory}", imp.e_n);
        }
    }
}

/// Below the sticking speed the ball stays: it leaves, if at all, at under 2 % of its impact
/// speed; with damping (e = 0.5) adhesion lowers the rebound further, more at low speed.
#[test]
fn sticks_below_the_sticking_speed_and_lowers_damped_rebounds() {
    let cfg = plate(9.5e-7, 0.0);
    let y = effective_youngs(&Material::STEEL_SOFT, &Material::STEEL_SOFT);
    let w = 300.0;
    let m = mass(R);
    let v_s = (2.0 * jkr_hysteresis_energy(w, R, y) / m).sqrt();
    let stuck = wall_impact(cfg, laws(&cfg, 1.0, w), 0.8 * v_s, 0.0, 0.0);
    println!("0.8 v_s = {:.4}: rebound ratio {:.2e}", 0.8 * v_s, stuck.e_n);
    assert!(stuck.e_n.abs() < 0.02);
    let mut drop_prev = 0.0;
    for v in [4.0 * v_s, 2.0 * v_s] {
        let dry = wall_impact(cfg, laws(&cfg, 0.5, 0.0), v, 0.0, 0.0);
        let wet = wall_impact(cfg, laws(&cfg, 0.5, w), v, 0.0, 0.0);
        let drop = dry.e_n - wet.e_n;
        println!("e = 0.5, v = {v:.4}: {:.5} without, {:.5} with adhesion", dry.e_n, wet.e_n);
        assert!(drop > drop_prev, "adhesion must lower the rebound more at lower speed");
        drop_prev = drop;
    }
}
