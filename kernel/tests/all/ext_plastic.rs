//! Thornton's elastic–perfectly plastic law (`restitution_velocity`, plastic form) against his
//! closed form: the kernel's rebound over a decade of impact speeds above yield, ball–wall and
//! ball–ball, elastic below the yield speed, and e ∝ v^{−1/4} well above it.

use crate::ext_support;
use ext_support::*;
use millstone_kernel::law::dynamic::NormalModel;
use millstone_kernel::law::plastic::thornton_restitution;
use millstone_kernel::law::{DynLaw, PlasticHertz};
use millstone_kernel::material::effective_youngs;
use millstone_kernel::{Coefficients, Laws, Material, WorldConfig};

const P_Y: f64 = 1.8e7;

fn laws(cfg: &WorldConfig) -> Laws<DynLaw> {
    let c = Coefficients { restitution: 0.3, sliding_friction: 0.0, rolling_friction: 0.0 };
    laws_of(cfg, c, |p| dyn_with(p, Some(NormalModel::Plastic(PlasticHertz::from_props(p, P_Y))), None))
}

/// Within 0.5 % of Thornton's closed form from 0.2 to 3 m/s, ball–wall and ball–ball.
#[test]
fn rebound_follows_thornton() {
    let cfg = plate(9.5e-8, 0.0);
    let law = PlasticHertz::new(effective_youngs(&Material::STEEL_SOFT, &Material::STEEL_SOFT), P_Y);
    let m = mass(R);
    for v in [0.2, 0.5, 1.0, 2.4, 3.0] {
        for (what, m_eff, r_eff) in [("ball-wall", m, R), ("ball-ball", 0.5 * m, 0.5 * R)] {
            let imp = if what == "ball-wall" { wall_impact(cfg, laws(&cfg), v, 0.0, 0.0) } else { pair_impact(cfg, laws(&cfg), v, 0.0, 0.0) };
            let theory = thornton_restitution(&law, m_eff, r_eff, v);
            println!("{what} v = {v}: e = {:.5}, Thornton {theory:.5} (yield speed {:.4} m/s)", imp.e_n, law.yield_speed(m_eff, r_eff));
            assert!(imp.separated);
            assert!((imp.e_n / theory - 1.0).abs() < 5e-3, "{what} v = {v}: e = {} vs {theory}", imp.e_n);
        }
    }
}

/// Below the yield speed the contact is elastic (e = 1); far above it e (v) v^{1/4} tends to a
/// constant (the v^{−1/4} law): e v^{1/4} changes by less than 3 % between 2 and 4 m/s.
#[test]
fn elastic_below_yield_and_quarter_power_above() {
    let cfg = plate(9.5e-8, 0.0);
    let law = PlasticHertz::new(effective_youngs(&Material::STEEL_SOFT, &Material::STEEL_SOFT), P_Y);
    let vy = law.yield_speed(mass(R), R);
    let imp = wall_impact(cfg, laws(&cfg), 0.5 * vy, 0.0, 0.0);
    println!("v = {:.4} (half the yield speed): e = {:.6}", 0.5 * vy, imp.e_n);
    assert!((imp.e_n - 1.0).abs() < 2e-3, "e = {}", imp.e_n);
    let e2 = wall_impact(cfg, laws(&cfg), 2.0, 0.0, 0.0).e_n * 2f64.powf(0.25);
    let e4 = wall_impact(cfg, laws(&cfg), 4.0, 0.0, 0.0).e_n * 4f64.powf(0.25);
    println!("e v^1/4: {e2:.4} at 2 m/s, {e4:.4} at 4 m/s");
    assert!((e4 / e2 - 1.0).abs() < 0.03);
}
