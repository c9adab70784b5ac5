//! The mesh wall wired into the world, against the analytic jar through the WORLD (its wall
//! stage, laws, ledger, jar force and collision counting): a ball rolling on the straight wall
//! and dropped on a flat face gives the analytic bits for every mesh (the flat parts are exact);
//! at rest in the curved end it sits where the chord geometry puts it; swinging in the curved
//! end it follows the analytic swing within an error that shrinks with the mesh; the per-ball
//! triangle lists give the grid query's bits; history carried or reset; the jar's orbit.

use crate::common;
use crate::mesh_support;
use common::Tape;
use mesh_support::{big_stack, JAR};
use millstone_kernel::law::HertzMindlin;
use millstone_kernel::mesh::{stadium, EdgeContacts, HistoryCarry, MeshOptions, MeshWall, WallMesh};
use millstone_kernel::{BallInit, Coefficients, ConfigError, Vec3, World, WorldConfig};

type W = World<32, 512, HertzMindlin>;

const R_BALL: f64 = 0.005;
const HALF_L: f64 = 0.5 * 0.03108;
const R_JAR: f64 = 0.020;
const HALF_D: f64 = 0.025;

/// A stadium mesh of `segments` per semicircle, leaked (the world holds it as `&'static`), its
/// grid reaching `reach` (the radius plus the per-ball list's skin).
fn mesh(segments: usize, reach: f64) -> &'static dyn WallMesh {
    let opts = MeshOptions::new(reach);
    match segments {
        16 => Box::leak(Box::new(MeshWall::<140, 4096, 131072>::from_mesh(stadium(&JAR, 16, &opts).unwrap(), &opts).unwrap())),
        64 => Box::leak(Box::new(MeshWall::<524, 4096, 131072>::from_mesh(stadium(&JAR, 64, &opts).unwrap(), &opts).unwrap())),
        256 => Box::leak(Box::new(MeshWall::<2060, 4096, 524288>::from_mesh(stadium(&JAR, 256, &opts).unwrap(), &opts).unwrap())),
        _ => unreachable!(),
    }
}

fn coeffs() -> Coefficients {
    Coefficients { restitution: 0.5, sliding_friction: 0.3, rolling_friction: 0.01 }
}

fn cfg(g: Vec3) -> WorldConfig {
    WorldConfig { gravity: g, grid_every: 0, ..WorldConfig::default() }
}

/// A world with the analytic jar (`mesh` None) or the mesh, and these balls (jar frame).
fn world(c: WorldConfig, mesh: Option<(&'static dyn WallMesh, HistoryCarry)>, balls: &[BallInit]) -> Box<W> {
    let mut w = Box::new(W::new(c, c.paper_laws(coeffs()).unwrap()).unwrap());
    if let Some((m, carry)) = mesh {
        w.set_mesh(m, carry).unwrap();
    }
    let x_jar = w.jar_position();
    for b in balls {
        w.add_ball(BallInit { position: b.position + x_jar, ..*b }).unwrap();
    }
    w
}

fn ball(p: Vec3, v: Vec3, spin: Vec3) -> BallInit {
    BallInit { position: p, velocity: v, angular_velocity: spin, radius: R_BALL }
}

/// Jar-frame position of ball 0 after each of `steps` steps (every `every`).
fn track(w: &mut W, steps: usize, every: usize) -> Vec<Vec3> {
    let mut out = Vec::new();
    for k in 0..steps {
        w.step().unwrap();
        if k % every == 0 {
            out.push(w.balls().position.get(0) - w.jar_position());
        }
    }
    out
}

#[test]
fn dropped_on_a_flat_face_and_rolling_on_the_straight_wall_give_the_analytic_bits_for_every_mesh() {
    big_stack(|| {
        // Dropped on the back face (gravity −z) with a sideways velocity and spin: it bounces,
        // slides, then rolls across many seams of the face's triangles.
        let drop = (
            cfg(Vec3::new(0.0, 0.0, -9.81)),
            ball(Vec3::new(-0.01, 0.004, -HALF_D + R_BALL + 0.002), Vec3::new(0.3, -0.1, -0.2), Vec3::new(5.0, 0.0, 20.0)),
        );
        // Rolling along the straight wall y = −R (gravity −y), started sliding.
        let roll = (
            cfg(Vec3::new(0.0, -9.81, 0.0)),
            ball(Vec3::new(-0.012, -R_JAR + R_BALL + 1e-4, 0.003), Vec3::new(0.4, 0.0, 0.05), Vec3::new(0.0, 0.0, 30.0)),
        );
        for (name, (c, b)) in [("drop", drop), ("roll", roll)] {
            let mut a = world(c, None, &[b]);
            track(&mut a, 40_000, 1);
            assert!(a.collisions().ball_wall.count + a.counters().open_ball_wall > 0, "{name}: it must touch the wall");
            for seg in [16, 64, 256] {
                let mut m = world(c, Some((mesh(seg, 1.2 * R_BALL), HistoryCarry::WithinPatch)), &[b]);
                track(&mut m, 40_000, 1);
                assert_eq!(m.state_hash(), a.state_hash(), "{name}, {seg} segments: not the analytic bits");
                let (la, lm) = (a.ledger().total, m.ledger().total);
                assert_eq!(la.dissipated().to_bits(), lm.dissipated().to_bits(), "{name}, {seg}: dissipation");
                assert_eq!(a.collisions().ball_wall, m.collisions().ball_wall, "{name}, {seg}: collisions");
            }
        }
    });
}

/// The ball settled in the left curved end under gravity pointing at angle `phi` (from +x, in
/// the x–y plane): its distance from the arc's centre (−L/2, 0).
fn rest_distance(mesh: Option<&'static dyn WallMesh>, phi: f64) -> f64 {
    let g = Vec3::new(phi.cos(), phi.sin(), 0.0) * 9.81;
    let centre = Vec3::new(-HALF_L, 0.0, 0.0);
    let start = centre + Vec3::new(phi.cos(), phi.sin(), 0.0) * (R_JAR - R_BALL - 2e-4);
    let mut w = world(cfg(g), mesh.map(|m| (m, HistoryCarry::WithinPatch)), &[ball(start, Vec3::ZERO, Vec3::ZERO)]);
    track(&mut w, 60_000, 60_000);
    let v = w.balls().velocity.get(0);
    assert!(v.norm() < 1e-4, "not at rest: {v:?}");
    (w.balls().position.get(0) - w.jar_position() - centre).norm()
}

#[test]
fn at_rest_in_the_curved_end_the_ball_sits_on_the_chord() {
    big_stack(|| {
        for seg in [16usize, 64, 256] {
            // Gravity toward the middle of a facet of the left end: the facets span
            // π/2 + kπ/n; facet k = n/2 is centred at π + π/(2n).
            let phi = std::f64::consts::PI * (1.0 + 0.5 / seg as f64);
            let analytic = rest_distance(None, phi);
            let meshed = rest_distance(Some(mesh(seg, 1.2 * R_BALL)), phi);
            // The facet's plane is the apothem R cos(π/2n) from the centre: the ball sits
            // closer by the sagitta, with the same overlap (the same Hertz spring under the
            // same load).
            let sagitta = R_JAR * (1.0 - (std::f64::consts::PI / (2.0 * seg as f64)).cos());
            let shift = analytic - meshed;
            assert!((shift - sagitta).abs() < 1e-9, "{seg} segments: shift {shift:e} m, sagitta {sagitta:e} m");
        }
    });
}

/// Where the swings start: 40° up the left end, clear of the 16-segment mesh's chords (sagitta
/// 96 µm) by 1 µm.
fn swing_start() -> Vec3 {
    let th = 40f64.to_radians();
    let clear = R_JAR * (1.0 - (std::f64::consts::PI / 32.0).cos()) + 1e-6;
    Vec3::new(-HALF_L, 0.0, 0.0) + Vec3::new(-th.cos(), th.sin(), 0.0) * (R_JAR - R_BALL - clear)
}

/// The largest distance between the swing in the mesh and the analytic swing, over 0.15 s
/// (about one period of the ball rolling in the 20 mm end).
fn swing_error(seg: usize) -> f64 {
    let g = Vec3::new(-9.81, 0.0, 0.0);
    let start = swing_start();
    let b = ball(start, Vec3::ZERO, Vec3::ZERO);
    let mut a = world(cfg(g), None, &[b]);
    let mut m = world(cfg(g), Some((mesh(seg, 1.2 * R_BALL), HistoryCarry::WithinPatch)), &[b]);
    let steps = (0.15 / a.dt()) as usize;
    let (ta, tm) = (track(&mut a, steps, 100), track(&mut m, steps, 100));
    ta.iter().zip(&tm).map(|(p, q)| (*p - *q).norm()).fold(0.0, f64::max)
}

#[test]
fn swinging_in_the_curved_end_converges_to_the_analytic_swing() {
    big_stack(|| {
        let e: Vec<f64> = [16, 64, 256].iter().map(|&s| swing_error(s)).collect();
        eprintln!("swing error 16/64/256 segments: {:.3e} {:.3e} {:.3e} m", e[0], e[1], e[2]);
        assert!(e[1] < 0.5 * e[0] && e[2] < 0.5 * e[1], "the error must shrink with the mesh: {e:?}");
        assert!(e[2] < 2e-4, "256 segments: {:.3e} m", e[2]);
    });
}

/// The 64-segment stadium with LIGGGHTS' rules: coplanar patches (each facet its own, so a
/// ball in the curved end meets several) and LIGGGHTS' edge activity.
fn mesh_liggghts(reach: f64) -> &'static dyn WallMesh {
    let opts = MeshOptions {
        smooth_angle_rad: MeshOptions::LIGGGHTS_COPLANAR_RAD,
        edge_contacts: EdgeContacts::Liggghts,
        ..MeshOptions::new(reach)
    };
    Box::leak(Box::new(MeshWall::<524, 4096, 131072>::from_mesh(stadium(&JAR, 64, &opts).unwrap(), &opts).unwrap()))
}

/// 24 balls of 10 mm driven at 600 rpm in the 64-segment mesh.
fn driven(reach: f64, carry: HistoryCarry, steps: u64) -> Box<W> {
    driven_in(mesh(64, reach), carry, steps)
}

/// 24 balls of 10 mm driven at 600 rpm in `m`.
fn driven_in(m: &'static dyn WallMesh, carry: HistoryCarry, steps: u64) -> Box<W> {
    let c = WorldConfig { grid_every: 0, ..WorldConfig::default() };
    let mut w = Box::new(W::new(c, c.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
    w.set_mesh(m, carry).unwrap();
    w.fill(24, 0.01, 7).unwrap();
    w.run(20_000).unwrap();
    w.set_rpm(600.0).unwrap();
    w.run(steps).unwrap();
    w
}

#[test]
fn per_ball_lists_give_the_grid_querys_bits_and_the_ledger_closes_on_the_orbiting_mesh() {
    big_stack(|| {
        // Reach 1.2 R: lists with a skin of 0.2 R; reach R: no skin, the grid's cell every step.
        let listed = driven(1.2 * R_BALL, HistoryCarry::WithinPatch, 60_000);
        let direct = driven(R_BALL, HistoryCarry::WithinPatch, 60_000);
        assert_eq!(listed.state_hash(), direct.state_hash());
        let mut w = listed;
        let c = w.collisions().ball_wall;
        assert!(c.count > 20, "ball-wall collisions: {}", c.count);
        let l = w.ledger();
        let (res, work) = (l.residual(), l.total.jar_work);
        assert!(work > 0.0 && res.abs() < 2e-3 * work, "residual {res:e} J of W_jar {work:e} J");
    });
}

#[test]
fn per_ball_lists_give_the_grid_querys_bits_with_liggghts_rules() {
    big_stack(|| {
        // Every facet its own patch: balls in the curved end meet two or three patches, off-face
        // entries and corners take the query's general path; per triangle and carried.
        for carry in [HistoryCarry::PerTriangle, HistoryCarry::WithinPatch] {
            let listed = driven_in(mesh_liggghts(1.2 * R_BALL), carry, 40_000);
            let direct = driven_in(mesh_liggghts(R_BALL), carry, 40_000);
            assert_eq!(listed.state_hash(), direct.state_hash(), "{carry:?}");
            assert!(listed.collisions().ball_wall.count > 20, "{carry:?}: {}", listed.collisions().ball_wall.count);
        }
    });
}

#[test]
fn reset_per_triangle_counts_a_collision_per_triangle_crossed() {
    big_stack(|| {
        // Rolling along the curved end's side wall (gravity −x), across facets of one patch.
        let g = Vec3::new(-9.81, 0.0, 0.0);
        let b = ball(swing_start(), Vec3::ZERO, Vec3::ZERO);
        let m = mesh(256, 1.2 * R_BALL);
        let run = |carry| {
            let mut w = world(cfg(g), Some((m, carry)), &[b]);
            // The first bounces off the start's 97 µm drop are over by 40 ms; then it rolls.
            track(&mut w, 40_000, 40_000);
            w.reset_statistics();
            let ys = track(&mut w, 100_000, 1000);
            let swept = ys.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max) - ys.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
            assert!(swept > 0.01, "it must roll across the end: {swept} m");
            w.collisions_with_open().ball_wall.count
        };
        let (carried, reset) = (run(HistoryCarry::WithinPatch), run(HistoryCarry::PerTriangle));
        // Carried: one long contact (on 256 segments the 0.7° creases do not make the ball
        // leave the wall; on 16 segments it bounces at each 11.25° crease: 16 collisions in this
        // swing). Reset: a new contact on each triangle (two per facet), ~180 here.
        assert_eq!(carried, 1);
        assert!(reset >= 20 * carried, "per triangle: {reset} collisions");
    });
}

#[test]
fn mesh_errors_reach_the_world() {
    big_stack(|| {
        let c = cfg(Vec3::ZERO);
        // A ball beyond the grid's reach.
        let mut w = Box::new(W::new(c, c.paper_laws(coeffs()).unwrap()).unwrap());
        w.set_mesh(mesh(64, 0.004), HistoryCarry::WithinPatch).unwrap();
        let e = w.add_ball(BallInit { position: w.jar_position(), radius: R_BALL, ..BallInit::default() }).unwrap_err();
        assert!(matches!(e, ConfigError::Mesh(_)), "{e:?}");
        assert!(e.to_string().contains("reach"), "{e}");
        // A ball through the mesh (inside the analytic jar, across a chord of the 16-segment mesh).
        let mut w = Box::new(W::new(c, c.paper_laws(coeffs()).unwrap()).unwrap());
        w.set_mesh(mesh(16, 1.2 * R_BALL), HistoryCarry::WithinPatch).unwrap();
        let phi = std::f64::consts::PI * (1.0 + 0.5 / 16.0); // middle of a facet: sagitta 96 µm
        let p = Vec3::new(-HALF_L + (R_JAR - R_BALL - 5e-5) * phi.cos(), (R_JAR - R_BALL - 5e-5) * phi.sin(), 0.0);
        let e = w.add_ball(BallInit { position: w.jar_position() + p, radius: R_BALL, ..BallInit::default() }).unwrap_err();
        assert_eq!(e, ConfigError::BallDoesNotFit { index: 0, overlaps_ball: None });
        // The mesh must come before the balls.
        let mut w = Box::new(W::new(c, c.paper_laws(coeffs()).unwrap()).unwrap());
        w.add_ball(BallInit { position: w.jar_position(), radius: R_BALL, ..BallInit::default() }).unwrap();
        assert!(w.set_mesh(mesh(64, 1.2 * R_BALL), HistoryCarry::WithinPatch).is_err());
    });
}

#[test]
fn a_mesh_world_resumed_from_a_snapshot_is_bit_identical() {
    big_stack(|| {
        let m = mesh(64, 1.2 * R_BALL);
        let c = WorldConfig { grid_every: 0, ..WorldConfig::default() };
        let start = |steps| {
            let mut w = Box::new(W::new(c, c.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
            w.set_mesh(m, HistoryCarry::PerTriangle).unwrap();
            w.fill(24, 0.01, 11).unwrap();
            w.set_rpm(600.0).unwrap();
            w.run(steps).unwrap();
            w
        };
        let straight = start(40_000);
        let mut first = start(20_000);
        let mut tape = Tape::default();
        first.visit_state(&mut tape).unwrap();
        let mut resumed = Box::new(W::new(c, c.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
        resumed.set_mesh(m, HistoryCarry::PerTriangle).unwrap();
        tape.read = Some(0);
        resumed.visit_state(&mut tape).unwrap();
        assert_eq!(tape.read, Some(tape.values.len()));
        resumed.run(20_000).unwrap();
        assert_eq!(resumed.state_hash(), straight.state_hash());
        assert_eq!(resumed.collisions(), straight.collisions());
    });
}

/// A stadium mesh of `segments` per semicircle with LIGGGHTS' coplanar patches (every facet of
/// the curved end its own patch), leaked, its grid reaching 1.2 R.
fn coplanar(segments: usize) -> &'static dyn WallMesh {
    let opts = MeshOptions { smooth_angle_rad: MeshOptions::LIGGGHTS_COPLANAR_RAD, ..MeshOptions::new(1.2 * R_BALL) };
    match segments {
        64 => Box::leak(Box::new(MeshWall::<524, 4096, 131072>::from_mesh(stadium(&JAR, 64, &opts).unwrap(), &opts).unwrap())),
        256 => Box::leak(Box::new(MeshWall::<2060, 4096, 524288>::from_mesh(stadium(&JAR, 256, &opts).unwrap(), &opts).unwrap())),
        _ => unreachable!(),
    }
}

/// A ball 20 µm from the back face and from the curved end at its apex (y = 0, a vertex of the
/// end), thrown into that corner at `speed` m/s along −x and along −z.
fn into_the_corner(speed: f64) -> BallInit {
    let gap = 2e-5;
    let p = Vec3::new(-HALF_L - (R_JAR - R_BALL - gap), 0.0, -HALF_D + R_BALL + gap);
    ball(p, Vec3::new(-speed, 0.0, -speed), Vec3::ZERO)
}

#[test]
fn a_ball_touching_more_patches_than_slots_is_a_step_error() {
    big_stack(|| {
        // LIGGGHTS' coplanar patches on 256 segments: every facet of the curved end its own
        // patch, 0.25 mm wide. A ball thrown at 7.1 m/s into the corner of the back face and the
        // curved end overlaps the face and eight or more facets: more than its eight slots.
        let mut w = world(cfg(Vec3::ZERO), Some((coplanar(256), HistoryCarry::WithinPatch)), &[into_the_corner(5.0)]);
        let e = (0..2000).find_map(|_| w.step().err()).expect("the step must refuse");
        match e {
            millstone_kernel::StepError::WallContacts { ball: 0, found, capacity: 8, .. } => assert!(found > 8, "{found}"),
            other => panic!("{other:?}"),
        }
        assert!(e.to_string().contains("smooth patches"), "{e}");
    });
}

#[test]
fn a_ball_on_four_patches_uses_four_slots_closes_the_ledger_and_resumes_bit_for_bit() {
    big_stack(|| {
        // LIGGGHTS' coplanar patches on the shipped 64 segments, history reset per triangle (the
        // cross-check's facet contacts): a ball thrown at 4.2 m/s into the corner of the back
        // face and the curved end, at a vertex of the end (y = 0), overlaps the face and three
        // facets at once: four contacts, one slot each.
        let m = coplanar(64);
        let mut w = world(cfg(Vec3::ZERO), Some((m, HistoryCarry::PerTriangle)), &[into_the_corner(3.0)]);
        let e0 = w.ledger().now.total();
        let mut at_four = None;
        for k in 0..3000 {
            w.step().unwrap();
            let open = w.counters().open_ball_wall;
            assert!(open <= 4, "step {k}: {open} open wall contacts");
            if open == 4 && at_four.is_none() {
                let mut tape = Tape::default();
                w.visit_state(&mut tape).unwrap();
                at_four = Some((k, tape));
            }
        }
        let (k4, mut tape) = at_four.expect("four wall contacts at once");
        // No jar work: what the ball had is stored, dissipated or the tangential springs' term.
        let l = w.ledger();
        assert!(l.total.dissipated() > 0.1 * e0, "dissipated {:e} J of {e0:e} J", l.total.dissipated());
        assert!(l.residual().abs() < 1e-3 * e0, "residual {:e} J of {e0:e} J", l.residual());
        // Resumed from the state with four open contacts (their keys and histories): the same bits.
        let mut resumed = world(cfg(Vec3::ZERO), Some((m, HistoryCarry::PerTriangle)), &[]);
        tape.read = Some(0);
        resumed.visit_state(&mut tape).unwrap();
        assert_eq!(tape.read, Some(tape.values.len()));
        resumed.run(3000 - 1 - k4 as u64).unwrap();
        assert_eq!(resumed.state_hash(), w.state_hash());
        assert_eq!(resumed.collisions(), w.collisions());
    });
}
