//! The contact-law conformance suite: every law of the kernel — the paper's Hertz, Mindlin with
//! history and constant rolling torque (static and run-time), and every extension law — must
//!
//! 1. act = −react: a pair evaluated from both sides gives opposite forces and swapped rolling
//!    torques, step by step along a collision with a turning normal;
//! 2. keep its tangential history in the tangent plane;
//! 3. respect the Coulomb limit |F_t| ≤ μ F_load (the load the normal and cohesion slots give);
//! 4. dissipate ≥ 0 in every ledger channel over a collision;
//! 5. close the ledger of a single collision to < 1e-3 of its energy.
//!
//! 1–3 drive the law directly with a prescribed contact history (two balls of different radii,
//! overlap δ_max sin(πt/T), normal turning by 0.04 rad, tangential velocity turning in the
//! tangent plane, both balls spinning); 4–5 run seeded random ball–wall and ball–ball impacts
//! (0.05–3 m/s, 0–80°, spins up to ±300 rad/s) in the world.

use crate::common;
use crate::ext_support;
use ext_support::*;
use millstone_kernel::law::dynamic::{NormalModel, RollingModel};
use millstone_kernel::law::lubrication::CRITICAL_STOKES_DEFAULT;
use millstone_kernel::law::mindlin::TangentialHistory;
use millstone_kernel::law::{
    AdhesiveHertz, CompositeHistory, ContactLaw, Conventions, CoulombCap, DynLaw, FrictionLoad, HertzMindlin, Kinematics,
    Laws, LubricatedHertz, NormalClamp, RollingLever, RollingTwist, ViscoelasticHertz, ViscousRolling,
};
use millstone_kernel::material::InteractionProps;
use millstone_kernel::rng::SplitMix64;
use millstone_kernel::{Coefficients, Vec3, WorldConfig};

const MU_S: f64 = 0.3;
const COEFFS: Coefficients = Coefficients { restitution: 0.5, sliding_friction: MU_S, rolling_friction: 0.045 };

/// Every law of the kernel, as run-time laws (the lab's and the mill's `DynLaw`), with the
/// contact conventions each runs with.
fn dyn_laws() -> Vec<(&'static str, fn(&InteractionProps) -> DynLaw, Conventions)> {
    let paper = Conventions::PAPER;
    let mut v: Vec<(&'static str, fn(&InteractionProps) -> DynLaw, Conventions)> = vec![
        ("paper (DynLaw)", DynLaw::paper, paper),
        ("paper, clamped normal force", |p| {
            let mut l = DynLaw::paper(p);
            if let NormalModel::Hertz(h) = &mut l.normal {
                h.clamp = NormalClamp::NonAttractive;
            }
            l
        }, paper),
        ("viscoelastic (restitution_velocity)", |p| {
            dyn_with(p, Some(NormalModel::Viscoelastic(ViscoelasticHertz::from_props(p, 3e-5))), None)
        }, paper),
        ("lubricated (lubrication)", |p| {
            dyn_with(p, Some(NormalModel::Lubricated(LubricatedHertz::from_props(p, 0.05, CRITICAL_STOKES_DEFAULT))), None)
        }, paper),
        ("adhesive (adhesion)", |p| dyn_with(p, Some(NormalModel::Adhesive(AdhesiveHertz::from_props(p, 300.0))), None), paper),
        ("viscous rolling (rolling_viscous)", |p| {
            dyn_with(p, None, Some(RollingModel::Viscous(ViscousRolling::from_props(p, 0.3))))
        }, paper),
        ("adhesive + viscous rolling", |p| {
            dyn_with(
                p,
                Some(NormalModel::Adhesive(AdhesiveHertz::from_props(p, 300.0))),
                Some(RollingModel::Viscous(ViscousRolling::from_props(p, 0.3))),
            )
        }, paper),
    ];
    // The conventions, one at a time and as LIGGGHTS' preset, on the paper's law and on an
    // extension law that goes lane by lane.
    v.push(("friction_load = total", |p| DynLaw::paper(p).with_conventions(Conventions { friction_load: FrictionLoad::Total, ..Conventions::PAPER }),
        Conventions { friction_load: FrictionLoad::Total, ..paper }));
    v.push(("coulomb_cap = spring", |p| DynLaw::paper(p).with_conventions(Conventions { coulomb_cap: CoulombCap::Spring, ..Conventions::PAPER }),
        Conventions { coulomb_cap: CoulombCap::Spring, ..paper }));
    v.push(("rolling_lever = reduced_radius", |p| DynLaw::paper(p).with_conventions(Conventions { rolling_lever: RollingLever::ReducedRadius, ..Conventions::PAPER }),
        Conventions { rolling_lever: RollingLever::ReducedRadius, ..paper }));
    v.push(("rolling_twist = none", |p| DynLaw::paper(p).with_conventions(Conventions { rolling_twist: RollingTwist::None, ..Conventions::PAPER }),
        Conventions { rolling_twist: RollingTwist::None, ..paper }));
    v.push(("viscous rolling, rolling_twist = none", |p| {
        dyn_with(p, None, Some(RollingModel::Viscous(ViscousRolling::from_props(p, 0.3))))
            .with_conventions(Conventions { rolling_twist: RollingTwist::None, ..Conventions::PAPER })
    }, Conventions { rolling_twist: RollingTwist::None, ..paper }));
    v.push(("conventions = liggghts", |p| DynLaw::paper(p).with_conventions(Conventions::LIGGGHTS), Conventions::LIGGGHTS));
    v.push(("liggghts, clamped normal force", |p| {
        let mut l = DynLaw::paper(p).with_conventions(Conventions::LIGGGHTS);
        if let NormalModel::Hertz(h) = &mut l.normal {
            h.clamp = NormalClamp::NonAttractive;
        }
        l
    }, Conventions::LIGGGHTS));
    v.push(("liggghts + adhesive + viscous rolling", |p| {
        dyn_with(
            p,
            Some(NormalModel::Adhesive(AdhesiveHertz::from_props(p, 300.0))),
            Some(RollingModel::Viscous(ViscousRolling::from_props(p, 0.3))),
        )
        .with_conventions(Conventions::LIGGGHTS)
    }, Conventions::LIGGGHTS));
    v
}

/// The Coulomb limit a law with conventions `c` keeps: |F_t| ≤ μ L with L the elastic load
/// or the total normal force, and with `coulomb_cap = spring` on the spring part alone.
fn coulomb_ok(c: Conventions, o: &millstone_kernel::law::ContactOutput) -> (f64, f64) {
    let load = o.normal.load + o.cohesion.extra_load;
    let l = match c.friction_load {
        FrictionLoad::Elastic => load,
        FrictionLoad::Total => (load + o.normal.f_damping).abs(),
    };
    let f = match c.coulomb_cap {
        CoulombCap::SpringAndDamping => o.tangential.force.norm(),
        CoulombCap::Spring => (o.tangential.force - o.tangential.damping).norm(),
    };
    (f, MU_S * l)
}

/// Kinematics of a prescribed contact between ball i (radius r_i) and j (r_j) at step s of n,
/// seen from i (`mirror = false`) or from j.
fn kinematics(s: usize, n: usize, mirror: bool) -> Kinematics {
    let (ri, rj) = (0.005, 0.003);
    let (mi, mj) = (mass(ri), mass(rj));
    let t_c = 2e-4;
    let dt = t_c / n as f64;
    let t = (s as f64 + 0.5) * dt;
    let delta_max = 4e-5;
    let phase = std::f64::consts::PI * t / t_c;
    let th = 0.3 + 200.0 * t;
    let normal = Vec3::new(th.sin(), 0.0, th.cos());
    let (t1, t2) = (Vec3::new(th.cos(), 0.0, -th.sin()), Vec3::new(0.0, 1.0, 0.0));
    let phi = 3000.0 * t;
    // Sticks in the first part of the contact, slides in the last.
    let frac = s as f64 / n as f64;
    let v_t = (t1 * phi.cos() + t2 * phi.sin()) * (0.002 + 0.4 * frac * frac * frac);
    let v_n = -delta_max * std::f64::consts::PI / t_c * phase.cos();
    let (wi, wj) = (Vec3::new(0.0, 40.0, 5.0), Vec3::new(3.0, -10.0, 0.0));
    let (ii, ij) = (0.4 * mi * ri * ri, 0.4 * mj * rj * rj);
    let k = Kinematics {
        delta_n: delta_max * phase.sin(),
        normal,
        v_n,
        v_t,
        omega_rel: wi - wj,
        r_eff: ri * rj / (ri + rj),
        m_eff: mi * mj / (mi + mj),
        lever_i: ri,
        lever_j: rj,
        inertia_eff: ii * ij / (ii + ij),
        dt,
        inv_dt: 1.0 / dt,
    };
    if !mirror {
        return k;
    }
    Kinematics {
        normal: -k.normal,
        v_t: -k.v_t,
        omega_rel: -k.omega_rel,
        lever_i: k.lever_j,
        lever_j: k.lever_i,
        ..k
    }
}

/// Checks 1–3 for one law.
fn two_sided<A, B, D, L>(name: &str, law: L, conv: Conventions)
where
    A: Copy + Default,
    B: Copy + Default,
    D: Copy + Default,
    L: ContactLaw<History = CompositeHistory<A, B, TangentialHistory, D>>,
{
    let n = 400;
    let (mut hi, mut hj) = (L::History::default(), L::History::default());
    let mut slid = 0;
    for s in 0..n {
        let (ki, kj) = (kinematics(s, n, false), kinematics(s, n, true));
        let (oi, oj) = (law.evaluate(&mut hi, &ki), law.evaluate(&mut hj, &kj));
        let fi = ki.normal * oi.f_normal() + oi.tangential.force;
        let fj = kj.normal * oj.f_normal() + oj.tangential.force;
        let scale = fi.norm().max(1e-9);
        assert!((fi + fj).norm() <= 1e-9 * scale, "{name}, step {s}: force on i {fi:?}, on j {fj:?}");
        let (ti, tj) = (oi.rolling.torque_i, oj.rolling.torque_j);
        let tscale = ti.norm().max(1e-12);
        assert!((ti - tj).norm() <= 1e-9 * tscale, "{name}, step {s}: rolling torque on i {ti:?} from i, {tj:?} from j");
        assert!((oi.rolling.torque_j - oj.rolling.torque_i).norm() <= 1e-9 * oi.rolling.torque_j.norm().max(1e-12));
        for (h, k) in [(&hi, &ki), (&hj, &kj)] {
            let d = h.tangential.delta_t;
            assert!(d.dot(k.normal).abs() <= 1e-9 * d.norm() + 1e-18, "{name}, step {s}: δ_t leaves the tangent plane: {d:?}");
        }
        for (o, k) in [(&oi, &ki), (&oj, &kj)] {
            let ft = o.tangential.force.norm();
            let (capped, limit) = coulomb_ok(conv, o);
            assert!(capped <= limit * (1.0 + 1e-9) + 1e-15, "{name}, step {s}: |F_t| (capped part) = {capped} > μ F = {limit}");
            assert!(o.tangential.force.dot(k.normal).abs() <= 1e-9 * ft + 1e-18, "{name}: F_t not tangential");
            assert!(o.normal.load >= 0.0, "{name}: negative load");
        }
        slid += oi.tangential.sliding as usize;
    }
    println!("{name}: two-sided evaluation agrees over {n} steps ({slid} sliding)");
}

/// Checks 4–5 for one law over seeded random impacts.
fn collisions<L: ContactLaw + Copy>(name: &str, cfg: WorldConfig, laws: Laws<L>) {
    let mut rng = SplitMix64(0x5eed_0c0f_f00d);
    let mut worst = (0.0f64, String::new());
    for case in 0..12 {
        let speed = 0.05 + 2.95 * rng.next_f64();
        let angle = 80.0 * rng.next_f64();
        let spin = 300.0 * rng.next_signed();
        for (what, imp) in
            [("ball-wall", wall_impact(cfg, laws, speed, angle, spin)), ("ball-ball", pair_impact(cfg, laws, speed, angle, spin))]
        {
            let c = imp.channels;
            let tol = -1e-9 * imp.energy;
            for (ch, v) in [
                ("normal damping", c.normal_damping),
                ("tangential damping", c.tangential_damping),
                ("sliding", c.sliding),
                ("rolling", c.rolling),
                ("cohesion", c.cohesion),
            ] {
                assert!(v >= tol, "{name} {what} case {case} ({speed:.3} m/s, {angle:.1}°, {spin:.0} rad/s): {ch} = {v:e} J");
            }
            assert!(
                imp.residual.abs() < 1e-3,
                "{name} {what} case {case} ({speed:.3} m/s, {angle:.1}°): ledger residual {:.2e} of the impact energy",
                imp.residual
            );
            if imp.residual.abs() > worst.0 {
                worst = (imp.residual.abs(), format!("{what} {speed:.3} m/s {angle:.1}° {spin:.0} rad/s"));
            }
        }
    }
    println!("{name}: 24 impacts, channels ≥ 0, worst ledger residual {:.2e} of the impact energy ({})", worst.0, worst.1);
}

#[test]
fn action_equals_reaction_history_in_plane_and_coulomb_limit() {
    let cfg = plate(9.5e-7, 0.0);
    let (bb, _) = cfg.interaction_props(COEFFS).unwrap();
    two_sided("paper (static HertzMindlin)", HertzMindlin::from_props(&bb), Conventions::PAPER);
    two_sided("liggghts (static HertzMindlin)", HertzMindlin::from_props(&bb).with_conventions(Conventions::LIGGGHTS), Conventions::LIGGGHTS);
    for (name, make, conv) in dyn_laws() {
        two_sided(name, make(&bb), conv);
    }
}

#[test]
fn every_channel_dissipates_and_the_ledger_closes_per_collision() {
    let cfg = plate(9.5e-7, 0.0);
    collisions("paper (static HertzMindlin)", cfg, cfg.paper_laws(COEFFS).unwrap());
    // NOTE: with `friction_load = total` the friction force at the first and last step of a
    // contact is μ|K_n δ − γ_n V_n| ∝ δ^¼ instead of μ K_n δ ∝ δ^{3/2}, and the ledger's residual
    // (the integrator's error at those steps, first order in dt) is 1.7–4.5× the elastic load's:
    // 1.1e-3 of the impact energy at 9.5e-7 s, 5.6e-4 at half the step (test
    // `conventions::total_load_residual_is_first_order_in_dt`). Those laws are checked against
    // the same bound at half the step.
    let half = plate(0.5 * 9.5e-7, 0.0);
    collisions("liggghts (static HertzMindlin)", half, half.laws_with(COEFFS, |p| HertzMindlin::from_props(p).with_conventions(Conventions::LIGGGHTS)).unwrap());
    for (name, make, conv) in dyn_laws() {
        let cfg = if conv.friction_load == FrictionLoad::Total { half } else { cfg };
        collisions(name, cfg, cfg.laws_with(COEFFS, make).unwrap());
    }
}

/// The run-time paper law is the static one, bit for bit, in the world.
#[test]
fn run_time_paper_law_is_the_static_law() {
    let cfg = plate(9.5e-7, 0.0);
    let a = wall_impact(cfg, cfg.paper_laws(COEFFS).unwrap(), 0.8, 35.0, 50.0);
    let b = wall_impact(cfg, cfg.laws_with(COEFFS, DynLaw::paper).unwrap(), 0.8, 35.0, 50.0);
    assert_eq!(a.e_n.to_bits(), b.e_n.to_bits());
    assert_eq!(a.e_t.to_bits(), b.e_t.to_bits());
}

/// A random contact at step `step` of a drive: overlaps from grazing to deep, normal and
/// tangential speeds that stick, cap the damping or slide, spins from rest to fast (exactly at
/// rest in some lanes), and a history that is off the tangent plane by a little or a lot.
fn random_contact(rng: &mut SplitMix64) -> (Kinematics, TangentialHistory) {
    let unit = |rng: &mut SplitMix64| {
        let v = Vec3::new(rng.next_signed(), rng.next_signed(), rng.next_signed());
        v * (1.0 / v.norm())
    };
    let normal = unit(rng);
    let v = Vec3::new(rng.next_signed(), rng.next_signed(), rng.next_signed()) * 10f64.powf(-3.0 + 3.5 * rng.next_f64());
    let v_t = v - normal * v.dot(normal);
    let spin = match rng.next_u64() % 4 {
        0 => Vec3::ZERO,
        _ => unit(rng) * 10f64.powf(-2.0 + 5.0 * rng.next_f64()),
    };
    let (ri, rj) = (0.0025 + 0.0025 * rng.next_f64(), 0.0025 + 0.0025 * rng.next_f64());
    let (mi, mj) = (mass(ri), mass(rj));
    let (ii, ij) = (0.4 * mi * ri * ri, 0.4 * mj * rj * rj);
    let k = Kinematics {
        delta_n: 10f64.powf(-9.0 + 4.5 * rng.next_f64()),
        normal,
        v_n: rng.next_signed() * 10f64.powf(-3.0 + 3.5 * rng.next_f64()),
        v_t,
        omega_rel: spin,
        r_eff: ri * rj / (ri + rj),
        m_eff: mi * mj / (mi + mj),
        lever_i: ri,
        lever_j: rj,
        inertia_eff: ii * ij / (ii + ij),
        dt: 9.5e-7,
        inv_dt: 1.0 / 9.5e-7,
    };
    let off_plane = [0.0, 1e-6, 1e-3, 0.02, 0.3, 1.0, 3.0][(rng.next_u64() % 7) as usize];
    let d = match rng.next_u64() % 5 {
        0 => Vec3::ZERO,
        1 => normal * 1e-7,
        _ => {
            let t = unit(rng);
            let t = t - normal * t.dot(normal);
            (t * (1.0 / t.norm()) + normal * off_plane) * 10f64.powf(-9.0 + 4.0 * rng.next_f64())
        }
    };
    let k_t = if d.norm2() == 0.0 { 0.0 } else { 1e4 * 10f64.powf(3.0 * rng.next_f64()) };
    (k, TangentialHistory { delta_t: d, k_t })
}

/// The lane evaluation the world's contact pipeline uses (four and eight lanes, on every SIMD
/// path this CPU runs, or on the one `MILLSTONE_SIMD` names) gives, in every lane, the bits of
/// the scalar law on that contact: outputs and history, for the static and the run-time paper
/// law (native lanes, with and without the clamp), for every contact convention and LIGGGHTS'
/// preset (native lanes) and for every extension law (lane by lane).
#[test]
fn lanes_match_scalar_bit_for_bit() {
    use millstone_kernel::law::lanes::KinematicsX;
    use millstone_kernel::simd::SimdPath;
    fn bits(o: &millstone_kernel::law::ContactOutput) -> Vec<u64> {
        let t = &o.tangential;
        let r = &o.rolling;
        let n = &o.normal;
        let c = &o.cohesion;
        [
            n.f_elastic, n.f_damping, n.contact_radius, n.sqrt_radius_mass, n.load, n.stored, c.f, c.extra_load, c.stored,
            t.force.x, t.force.y, t.force.z, t.damping.x, t.damping.y, t.damping.z, t.slip, t.spring_term, t.stored,
            t.damping_trial.x, t.damping_trial.y, t.damping_trial.z, t.trial_scale,
            r.torque_i.x, r.torque_i.y, r.torque_i.z, r.torque_j.x, r.torque_j.y, r.torque_j.z,
            if t.sliding { 1.0 } else { 0.0 },
        ]
        .iter()
        .map(|v| v.to_bits())
        .collect()
    }
    /// Every bit of a whole history (every slot's), through its snapshot visitor.
    fn history_bits<H: millstone_kernel::snapshot::Visit + Copy>(h: &H) -> Vec<u64> {
        struct Bits(Vec<u64>);
        impl millstone_kernel::snapshot::StateVisitor for Bits {
            fn f64(&mut self, x: &mut f64) {
                self.0.push(x.to_bits());
            }
            fn u64(&mut self, x: &mut u64) {
                self.0.push(*x);
            }
        }
        let (mut copy, mut b) = (*h, Bits(Vec::new()));
        copy.visit(&mut b);
        b.0
    }
    /// The lane law, compiled for a SIMD path.
    struct Evaluate<'a, L: ContactLaw, const LN: usize> {
        law: &'a L,
        h: &'a mut [L::History; LN],
        k: &'a KinematicsX<LN>,
    }
    impl<L: ContactLaw, const LN: usize> millstone_kernel::simd::Task for Evaluate<'_, L, LN> {
        type Output = millstone_kernel::law::lanes::ContactOutputX<LN>;
        #[inline(always)]
        fn run(self) -> Self::Output {
            self.law.evaluate_lanes(self.h, self.k)
        }
    }
    fn check<L: ContactLaw>(
        name: &str,
        law: &L,
        conv: Conventions,
        wrap: impl Fn(TangentialHistory) -> L::History + Copy,
        tang: impl Fn(&L::History) -> TangentialHistory + Copy,
    ) {
        // Each path with the widths the step runs on it: two lanes (SSE2) on the baseline,
        // four (AVX) on AVX2, eight (AVX-512) and four on AVX-512; the array loops of every
        // other width once, on the baseline.
        for path in common::simd_paths_to_test() {
            match path {
                SimdPath::Baseline => {
                    check_lanes::<L, 2>(name, law, conv, wrap, tang, path);
                    check_lanes::<L, 3>(name, law, conv, wrap, tang, path);
                }
                SimdPath::Avx2 => check_lanes::<L, 4>(name, law, conv, wrap, tang, path),
                _ => {
                    check_lanes::<L, 8>(name, law, conv, wrap, tang, path);
                    check_lanes::<L, 4>(name, law, conv, wrap, tang, path);
                }
            }
        }
    }
    fn check_lanes<L: ContactLaw, const LN: usize>(
        name: &str,
        law: &L,
        conv: Conventions,
        wrap: impl Fn(TangentialHistory) -> L::History,
        tang: impl Fn(&L::History) -> TangentialHistory,
        path: SimdPath,
    ) {
        let name = format!("{name} ({LN} lanes, {path})");
        let mut rng = SplitMix64(0x5eed);
        let mut branches = [0usize; 3];
        for _ in 0..16_000 / LN {
            let c: [(Kinematics, TangentialHistory); LN] = core::array::from_fn(|_| random_contact(&mut rng));
            let k4 = KinematicsX::<LN>::from_lanes(&core::array::from_fn(|l| c[l].0));
            let mut h4: [L::History; LN] = core::array::from_fn(|l| wrap(c[l].1));
            let o4 = path.run(Evaluate { law, h: &mut h4, k: &k4 }).unwrap();
            for l in 0..LN {
                let mut h = wrap(c[l].1);
                let o = law.evaluate(&mut h, &c[l].0);
                assert_eq!(bits(&o), bits(&o4.lane(l)), "{name}: lane {l} output differs for {:?}", c[l]);
                let (a, b) = (tang(&h), tang(&h4[l]));
                assert_eq!(
                    [a.delta_t.x, a.delta_t.y, a.delta_t.z, a.k_t].map(f64::to_bits),
                    [b.delta_t.x, b.delta_t.y, b.delta_t.z, b.k_t].map(f64::to_bits),
                    "{name}: lane {l} history differs"
                );
                assert_eq!(history_bits(&h), history_bits(&h4[l]), "{name}: lane {l}: a slot's history differs");
                branches[if !o.tangential.sliding { 0 } else if o.tangential.damping == Vec3::ZERO { 1 } else { 2 }] += 1;
            }
        }
        // Every branch of the Coulomb limit was taken often: stick, gross sliding, capped damping
        // (never capped when the cap tests the spring alone).
        match conv.coulomb_cap {
            CoulombCap::SpringAndDamping => assert!(branches.iter().all(|&b| b > 200), "{name}: branches stick/slide/capped {branches:?}"),
            CoulombCap::Spring => {
                assert!(branches[0] > 200 && branches[1] > 200 && branches[2] == 0, "{name}: branches stick/slide/capped {branches:?}")
            }
        }
    }
    let cfg = WorldConfig::default();
    for c in [COEFFS, Coefficients::CALIBRATED, Coefficients::STANDARD] {
        let (bb, _) = cfg.interaction_props(c).unwrap();
        let paper = HertzMindlin::from_props(&bb);
        let whole = |t| CompositeHistory { normal: (), cohesion: (), tangential: t, rolling: () };
        check("paper", &paper, Conventions::PAPER, whole, |h| h.tangential);
        let mut clamped = paper;
        clamped.normal.clamp = NormalClamp::NonAttractive;
        check("paper, clamped", &clamped, Conventions::PAPER, whole, |h| h.tangential);
        check("liggghts (static)", &paper.with_conventions(Conventions::LIGGGHTS), Conventions::LIGGGHTS, whole, |h| h.tangential);
        for (name, make, conv) in dyn_laws() {
            let law = make(&bb);
            check(name, &law, conv, |t| CompositeHistory { tangential: t, ..Default::default() }, |h| h.tangential);
        }
    }
}

/// The wall tests' four-lane distances give, in every lane, the bits of the scalar
/// `WallShape::distances` on that lane's point: random points in and around the jar, and the
/// seams (x = ±L/2, y = 0, x = 0, z = 0) where the side wall changes piece.
#[test]
fn wall_distances_in_lanes_match_scalar() {
    use millstone_kernel::law::lanes::V4;
    use millstone_kernel::{Stadium, WallShape};
    let jar = Stadium::EMAX_125ML;
    let half = 0.5 * jar.straight_length_m;
    let mut rng = SplitMix64(7);
    let mut pick = |k: usize| -> f64 {
        let u = rng.next_f64();
        match k % 4 {
            0 => (u - 0.5) * 0.08,
            1 => [half, -half, 0.0, -0.0][(u * 4.0) as usize % 4],
            2 => (u - 0.5) * 1e-9,
            _ => (u - 0.5) * 0.06,
        }
    };
    let mut checked = 0;
    for shape in [WallShape::Jar, WallShape::Plate] {
        for n in 0..4000 {
            let p: [Vec3; 4] = core::array::from_fn(|l| Vec3::new(pick(n + l), pick(n + 2 * l + 1), pick(3 * n + l)));
            let lanes = shape.distances_lanes(&jar, V4::from_lanes(p));
            for (l, &pl) in p.iter().enumerate() {
                let scalar = shape.distances(&jar, pl);
                for k in 0..3 {
                    let (d, nrm) = (lanes[k].0.to_array()[l], lanes[k].1.lane(l));
                    let (ds, ns) = scalar[k];
                    assert_eq!(d.to_bits(), ds.to_bits(), "{shape:?} slot {k} at {pl:?}: distance {d} vs {ds}");
                    for (a, b) in [(nrm.x, ns.x), (nrm.y, ns.y), (nrm.z, ns.z)] {
                        assert_eq!(a.to_bits(), b.to_bits(), "{shape:?} slot {k} at {pl:?}: normal {nrm:?} vs {ns:?}");
                    }
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 2 * 4000 * 4 * 3);
}

/// The liquid bridge (`WorldConfig::bridge`: viscous and capillary, forming at h_f and breaking
/// at d_r) with the paper's contact law, over seeded random ball–wall and ball–ball impacts from
/// outside the film until the bridge breaks: action = −reaction (a pair's total momentum is
/// kept), every channel ≥ 0 (the bridge's in the cohesion channel), and the ledger of each
/// impact closes to < 1e-3 of its energy.
#[test]
fn liquid_bridge_dissipates_and_the_ledger_closes_per_collision() {
    use millstone_kernel::law::LiquidBridge;
    use millstone_kernel::{BallInit, World};
    let bridge = LiquidBridge::viscous(0.01, 2e-5, 3e-4, 1e-6).with_capillary(0.05, 0.3, 1e-10);
    let cfg = WorldConfig { bridge, ..plate(9.5e-7, 0.0) };
    let laws = cfg.laws_with(COEFFS, DynLaw::paper).unwrap();
    let mut rng = SplitMix64(0xb41d_6e);
    let mut worst = 0.0f64;
    for case in 0..12 {
        let speed = 0.05 + 2.95 * rng.next_f64();
        let angle = 80.0f64 * rng.next_f64();
        let spin = 300.0 * rng.next_signed();
        let (vt, vn) = (speed * angle.to_radians().sin(), speed * angle.to_radians().cos());
        let gap0 = 1.5 * bridge.film_thickness_m;
        for pair in [false, true] {
            let mut w = Box::new(World::<4, 16, DynLaw>::new(cfg, laws).unwrap());
            if pair {
                for s in [1.0, -1.0] {
                    w.add_ball(BallInit {
                        position: Vec3::new(0.0, 0.0, 0.05 - s * (R + 0.5 * gap0)),
                        velocity: Vec3::new(0.5 * vt * s, 0.0, 0.5 * vn * s),
                        angular_velocity: Vec3::new(0.0, spin * s, 0.0),
                        radius: R,
                    })
                    .unwrap();
                }
            } else {
                w.add_ball(BallInit {
                    position: Vec3::new(0.0, 0.0, R + gap0),
                    velocity: Vec3::new(vt, 0.0, -vn),
                    angular_velocity: Vec3::new(0.0, spin, 0.0),
                    radius: R,
                })
                .unwrap();
            }
            let momentum = |w: &World<4, 16, DynLaw>| (0..w.balls().len).map(|i| w.balls().velocity.get(i) * mass(R)).fold(Vec3::ZERO, |a, b| a + b);
            let p0 = momentum(&w);
            let e0 = w.ledger().now.total();
            let mut formed = false;
            for _ in 0..(0.05 / cfg.dt) as u64 {
                w.step().unwrap();
                let (pairs, walls) = w.bridge_count();
                let now = if pair { pairs } else { walls };
                formed |= now > 0;
                if formed && now == 0 {
                    break;
                }
                if pair {
                    assert!((momentum(&w) - p0).norm() <= 1e-12 * p0.norm().max(1e-9), "case {case}: momentum not kept");
                }
            }
            assert!(formed, "case {case}: no bridge formed");
            let l = w.ledger();
            let c = if pair { l.total.ball_ball } else { l.total.ball_wall };
            let what = if pair { "ball-ball" } else { "ball-wall" };
            let tol = -1e-9 * e0;
            for (ch, v) in [("normal damping", c.normal_damping), ("tangential damping", c.tangential_damping), ("sliding", c.sliding), ("rolling", c.rolling), ("cohesion", c.cohesion)] {
                assert!(v >= tol, "bridge {what} case {case} ({speed:.3} m/s, {angle:.1}°): {ch} = {v:e} J");
            }
            assert!(c.cohesion > 0.0, "bridge {what} case {case}: no bridge energy");
            let residual = l.residual() / e0;
            assert!(residual.abs() < 1e-3, "bridge {what} case {case} ({speed:.3} m/s, {angle:.1}°): ledger residual {residual:.2e}");
            worst = worst.max(residual.abs());
        }
    }
    println!("liquid bridge: 24 impacts, channels ≥ 0, worst ledger residual {worst:.2e} of the impact energy");
}
