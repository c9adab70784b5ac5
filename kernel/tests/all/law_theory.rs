//! The contact laws checked against theory: Hertz contact time and overlap, restitution
//! recovered from the damping, the clamp convention, oblique impacts against rigid-body sliding
//! theory, rolling friction, and a ball at rest.

use crate::common;
use common::*;
use millstone_kernel::law::{Laws, NormalClamp};
use millstone_kernel::material::effective_youngs;
use millstone_kernel::timestep::{hertz_max_overlap, hertz_time};
use millstone_kernel::{Coefficients, Material, Vec3, WorldConfig};

const R: f64 = 0.005;

fn mass(r: f64) -> f64 {
    7700.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

#[test]
fn hertz_contact_time_and_overlap_within_one_percent() {
    let cfg = quiet_config();
    let y = effective_youngs(&Material::STEEL_SOFT, &Material::STEEL_SOFT);
    let m = mass(R);
    for v in [0.1, 1.0, 5.0] {
        let wall = wall_impact(cfg, elastic(0.0), R, v, 0.0);
        let pair = pair_impact(cfg, elastic(0.0), R, v, 0.0);
        for (what, imp, m_eff, r_eff) in [("ball-wall", wall, m, R), ("ball-ball", pair, 0.5 * m, 0.5 * R)] {
            let t = hertz_time(m_eff, r_eff, y, v);
            let d = hertz_max_overlap(m_eff, r_eff, y, v);
            let (et, ed) = (imp.duration / t - 1.0, imp.max_overlap / d - 1.0);
            println!("{what} v={v}: t_c {:.4e} (theory {t:.4e}, {et:+.2e}), δ_max {:.4e} (theory {d:.4e}, {ed:+.2e})", imp.duration, imp.max_overlap);
            assert!(et.abs() < 0.01, "{what} at {v} m/s: contact time off by {et}");
            assert!(ed.abs() < 0.01, "{what} at {v} m/s: max overlap off by {ed}");
        }
    }
}

#[test]
fn restitution_recovered_from_damping() {
    let cfg = quiet_config();
    for e in [0.3, 0.68] {
        let c = Coefficients { restitution: e, sliding_friction: 0.0, rolling_friction: 0.0 };
        for v in [0.1, 1.0, 5.0] {
            for (what, imp) in [("ball-wall", wall_impact(cfg, c, R, v, 0.0)), ("ball-ball", pair_impact(cfg, c, R, v, 0.0))] {
                let err = imp.e_n / e - 1.0;
                println!("{what} e={e} v={v}: measured {:.5} ({err:+.2e})", imp.e_n);
                assert!(err.abs() < 0.005, "{what} e={e} v={v}: restitution {} off by {err}", imp.e_n);
            }
        }
    }
}

/// With the force clamped at zero the balls leave before the attractive tail: restitution rises
/// above e. The expected values come from integrating m δ'' = −k δ^{3/2} − c δ^{1/4} δ' with the
/// clamp to convergence (dimensionless, step 1e-5): e = 0.3 → 0.3971, e = 0.68 → 0.7007.
#[test]
fn clamp_raises_restitution() {
    let cfg = quiet_config();
    for (e, expected) in [(0.3, 0.3971), (0.68, 0.7007)] {
        let c = Coefficients { restitution: e, sliding_friction: 0.0, rolling_friction: 0.0 };
        let mut laws = cfg.paper_laws(c).unwrap();
        laws.ball_wall.normal.clamp = NormalClamp::NonAttractive;
        let mut w = world_with(cfg, laws, &[ball([cfg.amplitude_m, 0.0, -0.025 + R + 1e-7], [0.0, 0.0, -1.0], R)]);
        w.run(2000).unwrap();
        let got = w.balls().velocity.z[0];
        println!("clamped e={e}: {got:.5} (expected {expected})");
        assert!((got / expected - 1.0).abs() < 0.005, "clamped restitution {got} for e = {e}");
        assert!(got > e * 1.02);
    }
}

fn sliding_theory(e: f64, mu: f64, angle_deg: f64) -> (f64, f64) {
    (1.0 - mu * (1.0 + e) / angle_deg.to_radians().tan(), 2.5 * mu * (1.0 + e))
}

/// Normalised oblique rebound of a ball–wall impact depends only on angle, e, μ (and ν): the
/// same at any speed, size and stiffness; above the sliding angle tan θ > 7/2 μ (1+e) it is
/// rigid-body sliding theory.
#[test]
fn oblique_wall_impacts_are_scale_free_and_follow_sliding_theory() {
    let (e, mu) = (0.68, 0.3);
    let c = Coefficients { restitution: e, sliding_friction: mu, rolling_friction: 0.0 };
    let base = quiet_config();
    let stiff = |y: f64, dt: f64| WorldConfig {
        ball: Material { youngs_modulus_pa: y, ..Material::STEEL_SOFT },
        wall: Material { youngs_modulus_pa: y, ..Material::STEEL_SOFT },
        dt,
        ..base
    };
    let sliding_angle = (3.5 * mu * (1.0 + e)).atan().to_degrees();
    for angle in [5.0, 15.0, 30.0, 45.0, 60.0, 70.0, 80.0, 85.0] {
        let reference = wall_impact(base, c, R, 1.0, angle);
        let variants = [
            ("0.1 m/s", wall_impact(base, c, R, 0.1, angle)),
            ("5 m/s", wall_impact(base, c, R, 5.0, angle)),
            ("5 mm ball", wall_impact(base, c, 0.0025, 1.0, angle)),
            ("20.5 GPa", wall_impact(stiff(20.5e9, 3e-7), c, R, 1.0, angle)),
            ("205 GPa", wall_impact(stiff(205e9, 9.5e-8), c, R, 1.0, angle)),
        ];
        for (what, v) in variants {
            let (de, ds) = (v.e_t - reference.e_t, v.spin - reference.spin);
            assert!(de.abs() < 2e-3 && ds.abs() < 2e-3, "{angle}°, {what}: e_t {} vs {}, spin {} vs {}", v.e_t, reference.e_t, v.spin, reference.spin);
        }
        let (et, spin) = sliding_theory(e, mu, angle);
        println!("{angle}°: e_t {:.5} spin {:.5}; theory (gross sliding) {et:.5} {spin:.5}", reference.e_t, reference.spin);
        if angle > sliding_angle {
            assert!((reference.e_t - et).abs() < 2e-3, "{angle}°: e_t {} vs theory {et}", reference.e_t);
            assert!((reference.spin / spin - 1.0).abs() < 2e-3, "{angle}°: spin {} vs theory {spin}", reference.spin);
        }
    }
}

/// Ball–ball and ball–wall contacts run the same law on the same normalised variables, so their
/// normalised rebounds agree — up to the one thing a flat wall does not have: two balls sliding
/// past each other turn their contact normal during the contact, by φ ≈ V_t t_c / 2R ≈
/// 1.5 (δ_max/R*) tan θ, which changes the tangential rebound by about V_n φ / V_t and the spin by
/// about φ tan θ. So the difference is bounded by 1.5 (δ_max/R*)(1 + tan θ) and must shrink with
/// the overlap: a hundred times stiffer balls (δ_max/R* 6.3 times smaller) must agree at least
/// four times better.
#[test]
fn oblique_ball_ball_matches_ball_wall_up_to_normal_rotation() {
    let (e, mu) = (0.68, 0.3);
    let c = Coefficients { restitution: e, sliding_friction: mu, rolling_friction: 0.0 };
    let soft = quiet_config();
    let hard = WorldConfig {
        ball: Material::STEEL,
        wall: Material::STEEL,
        dt: 9.5e-8,
        limits: millstone_kernel::timestep::StepLimits { max_rayleigh_fraction: 0.2, ..Default::default() },
        ..soft
    };
    let y_soft = effective_youngs(&Material::STEEL_SOFT, &Material::STEEL_SOFT);
    let y_hard = effective_youngs(&Material::STEEL, &Material::STEEL);
    for angle in [5.0f64, 30.0, 60.0, 80.0] {
        let v_n = angle.to_radians().cos();
        let mut gaps = [0.0; 2];
        for (k, (cfg, y)) in [(soft, y_soft), (hard, y_hard)].into_iter().enumerate() {
            let w = wall_impact(cfg, c, R, 1.0, angle);
            let p = pair_impact(cfg, c, R, 1.0, angle);
            let gap = (w.e_t - p.e_t).abs().max((w.spin - p.spin).abs() / 2.5);
            let ratio = hertz_max_overlap(0.5 * mass(R), 0.5 * R, y, v_n) / (0.5 * R);
            println!("{angle}° Y*={y:.3e}: wall e_t {:.5} spin {:.5}, pair e_t {:.5} spin {:.5}, gap {gap:.2e}, δ/R* {ratio:.2e}", w.e_t, w.spin, p.e_t, p.spin);
            let bound = 1.5 * ratio * (1.0 + angle.to_radians().tan());
            assert!(gap < bound, "{angle}°: ball-ball differs from ball-wall by {gap}, bound {bound}");
            gaps[k] = gap;
        }
        assert!(gaps[1] < gaps[0] / 4.0, "{angle}°: stiffer balls should agree better: {gaps:?}");
    }
}

/// A ball rolling without slip on the jar floor decelerates at a = (5/7) μ_r g: Eq. (16) with
/// lever R and load m g, τ = μ_r m g R, on a sphere of inertia 2/5 m R².
#[test]
fn rolling_friction_stops_a_rolling_ball_at_the_eq16_rate() {
    for (mu_r, v0) in [(0.045, 0.1), (0.01, 0.05)] {
        let cfg = WorldConfig { grid_every: 0, ..WorldConfig::default() };
        let c = Coefficients { restitution: 0.3, sliding_friction: 0.3, rolling_friction: mu_r };
        let laws = cfg.paper_laws(c).unwrap();
        let y_floor = -0.020 + R; // straight wall at y = −20 mm under gravity −y
        let b = millstone_kernel::BallInit {
            position: Vec3::new(cfg.amplitude_m - 0.008, y_floor, 0.0),
            velocity: Vec3::new(v0, 0.0, 0.0),
            angular_velocity: Vec3::new(0.0, 0.0, -v0 / R),
            radius: R,
        };
        let mut w = world_with(cfg, laws, &[b]);
        let g = 9.81;
        let a = 5.0 / 7.0 * mu_r * g;
        // Let the contact settle in, then fit the deceleration over the middle of the roll.
        let t_stop = v0 / a;
        w.run((0.05 * t_stop / cfg.dt) as u64).unwrap();
        let (t1, v1) = (w.time(), w.balls().velocity.x[0]);
        w.run((0.85 * t_stop / cfg.dt) as u64).unwrap();
        let (t2, v2) = (w.time(), w.balls().velocity.x[0]);
        let measured = (v1 - v2) / (t2 - t1);
        println!("μ_r = {mu_r}: deceleration {measured:.5} m/s², Eq. (16) gives {a:.5}");
        assert!((measured / a - 1.0).abs() < 0.01, "deceleration {measured} vs {a}");
        // And it comes to rest and stays there (no chatter of the constant torque).
        w.run((0.5 * t_stop / cfg.dt) as u64).unwrap();
        let v = w.balls().velocity.get(0).norm();
        let wz = w.balls().angular_velocity.get(0).norm();
        assert!(v < 1e-6 && wz < 1e-3, "ball still moving: v = {v}, ω = {wz}");
    }
}

/// A ball that has come to rest on the jar floor stays at rest for 1 s, at the static Hertz
/// overlap δ = (m g / (4/3 Y* √R))^{2/3}.
#[test]
fn ball_at_rest_stays_at_rest_for_one_second() {
    let cfg = WorldConfig { grid_every: 0, ..WorldConfig::default() };
    let laws: Laws<_> = cfg.paper_laws(Coefficients::CALIBRATED).unwrap();
    let m = mass(R);
    let y = effective_youngs(&cfg.ball, &cfg.wall);
    let delta = (m * 9.81 / (4.0 / 3.0 * y * R.sqrt())).powf(2.0 / 3.0);
    let start = Vec3::new(cfg.amplitude_m + 0.003, -0.020 + R + 1e-7, 0.004);
    let mut w = world_with(cfg, laws, &[ball(start.to_array(), [0.0; 3], R)]);
    w.run(50_000).unwrap();
    let p0 = w.balls().position.get(0);
    let sunk = start.y - 1e-7 - p0.y;
    assert!((sunk / delta - 1.0).abs() < 1e-3, "static overlap {sunk}, Hertz {delta}");
    let count0 = w.collisions().ball_wall.count;
    let steps = (1.0 / cfg.dt) as u64;
    let mut max_dev: f64 = 0.0;
    for _ in 0..steps / 1000 {
        w.run(1000).unwrap();
        max_dev = max_dev.max((w.balls().position.get(0) - p0).norm());
    }
    let v = w.balls().velocity.get(0).norm();
    println!("after {} s: max displacement {max_dev:.3e} m, speed {v:.3e} m/s", w.time());
    assert!(max_dev < 1e-9, "ball moved {max_dev} m");
    assert!(v < 1e-9);
    assert_eq!(w.collisions().ball_wall.count, count0, "the resting contact must not break");
}
