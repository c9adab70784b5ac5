//! The energy ledger closes: for a single collision within 1e-3 of the impact energy, and over a
//! 0.2 s driven run of the reference case within 1 % of the jar's work; the drive power of
//! Eq. (25) equals F·v_jar.

use crate::common;
use common::*;
use millstone_kernel::fill::ball_count_for_fill;
use millstone_kernel::{Coefficients, HertzMindlin, World, WorldConfig};

#[test]
fn single_collision_closes() {
    let cfg = quiet_config();
    for c in [Coefficients::CALIBRATED, Coefficients::STANDARD] {
        for angle in [0.0, 30.0, 75.0] {
            for speed in [0.5, 3.0] {
                let w = wall_impact(cfg, c, 0.005, speed, angle);
                let p = pair_impact(cfg, c, 0.005, speed, angle);
                println!("{c:?} {angle}° {speed} m/s: residual/impact energy wall {:.2e}, pair {:.2e}", w.residual, p.residual);
                assert!(w.residual.abs() < 1e-3 && p.residual.abs() < 1e-3);
            }
        }
    }
}

pub type Mill = World<64, 1024, HertzMindlin>;

/// The reference case: 24 × 10 mm balls (10 % fill), calibrated set, settled 0.15 s, then
/// driven at 600 rpm for 0.2 s from rest through the ramp.
fn reference(coefficients: Coefficients) -> Box<Mill> {
    let cfg = WorldConfig::default();
    let mut w = Box::new(Mill::new(cfg, cfg.paper_laws(coefficients).unwrap()).unwrap());
    let n = ball_count_for_fill(0.10, cfg.jar.volume(), 0.010);
    assert_eq!(n, 24);
    w.fill(n, 0.010, 7).unwrap();
    w.run((0.15 / cfg.dt) as u64).unwrap();
    w.reset_statistics();
    w.set_rpm(600.0).unwrap();
    w.run((0.2 / cfg.dt) as u64).unwrap();
    w
}

#[test]
fn driven_reference_run_closes_within_one_percent() {
    for c in [Coefficients::CALIBRATED, Coefficients::STANDARD] {
        let mut w = reference(c);
        let l = *w.ledger();
        let jar = l.total.jar_work;
        let rel = l.residual() / jar;
        println!(
            "{c:?}: W_jar {jar:.4e} J, ΔE {:.4e}, dissipated {:.4e}, spring term {:.3e}, residual {:.2e} of W_jar",
            l.now.total() - l.start.total(),
            l.total.dissipated(),
            l.total.spring_term(),
            rel
        );
        println!("  ball-ball {:?}\n  ball-wall {:?}", l.total.ball_ball, l.total.ball_wall);
        assert!(jar > 0.0, "the jar must do work on the balls");
        assert!(rel.abs() < 0.01, "ledger residual {rel} of W_jar");
        // Every dissipation channel is non-negative, and the ones the model has are used.
        for ch in [l.total.ball_ball, l.total.ball_wall] {
            assert!(ch.normal_damping > 0.0 && ch.tangential_damping > 0.0 && ch.sliding > 0.0 && ch.rolling > 0.0, "{ch:?}");
        }
        // The spring term is shown, and small.
        assert!(l.total.spring_term() != 0.0);
        assert!(l.total.spring_term().abs() < 0.05 * l.total.dissipated());
    }
}

#[test]
fn drive_power_is_force_dot_jar_velocity() {
    let w = reference(Coefficients::CALIBRATED);
    let d = *w.drive();
    let (p, wt) = (d.mean_power(), d.mean_omega_torque());
    println!(
        "<F·v_jar> = {p:.6e} W, <Ω T_drive,z> = {wt:.6e} W, Eq. 24 as written gives {:.4e} W; <T_drive,z> = {:.4e} N m",
        d.mean_power_eq24(),
        d.mean_torque()
    );
    assert!(p > 0.0);
    assert!((wt / p - 1.0).abs() < 1e-9, "Ω T_z and F·v_jar must agree");
    // ∫ F·v_jar dt and the ledger's trapezoidal jar work agree to the integration error.
    let mut w = w;
    let jar = w.ledger().total.jar_work;
    assert!((d.energy / jar - 1.0).abs() < 1e-3, "∫P dt = {} vs W_jar = {jar}", d.energy);
}

/// Every joule a channel books belongs to one collision: the per-collision energies (ended
/// collisions plus the ones still open) add up to the ledger's channels, kind by kind; and the
/// log-binned histograms hold every ended collision.
#[test]
fn collisions_carry_the_ledger_energy() {
    let cfg = WorldConfig::default();
    let mut w = Box::new(Mill::new(cfg, cfg.paper_laws(Coefficients::STANDARD).unwrap()).unwrap());
    w.fill(ball_count_for_fill(0.10, cfg.jar.volume(), 0.010), 0.010, 5).unwrap();
    w.set_rpm(900.0).unwrap();
    w.run((0.3 / cfg.dt) as u64).unwrap();
    let c = w.collisions_with_open();
    let ended = *w.collisions();
    let t = w.ledger().total;
    for (k, ch) in [(&c.ball_ball, t.ball_ball), (&c.ball_wall, t.ball_wall)] {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1e-12);
        assert!(close(k.sum_normal, ch.normal_damping), "{} vs {}", k.sum_normal, ch.normal_damping);
        assert!(close(k.sum_tangential, ch.tangential_damping));
        assert!(close(k.sum_sliding, ch.sliding));
        assert!(close(k.sum_rolling, ch.rolling));
    }
    for k in [&ended.ball_ball, &ended.ball_wall] {
        assert!(k.count > 10);
        assert_eq!(k.hist_normal.total(), k.count);
        assert_eq!(k.hist_tangential.total(), k.count);
    }
}
