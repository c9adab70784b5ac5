//! The viscoelastic Hertz law (`restitution_velocity`) against theory: the leading-order
//! restitution 1 − e = C (k_n/m*)^{2/5} A v^{1/5} of Kuwabara–Kono / Brilliantov et al. at weak
//! dissipation, and an independent RK4 integration of the same force at strong dissipation.

use crate::ext_support;
use ext_support::*;
use millstone_kernel::law::dynamic::NormalModel;
use millstone_kernel::law::viscoelastic::FIRST_ORDER_COEFFICIENT;
use millstone_kernel::law::ViscoelasticHertz;
use millstone_kernel::material::effective_youngs;
use millstone_kernel::timestep::hertz_time;
use millstone_kernel::{Coefficients, Material};

const NO_FRICTION: Coefficients = Coefficients { restitution: 0.3, sliding_friction: 0.0, rolling_friction: 0.0 };

fn laws(cfg: &millstone_kernel::WorldConfig, a: f64) -> millstone_kernel::Laws<millstone_kernel::law::DynLaw> {
    laws_of(cfg, NO_FRICTION, |p| dyn_with(p, Some(NormalModel::Viscoelastic(ViscoelasticHertz::from_props(p, a))), None))
}

/// The first-order constant equals 3 (5/4)^{3/5} (2/5) B(3/5, 3/2), computed here by quadrature
/// of ∫₀¹ x^{1/2} (1 − x^{5/2})^{1/2} dx.
#[test]
fn first_order_constant_is_the_dissipation_integral() {
    let n = 2_000_000;
    let mut s = 0.0;
    for k in 0..n {
        let x = (k as f64 + 0.5) / n as f64;
        s += x.sqrt() * (1.0 - x.powf(2.5)).sqrt();
    }
    let integral = s / n as f64;
    let c = 3.0 * 1.25f64.powf(0.6) * integral;
    println!("C = {c:.8}, constant {FIRST_ORDER_COEFFICIENT:.8}");
    assert!((c / FIRST_ORDER_COEFFICIENT - 1.0).abs() < 1e-5);
}

/// Weak dissipation: 1 − e follows C (k_n/m*)^{2/5} A v^{1/5} within 1 % over two decades of
/// impact speed (the second-order term is below 0.5 % here).
#[test]
fn weak_dissipation_follows_the_v_one_fifth_law() {
    let cfg = plate(9.5e-8, 0.0);
    let a = 2.0e-8; // s: (k/m)^{2/5} A ≈ 3e-4, 1 − e ≈ 5e-4 … 1.3e-3
    let law = ViscoelasticHertz::new(effective_youngs(&Material::STEEL_SOFT, &Material::STEEL_SOFT), a);
    let m = mass(R);
    for v in [0.05, 0.5, 5.0] {
        let imp = wall_impact(cfg, laws(&cfg, a), v, 0.0, 0.0);
        let theory = 1.0 - law.restitution_first_order(m, R, v);
        let measured = 1.0 - imp.e_n;
        println!("v = {v}: 1 − e = {measured:.4e}, first order {theory:.4e} ({:+.2e})", measured / theory - 1.0);
        assert!((measured / theory - 1.0).abs() < 0.01, "v = {v}: 1 − e = {measured} vs {theory}");
    }
}

/// Strong dissipation (e from 0.2 to 0.8): the kernel's rebound equals an independent RK4
/// integration of m ẍ = −k x^{3/2} − (3/2) A k x^{1/2} ẋ within 0.3 %, for ball–wall and
/// ball–ball, and e falls with the impact speed.
#[test]
fn strong_dissipation_matches_an_independent_integration() {
    let cfg = plate(9.5e-8, 0.0);
    let y = effective_youngs(&Material::STEEL_SOFT, &Material::STEEL_SOFT);
    let m = mass(R);
    for a in [5.0e-6, 3.0e-5] {
        let mut last = f64::INFINITY;
        for v in [0.1, 0.5, 2.0] {
            let wall = wall_impact(cfg, laws(&cfg, a), v, 0.0, 0.0);
            let pair = pair_impact(cfg, laws(&cfg, a), v, 0.0, 0.0);
            for (what, imp, m_eff, r_eff) in [("ball-wall", wall, m, R), ("ball-ball", pair, 0.5 * m, 0.5 * R)] {
                let k = 4.0 / 3.0 * y * r_eff.sqrt();
                let t_c = hertz_time(m_eff, r_eff, y, v);
                let e = rk4_restitution(m_eff, v, t_c, |x, u| k * x.powf(1.5) + 1.5 * a * k * x.sqrt() * u);
                println!("A = {a:e} v = {v} {what}: kernel {:.5}, RK4 {e:.5}", imp.e_n);
                assert!((imp.e_n / e - 1.0).abs() < 3e-3, "A = {a}, v = {v}, {what}: {} vs {e}", imp.e_n);
            }
            assert!(wall.e_n < last, "restitution must fall with speed");
            last = wall.e_n;
        }
    }
}
