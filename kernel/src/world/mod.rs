//! The world: balls, jar, contacts, ledger and statistics, and the fixed step that advances them.
//!
//! One module per stage of the step (the outline is on [`World::step`]):
//! [`integrate`] (drift, kick), [`ball_ball`] (rebuild, narrow phase, pair laws),
//! [`ball_wall`] (wall tests, wall laws), [`ledger_pass`] (dissipation at mid-step velocities),
//! [`step`] (the outline, body forces, counters, grid); [`config`], [`stats`] and
//! [`snapshot`](mod@snapshot) hold what a world is built from, what it measures and how it is saved.

mod ball_ball;
mod ball_wall;
mod bridges;
mod collision_log;
pub mod config;
mod integrate;
mod lanes_io;
mod ledger_pass;
mod mesh_walls;
mod snapshot;
pub mod stats;
mod step;

pub use config::{BallInit, Drag, WorldConfig};
pub use mesh_walls::MESH_LIST;
pub use stats::{DriveStats, JarProbe, WorkCounters};
pub use collision_log::LoggedRunError;

use crate::collision_log::CollisionLog;
use crate::collisions::CollisionStats;
use crate::contacts::{PairTable, ScratchX4, WallTable, WALL_SLOTS};
use crate::error::{CommandError, ConfigError, StepError};
use crate::detect;
use crate::fill;
use crate::grid::CellGrid;
use crate::jar::{JarMotion, Stadium};
use crate::law::{ContactLaw, HertzMindlin, Laws};
use crate::ledger::{EnergyLedger, Stored};
use crate::math::{Vec3, PI};
use crate::simd::{SimdError, SimdPath};
use crate::state::{Axes, Balls};

/// A fixed-capacity DEM world: at most `N` balls and `C` candidate ball–ball pairs, contact law
/// `L` (the paper's [`HertzMindlin`] by default). No heap: everything lives inline.
///
/// Large capacities make a large value; build it where it will stay (a `static`, a `Box`, or a
/// thread with a big stack).
pub struct World<const N: usize, const C: usize, L: ContactLaw = HertzMindlin> {
    cfg: WorldConfig,
    laws: Laws<L>,
    balls: Balls<N>,
    jar: JarMotion,
    /// Jar centre after the last step [m].
    jar_position: Vec3,
    /// Jar displacement over the last step / dt [m/s] (the wall velocity contacts see).
    jar_drift_velocity: Vec3,
    /// Positions at the last neighbour build.
    build_position: Axes<N>,
    order: [u32; N],
    /// The broad phase's grid of cells.
    bins: detect::Bins<N>,
    skin: f64,
    r_max: f64,
    needs_rebuild: bool,
    pairs: [PairTable<L::History, C>; 2],
    current: usize,
    active_pairs: [u32; C],
    n_active_pairs: usize,
    /// What the ledger pass needs of the open pair `active_pairs[a]`, at a (contiguous, so the
    /// pass after the kick streams through it).
    pair_scratch: [ScratchX4; C],
    /// What each open pair's law gives the scatter, at a (contact order; two threads only).
    pair_out: [ball_ball::PairOut; C],
    /// The pair laws' block buffers, one per half, of each width.
    pair_blocks: ball_ball::PairBlocks<L::History>,
    /// Open wall contacts of this step, in ball then slot order ([`crate::contacts::wall_key`]), and what
    /// the ledger pass needs of each ([`WALL_SLOTS`] per ball at most, stored flat).
    wall_open: [[u32; WALL_SLOTS]; N],
    wall_scratch: [ScratchX4; N],
    /// The sliding work of the open wall contacts' laws this step, in contact order (the
    /// ledger pass adds it to their collisions); eight per ball, so that a chunk of eight
    /// past the last of the 3N contacts still fits.
    wall_slip: [[f64; 8]; N],
    /// Overlap and normal of the open wall contacts of this step (the wall tests' output).
    wall_delta: [[f64; WALL_SLOTS]; N],
    wall_normal: [[Vec3; WALL_SLOTS]; N],
    n_wall_open: usize,
    walls: WallTable<L::History, N>,
    /// The triangle-mesh wall, if any (it replaces the analytic walls), and its per-ball state.
    mesh: mesh_walls::MeshWalls<N>,
    /// Drag force on each ball this step [N] (only when drag is on).
    drag_force: Axes<N>,
    /// Liquid bridges (only when `cfg.bridge` is on).
    bridges: bridges::Bridges<N, C>,
    /// Mid-step velocities ½(v_before + v_after) of the last kick, for the ledger.
    mid_velocity: Axes<N>,
    mid_angular_velocity: Axes<N>,
    /// Σ wall spring forces on the balls at the last step (for the jar's trapezoidal work).
    wall_spring_prev: Vec3,
    /// Σ stored elastic energy of open contacts after the last step [J].
    elastic: f64,
    ledger: EnergyLedger,
    collisions: CollisionStats,
    /// Finished collisions one by one, when the host asks for them (off by default).
    collision_log: CollisionLog,
    drive: DriveStats,
    probe: JarProbe,
    grid: CellGrid,
    counters: WorkCounters,
    step: u64,
    time: f64,
    failed: Option<StepError>,
    /// The instruction set the step runs on (`simd::selected()` when built).
    simd: SimdPath,
}

const fn assert_capacity<const N: usize, const C: usize>() {
    assert!(N > 0 && N <= 65_536, "ball capacity N must be in 1..=65536 (pair keys are 2 × 16 bits)");
    assert!(C > 0, "contact capacity C must be > 0");
}

impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    /// Builds an empty world (no balls yet), the jar at rest at phase 0.
    pub fn new(cfg: WorldConfig, laws: Laws<L>) -> Result<Self, ConfigError> {
        const { assert_capacity::<N, C>() };
        cfg.validate()?;
        let jar = JarMotion::new(cfg.amplitude_m, Vec3::ZERO, 0.0, cfg.max_angular_acceleration_rad_s2, cfg.max_rpm);
        let jar_position = jar.position();
        let mut order = [0u32; N];
        for (k, o) in order.iter_mut().enumerate() {
            *o = k as u32;
        }
        Ok(World {
            cfg,
            laws,
            balls: Balls::EMPTY,
            jar,
            jar_position,
            jar_drift_velocity: Vec3::ZERO,
            build_position: Axes::ZERO,
            order,
            bins: detect::Bins::EMPTY,
            skin: 0.0,
            r_max: 0.0,
            needs_rebuild: true,
            pairs: [PairTable::new(), PairTable::new()],
            current: 0,
            active_pairs: [0; C],
            n_active_pairs: 0,
            pair_scratch: [ScratchX4::default(); C],
            pair_out: [ball_ball::PairOut::default(); C],
            pair_blocks: ball_ball::PairBlocks::new(),
            wall_open: [[0; WALL_SLOTS]; N],
            wall_scratch: [ScratchX4::default(); N],
            wall_slip: [[0.0; 8]; N],
            wall_delta: [[0.0; WALL_SLOTS]; N],
            wall_normal: [[Vec3::ZERO; WALL_SLOTS]; N],
            n_wall_open: 0,
            walls: WallTable::new(),
            mesh: mesh_walls::MeshWalls::new(),
            drag_force: Axes::ZERO,
            bridges: bridges::Bridges::new(),
            mid_velocity: Axes::ZERO,
            mid_angular_velocity: Axes::ZERO,
            wall_spring_prev: Vec3::ZERO,
            elastic: 0.0,
            ledger: EnergyLedger::default(),
            collisions: CollisionStats::default(),
            collision_log: CollisionLog::default(),
            drive: DriveStats::default(),
            probe: JarProbe::default(),
            grid: CellGrid::new(&cfg.jar),
            counters: WorkCounters::default(),
            step: 0,
            time: 0.0,
            failed: None,
            simd: crate::simd::selected(),
        })
    }

    /// Adds one ball. Refuses a full world, a bad radius or state, a ball that touches a wall
    /// or another ball, and a time step too large for the ball.
    pub fn add_ball(&mut self, b: BallInit) -> Result<usize, ConfigError> {
        let index = self.balls.len;
        if index >= N {
            return Err(ConfigError::BallCapacity { capacity: N });
        }
        if !(b.radius.is_finite() && b.radius > 0.0) {
            return Err(ConfigError::Invalid { what: "ball", key: "radius_m", value: b.radius, expected: "finite and > 0" });
        }
        for (key, v) in [("position", b.position), ("velocity", b.velocity), ("angular_velocity", b.angular_velocity)] {
            if !v.is_finite() {
                let bad = if !v.x.is_finite() { v.x } else if !v.y.is_finite() { v.y } else { v.z };
                return Err(ConfigError::Invalid { what: "ball", key, value: bad, expected: "finite" });
            }
        }
        self.cfg.check_time_step(b.radius)?;
        if self.mesh.wall.is_some() {
            self.mesh.admit(b.position - self.jar_position, b.radius, index)?;
        } else if !self.cfg.walls.contains_ball(&self.cfg.jar, b.position - self.jar_position, b.radius) {
            return Err(ConfigError::BallDoesNotFit { index, overlaps_ball: None });
        }
        for j in 0..index {
            let d = self.balls.position.get(j) - b.position;
            let s = self.balls.radius[j] + b.radius;
            if d.norm2() < s * s {
                return Err(ConfigError::BallDoesNotFit { index, overlaps_ball: Some(j) });
            }
        }
        let m = self.cfg.ball.density_kg_m3 * 4.0 / 3.0 * PI * b.radius * b.radius * b.radius;
        let bl = &mut self.balls;
        bl.position.set(index, b.position);
        bl.velocity.set(index, b.velocity);
        bl.angular_velocity.set(index, b.angular_velocity);
        bl.radius[index] = b.radius;
        bl.mass[index] = m;
        bl.inv_mass[index] = 1.0 / m;
        bl.inertia[index] = 0.4 * m * b.radius * b.radius;
        bl.inv_inertia[index] = 1.0 / bl.inertia[index];
        bl.len += 1;
        if b.radius > self.r_max {
            self.r_max = b.radius;
            self.skin = self.cfg.skin_fraction * b.radius;
        }
        self.needs_rebuild = true;
        // A new ball brings energy from outside: the accounting interval starts again.
        self.refresh_stored();
        self.ledger.reset();
        Ok(index)
    }

    /// Adds `count` balls of the given diameter at rest, placed by [`fill::place_lattice`] with
    /// `seed` in the jar at its current position.
    pub fn fill(&mut self, count: usize, diameter_m: f64, seed: u64) -> Result<(), ConfigError> {
        let jar = self.cfg.jar;
        self.fill_within(&jar, count, diameter_m, seed)
    }

    /// [`World::fill`] with the lattice kept inside `jar` instead of the configured stadium: for
    /// a mesh wall that lies inside the stadium (a faceted jar's chords, by their sagitta), a
    /// stadium inside the mesh.
    pub fn fill_within(&mut self, jar: &Stadium, count: usize, diameter_m: f64, seed: u64) -> Result<(), ConfigError> {
        if !(diameter_m.is_finite() && diameter_m > 0.0) {
            return Err(ConfigError::Invalid { what: "fill", key: "diameter_m", value: diameter_m, expected: "finite and > 0" });
        }
        if self.balls.len + count > N {
            return Err(ConfigError::BallCapacity { capacity: N });
        }
        self.cfg.check_time_step(0.5 * diameter_m)?;
        let origin = self.jar_position;
        let gravity = self.cfg.gravity;
        fill::place_lattice(jar, 0.5 * diameter_m, count, seed, gravity, |p| {
            self.add_ball(BallInit { position: origin + p, radius: 0.5 * diameter_m, ..BallInit::default() }).map(|_| ())
        })
    }

    /// Sets the neighbour-list skin as a fraction of the largest radius; the list is rebuilt at
    /// the next step. The results do not depend on it (pairs act only when they overlap, always
    /// in key order), only the speed does: a thinner skin means fewer candidate pairs and more
    /// rebuilds.
    pub fn set_skin_fraction(&mut self, fraction: f64) -> Result<(), ConfigError> {
        if !(fraction.is_finite() && fraction > 0.0) {
            return Err(ConfigError::Invalid { what: "world", key: "skin_fraction", value: fraction, expected: "finite and > 0" });
        }
        self.cfg.skin_fraction = fraction;
        self.skin = fraction * self.r_max;
        self.needs_rebuild = true;
        Ok(())
    }

    /// Sets the rpm setpoint; takes effect at the next step through the ramp.
    pub fn set_rpm(&mut self, rpm: f64) -> Result<(), CommandError> {
        self.jar.set_rpm(rpm)
    }

    /// Starts a new statistics interval: ledger totals, collision statistics, drive and grid.
    /// Open contacts keep their history; a collision open now counts when it ends.
    pub fn reset_statistics(&mut self) {
        self.refresh_stored();
        self.ledger.reset();
        self.collisions = CollisionStats::default();
        self.drive = DriveStats::default();
        self.grid = CellGrid::new(&self.cfg.jar);
    }

    // ---------------------------------------------------------------- accessors

    pub fn config(&self) -> &WorldConfig {
        &self.cfg
    }
    pub fn laws(&self) -> &Laws<L> {
        &self.laws
    }
    pub fn balls(&self) -> &Balls<N> {
        &self.balls
    }
    pub fn jar(&self) -> &JarMotion {
        &self.jar
    }
    /// Jar centre [m].
    pub fn jar_position(&self) -> Vec3 {
        self.jar_position
    }
    /// Jar velocity at the current phase [m/s].
    pub fn jar_velocity(&self) -> Vec3 {
        self.jar.velocity()
    }
    pub fn step_count(&self) -> u64 {
        self.step
    }
    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.time
    }
    pub fn dt(&self) -> f64 {
        self.cfg.dt
    }
    /// The energy ledger, its stored energies brought up to date.
    pub fn ledger(&mut self) -> &EnergyLedger {
        self.refresh_stored();
        &self.ledger
    }
    pub fn collisions(&self) -> &CollisionStats {
        &self.collisions
    }
    pub fn drive(&self) -> &DriveStats {
        &self.drive
    }
    /// What the last step measured at the jar.
    pub fn probe(&self) -> &JarProbe {
        &self.probe
    }
    pub fn grid(&self) -> &CellGrid {
        &self.grid
    }
    pub fn counters(&self) -> &WorkCounters {
        &self.counters
    }
    /// Balls with at least one open wall contact after the last step (a ball touching the side
    /// wall and the floor counts once; `counters().open_ball_wall` counts both contacts).
    pub fn balls_on_wall(&self) -> usize {
        (0..self.balls.len).filter(|&i| self.walls.active[i].iter().any(|&a| a)).count()
    }

    /// The instruction set the step runs on ([`crate::simd`]).
    pub fn simd_path(&self) -> SimdPath {
        self.simd
    }

    /// Runs the step on `path` from now on (the same bits on every path); refused if this CPU
    /// cannot run it.
    pub fn set_simd_path(&mut self, path: SimdPath) -> Result<(), SimdError> {
        self.simd = path.check()?;
        Ok(())
    }

    /// The error that stopped the world, if any.
    pub fn failure(&self) -> Option<StepError> {
        self.failed
    }

    pub(super) fn refresh_stored(&mut self) {
        let (t, r) = self.balls.kinetic_energy();
        self.ledger.now = Stored {
            kinetic_translation: t,
            kinetic_rotation: r,
            potential: self.balls.potential_energy(self.cfg.gravity),
            elastic: self.elastic,
        };
    }

    /// FNV-1a hash of the raw bits of the dynamic state: step, time, jar phase and speeds, and
    /// every ball's position, velocity and angular velocity. Equal hashes, equal states.
    pub fn state_hash(&self) -> u64 {
        let mut h = Fnv::new();
        h.u64(self.step);
        h.f64(self.time);
        h.f64(self.jar.phase);
        h.f64(self.jar.omega);
        h.f64(self.jar.omega_setpoint);
        let b = &self.balls;
        h.u64(b.len as u64);
        for i in 0..b.len {
            for a in [&b.position, &b.velocity, &b.angular_velocity] {
                h.f64(a.x[i]);
                h.f64(a.y[i]);
                h.f64(a.z[i]);
            }
            h.f64(b.radius[i]);
        }
        h.0
    }

    /// Collision statistics of ball–ball and ball–wall contacts, including the still-open
    /// ones as if they ended now (for a snapshot; the world itself is not changed).
    pub fn collisions_with_open(&self) -> CollisionStats {
        let mut c = self.collisions;
        let t = &self.pairs[self.current];
        for s in 0..t.len {
            if t.active[s] {
                c.ball_ball.record(&t.collision[s], self.step);
            }
        }
        for i in 0..self.balls.len {
            for slot in 0..WALL_SLOTS {
                if self.walls.active[i][slot] {
                    c.ball_wall.record(&self.walls.collision[i][slot], self.step);
                }
            }
        }
        c
    }
}


/// FNV-1a, 64 bit.
struct Fnv(u64);
impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn u64(&mut self, v: u64) {
        for byte in v.to_le_bytes() {
            self.0 ^= byte as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01B3);
        }
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
}
