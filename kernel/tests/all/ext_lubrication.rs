//! The lubricated Hertz law (`lubrication`) against its formula: the rebound follows
//! e_wet = e_dry (1 − St_c/St), St = m* v / (6π μ_f R*²), and the ball sticks below St_c.

use crate::ext_support;
use ext_support::*;
use millstone_kernel::law::dynamic::NormalModel;
use millstone_kernel::law::lubrication::CRITICAL_STOKES_DEFAULT;
use millstone_kernel::law::LubricatedHertz;
use millstone_kernel::{Coefficients, Laws, WorldConfig};
use millstone_kernel::law::DynLaw;
use std::f64::consts::PI;

fn laws(cfg: &WorldConfig, e_dry: f64, mu_f: f64) -> Laws<DynLaw> {
    let c = Coefficients { restitution: e_dry, sliding_friction: 0.0, rolling_friction: 0.0 };
    laws_of(cfg, c, |p| dyn_with(p, Some(NormalModel::Lubricated(LubricatedHertz::from_props(p, mu_f, CRITICAL_STOKES_DEFAULT))), None))
}

/// Rebounds from St = 12 to St = 400, ball–wall and ball–ball, e_dry 0.5 and 0.9: within 0.3 %
/// (absolute 1e-3 near St_c) of the Stokes-number law.
#[test]
fn rebound_follows_the_stokes_number_law() {
    let cfg = plate(9.5e-7, 0.0);
    let m = mass(R);
    let mu_f = 0.1; // Pa s
    for e_dry in [0.5, 0.9] {
        for st_target in [12.0, 20.0, 50.0, 400.0] {
            for (what, m_eff, r_eff) in [("ball-wall", m, R), ("ball-ball", 0.5 * m, 0.5 * R)] {
                let v = st_target * 6.0 * PI * mu_f * r_eff * r_eff / m_eff;
                let imp = if what == "ball-wall" {
                    wall_impact(cfg, laws(&cfg, e_dry, mu_f), v, 0.0, 0.0)
                } else {
                    pair_impact(cfg, laws(&cfg, e_dry, mu_f), v, 0.0, 0.0)
                };
                let st = m_eff * v / (6.0 * PI * mu_f * r_eff * r_eff);
                let theory = e_dry * (1.0 - CRITICAL_STOKES_DEFAULT / st);
                println!("e_dry {e_dry} St {st:.1} {what} (v = {v:.4} m/s): e = {:.5}, law {theory:.5}", imp.e_n);
                assert!((imp.e_n - theory).abs() < (3e-3 * theory).max(1e-3), "{what} St {st}: {} vs {theory}", imp.e_n);
            }
        }
    }
}

/// Below the critical Stokes number the ball does not rebound: after the impact it leaves, if
/// at all, at less than 1 % of its impact speed.
#[test]
fn sticks_below_the_critical_stokes_number() {
    let cfg = plate(9.5e-7, 0.0);
    let m = mass(R);
    let mu_f = 0.1;
    for st in [2.0, 8.0] {
        let v = st * 6.0 * PI * mu_f * R * R / m;
        let imp = wall_impact(cfg, laws(&cfg, 0.8, mu_f), v, 0.0, 0.0);
        println!("St {st}: rebound ratio {:.2e}, separated {}", imp.e_n, imp.separated);
        assert!(imp.e_n.abs() < 0.01, "St {st}: rebound ratio {}", imp.e_n);
    }
}

/// Without film (μ_f = 0) the law is the paper's Hertz law: identical trajectory.
#[test]
fn dry_film_is_the_paper_law() {
    let cfg = plate(9.5e-7, 0.0);
    let c = Coefficients { restitution: 0.6, sliding_friction: 0.3, rolling_friction: 0.0 };
    let wet = wall_impact(cfg, laws_of(&cfg, c, |p| dyn_with(p, Some(NormalModel::Lubricated(LubricatedHertz::from_props(p, 0.0, 10.0))), None)), 0.7, 30.0, 5.0);
    let dry = wall_impact(cfg, laws_of(&cfg, c, DynLaw::paper), 0.7, 30.0, 5.0);
    println!("wet {:?}\ndry {:?}", wet.e_n, dry.e_n);
    assert!((wet.e_n - dry.e_n).abs() < 1e-12 && (wet.e_t - dry.e_t).abs() < 1e-12);
}
