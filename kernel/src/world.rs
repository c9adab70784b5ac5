//! The world: balls, jar, contacts, ledger and statistics, and the fixed step that advances them.

use crate::collisions::{CollisionAccumulator, CollisionStats};
use crate::contacts::{key_i, key_j, PairTable, Scratch, WallTable};
use crate::detect;
use crate::error::{CommandError, ConfigError, StepError};
use crate::fill;
use crate::grid::CellGrid;
use crate::jar::{JarMotion, Stadium, Wall, WallShape};
use crate::law::{ContactLaw, ContactOutput, HertzMindlin, Kinematics, Laws};
use crate::ledger::{Channels, EnergyLedger, Flows, Stored};
use crate::material::{effective_youngs, Coefficients, InteractionProps, Material};
use crate::math::{sqrt, Vec3, PI};
use crate::state::{Axes, Balls};
use crate::snapshot::{SnapshotError, StateVisitor, Visit};
use crate::timestep::{hertz_time, rayleigh_time, StepLimits};

/// Everything a world is built from, in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldConfig {
    /// Fixed time step [s] (Table 3: 9.5e-7).
    pub dt: f64,
    /// Gravity [m/s²] (default 9.81 along −y).
    pub gravity: Vec3,
    /// Jar geometry.
    pub jar: Stadium,
    /// Which walls there are: the jar (default) or a single plate (calibration rig).
    pub walls: WallShape,
    /// Orbit radius A [m] (default 0.017).
    pub amplitude_m: f64,
    /// Largest |dΩ/dt| of the rpm ramp [rad/s²] (default 500).
    pub max_angular_acceleration_rad_s2: f64,
    /// Largest rpm a setpoint may ask for (default 2000, the Emax's limit).
    pub max_rpm: f64,
    /// Ball material (all balls).
    pub ball: Material,
    /// Wall material.
    pub wall: Material,
    /// Neighbour-list skin as a fraction of the largest radius (default 0.2).
    pub skin_fraction: f64,
    /// Time-step limits.
    pub limits: StepLimits,
    /// Sample the occupancy/temperature grid every this many steps (0: never; default 100).
    pub grid_every: u32,
    /// Air drag on the balls (none by default).
    pub drag: Drag,
}

/// Drag of the air on a ball, relative to the air, which moves with the jar:
/// F = −(6π η R + ½ ρ_air C_d π R² |w|) w, w = v − v_jar (Stokes + quadratic form drag).
///
/// Units: η in Pa s, ρ_air in kg/m³, C_d dimensionless; F in N. Channel: air drag, booked as
/// −F·(v̄ − v_jar) dt; the jar's share F·v_jar dt goes to the jar's work (it moves the air).
/// Source: e.g. Clift, Grace & Weber, *Bubbles, Drops and Particles* (1978); for a sphere at
/// 10² < Re < 10⁵, C_d ≈ 0.4–0.5.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Drag {
    pub air_density_kg_m3: f64,
    pub drag_coefficient: f64,
    pub air_viscosity_pa_s: f64,
}

impl Drag {
    pub fn is_on(&self) -> bool {
        self.air_density_kg_m3 * self.drag_coefficient != 0.0 || self.air_viscosity_pa_s != 0.0
    }
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            dt: 9.5e-7,
            gravity: Vec3::new(0.0, -9.81, 0.0),
            jar: Stadium::EMAX_125ML,
            walls: WallShape::Jar,
            amplitude_m: 0.017,
            max_angular_acceleration_rad_s2: 500.0,
            max_rpm: 2000.0,
            ball: Material::STEEL_SOFT,
            wall: Material::STEEL_SOFT,
            skin_fraction: 0.2,
            limits: StepLimits::default(),
            grid_every: 100,
            drag: Drag::default(),
        }
    }
}

impl WorldConfig {
    /// The paper's model (Hertz–Mindlin, constant rolling torque) for these coefficients, the
    /// same set for ball–ball and ball–wall contacts.
    pub fn paper_laws(&self, c: Coefficients) -> Result<Laws<HertzMindlin>, ConfigError> {
        self.laws_with(c, HertzMindlin::from_props)
    }

    /// Ball–ball and ball–wall laws built by `make` from this configuration's materials and the
    /// coefficients.
    pub fn laws_with<L>(&self, c: Coefficients, make: impl Fn(&InteractionProps) -> L) -> Result<Laws<L>, ConfigError> {
        let (bb, bw) = self.interaction_props(c)?;
        Ok(Laws { ball_ball: make(&bb), ball_wall: make(&bw) })
    }

    /// Ball–ball and ball–wall interaction properties for these coefficients (validated).
    pub fn interaction_props(&self, c: Coefficients) -> Result<(InteractionProps, InteractionProps), ConfigError> {
        c.validate("coefficients")?;
        self.ball.validate("ball")?;
        self.wall.validate("wall")?;
        Ok((InteractionProps::new(&self.ball, &self.ball, c), InteractionProps::new(&self.ball, &self.wall, c)))
    }

    /// The impact speed the Hertz-time check uses [m/s].
    pub fn max_impact_speed(&self) -> f64 {
        if self.limits.max_impact_speed_m_s > 0.0 {
            self.limits.max_impact_speed_m_s
        } else {
            2.0 * self.amplitude_m * crate::jar::rpm_to_rad_s(self.max_rpm) + 1.0
        }
    }

    /// Checks the time step against a ball of radius r: dt ≤ f_R T_R and t_H / dt ≥ n_min, for
    /// ball–ball and ball–wall impacts at the largest expected speed.
    pub fn check_time_step(&self, radius: f64) -> Result<(), ConfigError> {
        let b = &self.ball;
        let t_r = rayleigh_time(radius, b.density_kg_m3, b.shear_modulus(), b.poisson_ratio);
        let m = b.density_kg_m3 * 4.0 / 3.0 * PI * radius * radius * radius;
        let v = self.max_impact_speed();
        let t_bb = hertz_time(0.5 * m, 0.5 * radius, effective_youngs(b, b), v);
        let t_bw = hertz_time(m, radius, effective_youngs(b, &self.wall), v);
        let t_h = if t_bb < t_bw { t_bb } else { t_bw };
        let l = &self.limits;
        if !(self.dt <= l.max_rayleigh_fraction * t_r && t_h / self.dt >= l.min_steps_per_contact) {
            return Err(ConfigError::TimeStepTooLarge {
                dt: self.dt,
                rayleigh_time: t_r,
                max_rayleigh_fraction: l.max_rayleigh_fraction,
                hertz_time: t_h,
                min_steps_per_contact: l.min_steps_per_contact,
                impact_speed: v,
            });
        }
        Ok(())
    }

    fn validate(&self) -> Result<(), ConfigError> {
        let pos = |key, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ConfigError::Invalid { what: "world", key, value: v, expected: "finite and > 0" })
            }
        };
        pos("dt", self.dt)?;
        if !(self.amplitude_m.is_finite() && self.amplitude_m >= 0.0) {
            return Err(ConfigError::Invalid {
                what: "world",
                key: "amplitude_m",
                value: self.amplitude_m,
                expected: "finite and >= 0",
            });
        }
        pos("max_angular_acceleration_rad_s2", self.max_angular_acceleration_rad_s2)?;
        pos("max_rpm", self.max_rpm)?;
        pos("skin_fraction", self.skin_fraction)?;
        pos("max_rayleigh_fraction", self.limits.max_rayleigh_fraction)?;
        pos("min_steps_per_contact", self.limits.min_steps_per_contact)?;
        let v = self.limits.max_impact_speed_m_s;
        if !(v.is_finite() && v >= 0.0) {
            return Err(ConfigError::Invalid {
                what: "world",
                key: "max_impact_speed_m_s",
                value: v,
                expected: "finite and >= 0",
            });
        }
        for (key, g) in [("gravity.x", self.gravity.x), ("gravity.y", self.gravity.y), ("gravity.z", self.gravity.z)] {
            if !g.is_finite() {
                return Err(ConfigError::Invalid { what: "world", key, value: g, expected: "finite" });
            }
        }
        for (key, v) in [
            ("drag.air_density_kg_m3", self.drag.air_density_kg_m3),
            ("drag.drag_coefficient", self.drag.drag_coefficient),
            ("drag.air_viscosity_pa_s", self.drag.air_viscosity_pa_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::Invalid { what: "world", key, value: v, expected: "finite and >= 0" });
            }
        }
        self.jar.validate()?;
        self.ball.validate("ball")?;
        pos("ball.density_kg_m3", self.ball.density_kg_m3)?;
        self.wall.validate("wall")?;
        Ok(())
    }
}

/// Initial state of one ball.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BallInit {
    /// Centre [m], lab frame.
    pub position: Vec3,
    pub velocity: Vec3,
    pub angular_velocity: Vec3,
    pub radius: f64,
}

/// Drive power and torque, integrated over time since the last statistics reset.
///
/// For a jar that translates on a circle, the drive's power is the jar's force on the balls
/// dotted with the jar velocity, P = F·v_jar, and the drive torque about the orbit centre is
/// T_drive = (x_jar − c) × F; since v_jar = Ω ẑ × (x_jar − c), P = Ω T_drive,z exactly (Eq. 25).
/// The paper's Eq. (24) sums (r_a − c) × F_a over the contact points r_a instead: that adds the
/// moment of the contact forces about the jar's own centre, which for a non-rotating jar is
/// carried by the bearing and does no work. Both are kept, to show the difference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriveStats {
    /// ∫ F·v_jar dt [J].
    pub energy: f64,
    /// ∫ T_drive,z dt [N m s].
    pub torque_drive_z_dt: f64,
    /// ∫ Ω T_drive,z dt [J].
    pub omega_torque_drive_dt: f64,
    /// ∫ T_eq24,z dt [N m s]: torque of the ball forces on the jar about the orbit centre,
    /// lever arms to the contact points (Eq. 24 as written).
    pub torque_eq24_z_dt: f64,
    /// ∫ Ω T_eq24,z dt [J].
    pub omega_torque_eq24_dt: f64,
    /// ∫ Ω dt [rad].
    pub angle: f64,
    /// Time covered [s].
    pub time: f64,
}

impl DriveStats {
    /// Mean drive power ⟨F·v_jar⟩ [W].
    pub fn mean_power(&self) -> f64 {
        if self.time > 0.0 { self.energy / self.time } else { 0.0 }
    }
    /// ⟨Ω T_drive,z⟩ [W] (equal to the mean power).
    pub fn mean_omega_torque(&self) -> f64 {
        if self.time > 0.0 { self.omega_torque_drive_dt / self.time } else { 0.0 }
    }
    /// Mean drive torque about the orbit centre [N m].
    pub fn mean_torque(&self) -> f64 {
        if self.time > 0.0 { self.torque_drive_z_dt / self.time } else { 0.0 }
    }
    /// Mean Eq. (24) torque (ball forces on the jar, contact-point levers) [N m].
    pub fn mean_torque_eq24(&self) -> f64 {
        if self.time > 0.0 { self.torque_eq24_z_dt / self.time } else { 0.0 }
    }
    /// −⟨Ω T_eq24,z⟩ [W]: what Eq. (25) with Eq. (24) as written gives for the drive power.
    pub fn mean_power_eq24(&self) -> f64 {
        if self.time > 0.0 { -self.omega_torque_eq24_dt / self.time } else { 0.0 }
    }
}

/// What one step measured at the jar.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JarProbe {
    /// Total force of the jar on the balls [N].
    pub force_on_balls: Vec3,
    /// Drive power F·v_jar [W].
    pub drive_power: f64,
    /// Drive torque about the orbit centre, z [N m].
    pub drive_torque_z: f64,
    /// Eq. (24) torque of the ball forces on the jar, z [N m].
    pub torque_eq24_z: f64,
}

/// Counters of the kernel's own work.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WorkCounters {
    pub steps: u64,
    pub neighbour_rebuilds: u64,
    /// Open ball–ball and ball–wall contacts after the last step.
    pub open_ball_ball: u64,
    pub open_ball_wall: u64,
    /// Candidate pairs in the neighbour list.
    pub candidate_pairs: u64,
}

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
    skin: f64,
    r_max: f64,
    needs_rebuild: bool,
    pairs: [PairTable<L::History, C>; 2],
    current: usize,
    active_pairs: [u32; C],
    n_active_pairs: usize,
    /// What the ledger pass needs of the open pair `active_pairs[a]`, at a (contiguous, so the
    /// pass after the kick streams through it).
    pair_scratch: [Scratch; C],
    /// Open wall contacts of this step, in ball then slot order: (ball << 2) | slot, and what
    /// the ledger pass needs of each (3 per ball at most, stored flat).
    wall_open: [[u32; 3]; N],
    wall_scratch: [[Scratch; 3]; N],
    n_wall_open: usize,
    walls: WallTable<L::History, N>,
    /// Drag force on each ball this step [N] (only when drag is on).
    drag_force: Axes<N>,
    /// Mid-step velocities ½(v_before + v_after) of the last kick, for the ledger.
    mid_velocity: Axes<N>,
    mid_angular_velocity: Axes<N>,
    /// Σ wall spring forces on the balls at the last step (for the jar's trapezoidal work).
    wall_spring_prev: Vec3,
    /// Σ stored elastic energy of open contacts after the last step [J].
    elastic: f64,
    ledger: EnergyLedger,
    collisions: CollisionStats,
    drive: DriveStats,
    probe: JarProbe,
    grid: CellGrid,
    counters: WorkCounters,
    step: u64,
    time: f64,
    failed: Option<StepError>,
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
            skin: 0.0,
            r_max: 0.0,
            needs_rebuild: true,
            pairs: [PairTable::new(), PairTable::new()],
            current: 0,
            active_pairs: [0; C],
            n_active_pairs: 0,
            pair_scratch: [Scratch::default(); C],
            wall_open: [[0; 3]; N],
            wall_scratch: [[Scratch::default(); 3]; N],
            n_wall_open: 0,
            walls: WallTable::new(),
            drag_force: Axes::ZERO,
            mid_velocity: Axes::ZERO,
            mid_angular_velocity: Axes::ZERO,
            wall_spring_prev: Vec3::ZERO,
            elastic: 0.0,
            ledger: EnergyLedger::default(),
            collisions: CollisionStats::default(),
            drive: DriveStats::default(),
            probe: JarProbe::default(),
            grid: CellGrid::new(&cfg.jar),
            counters: WorkCounters::default(),
            step: 0,
            time: 0.0,
            failed: None,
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
        if !self.cfg.walls.contains_ball(&self.cfg.jar, b.position - self.jar_position, b.radius) {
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
        if !(diameter_m.is_finite() && diameter_m > 0.0) {
            return Err(ConfigError::Invalid { what: "fill", key: "diameter_m", value: diameter_m, expected: "finite and > 0" });
        }
        if self.balls.len + count > N {
            return Err(ConfigError::BallCapacity { capacity: N });
        }
        self.cfg.check_time_step(0.5 * diameter_m)?;
        let jar = self.cfg.jar;
        let origin = self.jar_position;
        let gravity = self.cfg.gravity;
        fill::place_lattice(&jar, 0.5 * diameter_m, count, seed, gravity, |p| {
            self.add_ball(BallInit { position: origin + p, radius: 0.5 * diameter_m, ..BallInit::default() }).map(|_| ())
        })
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
    /// The error that stopped the world, if any.
    pub fn failure(&self) -> Option<StepError> {
        self.failed
    }

    fn refresh_stored(&mut self) {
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

    // ---------------------------------------------------------------- snapshot

    /// Visits the complete dynamic state in a fixed order: to save it, pass a visitor that
    /// records each value; to restore it into a world built from the same configuration, pass
    /// one that overwrites each value. The configuration and the laws are not part of it.
    ///
    /// Saving compacts the neighbour list to the open contacts and schedules a rebuild; the
    /// results do not depend on when the list is rebuilt (pairs are always evaluated in key
    /// order and only overlapping ones act), so a run continued from a snapshot is
    /// bit-identical to one that never stopped.
    pub fn visit_state(&mut self, v: &mut impl StateVisitor) -> Result<(), SnapshotError> {
        if self.failed.is_some() {
            return Err(SnapshotError::Failed);
        }
        v.u64(&mut self.step);
        v.f64(&mut self.time);
        let (mut phase, mut omega, mut set) = (self.jar.phase, self.jar.omega, self.jar.omega_setpoint);
        v.f64(&mut phase);
        v.f64(&mut omega);
        v.f64(&mut set);
        if !(phase.is_finite() && omega.is_finite() && set.is_finite()) {
            return Err(SnapshotError::Corrupt { what: "jar phase or speed" });
        }
        self.jar.restore(phase, omega, set);
        self.jar_position = self.jar.position();
        v.vec3(&mut self.jar_drift_velocity);
        v.vec3(&mut self.wall_spring_prev);
        v.f64(&mut self.elastic);
        v.f64(&mut self.r_max);
        v.f64(&mut self.skin);

        // Balls.
        let b = &mut self.balls;
        v.usize(&mut b.len);
        if b.len > N {
            let len = b.len;
            b.len = 0;
            return Err(SnapshotError::Capacity { what: "balls", len, capacity: N });
        }
        for i in 0..b.len {
            for a in [&mut b.position, &mut b.velocity, &mut b.angular_velocity] {
                v.f64(&mut a.x[i]);
                v.f64(&mut a.y[i]);
                v.f64(&mut a.z[i]);
            }
            v.f64(&mut b.radius[i]);
            v.f64(&mut b.mass[i]);
            v.f64(&mut b.inv_mass[i]);
            v.f64(&mut b.inertia[i]);
            v.f64(&mut b.inv_inertia[i]);
        }

        // Open ball–ball contacts: compact the table to them, in key order.
        let t = &mut self.pairs[self.current];
        let mut open = 0usize;
        for s in 0..t.len {
            if t.active[s] {
                t.key[open] = t.key[s];
                t.r_eff[open] = t.r_eff[s];
                t.m_eff[open] = t.m_eff[s];
                t.i_eff[open] = t.i_eff[s];
                t.history[open] = t.history[s];
                t.collision[open] = t.collision[s];
                t.active[open] = true;
                open += 1;
            }
        }
        t.len = open;
        v.usize(&mut t.len);
        if t.len > C {
            let len = t.len;
            t.len = 0;
            return Err(SnapshotError::Capacity { what: "contacts", len, capacity: C });
        }
        for s in 0..t.len {
            let mut k = t.key[s] as u64;
            v.u64(&mut k);
            let (i, j) = ((k >> 16) as usize, (k & 0xFFFF) as usize);
            if k > u32::MAX as u64 || i >= j || j >= self.balls.len {
                t.len = 0;
                return Err(SnapshotError::Corrupt { what: "contact key" });
            }
            t.key[s] = k as u32;
            t.active[s] = true;
            t.history[s].visit(v);
            t.collision[s].visit(v);
        }
        self.needs_rebuild = true;

        // Wall contacts.
        let w = &mut self.walls;
        for i in 0..self.balls.len {
            for slot in 0..3 {
                v.bool(&mut w.active[i][slot]);
                if w.active[i][slot] {
                    w.history[i][slot].visit(v);
                    w.collision[i][slot].visit(v);
                } else {
                    w.history[i][slot] = L::History::default();
                }
            }
        }

        // Ledger, statistics.
        self.ledger.step.visit(v);
        self.ledger.total.visit(v);
        self.ledger.start.visit(v);
        self.collisions.visit(v);
        let d = &mut self.drive;
        for x in [
            &mut d.energy,
            &mut d.torque_drive_z_dt,
            &mut d.omega_torque_drive_dt,
            &mut d.torque_eq24_z_dt,
            &mut d.omega_torque_eq24_dt,
            &mut d.angle,
            &mut d.time,
        ] {
            v.f64(x);
        }
        let p = &mut self.probe;
        v.vec3(&mut p.force_on_balls);
        v.f64(&mut p.drive_power);
        v.f64(&mut p.drive_torque_z);
        v.f64(&mut p.torque_eq24_z);
        let g = &mut self.grid;
        v.u64(&mut g.instants);
        for r in 0..crate::grid::GRID_Y {
            for c in 0..crate::grid::GRID_X {
                v.u64(&mut g.samples[r][c]);
                v.vec3(&mut g.sum_v[r][c]);
                v.f64(&mut g.sum_v2[r][c]);
            }
        }
        let k = &mut self.counters;
        for x in [&mut k.steps, &mut k.neighbour_rebuilds, &mut k.open_ball_ball, &mut k.open_ball_wall, &mut k.candidate_pairs] {
            v.u64(x);
        }
        // Check what a reader restored.
        let b = &self.balls;
        for i in 0..b.len {
            let ok = b.position.get(i).is_finite()
                && b.velocity.get(i).is_finite()
                && b.angular_velocity.get(i).is_finite()
                && b.radius[i] > 0.0
                && b.mass[i] > 0.0;
            if !ok {
                return Err(SnapshotError::Corrupt { what: "ball state" });
            }
        }
        self.build_position = self.balls.position;
        self.refresh_stored();
        Ok(())
    }

    // ---------------------------------------------------------------- the step

    /// Advances the world by one fixed step dt, in stages:
    ///
    /// 1. **drift** — x += v dt (semi-implicit Euler: the velocity of the previous kick);
    /// 2. **jar motion** — phase and speed through the ramp; the wall velocity is the jar's
    ///    displacement over the step / dt;
    /// 3. **detect** — rebuild the neighbour list if a ball moved more than skin/2 since the
    ///    last build;
    /// 4. **match contact history** — history is carried by the list entries and the wall
    ///    slots; merged across rebuilds;
    /// 5. **contact laws + ledger** — every overlapping pair and wall: forces, torques, stored
    ///    energy, slip and spring terms; contacts that separated end their collision;
    /// 6. **kick** — v += F/m dt, ω += τ/I dt, with gravity;
    /// 7. **counters** — dissipation at mid-step velocities, jar work, drive power and torque,
    ///    grid samples, time.
    ///
    /// Never panics. A non-finite state, a full contact table or a ball through a wall returns
    /// an error naming the ball and step, and the world refuses to go on.
    pub fn step(&mut self) -> Result<(), StepError> {
        if let Some(_) = self.failed {
            return Err(StepError::Poisoned);
        }
        let r = self.step_inner();
        if let Err(e) = r {
            self.failed = Some(e);
        }
        r
    }

    /// Runs `n` steps, stopping at the first error.
    pub fn run(&mut self, n: u64) -> Result<(), StepError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    fn step_inner(&mut self) -> Result<(), StepError> {
        let dt = self.cfg.dt;
        let n = self.balls.len;
        let step_no = self.step + 1;

        // 1. drift (forces and torques cleared for stage 5 on the way)
        let half_skin = 0.5 * self.skin;
        let moved_far = self.drift(dt, half_skin * half_skin);

        // 2. jar motion
        let jar_step = self.jar.advance(dt);
        self.jar_position = self.jar.position();
        let u = jar_step * (1.0 / dt);
        self.jar_drift_velocity = u;

        // 3–4. detect, history
        let mut flows = Flows::default();
        if self.needs_rebuild || moved_far {
            self.rebuild(step_no, &mut flows.ball_ball)?;
        }

        // 5. contact laws
        let mut elastic = 0.0;
        let mut wall_spring = Vec3::ZERO;
        let mut wall_damp = Vec3::ZERO;
        let mut torque_eq24 = 0.0;
        self.n_active_pairs = 0;
        self.ball_ball_contacts(step_no, &mut flows.ball_ball, &mut elastic);
        self.ball_wall_contacts(step_no, &mut flows.ball_wall, &mut elastic, &mut wall_spring, &mut wall_damp, &mut torque_eq24)?;

        // Body forces: air drag, relative to the air that moves with the jar.
        if self.cfg.drag.is_on() {
            self.apply_drag(u);
        }

        // 6. kick (gravity included)
        if !self.kick(dt) {
            let b = &self.balls;
            let bad = (0..n)
                .find(|&i| {
                    !(b.position.get(i).is_finite() && b.velocity.get(i).is_finite() && b.angular_velocity.get(i).is_finite())
                })
                .unwrap_or(0);
            return Err(StepError::NonFinite { ball: bad, step: step_no });
        }

        // 7. counters: dissipation at mid-step velocities, jar work, drive
        self.ledger_pass(&mut flows, u);
        flows.jar_work += ((self.wall_spring_prev + wall_spring) * 0.5 + wall_damp).dot(jar_step);
        self.wall_spring_prev = wall_spring;
        self.elastic = elastic;
        self.ledger.step = flows;
        self.ledger.total.add(&flows);

        let f_total = wall_spring + wall_damp;
        let v_jar = self.jar.velocity();
        let lever = self.jar_position - self.jar.orbit_centre;
        let t_drive = lever.cross(f_total).z;
        let omega = self.jar.omega;
        let power = f_total.dot(v_jar);
        self.probe = JarProbe { force_on_balls: f_total, drive_power: power, drive_torque_z: t_drive, torque_eq24_z: torque_eq24 };
        let d = &mut self.drive;
        d.energy += power * dt;
        d.torque_drive_z_dt += t_drive * dt;
        d.omega_torque_drive_dt += omega * t_drive * dt;
        d.torque_eq24_z_dt += torque_eq24 * dt;
        d.omega_torque_eq24_dt += omega * torque_eq24 * dt;
        d.angle += omega * dt;
        d.time += dt;

        self.step = step_no;
        self.time = step_no as f64 * dt;
        self.collisions.time += dt;
        self.counters.steps += 1;
        if self.cfg.grid_every > 0 && step_no % self.cfg.grid_every as u64 == 0 {
            self.sample_grid();
        }
        Ok(())
    }

    /// Drift x += v dt of every ball, and zeroes its force and torque for the contact stage.
    /// Returns whether a ball is now farther than √`limit2` from where the neighbour list was
    /// built (or the distance is not a number).
    #[inline(always)]
    fn drift(&mut self, dt: f64, limit2: f64) -> bool {
        let n = self.balls.len;
        let b = &mut self.balls;
        let (px, py, pz) = (&mut b.position.x[..n], &mut b.position.y[..n], &mut b.position.z[..n]);
        let (vx, vy, vz) = (&b.velocity.x[..n], &b.velocity.y[..n], &b.velocity.z[..n]);
        let bp = &self.build_position;
        let (bx, by, bz) = (&bp.x[..n], &bp.y[..n], &bp.z[..n]);
        let (fx, fy, fz) = (&mut b.force.x[..n], &mut b.force.y[..n], &mut b.force.z[..n]);
        let (tx, ty, tz) = (&mut b.torque.x[..n], &mut b.torque.y[..n], &mut b.torque.z[..n]);
        let mut far = false;
        for i in 0..n {
            px[i] += vx[i] * dt;
            py[i] += vy[i] * dt;
            pz[i] += vz[i] * dt;
            let (dx, dy, dz) = (px[i] - bx[i], py[i] - by[i], pz[i] - bz[i]);
            far |= !(dx * dx + dy * dy + dz * dz <= limit2);
            fx[i] = 0.0;
            fy[i] = 0.0;
            fz[i] = 0.0;
            tx[i] = 0.0;
            ty[i] = 0.0;
            tz[i] = 0.0;
        }
        far
    }

    /// Kick v += (F + m g)/m dt, ω += τ/I dt of every ball (gravity added to the force), keeping
    /// the mid-step velocities for the ledger. Returns whether every position and velocity is
    /// finite.
    #[inline(always)]
    fn kick(&mut self, dt: f64) -> bool {
        let n = self.balls.len;
        let g = self.cfg.gravity;
        let b = &mut self.balls;
        let (px, py, pz) = (&b.position.x[..n], &b.position.y[..n], &b.position.z[..n]);
        let (vx, vy, vz) = (&mut b.velocity.x[..n], &mut b.velocity.y[..n], &mut b.velocity.z[..n]);
        let av = &mut b.angular_velocity;
        let (wx, wy, wz) = (&mut av.x[..n], &mut av.y[..n], &mut av.z[..n]);
        let (fx, fy, fz) = (&mut b.force.x[..n], &mut b.force.y[..n], &mut b.force.z[..n]);
        let (tx, ty, tz) = (&b.torque.x[..n], &b.torque.y[..n], &b.torque.z[..n]);
        let (mass, inv_mass, inv_inertia) = (&b.mass[..n], &b.inv_mass[..n], &b.inv_inertia[..n]);
        let mv = &mut self.mid_velocity;
        let (mvx, mvy, mvz) = (&mut mv.x[..n], &mut mv.y[..n], &mut mv.z[..n]);
        let mw = &mut self.mid_angular_velocity;
        let (mwx, mwy, mwz) = (&mut mw.x[..n], &mut mw.y[..n], &mut mw.z[..n]);
        let mut finite = true;
        for i in 0..n {
            let m = mass[i];
            fx[i] += m * g.x;
            fy[i] += m * g.y;
            fz[i] += m * g.z;
            let im = inv_mass[i] * dt;
            let (dvx, dvy, dvz) = (fx[i] * im, fy[i] * im, fz[i] * im);
            mvx[i] = vx[i] + 0.5 * dvx;
            mvy[i] = vy[i] + 0.5 * dvy;
            mvz[i] = vz[i] + 0.5 * dvz;
            vx[i] += dvx;
            vy[i] += dvy;
            vz[i] += dvz;
            let ii = inv_inertia[i] * dt;
            let (dwx, dwy, dwz) = (tx[i] * ii, ty[i] * ii, tz[i] * ii);
            mwx[i] = wx[i] + 0.5 * dwx;
            mwy[i] = wy[i] + 0.5 * dwy;
            mwz[i] = wz[i] + 0.5 * dwz;
            wx[i] += dwx;
            wy[i] += dwy;
            wz[i] += dwz;
            // One sum per ball: infinite or NaN when any term is (or, harmlessly, on overflow).
            let sum = (px[i] + py[i] + pz[i]) + (vx[i] + vy[i] + vz[i]) + (wx[i] + wy[i] + wz[i]);
            finite &= sum.is_finite();
        }
        finite
    }

    fn rebuild(&mut self, step_no: u64, ch: &mut Channels) -> Result<(), StepError> {
        let n = self.balls.len;
        detect::sort_by_x(&mut self.order[..n], &self.balls.position.x);
        let (old, new) = if self.current == 0 {
            let (a, b) = self.pairs.split_at_mut(1);
            (&a[0], &mut b[0])
        } else {
            let (a, b) = self.pairs.split_at_mut(1);
            (&b[0], &mut a[0])
        };
        if let Err(needed) = detect::build_pairs(&self.balls, &self.order[..n], self.skin, self.r_max, new) {
            return Err(StepError::ContactCapacity { needed, capacity: C, step: step_no });
        }
        let laws = &self.laws;
        let stats = &mut self.collisions.ball_ball;
        let mut lost_spring = 0.0;
        detect::merge_history(old, new, |a| {
            // Cannot happen while the skin rule holds; end the collision rather than drop it.
            lost_spring += laws.ball_ball.separate(&old.history[a]).spring_term;
            stats.record(&old.collision[a], step_no);
        });
        ch.spring_term += lost_spring;
        self.current = 1 - self.current;
        self.build_position = self.balls.position;
        self.needs_rebuild = false;
        self.counters.neighbour_rebuilds += 1;
        self.counters.candidate_pairs = self.pairs[self.current].len as u64;
        Ok(())
    }

    #[inline(always)]
    fn ball_ball_contacts(&mut self, step_no: u64, ch: &mut Channels, elastic: &mut f64) {
        let dt = self.cfg.dt;
        let inv_dt = 1.0 / dt;
        let law = &self.laws.ball_ball;
        let b = &mut self.balls;
        let t = &mut self.pairs[self.current];
        let mut open = 0u64;
        // Narrow phase: which candidate pairs overlap (a tight loop), ending the collisions of
        // those that separated.
        let mut n_touch = 0usize;
        for s in 0..t.len {
            let k = t.key[s];
            let (i, j) = (key_i(k), key_j(k));
            let dx = b.position.x[i] - b.position.x[j];
            let dy = b.position.y[i] - b.position.y[j];
            let dz = b.position.z[i] - b.position.z[j];
            let r2 = dx * dx + dy * dy + dz * dz;
            let rsum = b.radius[i] + b.radius[j];
            if r2 < rsum * rsum {
                self.active_pairs[n_touch] = s as u32;
                n_touch += 1;
            } else if t.active[s] {
                t.active[s] = false;
                ch.spring_term += law.separate(&t.history[s]).spring_term;
                self.collisions.ball_ball.record(&t.collision[s], step_no);
                t.history[s] = L::History::default();
            }
        }
        self.n_active_pairs = n_touch;
        // Contact laws over the overlapping pairs, in key order.
        for a in 0..n_touch {
            let s = self.active_pairs[a] as usize;
            let k = t.key[s];
            let (i, j) = (key_i(k), key_j(k));
            let dx = b.position.x[i] - b.position.x[j];
            let dy = b.position.y[i] - b.position.y[j];
            let dz = b.position.z[i] - b.position.z[j];
            let r2 = dx * dx + dy * dy + dz * dz;
            let (ri, rj) = (b.radius[i], b.radius[j]);
            let rsum = ri + rj;
            let r = sqrt(r2);
            let nrm = Vec3::new(dx, dy, dz) * (1.0 / r);
            let delta = rsum - r;
            let wi = b.angular_velocity.get(i);
            let wj = b.angular_velocity.get(j);
            let v_rel = b.velocity.get(i) - b.velocity.get(j) - (wi * ri + wj * rj).cross(nrm);
            let v_n = v_rel.dot(nrm);
            let kin = Kinematics {
                delta_n: delta,
                normal: nrm,
                v_n,
                v_t: v_rel - nrm * v_n,
                omega_rel: wi - wj,
                r_eff: t.r_eff[s],
                m_eff: t.m_eff[s],
                lever_i: ri,
                lever_j: rj,
                inertia_eff: t.i_eff[s],
                dt,
                inv_dt,
            };
            if !t.active[s] {
                t.active[s] = true;
                t.history[s] = L::History::default();
                t.collision[s] = CollisionAccumulator { start_step: step_no, ..CollisionAccumulator::default() };
            }
            let out = law.evaluate(&mut t.history[s], &kin);
            let f = nrm * out.f_normal() + out.tangential.force;
            b.force.add(i, f);
            b.force.sub(j, f);
            let arm = nrm.cross(out.tangential.force);
            b.torque.add(i, arm * (-ri) + out.rolling.torque_i);
            b.torque.add(j, arm * (-rj) + out.rolling.torque_j);
            *elastic += out.stored();
            ch.sliding += out.tangential.slip;
            ch.spring_term += out.tangential.spring_term;
            t.collision[s].sliding += out.tangential.slip;
            self.pair_scratch[a] = scratch_of(&out, nrm, ri, rj);
            open += 1;
        }
        self.counters.open_ball_ball = open;
    }

    #[inline(always)]
    fn ball_wall_contacts(
        &mut self,
        step_no: u64,
        ch: &mut Channels,
        elastic: &mut f64,
        wall_spring: &mut Vec3,
        wall_damp: &mut Vec3,
        torque_eq24: &mut f64,
    ) -> Result<(), StepError> {
        let dt = self.cfg.dt;
        let inv_dt = 1.0 / dt;
        let law = &self.laws.ball_wall;
        let jar = self.cfg.jar;
        let shape = self.cfg.walls;
        let x_jar = self.jar_position;
        let u = self.jar_drift_velocity;
        let centre = self.jar.orbit_centre;
        let b = &mut self.balls;
        let w = &mut self.walls;
        let mut open = 0u64;
        for i in 0..b.len {
            let x = b.position.get(i);
            let p = x - x_jar;
            let ri = b.radius[i];
            let was_open = w.active[i][0] | w.active[i][1] | w.active[i][2];
            if !was_open && shape.surely_clear(&jar, p, ri) {
                continue;
            }
            for (slot, &wall) in Wall::ALL.iter().enumerate() {
                let touching = shape.touching(&jar, wall, p, ri);
                let Some((dist, nrm)) = touching else {
                    if w.active[i][slot] {
                        w.active[i][slot] = false;
                        ch.spring_term += law.separate(&w.history[i][slot]).spring_term;
                        self.collisions.ball_wall.record(&w.collision[i][slot], step_no);
                        w.history[i][slot] = L::History::default();
                    }
                    continue;
                };
                let delta = ri - dist;
                if !(delta < ri) {
                    return Err(StepError::Escaped { ball: i, step: step_no });
                }
                let wi = b.angular_velocity.get(i);
                let v_rel = b.velocity.get(i) - u - (wi * ri).cross(nrm);
                let v_n = v_rel.dot(nrm);
                let kin = Kinematics {
                    delta_n: delta,
                    normal: nrm,
                    v_n,
                    v_t: v_rel - nrm * v_n,
                    omega_rel: wi,
                    r_eff: ri,
                    m_eff: b.mass[i],
                    lever_i: ri,
                    lever_j: 0.0,
                    inertia_eff: b.inertia[i],
                    dt,
                    inv_dt,
                };
                if !w.active[i][slot] {
                    w.active[i][slot] = true;
                    w.history[i][slot] = L::History::default();
                    w.collision[i][slot] = CollisionAccumulator { start_step: step_no, ..CollisionAccumulator::default() };
                }
                let out = law.evaluate(&mut w.history[i][slot], &kin);
                let f = nrm * out.f_normal() + out.tangential.force;
                b.force.add(i, f);
                let arm = nrm.cross(out.tangential.force);
                b.torque.add(i, arm * (-ri) + out.rolling.torque_i);
                let damp = nrm * out.normal.f_damping + out.tangential.damping;
                *wall_damp += damp;
                *wall_spring += f - damp;
                // Eq. (24): ball force on the jar (−f) at the contact point, about the orbit centre.
                let contact = x - nrm * ri;
                *torque_eq24 += (contact - centre).cross(-f).z;
                *elastic += out.stored();
                ch.sliding += out.tangential.slip;
                ch.spring_term += out.tangential.spring_term;
                w.collision[i][slot].sliding += out.tangential.slip;
                let k = open as usize;
                self.wall_open.as_flattened_mut()[k] = ((i as u32) << 2) | slot as u32;
                self.wall_scratch.as_flattened_mut()[k] = scratch_of(&out, nrm, ri, 0.0);
                open += 1;
            }
        }
        self.n_wall_open = open as usize;
        self.counters.open_ball_wall = open;
        Ok(())
    }

    /// Books the dissipative channels with mid-step velocities v̄ = v_after − ½ Δv_kick.
    fn ledger_pass(&mut self, flows: &mut Flows, u: Vec3) {
        let dt = self.cfg.dt;
        let b = &self.balls;
        let (mv, mw) = (&self.mid_velocity, &self.mid_angular_velocity);
        let mid_v = |i: usize| mv.get(i);
        let mid_w = |i: usize| mw.get(i);
        if self.cfg.drag.is_on() {
            for i in 0..b.len {
                let f = self.drag_force.get(i);
                flows.drag -= f.dot(mid_v(i) - u) * dt;
                flows.jar_work += f.dot(u) * dt;
            }
        }
        let t = &mut self.pairs[self.current];
        for a in 0..self.n_active_pairs {
            let s = self.active_pairs[a] as usize;
            let k = t.key[s];
            let (i, j) = (key_i(k), key_j(k));
            let sc = &self.pair_scratch[a];
            let (wi, wj) = (mid_w(i), mid_w(j));
            let v_rel = mid_v(i) - mid_v(j) - (wi * sc.lever_i + wj * sc.lever_j).cross(sc.normal);
            let e = dissipation(sc, v_rel, wi, wj, dt);
            book(&mut flows.ball_ball, &mut t.collision[s], e);
        }
        let w = &mut self.walls;
        let keys = &self.wall_open.as_flattened()[..self.n_wall_open];
        let scratch = &self.wall_scratch.as_flattened()[..self.n_wall_open];
        for (&key, sc) in keys.iter().zip(scratch) {
            let (i, slot) = ((key >> 2) as usize, (key & 3) as usize);
            let wi = mid_w(i);
            let v_rel = mid_v(i) - u - (wi * sc.lever_i).cross(sc.normal);
            let e = dissipation(sc, v_rel, wi, Vec3::ZERO, dt);
            book(&mut flows.ball_wall, &mut w.collision[i][slot], e);
        }
    }

    fn apply_drag(&mut self, u: Vec3) {
        let d = self.cfg.drag;
        let b = &mut self.balls;
        for i in 0..b.len {
            let r = b.radius[i];
            let w = b.velocity.get(i) - u;
            let c = 6.0 * PI * d.air_viscosity_pa_s * r + 0.5 * d.air_density_kg_m3 * d.drag_coefficient * PI * r * r * w.norm();
            let f = w * (-c);
            self.drag_force.set(i, f);
            b.force.add(i, f);
        }
    }

    fn sample_grid(&mut self) {
        let x_jar = self.jar_position;
        let v_jar = self.jar.velocity();
        let b = &self.balls;
        self.grid.instants += 1;
        for i in 0..b.len {
            self.grid.record(b.position.get(i) - x_jar, b.velocity.get(i) - v_jar);
        }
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
            for slot in 0..3 {
                if self.walls.active[i][slot] {
                    c.ball_wall.record(&self.walls.collision[i][slot], self.step);
                }
            }
        }
        c
    }
}

#[inline(always)]
fn scratch_of(out: &ContactOutput, normal: Vec3, lever_i: f64, lever_j: f64) -> Scratch {
    Scratch {
        normal,
        lever_i,
        lever_j,
        f_damp_n: out.normal.f_damping,
        f_damp_t: out.tangential.damping,
        torque_i: out.rolling.torque_i,
        torque_j: out.rolling.torque_j,
    }
}

/// (normal damping, tangential damping, rolling) energy of one contact over the step [J].
#[inline(always)]
fn dissipation(sc: &Scratch, v_rel_mid: Vec3, wi_mid: Vec3, wj_mid: Vec3, dt: f64) -> (f64, f64, f64) {
    let v_n = v_rel_mid.dot(sc.normal);
    let v_t = v_rel_mid - sc.normal * v_n;
    let e_n = -sc.f_damp_n * v_n * dt;
    let e_t = -sc.f_damp_t.dot(v_t) * dt;
    let e_r = -(sc.torque_i.dot(wi_mid) + sc.torque_j.dot(wj_mid)) * dt;
    (e_n, e_t, e_r)
}

#[inline(always)]
fn book(ch: &mut Channels, acc: &mut CollisionAccumulator, (e_n, e_t, e_r): (f64, f64, f64)) {
    ch.normal_damping += e_n;
    ch.tangential_damping += e_t;
    ch.rolling += e_r;
    acc.normal_damping += e_n;
    acc.tangential_damping += e_t;
    acc.rolling += e_r;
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
