//! The collision log: one record per finished collision, the same collisions and energies the
//! kind statistics sum, the impact speeds of the first step of contact, the same bits as a
//! world without it, and an overflow that is an error.

use crate::common;

use common::{ball, laws, quiet_config, world_with};
use millstone_kernel::collision_log::{FinishedCollision, LOG_CAPACITY};
use millstone_kernel::collisions::{CollisionAccumulator, KindStats};
use millstone_kernel::fill::ball_count_for_fill;
use millstone_kernel::{Coefficients, HertzMindlin, Stadium, World, WorldConfig};

type Mill = World<64, 1024, HertzMindlin>;

/// 24 × 10 mm, calibrated, seed 11, settled 20 000 steps, then 600 rpm.
fn mill() -> Box<Mill> {
    let cfg = WorldConfig::default();
    let mut w = Box::new(Mill::new(cfg, cfg.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
    w.fill(ball_count_for_fill(0.1, cfg.jar.volume(), 0.01), 0.01, 11).unwrap();
    w
}

/// The kind statistics made again from the records, in their order.
fn restat(records: &[FinishedCollision], wall: bool) -> KindStats {
    let mut k = KindStats::default();
    for r in records.iter().filter(|r| r.wall == wall) {
        let acc = CollisionAccumulator {
            normal_damping: r.normal_j,
            tangential_damping: r.tangential_j,
            sliding: r.sliding_j,
            rolling: r.rolling_j,
            tangential_uncapped: r.tangential_uncapped_j,
            tangential_scaled: r.tangential_scaled_j,
            ..CollisionAccumulator::opened(r.start_step, r.impact_normal_m_s, r.impact_tangential_m_s)
        };
        k.record(&acc, r.end_step);
    }
    k
}

#[test]
fn records_are_the_collisions_the_statistics_count_and_change_no_bit() {
    let mut logged = mill();
    let mut plain = mill();
    let mut records = Vec::new();
    logged.run_logging(20_000, |r| records.extend_from_slice(r)).unwrap();
    plain.run(20_000).unwrap();
    logged.set_rpm(600.0).unwrap();
    plain.set_rpm(600.0).unwrap();
    logged.reset_statistics();
    plain.reset_statistics();
    let settled = records.len();
    // Drained in pieces: every 7 steps by hand, then by run_logging.
    for _ in 0..2_000 {
        logged.run(7).unwrap();
        logged.drain_collision_log(|r| records.extend_from_slice(r)).unwrap();
    }
    logged.run_logging(86_000, |r| records.extend_from_slice(r)).unwrap();
    plain.run(100_000).unwrap();
    assert_eq!(logged.state_hash(), plain.state_hash(), "the log changed the dynamics");
    let c = *logged.collisions();
    assert_eq!(c, *plain.collisions());
    let driven = &records[settled..];
    assert!(c.ball_ball.count > 100 && c.ball_wall.count > 10, "{c:?}");
    assert_eq!(restat(driven, false), c.ball_ball);
    assert_eq!(restat(driven, true), c.ball_wall);
    for r in &records {
        assert!(r.end_step > r.start_step && r.start_step > 0, "{r:?}");
        assert!(r.end_step <= logged.step_count());
        if r.wall {
            assert!(r.other < 3, "{r:?}");
        } else {
            assert!(r.ball < r.other && (r.other as usize) < logged.balls().len, "{r:?}");
        }
        // Every collision here opened with the log on.
        assert!(r.impact_normal_m_s > 0.0 && r.impact_tangential_m_s >= 0.0, "{r:?}");
    }
    // Ordered by the step they ended at.
    assert!(records.windows(2).all(|w| w[0].end_step <= w[1].end_step));
}

/// Steps until the first collision has ended; its records.
fn first_collision(w: &mut common::Small) -> Vec<FinishedCollision> {
    let mut recs = Vec::new();
    for _ in 0..1000 {
        w.run_logging(100, |x| recs.extend_from_slice(x)).unwrap();
        if !recs.is_empty() {
            break;
        }
    }
    assert_eq!(recs.len(), 1, "{recs:?}");
    recs
}

#[test]
fn impact_speeds_are_those_of_the_first_step() {
    // A ball onto the back face at 2 m/s, 30° from the normal, with a spin, no gravity.
    let cfg = quiet_config();
    let jar = Stadium::EMAX_125ML;
    let (r, vn, vt, spin) = (0.005, 2.0 * 30f64.to_radians().cos(), 2.0 * 30f64.to_radians().sin(), 40.0);
    let mut b = ball([cfg.amplitude_m, 0.0, -0.5 * jar.depth_m + r + 0.3 * vn * cfg.dt], [vt, 0.0, -vn], r);
    b.angular_velocity.y = spin;
    let mut w = world_with(cfg, laws(&cfg, Coefficients::CALIBRATED), &[b]);
    let recs = first_collision(&mut *w);
    let rec = recs[0];
    assert!(rec.wall && rec.ball == 0 && rec.other == 0, "{rec:?}");
    // The contact point moves at v + ω × (−R n), n = +z: along x, vt − ω_y R.
    let vt_contact = vt - spin * r;
    assert!((rec.impact_normal_m_s - vn).abs() < 1e-12, "{rec:?}");
    assert!((rec.impact_tangential_m_s - vt_contact.abs()).abs() < 1e-12, "{rec:?}");
    assert_eq!(w.collisions().ball_wall.count, 1);
    assert_eq!(w.collisions().ball_wall.sum_normal, rec.normal_j);
    assert!(rec.normal_j > 0.0 && rec.sliding_j + rec.tangential_j > 0.0);

    // Two balls head on, relative speed 1.5 m/s along z and 0.4 m/s across.
    let mut w = world_with(
        cfg,
        laws(&cfg, Coefficients::CALIBRATED),
        &[
            ball([cfg.amplitude_m, 0.0, -(r + 1e-7)], [0.2, 0.0, 0.75], r),
            ball([cfg.amplitude_m, 0.0, r + 1e-7], [-0.2, 0.0, -0.75], r),
        ],
    );
    let recs = first_collision(&mut *w);
    let rec = recs[0];
    assert!(!rec.wall && rec.ball == 0 && rec.other == 1, "{rec:?}");
    // The normal is that of the first step's positions, tilted by the drift across it.
    let dt = cfg.dt;
    let d = millstone_kernel::Vec3::new(0.4 * dt, 0.0, -2.0 * (r + 1e-7) + 1.5 * dt);
    let n = d * (1.0 / d.norm());
    let v = millstone_kernel::Vec3::new(0.4, 0.0, 1.5);
    let (v_n, v_t) = (v.dot(n), (v - n * v.dot(n)).norm());
    assert!((v_n + 1.5).abs() < 1e-4 && (v_t - 0.4).abs() < 1e-4);
    assert!((rec.impact_normal_m_s + v_n).abs() < 1e-12, "{rec:?} against {}", -v_n);
    assert!((rec.impact_tangential_m_s - v_t).abs() < 1e-12, "{rec:?} against {v_t}");
}

#[test]
fn a_full_log_is_an_error_not_a_silent_drop() {
    let mut w = mill();
    w.run(20_000).unwrap();
    w.set_rpm(600.0).unwrap();
    w.reset_statistics();
    w.set_collision_log(true);
    // Never drained: 0.6 s at 600 rpm ends more than LOG_CAPACITY collisions.
    w.run(630_000).unwrap();
    let ended = w.collisions().all().count as usize;
    assert!(ended > LOG_CAPACITY, "{ended}");
    assert_eq!(w.collision_log().len(), LOG_CAPACITY);
    let mut got = 0;
    let e = w.drain_collision_log(|r| got += r.len()).unwrap_err();
    assert_eq!(got, LOG_CAPACITY);
    assert_eq!(e.dropped as usize, ended - LOG_CAPACITY);
    assert!(e.to_string().contains("collision log full"), "{e}");
    // Drained, it records again, and the error was reported once.
    w.run(20_000).unwrap();
    assert!(w.drain_collision_log(|_| ()).is_ok());
}

#[test]
fn off_by_default_and_nothing_recorded() {
    let mut w = mill();
    w.run(20_000).unwrap();
    assert!(!w.collision_log().is_on());
    assert!(w.collisions().all().count > 0);
    assert!(w.collision_log().is_empty());
}
