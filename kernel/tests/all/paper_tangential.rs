//! The paper's readings of Eq. (18) (`collisions::PaperTangential`), each against its theory:
//!
//! - in the law: while a contact sticks the damping term before the limit is the damping applied,
//!   bit for bit, and the trial force is not scaled; while it slides the term is −γ_t V_t in full
//!   and the scale brings the trial force exactly to μ F;
//! - over a gross-sliding impact on a plate (every step of contact slides), the damping term
//!   before the limit integrates to ∫ γ_t(δ) V_c² dt, with δ(t) and the contact-point speed V_c(t)
//!   from an independent RK4 of the same contact (Hertz–dashpot normal motion, friction μ K_n δ
//!   slowing V_c at 7/2 μ F / m for a solid sphere), the scaled reading to
//!   ∫ s γ_t V_c² dt with s = μ F / (μ F + K_t V_c dt + γ_t V_c), the applied damping to almost
//!   nothing, and `with_sliding` adds the Coulomb sliding work to the applied damping.

use crate::ext_support;
use ext_support::*;
use millstone_kernel::collisions::PaperTangential;
use millstone_kernel::law::mindlin::TangentialHistory;
use millstone_kernel::law::{DynLaw, Kinematics, MindlinHistory, NormalOutput, TangentialLaw};
use millstone_kernel::material::{damping_ratio, InteractionProps};
use millstone_kernel::{BallInit, Coefficients, Vec3};

const C: Coefficients = Coefficients { restitution: 0.5, sliding_friction: 0.3, rolling_friction: 0.0 };

/// A contact at δ_n = 2e-5 m with the spring at `frac` of the limit after this step's stretch
/// and tangential speed `v_t`: the law's output and the limit μ F.
fn contact(p: &InteractionProps, frac: f64, v_t: f64) -> (millstone_kernel::law::TangentialOutput, f64, f64) {
    let law = MindlinHistory::from_props(p);
    let r_eff = R;
    let m_eff = mass(R);
    let delta_n = 2e-5;
    let a = (r_eff * delta_n).sqrt();
    let f_el = 4.0 / 3.0 * p.y_eff * a * delta_n;
    let k_t = 8.0 * p.g_eff * a;
    let beta = damping_ratio(p.coefficients.restitution);
    let gamma_t = 2.0 * (5.0f64 / 6.0).sqrt() * (-beta) * (k_t * m_eff).sqrt();
    let dt = 9.5e-7;
    let limit = p.coefficients.sliding_friction * f_el;
    let d_old = frac * limit / k_t - v_t * dt;
    let k = Kinematics {
        delta_n,
        normal: Vec3::new(0.0, 0.0, 1.0),
        v_n: 0.0,
        v_t: Vec3::new(v_t, 0.0, 0.0),
        omega_rel: Vec3::ZERO,
        r_eff,
        m_eff,
        lever_i: R,
        lever_j: 0.0,
        inertia_eff: 1.0,
        dt,
        inv_dt: 1.0 / dt,
    };
    let n = NormalOutput {
        f_elastic: f_el,
        f_damping: 0.0,
        contact_radius: a,
        sqrt_radius_mass: (a * m_eff).sqrt(),
        load: f_el,
        stored: 0.0,
    };
    let mut h = TangentialHistory { delta_t: Vec3::new(d_old, 0.0, 0.0), k_t };
    (law.force(&mut h, &k, &n, f_el), limit, gamma_t)
}

#[test]
fn damping_term_before_the_limit_in_the_law() {
    let cfg = plate(9.5e-7, 0.0);
    let (_, p) = cfg.interaction_props(C).unwrap();
    // Sticking: spring at 10 % of the limit, a slow creep whose damping keeps the sum below it.
    let (o, _, _) = contact(&p, 0.1, 1e-4);
    assert!(!o.sliding);
    assert_eq!(o.damping_trial, o.damping, "sticking: the term before the limit is the damping applied");
    assert_eq!(o.trial_scale, 1.0);
    // Gross sliding: the spring alone at 1.5 × the limit. No damping applied; the term before the
    // limit is −γ_t V_t; the scale brings the trial force to the limit.
    for v in [0.01, 0.3] {
        let (o, limit, gamma_t) = contact(&p, 1.5, v);
        assert!(o.sliding && o.damping == Vec3::ZERO);
        assert!((o.damping_trial.x / (-gamma_t * v) - 1.0).abs() < 1e-12, "{:?} vs {}", o.damping_trial, -gamma_t * v);
        let trial = 1.5 * limit + gamma_t * v;
        assert!((o.trial_scale * trial / limit - 1.0).abs() < 1e-9, "scale {} for trial {trial}, limit {limit}", o.trial_scale);
    }
    // Spring below the limit, spring + damping above: the damping applied is scaled down to the
    // limit; the term before it is the whole −γ_t V_t.
    let (o, limit, gamma_t) = contact(&p, 0.9, 0.05);
    assert!(o.sliding && o.damping.x > o.damping_trial.x && o.damping.x < 0.0);
    assert!((o.damping_trial.x / (-gamma_t * 0.05) - 1.0).abs() < 1e-12);
    assert!(((o.force.norm() - limit) / limit).abs() < 1e-9);
}

/// The independent gross-sliding impact: returns (∫ γ_t V_c² dt, ∫ s γ_t V_c² dt, ∫ μ F |V_c| dt).
fn sliding_impact_theory(p: &InteractionProps, v_n: f64, v_t: f64, dt: f64) -> (f64, f64, f64) {
    let m = mass(R);
    let beta = damping_ratio(p.coefficients.restitution);
    let mu = p.coefficients.sliding_friction;
    let c = 2.0 * (5.0f64 / 6.0).sqrt() * (-beta);
    // State (δ, u = dδ/dt, V_c); the normal motion does not feel friction on a flat plate.
    let deriv = |d: f64, u: f64, _vc: f64| -> [f64; 3] {
        if d <= 0.0 {
            return [u, 0.0, 0.0];
        }
        let a = (R * d).sqrt();
        let f_el = 4.0 / 3.0 * p.y_eff * a * d;
        let gamma_n = c * (2.0 * p.y_eff * a * m).sqrt();
        [u, -(f_el + gamma_n * u) / m, -3.5 * mu * f_el / m]
    };
    let integrand = |d: f64, vc: f64| -> [f64; 3] {
        if d <= 0.0 {
            return [0.0; 3];
        }
        let a = (R * d).sqrt();
        let k_t = 8.0 * p.g_eff * a;
        let gamma_t = c * (k_t * m).sqrt();
        let limit = mu * 4.0 / 3.0 * p.y_eff * a * d;
        let s = limit / (limit + k_t * vc * dt + gamma_t * vc);
        [gamma_t * vc * vc, s * gamma_t * vc * vc, limit * vc]
    };
    let h = 1e-10;
    let (mut d, mut u, mut vc) = (0.0f64, v_n, v_t);
    let mut acc = [0.0f64; 3];
    let mut touched = false;
    for _ in 0..10_000_000 {
        let k1 = deriv(d, u, vc);
        let s2 = [d + 0.5 * h * k1[0], u + 0.5 * h * k1[1], vc + 0.5 * h * k1[2]];
        let k2 = deriv(s2[0], s2[1], s2[2]);
        let s3 = [d + 0.5 * h * k2[0], u + 0.5 * h * k2[1], vc + 0.5 * h * k2[2]];
        let k3 = deriv(s3[0], s3[1], s3[2]);
        let s4 = [d + h * k3[0], u + h * k3[1], vc + h * k3[2]];
        let k4 = deriv(s4[0], s4[1], s4[2]);
        let (i1, i2, i4) = (integrand(d, vc), integrand(s2[0], s2[2]), integrand(s4[0], s4[2]));
        for q in 0..3 {
            acc[q] += h / 6.0 * (i1[q] + 4.0 * i2[q] + i4[q]);
        }
        d += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
        u += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
        vc += h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]);
        assert!(vc > 0.0, "the independent impact stopped sliding");
        touched |= d > 0.0;
        if touched && d <= 0.0 {
            return (acc[0], acc[1], acc[2]);
        }
    }
    panic!("the independent impact did not end");
}

#[test]
fn gross_sliding_impact_against_an_independent_integration() {
    let dt = 9.5e-7;
    let cfg = plate(dt, 0.0);
    let (_, p) = cfg.interaction_props(C).unwrap();
    for (speed, angle) in [(1.0f64, 80.0f64), (0.5, 75.0)] {
        let th = angle.to_radians();
        let (v_t, v_n) = (speed * th.sin(), speed * th.cos());
        let laws = cfg.laws_with(C, DynLaw::paper).unwrap();
        let mut w = Box::new(W::<DynLaw>::new(cfg, laws).unwrap());
        w.add_ball(BallInit {
            position: Vec3::new(0.0, 0.0, R + 0.2 * v_n * dt),
            velocity: Vec3::new(v_t, 0.0, -v_n),
            angular_velocity: Vec3::ZERO,
            radius: R,
        })
        .unwrap();
        let mut touched = false;
        for _ in 0..(0.01 / dt) as u64 {
            w.step().unwrap();
            let gap = w.balls().position.z[0] - R;
            touched |= gap < 0.0;
            if touched && gap > 0.0 {
                break;
            }
        }
        w.step().unwrap();
        let k = w.collisions().ball_wall;
        assert_eq!(k.count, 1, "one collision");
        let (uncapped, scaled, sliding) = sliding_impact_theory(&p, v_n, v_t, dt);
        let got = |r: PaperTangential| r.sum(&k);
        println!(
            "{speed} m/s at {angle}°: uncapped {:.5e} (theory {uncapped:.5e}), scaled {:.5e} ({scaled:.5e}), \
             applied {:.3e}, sliding {:.5e} ({sliding:.5e})",
            got(PaperTangential::Uncapped),
            got(PaperTangential::Scaled),
            got(PaperTangential::Applied),
            k.sum_sliding
        );
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        assert!(rel(got(PaperTangential::Uncapped), uncapped) < 2e-3, "uncapped reading against theory");
        assert!(rel(got(PaperTangential::Scaled), scaled) < 5e-3, "scaled reading against theory");
        assert!(rel(k.sum_sliding, sliding) < 5e-3, "sliding work against theory");
        assert!(got(PaperTangential::Applied) < 1e-3 * uncapped, "gross sliding applies (almost) no damping");
        assert_eq!(got(PaperTangential::WithSliding), k.sum_tangential + k.sum_sliding);
        // Far apart: the readings are worth telling apart.
        assert!(uncapped > 10.0 * sliding || sliding > 10.0 * uncapped || rel(uncapped, sliding) > 0.5);
    }
}
