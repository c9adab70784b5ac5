//! The contact conventions (`law::Conventions`), each against its own theory:
//!
//! - `friction_load`: the friction impulse of a gross-sliding impact is μ ∫F dt with F the
//!   elastic force (= m (1+e) V_n) or |F_n| with damping, the normal history taken from an
//!   independent RK4 integration of the Hertz–dashpot contact;
//! - `coulomb_cap`: below the limit the tangential force is the spring plus the full damping
//!   (`spring`) or is capped at μ F (`spring_and_damping`), from K_t and γ_t computed here;
//! - `rolling_lever`: the rolling torque is μ_r F R_i (and μ_r F R_j on j) or μ_r F R* on both;
//!   against a wall R* = R, so a ball rolling on the floor gives the same bits;
//! - `rolling_twist`: the torque opposes ω_rel (`resist`) or only its rolling part
//!   ω_rel − (ω_rel·n) n (`none`, LIGGGHTS' `cdt`): a ball spinning about the normal on the floor
//!   keeps its spin with `none` and is braked at μ_r m g R / I with `resist`; a rolling ball gives
//!   the same bits under both;
//! - `Conventions::PAPER` is what the laws are built with (the golden hash stays).

use crate::ext_support;
use ext_support::*;
use millstone_kernel::law::mindlin::TangentialHistory;
use millstone_kernel::law::{
    CompositeHistory, ContactLaw, Conventions, CoulombCap, DynLaw, FrictionLoad, HertzMindlin, Kinematics, RollingLever,
    RollingTwist,
};
use millstone_kernel::material::{damping_ratio, InteractionProps};
use millstone_kernel::{BallInit, Coefficients, Vec3, World, WorldConfig};

const C: Coefficients = Coefficients { restitution: 0.5, sliding_friction: 0.3, rolling_friction: 0.0 };

fn with(c: Conventions) -> impl Fn(&InteractionProps) -> DynLaw {
    move |p| DynLaw::paper(p).with_conventions(c)
}

/// ∫ K_n δ dt and ∫ |K_n δ + γ_n δ̇| dt over a normal impact at `v` on a plate (RK4, 1e-10 s):
/// the kernel's Hertz law, Eqs. (4), (5), (8), (10), integrated independently.
fn normal_impulses(p: &InteractionProps, m: f64, r: f64, v: f64) -> (f64, f64) {
    let beta = damping_ratio(p.coefficients.restitution);
    let force = |d: f64, u: f64| -> (f64, f64) {
        if d <= 0.0 {
            return (0.0, 0.0);
        }
        let a = (r * d).sqrt();
        let k_n = 4.0 / 3.0 * p.y_eff * a;
        let s_n = 2.0 * p.y_eff * a;
        let gamma = 2.0 * (5.0f64 / 6.0).sqrt() * (-beta) * (s_n * m).sqrt();
        (k_n * d, k_n * d + gamma * u)
    };
    let h = 1e-10;
    let (mut d, mut u) = (0.0f64, v);
    let (mut j_el, mut j_abs) = (0.0, 0.0);
    let acc = |d: f64, u: f64| -force(d, u).1 / m;
    let mut touched = false;
    for _ in 0..10_000_000 {
        let (k1d, k1u) = (u, acc(d, u));
        let (k2d, k2u) = (u + 0.5 * h * k1u, acc(d + 0.5 * h * k1d, u + 0.5 * h * k1u));
        let (k3d, k3u) = (u + 0.5 * h * k2u, acc(d + 0.5 * h * k2d, u + 0.5 * h * k2u));
        let (k4d, k4u) = (u + h * k3u, acc(d + h * k3d, u + h * k3u));
        // Simpson on the force over the step, with the stage states.
        let f = |dd: f64, uu: f64| force(dd, uu);
        let (f1, f2, f4) = (f(d, u), f(d + 0.5 * h * k2d, u + 0.5 * h * k2u), f(d + h * k3d, u + h * k3u));
        j_el += h / 6.0 * (f1.0 + 4.0 * f2.0 + f4.0);
        j_abs += h / 6.0 * (f1.1.abs() + 4.0 * f2.1.abs() + f4.1.abs());
        d += h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d);
        u += h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u);
        touched |= d > 0.0;
        if touched && d <= 0.0 {
            return (j_el, j_abs);
        }
    }
    panic!("the independent impact did not end");
}

/// A gross-sliding impact on a plate changes the tangential velocity by μ J / m, J the impulse
/// of the friction load: e_t = 1 − μ J / (m V_t). With the elastic load J = m (1+e) V_n (the
/// damping's impulse is zero), with the total load J = ∫|F_n| dt, larger by the attractive tail.
#[test]
fn friction_impulse_follows_the_chosen_load() {
    let cfg = plate(9.5e-7, 0.0);
    let (_, bw) = cfg.interaction_props(C).unwrap();
    let m = mass(R);
    for angle in [70.0f64, 75.0, 80.0] {
        let th = angle.to_radians();
        let (v_t, v_n) = (th.sin(), th.cos());
        let (j_el, j_abs) = normal_impulses(&bw, m, R, v_n);
        assert!((j_el / (m * (1.0 + C.restitution) * v_n) - 1.0).abs() < 1e-4, "elastic impulse {j_el} vs m(1+e)V_n");
        let mut got = [0.0; 2];
        for (k, (load, j)) in [(FrictionLoad::Elastic, j_el), (FrictionLoad::Total, j_abs)].into_iter().enumerate() {
            let conv = Conventions { friction_load: load, ..Conventions::PAPER };
            let imp = wall_impact(cfg, cfg.laws_with(C, with(conv)).unwrap(), 1.0, angle, 0.0);
            let theory = 1.0 - C.sliding_friction * j / (m * v_t);
            println!("{angle}° {load:?}: e_t {:.5}, theory {theory:.5} (J/(m V_n) = {:.4})", imp.e_t, j / (m * v_n));
            assert!(imp.separated);
            assert!((imp.e_t - theory).abs() < 2e-3, "{angle}° {load:?}: e_t {} vs μ J/(m V_t) theory {theory}", imp.e_t);
            got[k] = imp.e_t;
        }
        // The two loads are told apart: the total load's extra impulse is far above the tolerance.
        let extra = C.sliding_friction * (j_abs - j_el) / (m * v_t);
        assert!(extra > 4e-3 && (got[0] - got[1] - extra).abs() < 1e-3, "{angle}°: e_t {got:?}, expected gap {extra}");
    }
}

/// With the total load the ledger's residual is still the integrator's error at the ends of
/// the contact: first order in dt (it halves when the step halves).
#[test]
fn total_load_residual_is_first_order_in_dt() {
    let conv = Conventions { friction_load: FrictionLoad::Total, ..Conventions::PAPER };
    let c = Coefficients { restitution: 0.5, sliding_friction: 0.3, rolling_friction: 0.045 };
    let res: Vec<f64> = [9.5e-7, 4.75e-7, 2.375e-7]
        .iter()
        .map(|&dt| {
            let cfg = plate(dt, 0.0);
            wall_impact(cfg, cfg.laws_with(c, with(conv)).unwrap(), 2.141, 18.8, -278.0).residual.abs()
        })
        .collect();
    println!("residuals at dt, dt/2, dt/4: {res:?}");
    for w in res.windows(2) {
        let ratio = w[0] / w[1];
        assert!((1.8..2.2).contains(&ratio), "residual ratio {ratio} for a halved step: {res:?}");
    }
}

/// A contact of ball i (5 mm) and j (3 mm) with the spring at `frac` of the Coulomb limit and a
/// tangential velocity along the spring's stretch, so that spring + damping exceed the limit.
fn capped_contact(p: &InteractionProps, frac: f64) -> (Kinematics, TangentialHistory, f64, f64, f64) {
    let (ri, rj) = (0.005, 0.003);
    let (mi, mj) = (mass(ri), mass(rj));
    let r_eff = ri * rj / (ri + rj);
    let m_eff = mi * mj / (mi + mj);
    let delta_n = 2e-5;
    let a = (r_eff * delta_n).sqrt();
    let f_el = 4.0 / 3.0 * p.y_eff * a * delta_n;
    let k_t = 8.0 * p.g_eff * a;
    let beta = damping_ratio(p.coefficients.restitution);
    let gamma_t = 2.0 * (5.0f64 / 6.0).sqrt() * (-beta) * (k_t * m_eff).sqrt();
    let dt = 9.5e-7;
    let limit = p.coefficients.sliding_friction * f_el;
    let v_t = 0.05;
    // δ_pre = δ_old + v_t dt carries frac × μ F.
    let d_pre = frac * limit / k_t;
    let d_old = d_pre - v_t * dt;
    let k = Kinematics {
        delta_n,
        normal: Vec3::new(0.0, 0.0, 1.0),
        v_n: 0.0,
        v_t: Vec3::new(v_t, 0.0, 0.0),
        omega_rel: Vec3::ZERO,
        r_eff,
        m_eff,
        lever_i: ri,
        lever_j: rj,
        inertia_eff: 1.0,
        dt,
        inv_dt: 1.0 / dt,
    };
    (k, TangentialHistory { delta_t: Vec3::new(d_old, 0.0, 0.0), k_t }, k_t * d_pre, gamma_t * v_t, limit)
}

/// Below the limit, `coulomb_cap = spring` adds the full damping −γ_t V_t to the spring (and may
/// exceed μ F, as LIGGGHTS); `spring_and_damping` scales the damping so that |F_t| = μ F. Above
/// the limit (gross sliding) the two are the same: the spring carries μ F, no damping.
#[test]
fn damping_cap_below_the_limit() {
    let cfg = WorldConfig::default();
    let (bb, _) = cfg.interaction_props(Coefficients { restitution: 0.3, sliding_friction: 0.3, rolling_friction: 0.0 }).unwrap();
    let whole = |t| CompositeHistory { normal: (), cohesion: (), tangential: t, rolling: () };
    let (k, h, spring, damp, limit) = capped_contact(&bb, 0.9);
    assert!(spring + damp > limit * 1.05, "the scene must push spring + damping over the limit");
    let both = HertzMindlin::from_props(&bb);
    let spring_only = both.with_conventions(Conventions { coulomb_cap: CoulombCap::Spring, ..Conventions::PAPER });
    let o = both.evaluate(&mut whole(h), &k);
    let f = o.tangential.force.x;
    assert!((f.abs() / limit - 1.0).abs() < 1e-12 && o.tangential.sliding, "capped: |F_t| {f} vs μF {limit}");
    assert!((o.tangential.force.x + spring).abs() / spring < 1e-9 || o.tangential.damping.x.abs() < damp, "damping scaled down");
    let o = spring_only.evaluate(&mut whole(h), &k);
    let f = o.tangential.force.x;
    assert!((f + spring + damp).abs() / (spring + damp) < 1e-9, "spring only: F_t {f} vs −(K_t δ + γ_t V_t) = {}", -(spring + damp));
    assert!((o.tangential.damping.x + damp).abs() / damp < 1e-9 && !o.tangential.sliding, "full damping {}", o.tangential.damping.x);
    assert!(f.abs() > 1.05 * limit);
    // Gross sliding: identical bits.
    let (k, h, _, _, limit) = capped_contact(&bb, 1.3);
    let (a, b) = (both.evaluate(&mut whole(h), &k), spring_only.evaluate(&mut whole(h), &k));
    assert_eq!(a.tangential.force.x.to_bits(), b.tangential.force.x.to_bits());
    assert!((a.tangential.force.x.abs() / limit - 1.0).abs() < 1e-12 && a.tangential.damping == Vec3::ZERO);
}

/// The rolling torque is μ_r F R_i on i and μ_r F R_j on j (paper), or μ_r F R* on both (R*).
#[test]
fn rolling_torque_with_radius_or_reduced_radius() {
    let cfg = WorldConfig::default();
    let mu_r = 0.02;
    let (bb, _) = cfg.interaction_props(Coefficients { restitution: 0.3, sliding_friction: 0.3, rolling_friction: mu_r }).unwrap();
    let (mut k, h, _, _, _) = capped_contact(&bb, 0.5);
    k.omega_rel = Vec3::new(3.0, -4.0, 0.0); // |ω| = 5
    k.inertia_eff = 1.0; // the cap I* |ω| / dt far above the torque
    let whole = |t| CompositeHistory { normal: (), cohesion: (), tangential: t, rolling: () };
    let paper = HertzMindlin::from_props(&bb);
    let (ri, rj, rs) = (k.lever_i, k.lever_j, k.r_eff);
    let load = 4.0 / 3.0 * bb.y_eff * (rs * k.delta_n).sqrt() * k.delta_n;
    let unit = k.omega_rel * 0.2;
    for (lever, li, lj) in [(RollingLever::Radius, ri, rj), (RollingLever::ReducedRadius, rs, rs)] {
        let law = paper.with_conventions(Conventions { rolling_lever: lever, ..Conventions::PAPER });
        let o = law.evaluate(&mut whole(h), &k);
        let (ti, tj) = (unit * (-mu_r * load * li), unit * (mu_r * load * lj));
        println!("{lever:?}: τ_i {:?} (theory {ti:?}), τ_j {:?} (theory {tj:?})", o.rolling.torque_i, o.rolling.torque_j);
        assert!((o.rolling.torque_i - ti).norm() < 1e-12 * ti.norm(), "{lever:?}: τ_i");
        assert!((o.rolling.torque_j - tj).norm() < 1e-12 * tj.norm(), "{lever:?}: τ_j");
    }
    assert!(rs < 0.5 * ri, "R* = {rs} of R_i = {ri}");
}

/// Against a flat wall R* is the ball's radius: a ball rolling on the jar floor with R* gives the
/// same bits as with R_i, and ball–ball contacts of two equal balls get half the paper's torque.
#[test]
fn wall_rolling_is_the_same_with_either_lever() {
    let cfg = WorldConfig { grid_every: 0, ..WorldConfig::default() };
    let c = Coefficients { restitution: 0.3, sliding_friction: 0.3, rolling_friction: 0.045 };
    let run = |lever| {
        let conv = Conventions { rolling_lever: lever, ..Conventions::PAPER };
        let mut w = Box::new(World::<4, 16, DynLaw>::new(cfg, cfg.laws_with(c, with(conv)).unwrap()).unwrap());
        w.add_ball(BallInit {
            position: Vec3::new(cfg.amplitude_m - 0.008, -0.020 + R, 0.0),
            velocity: Vec3::new(0.1, 0.0, 0.0),
            angular_velocity: Vec3::new(0.0, 0.0, -0.1 / R),
            radius: R,
        })
        .unwrap();
        w.run(20_000).unwrap();
        (w.balls().velocity.x[0], w.balls().angular_velocity.z[0])
    };
    let (a, b) = (run(RollingLever::Radius), run(RollingLever::ReducedRadius));
    assert!(a.0 < 0.1 - 1e-3, "the ball decelerates: {a:?}");
    assert_eq!((a.0.to_bits(), a.1.to_bits()), (b.0.to_bits(), b.1.to_bits()));
}

/// With `rolling_twist = none` the torque is −μ_r F R_ij (ω̂ − (ω̂·n) n) on i and the opposite
/// (with R_ji) on j: zero for a pure twist (ω_rel ∥ n), the same bits as `resist` for a pure
/// roll (ω_rel ⟂ n), and for a general ω_rel the rolling part only, of magnitude μ_r F R sin θ.
#[test]
fn twisting_torque_resisted_or_not() {
    let cfg = WorldConfig::default();
    let mu_r = 0.02;
    let (bb, _) = cfg.interaction_props(Coefficients { restitution: 0.3, sliding_friction: 0.3, rolling_friction: mu_r }).unwrap();
    let (mut k, h, _, _, _) = capped_contact(&bb, 0.5); // n = +z
    k.inertia_eff = 1.0; // the cap I* |ω| / dt far above the torque
    let whole = |t| CompositeHistory { normal: (), cohesion: (), tangential: t, rolling: () };
    let paper = HertzMindlin::from_props(&bb);
    let law = |twist| paper.with_conventions(Conventions { rolling_twist: twist, ..Conventions::PAPER });
    let (resist, none) = (law(RollingTwist::Resist), law(RollingTwist::None));
    let load = 4.0 / 3.0 * bb.y_eff * (k.r_eff * k.delta_n).sqrt() * k.delta_n;
    let (ri, rj) = (k.lever_i, k.lever_j);
    // A general ω_rel, 3-4-12 (|ω| = 13): resist opposes all of it, none its x-y part.
    k.omega_rel = Vec3::new(3.0, -4.0, 12.0);
    let unit = k.omega_rel * (1.0 / 13.0);
    let rolling = Vec3::new(3.0, -4.0, 0.0) * (1.0 / 13.0);
    for (law, dir, name) in [(&resist, unit, "resist"), (&none, rolling, "none")] {
        let o = law.evaluate(&mut whole(h), &k);
        let (ti, tj) = (dir * (-mu_r * load * ri), dir * (mu_r * load * rj));
        println!("{name}: τ_i {:?} (theory {ti:?}), τ_j {:?} (theory {tj:?})", o.rolling.torque_i, o.rolling.torque_j);
        assert!((o.rolling.torque_i - ti).norm() < 1e-12 * ti.norm(), "{name}: τ_i");
        assert!((o.rolling.torque_j - tj).norm() < 1e-12 * tj.norm(), "{name}: τ_j");
    }
    assert!((none.evaluate(&mut whole(h), &k).rolling.torque_i.norm() / (mu_r * load * ri) - 5.0 / 13.0).abs() < 1e-12, "|τ| = μ_r F R sin θ");
    // A pure twist: no torque with none, the full one with resist.
    k.omega_rel = Vec3::new(0.0, 0.0, -7.0);
    assert_eq!(none.evaluate(&mut whole(h), &k).rolling.torque_i, Vec3::ZERO);
    assert_eq!(none.evaluate(&mut whole(h), &k).rolling.torque_j, Vec3::ZERO);
    let t = resist.evaluate(&mut whole(h), &k).rolling.torque_i;
    assert!((t.z - mu_r * load * ri).abs() < 1e-12 * mu_r * load * ri, "resist brakes the twist: {t:?}");
    // A pure roll: the same bits.
    k.omega_rel = Vec3::new(-2.5, 6.0, 0.0);
    let (a, b) = (resist.evaluate(&mut whole(h), &k).rolling, none.evaluate(&mut whole(h), &k).rolling);
    assert_eq!((a.torque_i, a.torque_j), (b.torque_i, b.torque_j));
    assert!(a.torque_i.norm() > 0.0);
}

/// Through the world: a ball resting on a plate (normal +z, gravity −z) and spinning about z at
/// ω₀. With `none` nothing brakes the spin (the contact point does not slide either); with
/// `resist` the rolling torque μ_r F R decelerates it, F the elastic normal force, whose
/// impulse is m g t + m (v_z(t) − v_z(0)) less the damping's, ∫γ_n(δ) δ̇ dt = ∫₀^δ γ_n dδ =
/// (4/5) γ_n(δ) δ (γ_n ∝ δ^¼, Eq. 17; 0.4 % of the whole here): at F = m g the rate is
/// μ_r m g R / I = 2.5 μ_r g / R. A ball rolling on the plate (ω ⟂ n) gives the same bits
/// under both.
#[test]
fn spin_about_the_normal_kept_or_braked_rolling_unchanged() {
    let g = 9.81;
    let cfg = plate(9.5e-7, g);
    let c = Coefficients { restitution: 0.3, sliding_friction: 0.3, rolling_friction: 0.045 };
    let (m, inertia) = (mass(R), 0.4 * mass(R) * R * R);
    let run = |twist, v: Vec3, w: Vec3, steps: u64| {
        let conv = Conventions { rolling_twist: twist, ..Conventions::PAPER };
        let mut world = Box::new(World::<4, 16, DynLaw>::new(cfg, cfg.laws_with(c, with(conv)).unwrap()).unwrap());
        world.add_ball(BallInit { position: Vec3::new(0.0, 0.0, R + 1e-9), velocity: v, angular_velocity: w, radius: R }).unwrap();
        world.run(steps).unwrap();
        let b = world.balls();
        let v = Vec3::new(b.velocity.x[0], b.velocity.y[0], b.velocity.z[0]);
        (v, Vec3::new(b.angular_velocity.x[0], b.angular_velocity.y[0], b.angular_velocity.z[0]), R - b.position.z[0])
    };
    let (w0, steps) = (20.0, 40_000);
    let t = steps as f64 * cfg.dt;
    let spin = Vec3::new(0.0, 0.0, w0);
    let (_, kept, _) = run(RollingTwist::None, Vec3::ZERO, spin, steps);
    let (v, braked, delta) = run(RollingTwist::Resist, Vec3::ZERO, spin, steps);
    let (_, bw) = cfg.interaction_props(c).unwrap();
    let s_n = 2.0 * bw.y_eff * (R * delta).sqrt();
    let gamma_n = 2.0 * (5.0f64 / 6.0).sqrt() * (-damping_ratio(c.restitution)) * (s_n * m).sqrt();
    let damping_impulse = 0.8 * gamma_n * delta;
    let theory = w0 - c.rolling_friction * R * (m * g * t + m * v.z - damping_impulse) / inertia;
    println!(
        "ω after {t} s: none {kept:?}, resist {braked:?} (theory ω_z {theory}, rate {} rad/s², damping impulse {:.2e} of {:.2e})",
        2.5 * c.rolling_friction * g / R,
        damping_impulse,
        m * g * t
    );
    assert_eq!(kept.z, w0, "none keeps the spin about the normal");
    assert!(kept.x.abs() < 1e-9 && kept.y.abs() < 1e-9);
    assert!(w0 - theory > 5.0, "the run must brake noticeably: theory {theory}");
    assert!((braked.z - theory).abs() < 1e-4 * (w0 - theory), "resist: ω_z {} vs theory {theory}", braked.z);
    let roll = (Vec3::new(0.1, 0.0, 0.0), Vec3::new(0.0, 0.1 / R, 0.0));
    let (a, b) = (run(RollingTwist::Resist, roll.0, roll.1, 20_000), run(RollingTwist::None, roll.0, roll.1, 20_000));
    assert!(a.0.x < 0.1 - 1e-3, "the rolling ball decelerates: {a:?}");
    assert_eq!((a.0, a.1), (b.0, b.1));
}

/// `Conventions::PAPER` is what `from_props` builds (the golden hash is unchanged); the static
/// and the run-time laws with LIGGGHTS' preset give the same bits in the world.
#[test]
fn paper_is_the_default_and_presets_agree_static_and_run_time() {
    let cfg = plate(9.5e-7, 0.0);
    let (bb, _) = cfg.interaction_props(C).unwrap();
    assert_eq!(HertzMindlin::from_props(&bb), HertzMindlin::from_props(&bb).with_conventions(Conventions::PAPER));
    assert_eq!(DynLaw::paper(&bb), DynLaw::paper(&bb).with_conventions(Conventions::default()));
    assert_ne!(DynLaw::paper(&bb), DynLaw::paper(&bb).with_conventions(Conventions::LIGGGHTS));
    let s = wall_impact(cfg, cfg.laws_with(C, |p| HertzMindlin::from_props(p).with_conventions(Conventions::LIGGGHTS)).unwrap(), 0.8, 35.0, 50.0);
    let d = wall_impact(cfg, cfg.laws_with(C, with(Conventions::LIGGGHTS)).unwrap(), 0.8, 35.0, 50.0);
    assert_eq!((s.e_n.to_bits(), s.e_t.to_bits()), (d.e_n.to_bits(), d.e_t.to_bits()));
    let p = pair_impact(cfg, cfg.laws_with(C, with(Conventions::PAPER)).unwrap(), 0.8, 35.0, 50.0);
    let l = pair_impact(cfg, cfg.laws_with(C, with(Conventions::LIGGGHTS)).unwrap(), 0.8, 35.0, 50.0);
    assert!(p.e_t != l.e_t, "LIGGGHTS' conventions change an oblique pair impact");
}
