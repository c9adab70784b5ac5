//! Scene builders shared by the kernel's tests.
#![allow(dead_code)]

use millstone_kernel::law::{ContactLaw, Laws};
use millstone_kernel::{BallInit, Coefficients, HertzMindlin, Vec3, World, WorldConfig};

pub type Small = World<8, 64, HertzMindlin>;

/// A world with the jar at rest and no gravity.
pub fn quiet_config() -> WorldConfig {
    WorldConfig { gravity: Vec3::ZERO, grid_every: 0, ..WorldConfig::default() }
}

pub fn laws(cfg: &WorldConfig, c: Coefficients) -> Laws<HertzMindlin> {
    cfg.paper_laws(c).unwrap()
}

pub fn world_with<L: ContactLaw>(cfg: WorldConfig, laws: Laws<L>, balls: &[BallInit]) -> Box<World<8, 64, L>> {
    let mut w = Box::new(World::<8, 64, L>::new(cfg, laws).unwrap());
    for b in balls {
        w.add_ball(*b).unwrap();
    }
    w
}

pub fn ball(p: [f64; 3], v: [f64; 3], radius: f64) -> BallInit {
    BallInit { position: Vec3::from_array(p), velocity: Vec3::from_array(v), angular_velocity: Vec3::ZERO, radius }
}

/// Coefficients without dissipation of any kind.
pub fn elastic(mu: f64) -> Coefficients {
    Coefficients { restitution: 1.0, sliding_friction: mu, rolling_friction: 0.0 }
}

use millstone_kernel::Stadium;

/// One impact, measured.
#[derive(Clone, Copy, Debug)]
pub struct Impact {
    /// Contact duration, first touch to separation, with linear interpolation of δ_n at both
    /// ends [s].
    pub duration: f64,
    pub max_overlap: f64,
    /// Relative normal and tangential centre velocity after / before: e_n = −V_n'/V_n, e_t = V_t'/V_t.
    pub e_n: f64,
    pub e_t: f64,
    /// Normalised spin after impact, ω' R m / (m* V_n) (ball i; 2.5 μ (1+e) in gross sliding).
    pub spin: f64,
    /// Ledger residual / impact energy.
    pub residual: f64,
    pub steps: u64,
}

/// A ball hitting the jar's back face (z = −depth/2) at `speed`, `angle` from the normal,
/// no spin, no gravity, jar at rest.
pub fn wall_impact(cfg: WorldConfig, c: Coefficients, radius: f64, speed: f64, angle_deg: f64) -> Impact {
    let jar = Stadium::EMAX_125ML;
    let th = angle_deg.to_radians();
    let (vt, vn) = (speed * th.sin(), speed * th.cos());
    let z0 = -0.5 * jar.depth_m + radius + 0.2 * vn * cfg.dt;
    let laws = cfg.paper_laws(c).unwrap();
    let mut w = world_with(cfg, laws, &[ball([cfg.amplitude_m, 0.0, z0], [vt, 0.0, -vn], radius)]);
    let e0 = w.ledger().now.total();
    let m = w.balls().mass[0];
    let overlap = |w: &World<8, 64, HertzMindlin>| radius - (w.balls().position.z[0] + 0.5 * jar.depth_m);
    let mut imp = measure(&mut *w, overlap, e0);
    let b = w.balls();
    imp.e_n = b.velocity.z[0] / vn;
    imp.e_t = b.velocity.x[0] / vt;
    imp.spin = b.angular_velocity.y[0] * radius * m / (m * vn);
    imp
}

/// Two equal balls colliding with equal and opposite velocities (relative speed `speed`,
/// `angle` from the normal), no spin, no gravity.
pub fn pair_impact(cfg: WorldConfig, c: Coefficients, radius: f64, speed: f64, angle_deg: f64) -> Impact {
    let th = angle_deg.to_radians();
    let (vt, vn) = (speed * th.sin(), speed * th.cos());
    let gap = 0.1 * vn * cfg.dt;
    let x = cfg.amplitude_m;
    let laws = cfg.paper_laws(c).unwrap();
    let mut w = world_with(
        cfg,
        laws,
        &[
            ball([x, 0.0, -(radius + gap)], [0.5 * vt, 0.0, 0.5 * vn], radius),
            ball([x, 0.0, radius + gap], [-0.5 * vt, 0.0, -0.5 * vn], radius),
        ],
    );
    let e0 = w.ledger().now.total();
    let m = w.balls().mass[0];
    let overlap = |w: &World<8, 64, HertzMindlin>| {
        let b = w.balls();
        2.0 * radius - (b.position.get(1) - b.position.get(0)).norm()
    };
    let mut imp = measure(&mut *w, overlap, e0);
    let b = w.balls();
    let v_rel = b.velocity.get(0) - b.velocity.get(1);
    imp.e_n = -v_rel.z / vn;
    imp.e_t = v_rel.x / vt;
    // Ball 0's contact point is at +z; friction on it points −x; its spin is about −y.
    imp.spin = -b.angular_velocity.y[0] * radius * m / (0.5 * m * vn);
    imp
}

fn measure(w: &mut World<8, 64, HertzMindlin>, overlap: impl Fn(&World<8, 64, HertzMindlin>) -> f64, e0: f64) -> Impact {
    let dt = w.dt();
    let mut prev = overlap(w);
    let (mut start, mut end) = (None, None);
    let mut max_overlap: f64 = 0.0;
    let mut steps = 0;
    while end.is_none() && steps < 10_000_000 {
        w.step().unwrap();
        steps += 1;
        let d = overlap(w);
        let t = w.time();
        if start.is_none() && prev <= 0.0 && d > 0.0 {
            start = Some(t - dt + dt * (-prev) / (d - prev));
        }
        if start.is_some() && prev > 0.0 && d <= 0.0 {
            end = Some(t - dt + dt * prev / (prev - d));
        }
        max_overlap = max_overlap.max(d);
        prev = d;
    }
    // Let the contact tables see the separation.
    w.step().unwrap();
    let residual = w.ledger().residual() / e0;
    Impact {
        duration: end.unwrap() - start.unwrap(),
        max_overlap,
        e_n: 0.0,
        e_t: 0.0,
        spin: 0.0,
        residual,
        steps,
    }
}

/// A snapshot visitor that records every value, then (with `read` set) plays them back.
#[derive(Default)]
pub struct Tape {
    pub values: Vec<u64>,
    pub read: Option<usize>,
}
impl millstone_kernel::snapshot::StateVisitor for Tape {
    fn f64(&mut self, x: &mut f64) {
        let mut b = x.to_bits();
        self.u64(&mut b);
        *x = f64::from_bits(b);
    }
    fn u64(&mut self, x: &mut u64) {
        match &mut self.read {
            None => self.values.push(*x),
            Some(k) => {
                *x = self.values[*k];
                *k += 1;
            }
        }
    }
}


/// The SIMD paths a test runs on: the one `MILLSTONE_SIMD` names (the test fails if this CPU
/// cannot run it), else every path this CPU runs.
pub fn simd_paths_to_test() -> Vec<millstone_kernel::simd::SimdPath> {
    use millstone_kernel::simd::{SimdPath, ENV};
    match std::env::var(ENV) {
        Ok(v) if !v.trim().is_empty() => {
            vec![SimdPath::from_env_value(Some(&v)).unwrap_or_else(|e| panic!("{ENV}={v}: {e}"))]
        }
        _ => SimdPath::available_paths().collect(),
    }
}
