//! The jar: analytic stadium-prism walls and the circular translation that drives them.

use crate::error::{CommandError, ConfigError};
use crate::law::lanes::{neg, select, F, V};
use crate::math::{cos, sin, sqrt, Vec3, PI, TAU};

/// A stadium prism in its own frame: x along the straight walls, y across, z through the depth;
/// centre at the origin, flat faces at z = ±depth/2, straight walls at y = ±end_radius for
/// |x| ≤ straight_length/2, half-cylinders of radius end_radius about the z-axes through
/// x = ±straight_length/2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stadium {
    /// Length of each straight wall [m].
    pub straight_length_m: f64,
    /// Radius of the half-cylinders (half the width) [m].
    pub end_radius_m: f64,
    /// Distance between the flat faces [m].
    pub depth_m: f64,
}

/// The wall surfaces a ball can touch, each with its own contact (and history).
///
/// The two straight walls and the two half-cylinders join tangent-continuously into one
/// side wall: a ball rolling from a straight wall onto a half-cylinder keeps its contact, its
/// history and its collision. A ball in a corner between a flat face and the side wall has two
/// contacts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Wall {
    /// Flat face at z = −depth/2 (normal +z).
    FaceBack = 0,
    /// Flat face at z = +depth/2 (normal −z).
    FaceFront = 1,
    /// Straight walls and half-cylinders.
    Side = 2,
}

impl Wall {
    pub const ALL: [Wall; 3] = [Wall::FaceBack, Wall::FaceFront, Wall::Side];
}

/// Which walls a world has.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WallShape {
    /// The stadium jar of [`Stadium`] (the mill). The default.
    #[default]
    Jar,
    /// One infinite flat plate through the jar frame's origin, normal +z (the drop-test rig of
    /// the measured-data contract); it uses the [`Wall::FaceBack`] slot.
    Plate,
}

impl WallShape {
    /// Like [`Stadium::touching`], for this shape.
    #[inline(always)]
    pub fn touching(self, jar: &Stadium, wall: Wall, p: Vec3, r: f64) -> Option<(f64, Vec3)> {
        match self {
            WallShape::Jar => jar.touching(wall, p, r),
            WallShape::Plate => match wall {
                Wall::FaceBack if p.z < r => Some((p.z, Vec3::new(0.0, 0.0, 1.0))),
                _ => None,
            },
        }
    }

    /// Distance from p (jar frame) to each wall slot of [`Wall::ALL`], measured inward, with the
    /// inward normal: the values [`WallShape::touching`] gives where a ball touches (a wall the
    /// shape lacks is infinitely far). One square root at most (the half-cylinders).
    #[inline(always)]
    pub fn distances(self, jar: &Stadium, p: Vec3) -> [(f64, Vec3); 3] {
        let (up, down) = (Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, -1.0));
        match self {
            WallShape::Jar => {
                let half_depth = 0.5 * jar.depth_m;
                let (d, n, _) = jar.side_distance(p);
                [(p.z + half_depth, up), (half_depth - p.z, down), (d, n)]
            }
            WallShape::Plate => [(p.z, up), (f64::INFINITY, down), (f64::INFINITY, up)],
        }
    }

    /// [`WallShape::distances`] of W points side by side, each lane the same bits as the
    /// scalar call on that lane's point (both pieces of the side wall are computed and the
    /// lane's own kept; test `conformance::wall_distances_in_lanes_match_scalar`).
    #[inline(always)]
    pub fn distances_lanes<const W: usize>(self, jar: &Stadium, p: V<W>) -> [(F<W>, V<W>); 3] {
        let zero = F::ZERO;
        let up = V { x: zero, y: zero, z: F::ONE };
        let down = V { x: zero, y: zero, z: F::splat(-1.0) };
        match self {
            WallShape::Jar => {
                let half_depth = F::splat(0.5 * jar.depth_m);
                let half = F::splat(0.5 * jar.straight_length_m);
                let r = F::splat(jar.end_radius_m);
                let ax = select(p.x.cmp_lt(zero), neg(p.x), p.x);
                // Straight walls: y = ±R.
                let plus_y = p.y.cmp_ge(zero);
                let d_straight = select(plus_y, r - p.y, r + p.y);
                let n_straight = V { x: zero, y: select(plus_y, F::splat(-1.0), F::ONE), z: zero };
                // Half-cylinders about x = ±L/2.
                let qx = select(p.x.cmp_gt(zero), p.x - half, p.x + half);
                let rho = (qx * qx + p.y * p.y).sqrt();
                let n_cyl = V { x: neg(qx) / rho, y: neg(p.y) / rho, z: zero };
                let straight = ax.cmp_le(half);
                let side = (select(straight, d_straight, r - rho), V::select(straight, n_straight, n_cyl));
                [(p.z + half_depth, up), (half_depth - p.z, down), side]
            }
            WallShape::Plate => {
                let inf = F::splat(f64::INFINITY);
                [(p.z, up), (inf, down), (inf, up)]
            }
        }
    }

    /// A cheap sufficient test (no square root) that a ball touches no wall; `false` means
    /// "maybe touching", to be settled by [`WallShape::touching`].
    #[inline(always)]
    pub fn surely_clear(self, jar: &Stadium, p: Vec3, r: f64) -> bool {
        match self {
            WallShape::Jar => {
                let hd = 0.5 * jar.depth_m;
                let az = if p.z < 0.0 { -p.z } else { p.z };
                let ax = if p.x < 0.0 { -p.x } else { p.x };
                let ay = if p.y < 0.0 { -p.y } else { p.y };
                let half = 0.5 * jar.straight_length_m;
                let re = jar.end_radius_m;
                let faces = hd - az >= r;
                let side = if ax <= half {
                    re - ay >= r
                } else {
                    let (qx, inner) = (ax - half, re - r);
                    inner > 0.0 && qx * qx + ay * ay <= inner * inner
                };
                faces & side
            }
            WallShape::Plate => p.z >= r,
        }
    }

    /// Whether a ball of radius r at p (jar frame) is clear of every wall.
    pub fn contains_ball(self, jar: &Stadium, p: Vec3, r: f64) -> bool {
        match self {
            WallShape::Jar => jar.contains_ball(p, r),
            WallShape::Plate => p.z > r,
        }
    }
}

/// The piece of the side wall a contact is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SidePiece {
    StraightPlusY,
    StraightMinusY,
    CylinderPlusX,
    CylinderMinusX,
}

impl Stadium {
    /// The paper's 125 ml Emax jar as we model it: straight walls 31.08 mm, end radius 20 mm,
    /// depth 50 mm (124.99 ml).
    pub const EMAX_125ML: Stadium = Stadium { straight_length_m: 0.03108, end_radius_m: 0.020, depth_m: 0.050 };

    /// Inner volume [m³]: (2 R L + π R²) · depth.
    pub fn volume(&self) -> f64 {
        let r = self.end_radius_m;
        (2.0 * r * self.straight_length_m + PI * r * r) * self.depth_m
    }

    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        for (key, v) in [
            ("straight_length_m", self.straight_length_m),
            ("end_radius_m", self.end_radius_m),
            ("depth_m", self.depth_m),
        ] {
            let ok = v.is_finite() && if key == "straight_length_m" { v >= 0.0 } else { v > 0.0 };
            if !ok {
                return Err(ConfigError::Invalid { what: "jar", key, value: v, expected: "finite and > 0" });
            }
        }
        Ok(())
    }

    /// Distance from a point p (jar frame) to the side wall, measured inward, with the inward
    /// unit normal there and the piece. Negative outside the jar.
    #[inline(always)]
    pub fn side_distance(&self, p: Vec3) -> (f64, Vec3, SidePiece) {
        let half = 0.5 * self.straight_length_m;
        let r = self.end_radius_m;
        let ax = if p.x < 0.0 { -p.x } else { p.x };
        if ax <= half {
            if p.y >= 0.0 {
                (r - p.y, Vec3::new(0.0, -1.0, 0.0), SidePiece::StraightPlusY)
            } else {
                (r + p.y, Vec3::new(0.0, 1.0, 0.0), SidePiece::StraightMinusY)
            }
        } else {
            let qx = if p.x > 0.0 { p.x - half } else { p.x + half };
            let rho = sqrt(qx * qx + p.y * p.y);
            let piece = if p.x > 0.0 { SidePiece::CylinderPlusX } else { SidePiece::CylinderMinusX };
            // rho > 0 here since |qx| > 0.
            (r - rho, Vec3::new(-qx / rho, -p.y / rho, 0.0), piece)
        }
    }

    /// Like [`Stadium::distance`] but only for a ball of radius r that may touch the wall:
    /// `None` when the distance is surely larger than r (no square root then).
    #[inline(always)]
    pub fn touching(&self, wall: Wall, p: Vec3, r: f64) -> Option<(f64, Vec3)> {
        let half_depth = 0.5 * self.depth_m;
        match wall {
            Wall::FaceBack => {
                let d = p.z + half_depth;
                if d < r { Some((d, Vec3::new(0.0, 0.0, 1.0))) } else { None }
            }
            Wall::FaceFront => {
                let d = half_depth - p.z;
                if d < r { Some((d, Vec3::new(0.0, 0.0, -1.0))) } else { None }
            }
            Wall::Side => {
                let half = 0.5 * self.straight_length_m;
                let re = self.end_radius_m;
                let ax = if p.x < 0.0 { -p.x } else { p.x };
                if ax <= half {
                    let ay = if p.y < 0.0 { -p.y } else { p.y };
                    if re - ay >= r {
                        return None;
                    }
                } else {
                    let qx = ax - half;
                    let inner = re - r;
                    if inner > 0.0 && qx * qx + p.y * p.y <= inner * inner {
                        return None;
                    }
                }
                let (d, n, _) = self.side_distance(p);
                if d < r { Some((d, n)) } else { None }
            }
        }
    }

    /// Distance from p to a wall, measured inward, and the wall's inward normal.
    #[inline(always)]
    pub fn distance(&self, wall: Wall, p: Vec3) -> (f64, Vec3) {
        let half_depth = 0.5 * self.depth_m;
        match wall {
            Wall::FaceBack => (p.z + half_depth, Vec3::new(0.0, 0.0, 1.0)),
            Wall::FaceFront => (half_depth - p.z, Vec3::new(0.0, 0.0, -1.0)),
            Wall::Side => {
                let (d, n, _) = self.side_distance(p);
                (d, n)
            }
        }
    }

    /// Whether a ball of radius r at p (jar frame) lies inside without touching any wall.
    pub fn contains_ball(&self, p: Vec3, r: f64) -> bool {
        Wall::ALL.iter().all(|&w| self.distance(w, p).0 > r)
    }
}

/// Jar kinematics: a translation without turning along a circle of radius A about the orbit
/// centre, in the x–y plane. The phase φ is integrated from the angular speed Ω, and Ω follows
/// the setpoint through a bounded ramp, so position and velocity stay continuous under any
/// live rpm change.
///
/// Per step: α = clamp((Ω_set − Ω)/dt, ±α_max), Ω' = Ω + α dt, φ' = φ + ½(Ω + Ω') dt
/// (exact for constant α within the step), centre c + A (cos φ, sin φ, 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JarMotion {
    /// Orbit radius A [m].
    pub amplitude: f64,
    /// Orbit centre [m].
    pub orbit_centre: Vec3,
    /// Phase φ [rad], kept in [0, 2π).
    pub phase: f64,
    /// Angular speed Ω [rad/s].
    pub omega: f64,
    /// Setpoint Ω_set [rad/s].
    pub omega_setpoint: f64,
    /// Largest |dΩ/dt| [rad/s²].
    pub max_angular_acceleration: f64,
    /// Allowed rpm range for setpoints.
    pub max_rpm: f64,
    /// cos φ and sin φ, kept with the phase (one sin/cos per step).
    cos_sin: (f64, f64),
}

/// rpm → rad/s.
pub fn rpm_to_rad_s(rpm: f64) -> f64 {
    rpm * TAU / 60.0
}
/// rad/s → rpm.
pub fn rad_s_to_rpm(w: f64) -> f64 {
    w * 60.0 / TAU
}

impl JarMotion {
    pub fn new(amplitude: f64, orbit_centre: Vec3, phase: f64, max_angular_acceleration: f64, max_rpm: f64) -> Self {
        JarMotion {
            amplitude,
            orbit_centre,
            phase,
            omega: 0.0,
            omega_setpoint: 0.0,
            max_angular_acceleration,
            max_rpm,
            cos_sin: (cos(phase), sin(phase)),
        }
    }

    /// Centre of the jar at phase φ [m].
    #[inline(always)]
    pub fn position(&self) -> Vec3 {
        let (c, s) = self.cos_sin;
        self.orbit_centre + Vec3::new(self.amplitude * c, self.amplitude * s, 0.0)
    }

    /// Velocity of the jar dx/dt = A Ω (−sin φ, cos φ, 0) [m/s].
    #[inline(always)]
    pub fn velocity(&self) -> Vec3 {
        let v = self.amplitude * self.omega;
        let (c, s) = self.cos_sin;
        Vec3::new(-v * s, v * c, 0.0)
    }

    /// Restores the phase and speeds (from a checkpoint).
    pub fn restore(&mut self, phase: f64, omega: f64, omega_setpoint: f64) {
        self.phase = phase;
        self.omega = omega;
        self.omega_setpoint = omega_setpoint;
        self.cos_sin = (cos(phase), sin(phase));
    }

    /// Sets the rpm setpoint; the angular speed follows through the ramp.
    pub fn set_rpm(&mut self, rpm: f64) -> Result<(), CommandError> {
        if !rpm.is_finite() {
            return Err(CommandError::NotFinite { rpm });
        }
        if !(0.0..=self.max_rpm).contains(&rpm) {
            return Err(CommandError::OutOfRange { rpm, min: 0.0, max: self.max_rpm });
        }
        self.omega_setpoint = rpm_to_rad_s(rpm);
        Ok(())
    }

    /// Advances by dt; returns the jar displacement over the step [m].
    #[inline]
    pub fn advance(&mut self, dt: f64) -> Vec3 {
        let before = self.position();
        let max_dw = self.max_angular_acceleration * dt;
        let mut dw = self.omega_setpoint - self.omega;
        if dw > max_dw {
            dw = max_dw;
        } else if dw < -max_dw {
            dw = -max_dw;
        }
        let w_new = self.omega + dw;
        self.phase += 0.5 * (self.omega + w_new) * dt;
        self.omega = w_new;
        if self.phase >= TAU {
            self.phase -= TAU;
        } else if self.phase < 0.0 {
            self.phase += TAU;
        }
        self.cos_sin = (cos(self.phase), sin(self.phase));
        self.position() - before
    }
}
