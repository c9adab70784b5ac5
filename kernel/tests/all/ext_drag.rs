//! The kernel's air drag (`air_drag`, fitted by `millstone diagnose`) against the analytic
//! fall with quadratic drag: z(t) = z₀ − (v_t²/g) ln cosh(g t / v_t), v_t = √(2 m g/(ρ C_d π R²)).

use crate::ext_support;
use ext_support::*;
use millstone_kernel::law::{DynLaw, Laws};
use millstone_kernel::{BallInit, Coefficients, Drag, Vec3, World};
use std::f64::consts::PI;

#[test]
fn quadratic_drag_fall_matches_the_analytic_solution() {
    let g = 9.81;
    for cd in [0.47, 20.0] {
        let mut cfg = plate(9.5e-7, g);
        cfg.drag = Drag { air_density_kg_m3: 1.204, drag_coefficient: cd, air_viscosity_pa_s: 0.0 };
        let laws: Laws<DynLaw> = cfg.laws_with(Coefficients::CALIBRATED, DynLaw::paper).unwrap();
        let mut w = Box::new(World::<1, 8, DynLaw>::new(cfg, laws).unwrap());
        let z0 = 1.0;
        w.add_ball(BallInit { position: Vec3::new(0.0, 0.0, z0), radius: R, ..BallInit::default() }).unwrap();
        let m = w.balls().mass[0];
        let vt = (2.0 * m * g / (1.204 * cd * PI * R * R)).sqrt();
        let t_end = 0.4;
        w.run((t_end / cfg.dt) as u64).unwrap();
        let t = w.time();
        let z = z0 - vt * vt / g * (g * t / vt).cosh().ln();
        let v = -vt * (g * t / vt).tanh();
        let free = z0 - 0.5 * g * t * t;
        println!("C_d {cd}: z {:.6} analytic {z:.6} (free fall {free:.6}), v {:.6} analytic {v:.6}", w.balls().position.z[0], w.balls().velocity.z[0]);
        assert!((w.balls().position.z[0] - z).abs() < 2e-6);
        assert!((w.balls().velocity.z[0] / v - 1.0).abs() < 1e-4);
        let l = *w.ledger();
        let rel = l.residual() / (m * g * (z0 - z));
        println!("drag {:.4e} J, ledger residual {rel:.2e} of the drop energy", l.total.drag);
        assert!(l.total.drag > 0.0 && rel.abs() < 1e-5);
    }
}
