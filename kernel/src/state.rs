//! Ball state, struct-of-arrays: one array per quantity and per axis, capacity `N`.

use crate::math::Vec3;

/// One cache line of nothing, placed after each per-ball array.
///
/// Without it, arrays of a capacity that is a multiple of 512 balls (1024 in the lab and the
/// benches) start a multiple of 4 KiB apart, so entry i of every array maps to the same L1 set.
/// The kick touches 24 such arrays, more than the set's 12 ways, and they evict each other on
/// every ball. A line after each array moves the next one to the next set. Measured with
/// cachegrind on bench case (b): L1 data misses fell from 8 200 to 3 600 per step.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Pad([u64; 8]);

impl Pad {
    pub const LINE: Pad = Pad([0; 8]);
}

impl core::fmt::Debug for Pad {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("..")
    }
}

/// Three per-axis arrays of one vector quantity (`x[i]`, `y[i]`, `z[i]` for ball i).
///
/// Layout: each axis is a contiguous `[f64; N]`, so per-ball loops over one axis vectorise; in
/// declared order, each followed by a [`Pad`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Axes<const N: usize> {
    pub x: [f64; N],
    _pad_x: Pad,
    pub y: [f64; N],
    _pad_y: Pad,
    pub z: [f64; N],
    _pad_z: Pad,
}

impl<const N: usize> Axes<N> {
    pub const ZERO: Self = Axes { x: [0.0; N], _pad_x: Pad::LINE, y: [0.0; N], _pad_y: Pad::LINE, z: [0.0; N], _pad_z: Pad::LINE };

    /// Copies the first `n` entries of each axis from `src` (the rest unchanged): a world of
    /// n balls copies n × 24 bytes, not the whole capacity.
    #[inline(always)]
    pub fn copy_first(&mut self, src: &Axes<N>, n: usize) {
        self.x[..n].copy_from_slice(&src.x[..n]);
        self.y[..n].copy_from_slice(&src.y[..n]);
        self.z[..n].copy_from_slice(&src.z[..n]);
    }

    #[inline(always)]
    pub fn get(&self, i: usize) -> Vec3 {
        Vec3::new(self.x[i], self.y[i], self.z[i])
    }
    #[inline(always)]
    pub fn set(&mut self, i: usize, v: Vec3) {
        self.x[i] = v.x;
        self.y[i] = v.y;
        self.z[i] = v.z;
    }
    #[inline(always)]
    pub fn add(&mut self, i: usize, v: Vec3) {
        self.x[i] += v.x;
        self.y[i] += v.y;
        self.z[i] += v.z;
    }
    #[inline(always)]
    pub fn sub(&mut self, i: usize, v: Vec3) {
        self.x[i] -= v.x;
        self.y[i] -= v.y;
        self.z[i] -= v.z;
    }
    /// Zeroes the first n entries.
    #[inline]
    pub fn clear(&mut self, n: usize) {
        self.x[..n].fill(0.0);
        self.y[..n].fill(0.0);
        self.z[..n].fill(0.0);
    }
}

/// The balls. Positions and velocities are in the inertial (lab) frame. Arrays in declared
/// order, each followed by a [`Pad`].
///
/// Plain arrays and one `len`, not a `heapless::Vec` per quantity: the 20 arrays share one
/// length (ball i is entry i of each), which a container per array would store, check and keep
/// equal 20 times over.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Balls<const N: usize> {
    /// Number of balls in use (≤ N).
    pub len: usize,
    /// Centre positions [m].
    pub position: Axes<N>,
    /// Velocities [m/s].
    pub velocity: Axes<N>,
    /// Angular velocities [rad/s].
    pub angular_velocity: Axes<N>,
    /// Contact + body forces of the current step [N].
    pub force: Axes<N>,
    /// Contact torques of the current step [N m].
    pub torque: Axes<N>,
    /// Radius R [m].
    pub radius: [f64; N],
    _pad_radius: Pad,
    /// Mass m = ρ 4/3 π R³ [kg].
    pub mass: [f64; N],
    _pad_mass: Pad,
    /// 1/m [1/kg].
    pub inv_mass: [f64; N],
    _pad_inv_mass: Pad,
    /// Moment of inertia I = 2/5 m R² [kg m²].
    pub inertia: [f64; N],
    _pad_inertia: Pad,
    /// 1/I [1/(kg m²)].
    pub inv_inertia: [f64; N],
    _pad_inv_inertia: Pad,
}

impl<const N: usize> Balls<N> {
    pub const EMPTY: Self = Balls {
        len: 0,
        position: Axes::ZERO,
        velocity: Axes::ZERO,
        angular_velocity: Axes::ZERO,
        force: Axes::ZERO,
        torque: Axes::ZERO,
        radius: [0.0; N],
        _pad_radius: Pad::LINE,
        mass: [0.0; N],
        _pad_mass: Pad::LINE,
        inv_mass: [0.0; N],
        _pad_inv_mass: Pad::LINE,
        inertia: [0.0; N],
        _pad_inertia: Pad::LINE,
        inv_inertia: [0.0; N],
        _pad_inv_inertia: Pad::LINE,
    };

    /// Kinetic energy, translation + rotation: Σ ½ m |v|² + ½ I |ω|² [J].
    pub fn kinetic_energy(&self) -> (f64, f64) {
        let mut t = 0.0;
        let mut r = 0.0;
        for i in 0..self.len {
            t += 0.5 * self.mass[i] * self.velocity.get(i).norm2();
            r += 0.5 * self.inertia[i] * self.angular_velocity.get(i).norm2();
        }
        (t, r)
    }

    /// Gravitational potential energy −Σ m g·x [J].
    pub fn potential_energy(&self, gravity: Vec3) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len {
            e -= self.mass[i] * gravity.dot(self.position.get(i));
        }
        e
    }
}
