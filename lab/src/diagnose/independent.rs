//! Drop tests made by an independent code (not millstone's kernel), for the tests: a ball
//! dropped onto a plate, flights integrated with RK4 (gravity and air drag with a free linear
//! and quadratic coefficient), each impact integrated with RK4 at 10 ns in its own 1-D contact
//! law. Nothing here calls the kernel's step; only the frames leave the module. The Rust twin
//! of `docs/examples/thornton_drops/make_data.py`, extended with the effects the tests hide.
//!
//! Contact laws (overlap a ≥ 0, rate u = ȧ, K = 4/3 E* √R, m the ball's mass):
//!
//! - [`Contact::Hertz`]: F = K a^{3/2} + 2√(5/6) |β(e)| √(m 2E*√(R a)) u, the paper's law
//!   (constant restitution e), written and integrated here independently;
//! - [`Contact::Hooke`]: F = k a + c u with k and c chosen so that the restitution is e at any
//!   speed and the contact lasts as long as Hertz's at `v_match` — a code with a linear
//!   spring: the same restitution, a different contact (the model-form difference of a control);
//! - [`Contact::Thornton`]: Thornton's (1997) elastic–perfectly plastic law with limiting
//!   pressure p_y, e ∝ v^{−1/4} well above the yield speed (see make_data.py);
//! - [`Contact::Adhesive`]: Hertz with restitution e, and at separation the ball pays the
//!   energy `energy_j` of breaking an adhesive neck (v_out² → v_out² − 2ΔE/m; it stays below);
//! - [`Contact::Film`]: Hertz with restitution e_dry, the rebound scaled by the viscous film's
//!   (1 − St_c/St), St = m v / (6π μ_f R²) (Davis, Serayssol & Hinch 1986; 0 below St_c).

use super::experiment::Experiment;
use super::measured::{Measured, RunFrames};
use super::synth::{Camera, Gauss};
use std::f64::consts::PI;
use std::path::PathBuf;

/// The contact law of the independent code.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Contact {
    Hertz { restitution: f64 },
    Hooke { restitution: f64, v_match_m_s: f64 },
    Thornton { yield_pressure_pa: f64 },
    Adhesive { restitution: f64, energy_j: f64 },
    Film { dry_restitution: f64, viscosity_pa_s: f64, critical_stokes: f64 },
}

/// Drag on the ball in flight: F = −(b + c |v|) v.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Drag {
    /// Linear coefficient b [kg/s] (still air: 6π μ R = 1.7e-6 for a 10 mm ball).
    pub linear_kg_s: f64,
    /// Quadratic coefficient c [kg/m] (½ ρ C_d π R²).
    pub quadratic_kg_m: f64,
}

/// The physics of the independent code.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Physics {
    pub contact: Contact,
    pub drag: Drag,
}

/// Ball and plate as the experiment declares them.
#[derive(Clone, Copy, Debug)]
struct Ball {
    r: f64,
    m: f64,
    e_eff: f64,
    g: f64,
    /// RK4 step of the contacts [s].
    h: f64,
}

impl Ball {
    fn of(exp: &Experiment) -> Ball {
        let (b, w) = (&exp.ball, &exp.wall);
        let e_eff = 1.0 / ((1.0 - b.poisson_ratio.powi(2)) / b.youngs_modulus_pa + (1.0 - w.poisson_ratio.powi(2)) / w.youngs_modulus_pa);
        Ball { r: exp.radius(), m: exp.mass(), e_eff, g: -exp.gravity_m_s2[2], h: CONTACT_STEP_S }
    }
    fn k(&self) -> f64 {
        4.0 / 3.0 * self.e_eff * self.r.sqrt()
    }
}

/// The RK4 step of every contact [s].
const CONTACT_STEP_S: f64 = 1e-8;

fn beta(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let l = e.ln();
    (l / (l * l + PI * PI).sqrt()).abs()
}

/// One impact at speed `v_in` > 0: the rebound speed, the contact's duration and its overlap
/// every µs (so the camera sees the contact).
pub fn impact(exp: &Experiment, contact: &Contact, v_in: f64) -> (f64, f64, Vec<f64>) {
    impact_of(&Ball::of(exp), contact, v_in)
}

/// One impact at speed `v_in` integrated with RK4 steps of `step_s` (the code's own is 1e-8 s),
/// with or without gravity during the contact: the rebound speed and the contact's duration.
/// For measuring the code's own error and what gravity does to the restitution.
pub fn impact_with(exp: &Experiment, contact: &Contact, v_in: f64, step_s: f64, gravity: bool) -> (f64, f64) {
    let b = Ball::of(exp);
    let b = Ball { g: if gravity { b.g } else { 0.0 }, h: step_s, ..b };
    let (v, tc, _) = impact_of(&b, contact, v_in);
    (v, tc)
}

fn impact_of(b: &Ball, contact: &Contact, v_in: f64) -> (f64, f64, Vec<f64>) {
    let k = b.k();
    let hertz_damped = |e: f64| {
        let d = 2.0 * (5.0f64 / 6.0).sqrt() * beta(e);
        move |a: f64, u: f64| {
            let a = a.max(0.0);
            k * a.powf(1.5) + d * (b.m * 2.0 * b.e_eff * (b.r * a).sqrt()).sqrt() * u
        }
    };
    match *contact {
        Contact::Hertz { restitution } => integrate(b, v_in, &mut |a, u, _| hertz_damped(restitution)(a, u), 0.0),
        Contact::Adhesive { restitution, energy_j } => {
            let (v, tc, tr) = integrate(b, v_in, &mut |a, u, _| hertz_damped(restitution)(a, u), 0.0);
            let v2 = v * v - 2.0 * energy_j / b.m;
            (if v2 > 0.0 { v2.sqrt() } else { 0.0 }, tc, tr)
        }
        Contact::Film { dry_restitution, viscosity_pa_s, critical_stokes } => {
            let (v, tc, tr) = integrate(b, v_in, &mut |a, u, _| hertz_damped(dry_restitution)(a, u), 0.0);
            let st = b.m * v_in / (6.0 * PI * viscosity_pa_s * b.r * b.r);
            (if st > critical_stokes { v * (1.0 - critical_stokes / st) } else { 0.0 }, tc, tr)
        }
        Contact::Hooke { restitution, v_match_m_s } => {
            // Hertz contact time at v (elastic): 2.868 (m²/(R E*² v))^{1/5}; a linear spring with
            // damping ratio ζ lasts π/ω_d with e = exp(−ζπ/√(1−ζ²)).
            let tc = 2.868 * (b.m * b.m / (b.r * b.e_eff * b.e_eff * v_match_m_s)).powf(0.2);
            let z = beta(restitution);
            let wd = PI / tc;
            let w0 = wd / (1.0 - z * z).sqrt();
            let (kl, c) = (b.m * w0 * w0, 2.0 * z * b.m * w0);
            integrate(b, v_in, &mut |a, u, _| kl * a + c * u, 0.0)
        }
        Contact::Thornton { yield_pressure_pa: py } => {
            let ay = b.r * (PI * py / (2.0 * b.e_eff)).powi(2);
            let fy = k * ay.powf(1.5);
            // Unloading branch (R_p, a_p), set at maximum compression; it ends at the permanent
            // deformation a_p, not at 0.
            let unloading: std::cell::Cell<Option<(f64, f64)>> = std::cell::Cell::new(None);
            let loading = |a: f64| if a <= ay { k * a.max(0.0).powf(1.5) } else { fy + PI * py * b.r * (a - ay) };
            let mut force = |a: f64, _u: f64, turned: bool| -> f64 {
                if turned && unloading.get().is_none() {
                    let fmax = loading(a);
                    unloading.set(Some(if a > ay {
                        let rp = 4.0 * b.e_eff / (3.0 * fmax) * ((2.0 * fmax + fy) / (2.0 * PI * py)).powf(1.5);
                        (rp, a - (3.0 * fmax / (4.0 * b.e_eff * rp.sqrt())).powf(2.0 / 3.0))
                    } else {
                        (b.r, 0.0)
                    }));
                }
                match unloading.get() {
                    None => loading(a),
                    Some((rp, ap)) => 4.0 / 3.0 * b.e_eff * rp.sqrt() * (a - ap).max(0.0).powf(1.5),
                }
            };
            integrate_until(b, v_in, &mut force, &mut || unloading.get().map(|(_, ap)| ap).unwrap_or(0.0))
        }
    }
}

/// Thornton's closed form of the restitution at impact speed v (make_data.py; 1 below yield).
pub fn thornton_restitution(exp: &Experiment, yield_pressure_pa: f64, v: f64) -> f64 {
    let b = Ball::of(exp);
    let ay = b.r * (PI * yield_pressure_pa / (2.0 * b.e_eff)).powi(2);
    let vy = (2.0 * (0.4 * b.k() * ay.powf(2.5)) / b.m).sqrt();
    if v <= vy {
        return 1.0;
    }
    let x = vy / v;
    (6.0 * 3f64.sqrt() / 5.0).sqrt() * (1.0 - x * x / 6.0).sqrt() * (x / (x + 2.0 * (6.0 / 5.0 - x * x / 5.0).sqrt())).powf(0.25)
}

fn integrate(b: &Ball, v_in: f64, f: &mut dyn FnMut(f64, f64, bool) -> f64, end: f64) -> (f64, f64, Vec<f64>) {
    integrate_until(b, v_in, f, &mut || end)
}

/// RK4 on (a, u), u' = g − F/m, steps of `b.h` (10 ns);
/// `f(a, u, turned)`, `turned` once the overlap has passed its maximum; ends when a returns to
/// `end()` while separating.
fn integrate_until(b: &Ball, v_in: f64, f: &mut dyn FnMut(f64, f64, bool) -> f64, end: &mut dyn FnMut() -> f64) -> (f64, f64, Vec<f64>) {
    let h = b.h;
    let (mut a, mut u, mut t) = (0.0f64, v_in, 0.0f64);
    let mut turned = false;
    let mut trace = vec![];
    let mut next_sample = 0.0;
    loop {
        if t >= next_sample {
            trace.push(a);
            next_sample += 1e-6;
        }
        let acc = |a: f64, u: f64, f: &mut dyn FnMut(f64, f64, bool) -> f64| b.g - f(a, u, turned) / b.m;
        let (k1a, k1u) = (u, acc(a, u, f));
        let (k2a, k2u) = (u + 0.5 * h * k1u, acc(a + 0.5 * h * k1a, u + 0.5 * h * k1u, f));
        let (k3a, k3u) = (u + 0.5 * h * k2u, acc(a + 0.5 * h * k2a, u + 0.5 * h * k2u, f));
        let (k4a, k4u) = (u + h * k3u, acc(a + h * k3a, u + h * k3u, f));
        let a1 = a + h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a);
        let u1 = u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u);
        t += h;
        if !turned && u1 <= 0.0 {
            turned = true;
            f(a1, 0.0, true);
        }
        let e = end();
        if turned && a1 <= e {
            let s = (a - e) / (a - a1).max(1e-300);
            return (-(u + s * (u1 - u)), t - h + s * h, trace);
        }
        a = a1;
        u = u1;
        if t > 1e-2 {
            return (0.0, t, trace);
        }
    }
}

/// The trajectory of one drop (height of the centre) at `times`, from rest at `z0`.
fn drop_heights(b: &Ball, p: &Physics, z0: f64, v0: f64, times: &[f64]) -> Vec<f64> {
    // Dense samples (t, z), then linear interpolation at the frames.
    let mut ts = vec![0.0];
    let mut zs = vec![z0];
    let t_end = times.last().copied().unwrap_or(0.0);
    let (mut t, mut z, mut v) = (0.0f64, z0, v0);
    let h = 1e-5;
    let acc = |v: f64| -b.g - (p.drag.linear_kg_s + p.drag.quadratic_kg_m * v.abs()) * v / b.m;
    'outer: while t < t_end {
        // Flight (RK4) until z = R falling.
        loop {
            let (k1z, k1v) = (v, acc(v));
            let (k2z, k2v) = (v + 0.5 * h * k1v, acc(v + 0.5 * h * k1v));
            let (k3z, k3v) = (v + 0.5 * h * k2v, acc(v + 0.5 * h * k2v));
            let (k4z, k4v) = (v + h * k3v, acc(v + h * k3v));
            let z1 = z + h / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z);
            let v1 = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            if z1 <= b.r && v1 < 0.0 {
                // Touch: cubic Hermite between (z, v) and (z1, v1), solved for z = R by bisection.
                let (mut lo, mut hi) = (0.0, 1.0);
                let herm = |s: f64| {
                    let (s2, s3) = (s * s, s * s * s);
                    (2.0 * s3 - 3.0 * s2 + 1.0) * z + (s3 - 2.0 * s2 + s) * h * v + (-2.0 * s3 + 3.0 * s2) * z1 + (s3 - s2) * h * v1
                };
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if herm(mid) > b.r { lo = mid } else { hi = mid }
                }
                t += lo * h;
                v = v + lo * (v1 - v);
                z = b.r;
                ts.push(t);
                zs.push(z);
                break;
            }
            t += h;
            z = z1;
            v = v1;
            ts.push(t);
            zs.push(z);
            if t >= t_end {
                break 'outer;
            }
        }
        let v_in = -v;
        if v_in < 2e-3 {
            break;
        }
        let (v_out, tc, trace) = impact_of(b, &p.contact, v_in);
        for (i, a) in trace.iter().enumerate() {
            ts.push(t + i as f64 * 1e-6);
            zs.push(b.r - a);
        }
        t += tc;
        z = b.r;
        v = v_out;
        ts.push(t);
        zs.push(z);
        if v_out < 2e-3 {
            break;
        }
    }
    times
        .iter()
        .map(|&tf| {
            let j = ts.partition_point(|&x| x <= tf);
            if j == 0 {
                zs[0]
            } else if j >= ts.len() {
                // At rest on the plate (or the run's end).
                if v.abs() < 2e-3 { b.r } else { *zs.last().unwrap() }
            } else {
                let (t0, t1) = (ts[j - 1], ts[j]);
                let f = if t1 > t0 { (tf - t0) / (t1 - t0) } else { 1.0 };
                zs[j - 1] + f * (zs[j] - zs[j - 1])
            }
        })
        .collect()
}

/// Records every run of a drop experiment (`rig = "plate"`, vertical gravity, balls starting
/// above the plate with a vertical velocity) under `physics`, like [`super::synth::record`].
pub fn record(exp: &Experiment, physics: &Physics, cam: &Camera) -> Measured {
    let b = Ball::of(exp);
    let mut g = Gauss::new(cam.seed);
    let mut runs = vec![];
    for run in &exp.runs {
        let n = (run.duration_s / cam.frame_dt_s).floor() as usize;
        let kept: Vec<f64> =
            (0..=n).map(|i| i as f64 * cam.frame_dt_s).enumerate().filter(|(i, _)| *i == 0 || g.uniform() >= cam.drop_fraction).map(|(_, t)| t).collect();
        let z = drop_heights(&b, physics, run.position_m[2], run.velocity_m_s[2], &kept);
        let pos = z
            .iter()
            .map(|z| [run.position_m[0] + cam.noise_m * g.next(), run.position_m[1] + cam.noise_m * g.next(), z + cam.noise_m * g.next()])
            .collect::<Vec<_>>();
        runs.push(RunFrames { id: run.id, lines: vec![0; kept.len()], t: kept, pos });
    }
    Measured { file: PathBuf::from("<independent>"), runs }
}

/// The restitution a lab calibrates by Eq. (19), e = √(h_bounce/h_drop), from one drop from
/// height `h` onto the plate under `contact` (no drag).
pub fn eq19_restitution(exp: &Experiment, contact: &Contact, h: f64) -> f64 {
    let b = Ball::of(exp);
    let v_in = (2.0 * b.g * h).sqrt();
    let (v_out, _, _) = impact_of(&b, contact, v_in);
    v_out / v_in
}

// ------------------------------------------------------------------------------ jar rig

/// The physics of the independent code's jar rig: a ball in the mid plane of the stadium
/// (x along the straight walls, y across; gravity in that plane), Hertz normal force with the
/// paper's constant-restitution dashpot (as [`Contact::Hertz`]), a Mindlin-type tangential spring
/// k_t = 8 G* √(R δ) capped by Coulomb's μ_s F_el, a constant rolling torque μ_r R F_el against
/// the rolling, and drag in flight; integrated by symplectic Euler at 0.2 µs (2.5 % of the
/// shortest contact's period), never the kernel's step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JarPhysics {
    pub restitution: f64,
    pub sliding_friction: f64,
    pub rolling_friction: f64,
    pub drag: Drag,
}

/// What the planar code can add to its contact law (none by default).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallExtras {
    /// Energy an adhesive neck takes from each separation [J]: the ball leaves with
    /// v_n² → v_n² − 2ΔE/m, or stays (as [`Contact::Adhesive`]).
    pub adhesion_energy_j: f64,
    /// A liquid bridge between ball and wall.
    pub bridge: Option<Bridge>,
}

/// The independent code's liquid bridge: a normal viscous force F = 6π μ R² v_n / max(d, d_min)
/// against the normal motion (v_n the approach speed, d the gap; in contact d = d_min) and a
/// tangential one, 6π μ R (8/15 ln(R/d) + 0.9588) against the contact point's slip, from the step
/// the gap falls to the film thickness h_f until it exceeds the rupture distance d_r (LIGGGHTS'
/// `easo/capillary/viscous` with its capillary part off; Shi & McCarthy 2008, Eqs. 40, 41).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bridge {
    pub viscosity_pa_s: f64,
    pub film_thickness_m: f64,
    pub rupture_distance_m: f64,
    pub min_gap_m: f64,
}

/// The ball's centre at `times` for one run of a jar experiment (2-D in x, y; z stays at its
/// start) or of a plate experiment (2-D in x, z; y stays: oblique throws and drops), with the
/// contact law's extras. The plane: the jar's x–y plane (spin ω_z), or the plate's x–z plane (the
/// spin in its x → z sense, −ω_y).
fn planar_positions(exp: &Experiment, p: &JarPhysics, extras: &WallExtras, k: usize, times: &[f64]) -> Vec<[f64; 3]> {
    let b = Ball::of(exp);
    let jar = exp.stadium();
    let (half, re) = (0.5 * jar.straight_length_m, jar.end_radius_m);
    let run = &exp.runs[k];
    let plate = exp.rig == super::experiment::Rig::Plate;
    let (bw, ww) = (&exp.ball, &exp.wall);
    let g_of = |e: f64, nu: f64| e / (2.0 * (1.0 + nu));
    let g_eff = 1.0 / ((2.0 - bw.poisson_ratio) / g_of(bw.youngs_modulus_pa, bw.poisson_ratio) + (2.0 - ww.poisson_ratio) / g_of(ww.youngs_modulus_pa, ww.poisson_ratio));
    let inertia = 0.4 * b.m * b.r * b.r;
    let k = b.k();
    let damp = 2.0 * (5.0f64 / 6.0).sqrt() * beta(p.restitution);
    // In-plane axes: (x, y) in the jar, (x, z) on the plate.
    let second = if plate { 2 } else { 1 };
    let grav = [exp.gravity_m_s2[0], exp.gravity_m_s2[second]];
    let (mut x, mut v) = ([run.position_m[0], run.position_m[second]], [run.velocity_m_s[0], run.velocity_m_s[second]]);
    let mut w = if plate { -run.angular_velocity_rad_s[1] } else { run.angular_velocity_rad_s[2] };
    let mut xi = 0.0f64; // tangential spring [m]
    let mut touching = false;
    let mut bridged = false;
    let dt = 2e-7;
    let mut out = Vec::with_capacity(times.len());
    let mut t = 0.0;
    for &tf in times {
        while t < tf {
            // Overlap and the unit normal towards the wall: the plate; in the jar the nearest
            // wall, the straight walls for |x| ≤ L/2, the end circles beyond.
            let (delta, n) = if plate {
                (b.r - x[1], [0.0, -1.0])
            } else if x[0].abs() <= half {
                let s = if x[1] >= 0.0 { 1.0 } else { -1.0 };
                (x[1].abs() + b.r - re, [0.0, s])
            } else {
                let c = [half * x[0].signum(), 0.0];
                let rel = [x[0] - c[0], x[1] - c[1]];
                let l = (rel[0] * rel[0] + rel[1] * rel[1]).sqrt().max(1e-300);
                (l + b.r - re, [rel[0] / l, rel[1] / l])
            };
            let mut f = [0.0, 0.0];
            let mut torque = 0.0;
            let vn = v[0] * n[0] + v[1] * n[1]; // > 0: into the wall
            let tan = [-n[1], n[0]];
            let vt = v[0] * tan[0] + v[1] * tan[1] + w * b.r; // contact point's slip along tan
            if delta > 0.0 {
                let f_el = k * delta.powf(1.5);
                let fn_ = f_el + damp * (b.m * 2.0 * b.e_eff * (b.r * delta).sqrt()).sqrt() * vn;
                if !touching {
                    xi = 0.0;
                    touching = true;
                }
                let kt = 8.0 * g_eff * (b.r * delta).sqrt();
                xi += vt * dt;
                let cap = p.sliding_friction * f_el;
                if kt * xi.abs() > cap {
                    xi = cap / kt * xi.signum();
                }
                let ft = -kt * xi;
                f = [-fn_ * n[0] + ft * tan[0], -fn_ * n[1] + ft * tan[1]];
                // The friction force at the contact point (centre + R n) turns the ball: τ_z = R (n × F_t)_z = R ft.
                torque = b.r * ft;
                // Constant rolling torque against the rolling, smoothed over |ω| < 0.1 rad/s.
                let roll = p.rolling_friction * b.r * f_el;
                torque -= roll * (w / 0.1).clamp(-1.0, 1.0);
            } else {
                if touching && extras.adhesion_energy_j > 0.0 && vn < 0.0 {
                    // The neck breaks as the contact opens: it takes ΔE of the normal motion.
                    let out2 = vn * vn - 2.0 * extras.adhesion_energy_j / b.m;
                    let vn_new = if out2 > 0.0 { -out2.sqrt() } else { 0.0 };
                    for c in 0..2 {
                        v[c] += (vn_new - vn) * n[c];
                    }
                }
                touching = false;
            }
            if let Some(br) = extras.bridge {
                let gap = -delta;
                bridged = if bridged { gap <= br.rupture_distance_m } else { gap <= br.film_thickness_m };
                if bridged {
                    let d = gap.max(br.min_gap_m);
                    let fv = 6.0 * PI * br.viscosity_pa_s * b.r * b.r * vn / d;
                    let ft = -6.0 * PI * br.viscosity_pa_s * b.r * ((8.0 / 15.0) * (b.r / d).ln().max(0.0) + 0.9588) * vt;
                    f[0] += -fv * n[0] + ft * tan[0];
                    f[1] += -fv * n[1] + ft * tan[1];
                    torque += b.r * ft;
                }
            }
            let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
            let cd = p.drag.linear_kg_s + p.drag.quadratic_kg_m * speed;
            for c in 0..2 {
                v[c] += dt * (grav[c] + (f[c] - cd * v[c]) / b.m);
                x[c] += dt * v[c];
            }
            w += dt * torque / inertia;
            t += dt;
        }
        out.push(if plate { [x[0], run.position_m[1], x[1]] } else { [x[0], x[1], run.position_m[2]] });
    }
    out
}

/// Records every run of a jar or plate experiment under `physics` and `extras` with the planar
/// code (symplectic Euler at 0.2 µs, continuous contact with friction and rolling), like [`record`].
pub fn record_planar(exp: &Experiment, physics: &JarPhysics, extras: &WallExtras, cam: &Camera) -> Measured {
    let mut g = Gauss::new(cam.seed);
    let mut runs = vec![];
    for (k, run) in exp.runs.iter().enumerate() {
        let n = (run.duration_s / cam.frame_dt_s).floor() as usize;
        let kept: Vec<f64> =
            (0..=n).map(|i| i as f64 * cam.frame_dt_s).enumerate().filter(|(i, _)| *i == 0 || g.uniform() >= cam.drop_fraction).map(|(_, t)| t).collect();
        let pos = planar_positions(exp, physics, extras, k, &kept)
            .iter()
            .map(|p| [p[0] + cam.noise_m * g.next(), p[1] + cam.noise_m * g.next(), p[2] + cam.noise_m * g.next()])
            .collect();
        runs.push(RunFrames { id: run.id, lines: vec![0; kept.len()], t: kept, pos });
    }
    Measured { file: PathBuf::from("<independent planar>"), runs }
}

/// Records every run of a jar experiment under `physics`, like [`record`].
pub fn record_jar(exp: &Experiment, physics: &JarPhysics, cam: &Camera) -> Measured {
    record_planar(exp, physics, &WallExtras::default(), cam)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::synth::drop_experiment;
    use millstone_kernel::Coefficients;

    fn exp() -> Experiment {
        drop_experiment("t", Coefficients::CALIBRATED, &[0.1], 0.5)
    }

    /// The integrated restitution of each law against its closed form (without gravity, which
    /// the closed forms leave out: it changes e by g t_c / v, 0.6 % at 0.3 m/s).
    #[test]
    fn restitution_of_each_law_against_theory() {
        let e = exp();
        let b = Ball { g: 0.0, ..Ball::of(&e) };
        let impact = |_: &Experiment, c: &Contact, v: f64| impact_of(&b, c, v);
        for v in [0.3, 1.0, 2.4] {
            for c in [Contact::Hertz { restitution: 0.3 }, Contact::Hooke { restitution: 0.3, v_match_m_s: 1.5 }] {
                let (vo, _, _) = impact(&e, &c, v);
                assert!((vo / v / 0.3 - 1.0).abs() < 0.01, "{c:?} at {v}: e = {}", vo / v);
            }
            let py = 1.8e7;
            let (vo, _, _) = impact(&e, &Contact::Thornton { yield_pressure_pa: py }, v);
            let th = thornton_restitution(&e, py, v);
            assert!((vo / v / th - 1.0).abs() < 0.01, "Thornton at {v}: {} vs closed form {th}", vo / v);
            let ea = 1e-4;
            let (vo, _, _) = impact(&e, &Contact::Adhesive { restitution: 0.5, energy_j: ea }, v);
            let want = ((0.5 * v).powi(2) - 2.0 * ea / b.m).max(0.0).sqrt();
            assert!((vo - want).abs() < 0.01 * v, "adhesive at {v}: {vo} vs {want}");
            let (mu, stc) = (0.2, 10.0);
            let (vo, _, _) = impact(&e, &Contact::Film { dry_restitution: 0.6, viscosity_pa_s: mu, critical_stokes: stc }, v);
            let st = b.m * v / (6.0 * PI * mu * b.r * b.r);
            let want = if st > stc { 0.6 * v * (1.0 - stc / st) } else { 0.0 };
            assert!((vo - want).abs() < 0.01 * v, "film at {v}: {vo} vs {want}");
        }
        // The linear spring lasts as long as Hertz at the matching speed.
        let (_, th, _) = impact(&e, &Contact::Hertz { restitution: 0.99 }, 1.5);
        let (_, tl, _) = impact(&e, &Contact::Hooke { restitution: 0.99, v_match_m_s: 1.5 }, 1.5);
        assert!((th / tl - 1.0).abs() < 0.02, "Hertz {th} s, Hooke {tl} s");
    }

    /// Free fall with linear drag against the closed form z(t) = z0 − (g/λ) t + (g/λ²)(1 − e^{−λt}).
    #[test]
    fn flight_with_linear_drag_against_theory() {
        let e = exp();
        let b = Ball::of(&e);
        let lin = 5e-3;
        let p = Physics { contact: Contact::Hertz { restitution: 0.3 }, drag: Drag { linear_kg_s: lin, quadratic_kg_m: 0.0 } };
        let times: Vec<f64> = (0..100).map(|i| i as f64 * 1e-3).collect();
        let z = drop_heights(&b, &p, 0.5, 0.0, &times);
        let l = lin / b.m;
        for (t, z) in times.iter().zip(&z) {
            let want = 0.5 - b.g / l * t + b.g / (l * l) * (1.0 - (-l * t).exp());
            assert!((z - want).abs() < 1e-9, "t = {t}: {z} vs {want}");
        }
    }

    /// The jar code against theory: a ball released from rest at 1 mm above the bottom of the end
    /// circle rolls without slipping (μ_s large, μ_r = 0), a pendulum of length R_e − r with the
    /// rolling factor 7/5: period 2π √(7 (R_e − r) / (5 g)) at small amplitude.
    #[test]
    fn jar_rolling_pendulum_period() {
        use crate::diagnose::synth::wall_release_experiment;
        let mut e = wall_release_experiment("p", Coefficients::CALIBRATED, &[(0.0, 1.0)], 1.0);
        let jar = e.stadium();
        let (half, re, r) = (0.5 * jar.straight_length_m, jar.end_radius_m, e.radius());
        let l = re - r;
        // Start on the end circle at angle 0.1 rad from its bottom (gravity −x: bottom at x = −half − l).
        let th: f64 = 0.1;
        e.runs[0].position_m = [-half - l * th.cos(), l * th.sin(), 0.0];
        let p = JarPhysics { restitution: 0.3, sliding_friction: 5.0, rolling_friction: 0.0, drag: Drag::default() };
        let times: Vec<f64> = (0..4000).map(|i| i as f64 * 2.5e-4).collect();
        let pos = planar_positions(&e, &p, &WallExtras::default(), 0, &times);
        // Zero crossings of y (through the bottom).
        let cross: Vec<f64> = (1..pos.len()).filter(|&i| pos[i - 1][1] > 0.0 && pos[i][1] <= 0.0).map(|i| times[i]).collect();
        assert!(cross.len() >= 3, "{cross:?}");
        let period = (cross[cross.len() - 1] - cross[0]) / (cross.len() - 1) as f64;
        let want = std::f64::consts::TAU * (7.0 * l / (5.0 * 9.81)).sqrt();
        assert!((period / want - 1.0).abs() < 0.01, "period {period} vs {want}");
    }

    /// A ball set sliding on the plate without spin (μ_r = 0) ends rolling at 5/7 of its speed,
    /// whatever μ_s (the solid sphere's I = 2/5 m R²).
    #[test]
    fn planar_plate_slide_ends_rolling_at_five_sevenths() {
        let mut e = exp();
        e.runs[0].position_m = [0.0, 0.0, e.radius() - 2e-6];
        e.runs[0].velocity_m_s = [0.4, 0.0, 0.0];
        for mu in [0.1, 0.5] {
            let p = JarPhysics { restitution: 0.3, sliding_friction: mu, rolling_friction: 0.0, drag: Drag::default() };
            let times: Vec<f64> = (0..400).map(|i| i as f64 * 1e-3).collect();
            let pos = planar_positions(&e, &p, &WallExtras::default(), 0, &times);
            let v_end = (pos[399][0] - pos[349][0]) / 0.05;
            assert!((v_end / (0.4 * 5.0 / 7.0) - 1.0).abs() < 2e-3, "μ {mu}: rolls at {v_end} m/s, want {}", 0.4 * 5.0 / 7.0);
        }
    }

    /// The planar code's adhesive separation against the 1-D RK4 code's (`Contact::Adhesive`):
    /// the same rebound v_out² = (e v)² − 2ΔE/m of a normal impact, without gravity.
    #[test]
    fn planar_adhesion_matches_the_one_dimensional_code() {
        let mut e = exp();
        e.gravity_m_s2 = [0.0, 0.0, 0.0];
        let b = Ball { g: 0.0, ..Ball::of(&e) };
        let energy_j = 2e-5;
        for v in [0.3, 1.0] {
            e.runs[0].position_m = [0.0, 0.0, e.radius() + 1e-6];
            e.runs[0].velocity_m_s = [0.0, 0.0, -v];
            let p = JarPhysics { restitution: 0.5, sliding_friction: 0.3, rolling_friction: 0.0, drag: Drag::default() };
            let x = WallExtras { adhesion_energy_j: energy_j, bridge: None };
            let pos = planar_positions(&e, &p, &x, 0, &[0.004, 0.005]);
            let v_out = (pos[1][2] - pos[0][2]) / 0.001;
            let (want, _, _) = impact_of(&b, &Contact::Adhesive { restitution: 0.5, energy_j }, v);
            println!("v {v}: planar {v_out:.5}, 1-D {want:.5}, law {:.5}", ((0.5 * v).powi(2) - 2.0 * energy_j / b.m).sqrt());
            assert!((v_out / want - 1.0).abs() < 5e-3, "v {v}: {v_out} vs {want}");
        }
    }

    /// Through the bridge's film before contact (no gravity) the approach speed follows
    /// v(d) = v₀ − (6π μ R²/m) ln(h_f/d), to 1e-3 of its change.
    #[test]
    fn planar_bridge_approach_follows_the_log_law() {
        let mut e = exp();
        e.gravity_m_s2 = [0.0, 0.0, 0.0];
        let r = e.radius();
        let br = Bridge { viscosity_pa_s: 0.1, film_thickness_m: 2e-4, rupture_distance_m: 5e-4, min_gap_m: 1e-6 };
        let v0 = 0.2;
        e.runs[0].position_m = [0.0, 0.0, r + 3e-4];
        e.runs[0].velocity_m_s = [0.0, 0.0, -v0];
        let p = JarPhysics { restitution: 0.5, sliding_friction: 0.3, rolling_friction: 0.0, drag: Drag::default() };
        let x = WallExtras { adhesion_energy_j: 0.0, bridge: Some(br) };
        let c = 6.0 * PI * br.viscosity_pa_s * r * r / e.mass();
        for gap in [1e-4, 3e-5] {
            // The time to reach `gap` from the ODE's closed form, then the code's speed there.
            let t_film = 1e-4 / v0;
            let steps = 200_000;
            let (mut d, mut t) = (br.film_thickness_m, t_film);
            let h = (br.film_thickness_m - gap) / steps as f64;
            for _ in 0..steps {
                let vm = v0 - c * (br.film_thickness_m / (d - 0.5 * h)).ln();
                t += h / vm;
                d -= h;
            }
            let pos = planar_positions(&e, &p, &x, 0, &[t - 1e-7, t + 1e-7]);
            let v = -(pos[1][2] - pos[0][2]) / 2e-7;
            let want = v0 - c * (br.film_thickness_m / gap).ln();
            println!("gap {gap}: {v:.6} m/s, law {want:.6} (change {:.5})", v0 - want);
            assert!((v - want).abs() < 1e-3 * (v0 - want) + 1e-6, "gap {gap}: {v} vs {want}");
        }
    }
}
