//! The liquid bridge (`WorldConfig::bridge`, `law::LiquidBridge`) in the world against its
//! closed forms: a ball through the film follows v_n(d) = v_n(h_f) + (6π μ R*²/m*) ln(h_f/d), a
//! ball leaving an elastic contact pays the capillary work W = ∫₀^{d_r} |F_cap| dd
//! (v_out² = v_in² − 2W/m*), the slip of a ball sliding in the film decays at the tangential
//! rate c_t/m_t, a pair's bridge acts equally and oppositely, forms at h_f and breaks at d_r, and
//! a world with bridges resumes from a snapshot bit for bit.

use crate::ext_support;
use ext_support::*;
use millstone_kernel::law::{DynLaw, LiquidBridge};
use millstone_kernel::snapshot::StateVisitor;
use millstone_kernel::{BallInit, Coefficients, Vec3, WorldConfig};

const ELASTIC: Coefficients = Coefficients { restitution: 1.0, sliding_friction: 0.0, rolling_friction: 0.0 };

fn world(cfg: WorldConfig) -> Box<W<DynLaw>> {
    Box::new(W::<DynLaw>::new(cfg, cfg.laws_with(ELASTIC, DynLaw::paper).unwrap()).unwrap())
}

fn plate_with(bridge: LiquidBridge) -> WorldConfig {
    WorldConfig { bridge, ..plate(9.5e-7, 0.0) }
}

/// Approach through a viscous film, no contact yet: nothing before the film forms; then the
/// speed at each gap is the log law's to within one step's change at that gap, at dt and at
/// dt/2 (semi-implicit Euler, first order in dt: where the film forms between two steps and the
/// one-sided sum of the force are each up to one step's change).
#[test]
fn approach_through_the_film_follows_the_log_law() {
    let b = LiquidBridge::viscous(0.1, 2e-4, 5e-4, 1e-6);
    let m = mass(R);
    let v0 = 0.2;
    let gaps = [1.5e-4, 1e-4, 5e-5, 2e-5, 1e-5];
    // (gap, speed error, one step's speed change there) at each gap of `gaps`.
    let approach = |dt: f64| -> Vec<(f64, f64, f64)> {
        let mut w = world(WorldConfig { bridge: b, ..plate(dt, 0.0) });
        w.add_ball(BallInit { position: Vec3::new(0.0, 0.0, R + 3e-4), velocity: Vec3::new(0.0, 0.0, -v0), radius: R, ..BallInit::default() }).unwrap();
        let mut out = vec![];
        while out.len() < gaps.len() {
            let v_before = w.balls().velocity.z[0];
            w.step().unwrap();
            let g = w.balls().position.z[0] - R;
            if g > b.film_thickness_m {
                assert_eq!(w.balls().velocity.z[0], v_before, "no force before the film forms");
            }
            if g <= gaps[out.len()] {
                let law = -v0 + b.viscous_speed_change(b.film_thickness_m, g, R, m);
                let one_step = b.viscous_speed_change(g, g - v_before.abs() * dt, R, m);
                out.push((g, w.balls().velocity.z[0] - law, one_step));
            }
        }
        assert_eq!(w.bridge_count(), (0, 1));
        out
    };
    let (coarse, fine) = (approach(9.5e-7), approach(4.75e-7));
    for ((g, e, step), (_, e2, step2)) in coarse.iter().zip(&fine) {
        println!("gap {g:.3e} m: speed − law {e:+.3e} m/s (one step's change {step:.3e}); at dt/2 {e2:+.3e} ({step2:.3e})");
        assert!(e.abs() < *step && e2.abs() < *step2, "gap {g}: error {e}, {e2} above one step's change {step}, {step2}");
    }
}

/// A ball sliding parallel to the plate inside the film (no gravity, no normal motion): the slip
/// of its contact point decays as exp(−c_t t / m_t), c_t = 6π μ R (8/15 ln(R/d) + 0.9588),
/// 1/m_t = 1/m + R²/I = 3.5/m, to 1e-3 (first order in dt); the gap stays.
#[test]
fn slip_in_the_film_decays_at_the_tangential_rate() {
    let b = LiquidBridge::viscous(0.2, 3e-5, 2e-4, 1e-6);
    let mut w = world(plate_with(b));
    let gap = 2e-5;
    w.add_ball(BallInit { position: Vec3::new(0.0, 0.0, R + gap), velocity: Vec3::new(0.3, 0.0, 0.0), radius: R, ..BallInit::default() }).unwrap();
    let m_t = mass(R) / 3.5;
    let rate = b.tangential_coefficient(gap, R) / m_t;
    let t_end = 1.0 / rate;
    let steps = (t_end / 9.5e-7).round() as u64;
    w.run(steps).unwrap();
    let bl = w.balls();
    // Contact point at centre − R ẑ: slip = v_x − ω_y R.
    let slip = bl.velocity.x[0] - bl.angular_velocity.y[0] * R;
    let want = 0.3 * (-(rate * steps as f64 * 9.5e-7)).exp();
    println!("slip {slip:.6} m/s after {steps} steps, law {want:.6} (rate {rate:.1}/s)");
    assert!((slip / want - 1.0).abs() < 1e-3, "slip {slip} vs {want}");
    assert!((bl.position.z[0] - R - gap).abs() < 1e-12, "the gap moved: {}", bl.position.z[0] - R);
}

/// An elastic impact with a capillary bridge formed at contact: the ball leaves slower by the
/// capillary work, v_out² = v_in² − 2W/m (the attraction in contact is returned within it), to
/// 1 % of 2W/m; the bridge breaks at d_r and the ledger closes.
#[test]
fn separation_pays_the_capillary_work() {
    let b = LiquidBridge::viscous(0.0, 0.0, 3e-4, 1e-6).with_capillary(0.07, 0.2, 1e-10);
    let cfg = plate_with(b);
    let m = mass(R);
    let work = b.capillary_work(0.0, b.rupture_distance_m, R);
    for v_in in [0.03, 0.05, 0.1] {
        let mut w = world(cfg);
        w.add_ball(BallInit { position: Vec3::new(0.0, 0.0, R + 1e-6), velocity: Vec3::new(0.0, 0.0, -v_in), radius: R, ..BallInit::default() }).unwrap();
        let e0 = w.ledger().now.total();
        let mut formed = false;
        for _ in 0..200_000 {
            w.step().unwrap();
            formed |= w.bridge_count().1 == 1;
            if formed && w.bridge_count().1 == 0 {
                break;
            }
        }
        assert!(formed && w.bridge_count().1 == 0, "the bridge formed and broke");
        let v_out = w.balls().velocity.z[0];
        let want2 = v_in * v_in - 2.0 * work / m;
        println!("v_in {v_in}: v_out² {:.6e}, law {want2:.6e} (2W/m = {:.3e})", v_out * v_out, 2.0 * work / m);
        assert!((v_out * v_out - want2).abs() < 0.01 * 2.0 * work / m, "v_in {v_in}: v_out {v_out}");
        let l = w.ledger();
        let c = l.total.ball_wall.cohesion;
        assert!((c / work - 1.0).abs() < 0.01, "cohesion channel {c} J vs W {work} J");
        assert!(l.residual().abs() < 1e-4 * e0, "ledger residual {:e} of {e0:e} J", l.residual());
    }
}

/// Two balls with a viscous and capillary bridge: total momentum is kept to round-off, the
/// bridge forms at h_f on approach and exists until the gap passes d_r, and its energy is in the
/// ball–ball cohesion channel with the ledger closed.
#[test]
fn pair_bridge_is_equal_and_opposite_and_breaks_at_the_rupture_distance() {
    let b = LiquidBridge::viscous(0.02, 5e-5, 4e-4, 2e-6).with_capillary(0.02, 0.0, 1e-10);
    let cfg = WorldConfig { bridge: b, ..plate(9.5e-7, 0.0) };
    let mut w = Box::new(W::<DynLaw>::new(cfg, cfg.laws_with(Coefficients { restitution: 0.8, ..ELASTIC }, DynLaw::paper).unwrap()).unwrap());
    let z = 0.05;
    let gap0 = 2e-4;
    for (s, r) in [(1.0, R), (-1.0, 0.7 * R)] {
        let x = if s > 0.0 { -(R + 0.5 * gap0) } else { 0.7 * R + 0.5 * gap0 };
        w.add_ball(BallInit { position: Vec3::new(x, 0.0, z), velocity: Vec3::new(0.4 * s, 0.01 * s, 0.0), radius: r, ..BallInit::default() }).unwrap();
    }
    let (m0, m1) = (mass(R), mass(0.7 * R));
    let p0 = w.balls().velocity.get(0) * m0 + w.balls().velocity.get(1) * m1;
    let e0 = w.ledger().now.total();
    let gap = |w: &W<DynLaw>| (w.balls().position.get(1) - w.balls().position.get(0)).norm() - 1.7 * R;
    let (mut formed_at, mut broke_at, mut prev) = (None, None, gap(&w));
    for _ in 0..100_000 {
        w.step().unwrap();
        let g = gap(&w);
        let n = w.bridge_count().0;
        if formed_at.is_none() && n == 1 {
            formed_at = Some(g);
            assert!(g <= b.film_thickness_m && prev > b.film_thickness_m, "formed at gap {g}");
        }
        if formed_at.is_some() && n == 0 {
            broke_at = Some(g);
            assert!(g > b.rupture_distance_m && prev <= b.rupture_distance_m, "broke at gap {g}");
            break;
        }
        prev = g;
        let p = w.balls().velocity.get(0) * m0 + w.balls().velocity.get(1) * m1;
        assert!((p - p0).norm() < 1e-15, "momentum {p:?} vs {p0:?}");
    }
    assert!(formed_at.is_some() && broke_at.is_some(), "formed {formed_at:?}, broke {broke_at:?}");
    let l = w.ledger();
    assert!(l.total.ball_ball.cohesion > 0.0, "bridge energy {}", l.total.ball_ball.cohesion);
    assert!(l.residual().abs() < 1e-4 * e0, "ledger residual {:e} of {e0:e}", l.residual());
}

/// A world with bridges saved mid-bridge and restored into a fresh world goes on bit for bit.
#[test]
fn bridges_resume_from_a_snapshot() {
    struct Tape(Vec<u64>, usize, bool);
    impl StateVisitor for Tape {
        fn f64(&mut self, x: &mut f64) {
            let mut b = x.to_bits();
            self.u64(&mut b);
            *x = f64::from_bits(b);
        }
        fn u64(&mut self, x: &mut u64) {
            if self.2 {
                *x = self.0[self.1];
                self.1 += 1;
            } else {
                self.0.push(*x);
            }
        }
    }
    let b = LiquidBridge::viscous(0.05, 0.0, 3e-4, 1e-6);
    let cfg = WorldConfig { bridge: b, ..plate(9.5e-7, 9.81) };
    let mut a = world(cfg);
    a.add_ball(BallInit { position: Vec3::new(0.0, 0.0, R + 1e-4), velocity: Vec3::new(0.1, 0.0, -0.3), radius: R, ..BallInit::default() }).unwrap();
    a.add_ball(BallInit { position: Vec3::new(0.0101, 0.0, R + 2e-3), velocity: Vec3::new(-0.2, 0.0, -0.3), radius: R, ..BallInit::default() }).unwrap();
    let mut saw = (0, 0);
    for _ in 0..3000 {
        a.step().unwrap();
        let c = a.bridge_count();
        saw = (saw.0.max(c.0), saw.1.max(c.1));
        if c.1 > 0 && a.step_count() > 500 {
            break;
        }
    }
    assert!(saw.1 > 0, "a wall bridge formed");
    let mut tape = Tape(vec![], 0, false);
    a.visit_state(&mut tape).unwrap();
    let mut b2 = world(cfg);
    b2.add_ball(BallInit { position: Vec3::new(0.0, 0.0, 0.02), radius: R, ..BallInit::default() }).unwrap();
    b2.add_ball(BallInit { position: Vec3::new(0.02, 0.0, 0.02), radius: R, ..BallInit::default() }).unwrap();
    tape.2 = true;
    b2.visit_state(&mut tape).unwrap();
    assert_eq!(a.bridge_count(), b2.bridge_count());
    for _ in 0..5000 {
        a.step().unwrap();
        b2.step().unwrap();
    }
    assert_eq!(a.state_hash(), b2.state_hash());
}
