//! Scenes shared by the conformance suite and the theory tests of the extension laws: single
//! impacts on a plate and between two balls, for any contact law.
#![allow(dead_code)]

use millstone_kernel::law::dynamic::{CohesionModel, NormalModel, RollingModel};
use millstone_kernel::law::{ContactLaw, DynLaw, Laws};
use millstone_kernel::material::InteractionProps;
use millstone_kernel::{BallInit, Coefficients, Vec3, WallShape, World, WorldConfig};

pub const R: f64 = 0.005;

pub type W<L> = World<4, 16, L>;

pub fn mass(r: f64) -> f64 {
    7700.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// A plate rig without gravity (or with, when `g` ≠ 0) at time step `dt`.
pub fn plate(dt: f64, g: f64) -> WorldConfig {
    let mut c = WorldConfig {
        walls: WallShape::Plate,
        amplitude_m: 0.0,
        gravity: Vec3::new(0.0, 0.0, -g),
        grid_every: 0,
        dt,
        ..WorldConfig::default()
    };
    c.limits.max_impact_speed_m_s = 5.0;
    c
}

/// Ball–ball and ball–wall laws built by `make` from a configuration's materials.
pub fn laws_of<L>(cfg: &WorldConfig, c: Coefficients, make: impl Fn(&InteractionProps) -> L) -> Laws<L> {
    cfg.laws_with(c, make).unwrap()
}

/// The paper's run-time law with one slot replaced.
pub fn dyn_with(
    p: &InteractionProps,
    normal: Option<NormalModel>,
    rolling: Option<RollingModel>,
) -> DynLaw {
    let base = DynLaw::paper(p);
    DynLaw {
        normal: normal.unwrap_or(base.normal),
        cohesion: CohesionModel::None(millstone_kernel::law::NoCohesion),
        tangential: base.tangential,
        rolling: rolling.unwrap_or(base.rolling),
    }
}

/// One impact, measured.
#[derive(Clone, Copy, Debug)]
pub struct Impact {
    /// Normal restitution −V_n'/V_n of the contact point's centre velocity.
    pub e_n: f64,
    /// Tangential velocity ratio V_t'/V_t (NaN for a normal impact).
    pub e_t: f64,
    /// Ledger residual / impact energy.
    pub residual: f64,
    /// The ledger's channels of the collision (ball–wall or ball–ball) [J].
    pub channels: millstone_kernel::ledger::Channels,
    /// Kinetic energy at the start [J].
    pub energy: f64,
    /// Whether the contact had ended when the measurement stopped.
    pub separated: bool,
}

/// A ball hitting the plate at `speed`, `angle` from the normal, with spin `spin` [rad/s]
/// about y, no gravity.
pub fn wall_impact<L: ContactLaw>(cfg: WorldConfig, laws: Laws<L>, speed: f64, angle_deg: f64, spin: f64) -> Impact {
    let th = angle_deg.to_radians();
    let (vt, vn) = (speed * th.sin(), speed * th.cos());
    let z0 = R + 0.2 * vn * cfg.dt;
    let mut w = Box::new(W::<L>::new(cfg, laws).unwrap());
    w.add_ball(BallInit {
        position: Vec3::new(0.0, 0.0, z0),
        velocity: Vec3::new(vt, 0.0, -vn),
        angular_velocity: Vec3::new(0.0, spin, 0.0),
        radius: R,
    })
    .unwrap();
    let e0 = w.ledger().now.total();
    let separated = step_through_contact(&mut w, cfg.dt, |w| w.balls().position.z[0] - R);
    let b = w.balls();
    let e_n = b.velocity.z[0] / vn;
    let e_t = if vt != 0.0 { b.velocity.x[0] / vt } else { f64::NAN };
    let channels = w.ledger().total.ball_wall;
    let residual = w.ledger().residual() / e0;
    Impact { e_n, e_t, residual, channels, energy: e0, separated }
}

/// Steps (for at most 0.05 s) until `gap` (the surface distance, < 0 in contact) has gone
/// negative and positive again, then one more step so the contact table sees the separation.
/// Returns whether the contact ended.
fn step_through_contact<L: ContactLaw>(w: &mut W<L>, dt: f64, gap: impl Fn(&W<L>) -> f64) -> bool {
    let mut touched = false;
    for _ in 0..(0.05 / dt) as u64 {
        w.step().unwrap();
        let g = gap(w);
        if g < 0.0 {
            touched = true;
        }
        if touched && g > 0.0 {
            w.step().unwrap();
            return true;
        }
    }
    false
}

/// Two equal balls colliding with equal and opposite velocities (relative speed `speed`,
/// `angle` from the normal), spins ±`spin` about y, no gravity.
pub fn pair_impact<L: ContactLaw>(cfg: WorldConfig, laws: Laws<L>, speed: f64, angle_deg: f64, spin: f64) -> Impact {
    let th = angle_deg.to_radians();
    let (vt, vn) = (speed * th.sin(), speed * th.cos());
    let gap = 0.1 * vn * cfg.dt;
    let z = 0.05;
    let mut w = Box::new(W::<L>::new(cfg, laws).unwrap());
    for (s, zz) in [(1.0, z - (R + gap)), (-1.0, z + R + gap)] {
        w.add_ball(BallInit {
            position: Vec3::new(0.0, 0.0, zz),
            velocity: Vec3::new(0.5 * vt * s, 0.0, 0.5 * vn * s),
            angular_velocity: Vec3::new(0.0, spin * s, 0.0),
            radius: R,
        })
        .unwrap();
    }
    let e0 = w.ledger().now.total();
    let separated = step_through_contact(&mut w, cfg.dt, |w| {
        let b = w.balls();
        (b.position.get(1) - b.position.get(0)).norm() - 2.0 * R
    });
    let b = w.balls();
    let v_rel = b.velocity.get(0) - b.velocity.get(1);
    let e_n = -v_rel.z / vn;
    let e_t = if vt != 0.0 { v_rel.x / vt } else { f64::NAN };
    let channels = w.ledger().total.ball_ball;
    let residual = w.ledger().residual() / e0;
    Impact { e_n, e_t, residual, channels, energy: e0, separated }
}

/// Normal restitution of an independent integration of m x'' = f(x, x') (x the overlap, f the
/// repulsive force) with classical RK4 at `steps` steps per unit of the Hertz time: impact at
/// speed v, returns −x'(end)/v at x = 0.
pub fn rk4_restitution(m: f64, v: f64, t_c: f64, f: impl Fn(f64, f64) -> f64) -> f64 {
    let h = t_c / 20_000.0;
    let (mut x, mut u) = (0.0f64, v); // u = dx/dt > 0 while approaching
    let acc = |x: f64, u: f64| if x > 0.0 { -f(x, u) / m } else { 0.0 };
    let mut t = 0.0;
    loop {
        let k1x = u;
        let k1u = acc(x, u);
        let k2x = u + 0.5 * h * k1u;
        let k2u = acc(x + 0.5 * h * k1x, u + 0.5 * h * k1u);
        let k3x = u + 0.5 * h * k2u;
        let k3u = acc(x + 0.5 * h * k2x, u + 0.5 * h * k2u);
        let k4x = u + h * k3u;
        let k4u = acc(x + h * k3x, u + h * k3u);
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let un = u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u);
        t += h;
        if xn <= 0.0 && t > h {
            // Linear interpolation of u to the crossing x = 0.
            let s = x / (x - xn);
            let u_end = u + s * (un - u);
            return -u_end / v;
        }
        x = xn;
        u = un;
        if t > 100.0 * t_c {
            return 0.0; // never left
        }
    }
}
