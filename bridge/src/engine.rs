//! The kernel as the bridge drives it: the world built from a [`Scenario`], the settle reset,
//! the rolling dissipation window, and rpm commands applied at step boundaries.
//!
//! The bridge, `--replay` and the tests all step through [`Engine`], so a run and its replay
//! execute the same sequence of kernel calls and agree bit for bit.

use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

use millstone_kernel::fill::ball_count_for_fill;
use millstone_kernel::mesh::{HistoryCarry, MeshError, MeshWall, paper, stadium, HOST_GRID_CELLS, HOST_GRID_REFS};
use millstone_kernel::{CommandError, ConfigError as KernelConfigError, HertzMindlin, Stadium, StepError, World, WorldConfig};
use millstone_msgs::shm::{BALL_CAPACITY, BallFrame, DissipationWindow, JarState};

use crate::config::{BridgeConfig, MAX_FACETS};

/// Ball capacity of the bridge's world (= the ball frame's capacity).
pub const N_BALLS: usize = BALL_CAPACITY;
/// Candidate-pair capacity.
pub const N_PAIRS: usize = 8192;
/// The world the bridge runs. Megabytes large: build it on a big stack (see [`STACK_BYTES`]).
pub type MillWorld = World<N_BALLS, N_PAIRS, HertzMindlin>;
/// Stack size of a thread that builds a [`MillWorld`].
pub const STACK_BYTES: usize = 256 << 20;

/// Cumulative statistics at one step, since the last statistics reset.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    pub step: u64,
    pub time_s: f64,
    pub count_bb: u64,
    pub count_bw: u64,
    pub sum_normal: f64,
    pub sum_tangential: f64,
    pub normal_damping: f64,
    pub tangential_damping: f64,
    pub sliding: f64,
    pub rolling: f64,
    pub cohesion: f64,
    pub drag: f64,
    pub drive_energy: f64,
    /// Instantaneous granular temperature [m²/s²].
    pub theta: f64,
}

impl Sample {
    pub fn of(w: &mut MillWorld) -> Sample {
        let c = *w.collisions();
        let t = w.ledger().total;
        let drive = w.drive().energy;
        Sample {
            step: w.step_count(),
            time_s: w.time(),
            count_bb: c.ball_ball.count,
            count_bw: c.ball_wall.count,
            sum_normal: c.ball_ball.sum_normal + c.ball_wall.sum_normal,
            sum_tangential: c.ball_ball.sum_tangential + c.ball_wall.sum_tangential,
            normal_damping: t.ball_ball.normal_damping + t.ball_wall.normal_damping,
            tangential_damping: t.ball_ball.tangential_damping + t.ball_wall.tangential_damping,
            sliding: t.ball_ball.sliding + t.ball_wall.sliding,
            rolling: t.ball_ball.rolling + t.ball_wall.rolling,
            cohesion: t.ball_ball.cohesion + t.ball_wall.cohesion,
            drag: t.drag,
            drive_energy: drive,
            theta: granular_temperature(w),
        }
    }
}

/// θ = (⟨|V|²⟩ − |⟨V⟩|²)/3 of the ball velocities relative to the jar [m²/s²].
pub fn granular_temperature(w: &MillWorld) -> f64 {
    let b = w.balls();
    let n = b.len;
    if n == 0 {
        return 0.0;
    }
    let vj = w.jar_velocity();
    let (mut sx, mut sy, mut sz, mut s2) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let (vx, vy, vz) = (b.velocity.x[i] - vj.x, b.velocity.y[i] - vj.y, b.velocity.z[i] - vj.z);
        sx += vx;
        sy += vy;
        sz += vz;
        s2 += vx * vx + vy * vy + vz * vz;
    }
    let inv = 1.0 / n as f64;
    let (mx, my, mz) = (sx * inv, sy * inv, sz * inv);
    ((s2 * inv - (mx * mx + my * my + mz * mz)) / 3.0).max(0.0)
}

/// The dissipation window between two samples; `theta_mean` is the mean θ of the samples in
/// (a, b].
pub fn window_between(a: &Sample, b: &Sample, theta_mean: f64, rpm: f64, rpm_setpoint: f64) -> DissipationWindow {
    let dt = b.time_s - a.time_s;
    let inv = if dt > 0.0 { 1.0 / dt } else { 0.0 };
    let bb = b.count_bb - a.count_bb;
    let bw = b.count_bw - a.count_bw;
    let n = bb + bw;
    let e_n = b.sum_normal - a.sum_normal;
    let e_t = b.sum_tangential - a.sum_tangential;
    let per = |e: f64| if n > 0 { e / n as f64 } else { 0.0 };
    let p = |x: f64, y: f64| (y - x) * inv;
    let p_nd = p(a.normal_damping, b.normal_damping);
    let p_td = p(a.tangential_damping, b.tangential_damping);
    let p_sl = p(a.sliding, b.sliding);
    let p_ro = p(a.rolling, b.rolling);
    let p_co = p(a.cohesion, b.cohesion);
    let p_dr = p(a.drag, b.drag);
    DissipationWindow {
        step_start: a.step,
        step_end: b.step,
        collisions_ball_ball: bb,
        collisions_ball_wall: bw,
        time_start_s: a.time_s,
        time_end_s: b.time_s,
        mean_e_n_j: per(e_n),
        mean_e_t_j: per(e_t),
        p_n_w: e_n * inv,
        p_t_w: e_t * inv,
        collision_frequency_hz: n as f64 * inv,
        drive_power_w: p(a.drive_energy, b.drive_energy),
        p_normal_damping_w: p_nd,
        p_tangential_damping_w: p_td,
        p_sliding_w: p_sl,
        p_rolling_w: p_ro,
        p_cohesion_w: p_co,
        p_drag_w: p_dr,
        p_dissipated_w: p_nd + p_td + p_sl + p_ro + p_co + p_dr,
        granular_temperature_m2_s2: theta_mean,
        rpm,
        rpm_setpoint,
    }
}

/// A ring of the last `samples_per_window + 1` samples. A `VecDeque` rather than a
/// `heapless::Deque`: its bound is the configuration's (up to 1 001 samples), known at run time.
#[derive(Clone, Debug)]
pub struct WindowRing {
    samples: std::collections::VecDeque<Sample>,
    capacity: usize,
}

impl WindowRing {
    pub fn new(samples_per_window: u32) -> Self {
        WindowRing { samples: Default::default(), capacity: samples_per_window as usize + 1 }
    }
    pub fn clear(&mut self) {
        self.samples.clear();
    }
    pub fn push(&mut self, s: Sample) {
        if self.samples.len() == self.capacity {
            self.samples.pop_front();
        }
        self.samples.push_back(s);
    }
    /// The window from the oldest to the newest sample (`None` with fewer than two).
    pub fn window(&self, rpm: f64, rpm_setpoint: f64) -> Option<DissipationWindow> {
        let (a, b) = (self.samples.front()?, self.samples.back()?);
        if self.samples.len() < 2 {
            return None;
        }
        let k = self.samples.len() - 1;
        let theta = self.samples.iter().skip(1).map(|s| s.theta).sum::<f64>() / k as f64;
        Some(window_between(a, b, theta, rpm, rpm_setpoint))
    }
}

/// Why an engine could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error("scenario: {0}")]
    Kernel(#[from] KernelConfigError),
    #[error("scenario: {count} balls do not fit the bridge's world (capacity {capacity})")]
    TooManyBalls { count: usize, capacity: usize },
    #[error("scenario: the paper's jar of {facets} facets per semicircle for balls of {diameter_m} m: {source}")]
    Mesh { facets: usize, diameter_m: f64, source: MeshError },
}

/// The bridge's mesh wall: the paper's jar, up to [`MAX_FACETS`] facets per semicircle, on the
/// kernel's host grid capacities (as the lab's mesh wall).
pub type PaperJar = MeshWall<{ paper::triangles(MAX_FACETS) }, HOST_GRID_CELLS, HOST_GRID_REFS>;
/// The paper's jar for this stadium, facet count and balls: built and indexed once
/// per process for each (facets, diameter, stadium) and kept (the world holds it as
/// `&'static`). The grid reaches R (1 + [`paper::LIST_REACH`]), as the lab's paper jar.
fn paper_jar(jar: &Stadium, facets: usize, diameter_m: f64) -> Result<&'static PaperJar, BuildError> {
    type Key = (usize, u64, [u64; 3]);
    static CACHE: OnceLock<Mutex<HashMap<Key, &'static PaperJar>>> = OnceLock::new();
    let key = (facets, diameter_m.to_bits(), [jar.straight_length_m.to_bits(), jar.end_radius_m.to_bits(), jar.depth_m.to_bits()]);
    let cache = CACHE.get_or_init(Default::default);
    if let Some(m) = cache.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        return Ok(m);
    }
    let bad = |source| BuildError::Mesh { facets, diameter_m, source };
    let opts = paper::options(paper::reach(diameter_m));
    let tri = stadium(jar, facets, &opts).map_err(bad)?;
    let wall = Box::new(MeshWall::from_mesh(tri, &opts).map_err(bad)?);
    wall.check_ball(0.5 * diameter_m).map_err(bad)?;
    let wall: &'static PaperJar = Box::leak(wall);
    cache.lock().unwrap_or_else(|e| e.into_inner()).insert(key, wall);
    Ok(wall)
}

/// The kernel plus what the bridge keeps beside it.
pub struct Engine {
    pub world: Box<MillWorld>,
    /// Step after which the statistics were reset (0 when `settle_s` is 0).
    pub settle_steps: u64,
    sample_every: u64,
    ring: WindowRing,
    latest: Option<DissipationWindow>,
    /// Steps since the last statistics reset, at the latest sample.
    base_step: u64,
    /// Wall time spent in the window samples and the settle reset [s].
    sample_time_s: f64,
}

/// The number of balls a configuration asks for (`ball_count`, or Table 4's rule for
/// `fill_ratio`).
pub fn ball_count(cfg: &BridgeConfig) -> usize {
    let s = &cfg.scenario;
    match (s.ball_count, s.fill_ratio) {
        (Some(n), _) => n,
        (None, Some(f)) => ball_count_for_fill(f, WorldConfig::default().jar.volume(), s.ball_diameter_m),
        (None, None) => 0,
    }
}

impl Engine {
    /// Builds and fills the world and sets the initial rpm. Call on a thread with a stack of
    /// at least [`STACK_BYTES`].
    pub fn new(cfg: &BridgeConfig) -> Result<Engine, BuildError> {
        let s = &cfg.scenario;
        let wc = WorldConfig { dt: s.dt_s, ..WorldConfig::default() };
        let laws = wc.paper_laws(s.coefficients.coefficients())?;
        let count = ball_count(cfg);
        if count > N_BALLS {
            return Err(BuildError::TooManyBalls { count, capacity: N_BALLS });
        }
        let mut world: Box<MillWorld> = Box::new(World::new(wc, laws)?);
        match s.paper_facets() {
            None => world.fill(count, s.ball_diameter_m, s.seed)?,
            Some(facets) => {
                // The paper's jar: its facets as the wall, history carried across a facet's
                // triangles, the lattice inside the facets (as the lab's `[jar] shape = "paper"`).
                world.set_mesh(paper_jar(&wc.jar, facets, s.ball_diameter_m)?, HistoryCarry::WithinPatch)?;
                world.fill_within(&paper::fill_stadium(&wc.jar, facets), count, s.ball_diameter_m, s.seed)?;
            }
        }
        world.set_rpm(s.rpm).map_err(|_| KernelConfigError::Invalid {
            what: "scenario",
            key: "rpm",
            value: s.rpm,
            expected: "in [0, max_rpm]",
        })?;
        let settle_steps = (s.settle_s / s.dt_s).round() as u64;
        let mut ring = WindowRing::new(cfg.dissipation.samples_per_window);
        ring.push(Sample::of(&mut world));
        Ok(Engine { world, settle_steps, sample_every: cfg.sample_every_steps(), ring, latest: None, base_step: 0, sample_time_s: 0.0 })
    }

    /// Sets the rpm setpoint at this step boundary (the kernel's ramp takes it from here).
    pub fn set_rpm(&mut self, rpm: f64) -> Result<(), CommandError> {
        self.world.set_rpm(rpm)
    }

    /// One kernel step, then the settle reset and the window sample when due. Returns the new
    /// dissipation window when one was completed by this step.
    pub fn step(&mut self) -> Result<Option<DissipationWindow>, StepError> {
        self.world.step()?;
        let step = self.world.step_count();
        if self.settle_steps > 0 && step == self.settle_steps {
            let t = std::time::Instant::now();
            self.world.reset_statistics();
            self.ring.clear();
            self.ring.push(Sample::of(&mut self.world));
            self.base_step = step;
            self.latest = None;
            self.sample_time_s += t.elapsed().as_secs_f64();
            return Ok(None);
        }
        if (step - self.base_step).is_multiple_of(self.sample_every) {
            let t = std::time::Instant::now();
            self.ring.push(Sample::of(&mut self.world));
            let (rpm, set) = self.rpm();
            self.latest = self.ring.window(rpm, set);
            self.sample_time_s += t.elapsed().as_secs_f64();
            return Ok(self.latest);
        }
        Ok(None)
    }

    /// Wall time spent so far in the window samples and the settle reset [s] (timed around
    /// each, not per step).
    pub fn sample_time_s(&self) -> f64 {
        self.sample_time_s
    }

    /// The latest completed dissipation window.
    pub fn latest_window(&self) -> Option<DissipationWindow> {
        self.latest
    }

    /// (actual, setpoint) jar speed [rpm].
    pub fn rpm(&self) -> (f64, f64) {
        let j = self.world.jar();
        (millstone_kernel::rad_s_to_rpm(j.omega), millstone_kernel::rad_s_to_rpm(j.omega_setpoint))
    }

    /// The jar state (pacing fields zero; the caller fills them).
    pub fn jar_state(&self) -> JarState {
        let w = &self.world;
        let j = w.jar();
        let p = w.jar_position();
        let v = w.jar_velocity();
        JarState {
            step: w.step_count(),
            ball_count: w.balls().len as u64,
            time_s: w.time(),
            dt_s: w.dt(),
            position: [p.x, p.y, p.z],
            velocity: [v.x, v.y, v.z],
            phase_rad: j.phase,
            omega_rad_s: j.omega,
            omega_setpoint_rad_s: j.omega_setpoint,
            wall_time_s: 0.0,
            real_time_factor: 0.0,
            lag_s: 0.0,
        }
    }

    /// Writes the complete ball state into a frame (e.g. one loaned in shared memory).
    pub fn write_frame(&self, f: &mut BallFrame) {
        let w = &self.world;
        let b = w.balls();
        let j = w.jar();
        let p = w.jar_position();
        f.step = w.step_count();
        f.count = b.len as u64;
        f.state_hash = w.state_hash();
        f.time_s = w.time();
        f.jar_phase_rad = j.phase;
        f.jar_omega_rad_s = j.omega;
        f.jar_omega_setpoint_rad_s = j.omega_setpoint;
        f.jar_position = [p.x, p.y, p.z];
        for i in 0..b.len {
            f.radius[i] = b.radius[i];
            f.position[i] = [b.position.x[i], b.position.y[i], b.position.z[i]];
            f.velocity[i] = [b.velocity.x[i], b.velocity.y[i], b.velocity.z[i]];
            f.angular_velocity[i] = [b.angular_velocity.x[i], b.angular_velocity.y[i], b.angular_velocity.z[i]];
        }
    }
}

/// Runs `f` on a fresh thread with a stack big enough for a [`MillWorld`] and returns its
/// result (panics propagate).
pub fn on_big_stack<T: Send + 'static>(name: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .name(name.into())
        .stack_size(STACK_BYTES)
        .spawn(f)
        .expect("spawn thread")
        .join()
        .unwrap_or_else(|p| std::panic::resume_unwind(p))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::path::Path;

    pub(crate) fn small_config(extra: &str) -> BridgeConfig {
        let text = format!(
            "[scenario]\nball_diameter_m = 0.01\nball_count = 8\ncoefficients = \"calibrated\"\nrpm = 900\nsettle_s = 0.002\n\
             [dissipation]\nwindow_s = 0.002\nsamples_per_window = 4\n{extra}"
        );
        BridgeConfig::parse(&text, Path::new("test.toml")).unwrap()
    }

    #[test]
    fn windows_are_differences_of_cumulative_statistics() {
        on_big_stack("t", || {
            let cfg = small_config("");
            let mut e = Engine::new(&cfg).unwrap();
            assert_eq!(e.world.balls().len, 8);
            let every = cfg.sample_every_steps();
            let mut windows = Vec::new();
            for _ in 0..(e.settle_steps + 12 * every) {
                if let Some(w) = e.step().unwrap() {
                    windows.push(w);
                }
            }
            assert!(windows.len() >= 10, "{}", windows.len());
            for w in &windows {
                assert!(w.step_end > w.step_start);
                // A window never spans the settle reset (statistics start anew there).
                assert!(w.step_end <= e.settle_steps || w.step_start >= e.settle_steps, "window spans the reset");
                assert!(w.step_end - w.step_start <= 4 * every);
                assert!(w.p_dissipated_w >= 0.0 && w.p_normal_damping_w >= 0.0);
                assert!(w.granular_temperature_m2_s2 >= 0.0);
            }
            assert!(e.sample_time_s() > 0.0, "the samples are timed");
            let last = windows.last().unwrap();
            assert_eq!(last.step_end - last.step_start, 4 * every);
            assert_eq!(e.latest_window(), Some(*last));
        });
    }

    /// The paper's reference charge (24 balls of 10 mm, 10 % fill, calibrated, 600 rpm) in the
    /// given jar lines (`jar = …`, `facets_per_semicircle = …`).
    pub(crate) fn reference_in(jar: &str) -> BridgeConfig {
        let text = format!("[scenario]\nball_diameter_m = 0.01\nfill_ratio = 0.1\ncoefficients = \"calibrated\"\nrpm = 600\n{jar}\n");
        BridgeConfig::parse(&text, Path::new("test.toml")).unwrap()
    }

    #[test]
    fn the_papers_jar_is_its_faceted_mesh_filled_inside_the_facets() {
        on_big_stack("t", || {
            let jar = WorldConfig::default().jar;
            for (lines, facets) in [("jar = \"paper\"", 12), ("jar = \"paper\"\nfacets_per_semicircle = 24", 24)] {
                let cfg = reference_in(lines);
                let e = Engine::new(&cfg).unwrap();
                assert_eq!(e.world.balls().len, 24);
                let mesh = e.world.mesh().expect("the paper's jar is a mesh wall");
                let built = paper_jar(&jar, facets, 0.01).unwrap();
                assert_eq!(built.mesh().len(), paper::triangles(facets));
                assert!(std::ptr::addr_eq(mesh as *const dyn millstone_kernel::mesh::WallMesh, built as *const PaperJar), "built once, kept");
                // Every ball starts inside the stadium inscribed in the facets.
                let inner = paper::fill_stadium(&jar, facets);
                let b = e.world.balls();
                let x0 = e.world.jar_position();
                for i in 0..b.len {
                    let p = b.position.get(i) - x0;
                    let r = b.radius[i];
                    let dx = (p.x.abs() - 0.5 * inner.straight_length_m).max(0.0);
                    assert!((dx * dx + p.y * p.y).sqrt() <= inner.end_radius_m - r + 1e-12, "ball {i} at {p:?}");
                    assert!(p.z.abs() <= 0.5 * inner.depth_m - r + 1e-12, "ball {i} at {p:?}");
                    assert!(mesh.contains_ball(p, r), "ball {i} at {p:?} inside the facets");
                }
            }
            assert!(Engine::new(&reference_in("")).unwrap().world.mesh().is_none(), "the analytic jar by default");
        });
    }

    #[test]
    fn the_papers_jar_runs_deterministically_and_is_not_the_analytic_jar() {
        on_big_stack("t", || {
            // 0.2 s: the charge falls onto the facets and the jar starts its ramp.
            let steps = (0.2 / 9.5e-7) as u64;
            let run = |cfg: &BridgeConfig| {
                let mut e = Engine::new(cfg).unwrap();
                let mut wall_contacts = 0u64;
                for _ in 0..steps {
                    e.step().unwrap();
                    wall_contacts += e.world.balls_on_wall() as u64;
                }
                (e.world.state_hash(), wall_contacts)
            };
            let paper = reference_in("jar = \"paper\"");
            let (h1, c1) = run(&paper);
            let (h2, c2) = run(&paper);
            assert_eq!((h1, c1), (h2, c2), "the same bits twice");
            assert!(c1 > steps, "the balls rest on the facets: {c1} balls on the wall summed over {steps} steps");
            let (ha, _) = run(&reference_in(""));
            assert_ne!(h1, ha, "the faceted jar is not the analytic one");
        });
    }

    #[test]
    fn frame_hash_is_the_kernels_state_hash() {
        on_big_stack("t", || {
            let cfg = small_config("");
            let mut e = Engine::new(&cfg).unwrap();
            for _ in 0..500 {
                e.step().unwrap();
            }
            let mut f = Box::new(BallFrame::ZERO);
            e.write_frame(&mut f);
            assert_eq!(f.state_hash, e.world.state_hash());
            assert_eq!(f.recompute_state_hash(), e.world.state_hash());
            f.velocity[3][1] += 1e-12;
            assert_ne!(f.recompute_state_hash(), e.world.state_hash());
        });
    }
}
