//! A scenario running on the kernel: settle with the jar at rest, then drive.

use crate::error::LabError;
use crate::scenario::Scenario;
use millstone_kernel::law::DynLaw;
use millstone_kernel::World;
use std::path::Path;

/// Most balls a lab world holds.
pub const MAX_BALLS: usize = 1024;
/// Most candidate ball–ball pairs (neighbour list entries).
pub const MAX_PAIRS: usize = 16384;

/// The lab's world: capacity for every case of Table 4 and more. About 10 MB: it lives in a
/// `Box`, and is built on a thread with a large stack (see `main`).
pub type LabWorld = World<MAX_BALLS, MAX_PAIRS, DynLaw>;

/// Where a run is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Jar at rest, balls settling under gravity.
    Settle,
    /// Jar driven at the scenario's rpm; statistics since the start of this phase.
    Drive,
}

/// A scenario and its world.
pub struct Run {
    pub scenario: Scenario,
    pub world: Box<LabWorld>,
    pub settle_steps: u64,
    pub drive_steps: u64,
}

impl Run {
    /// Builds the world and fills it; `file` names the scenario in errors.
    pub fn new(scenario: Scenario, file: &Path) -> Result<Run, LabError> {
        let world = build_world(&scenario, file)?;
        let dt = scenario.run.dt_s;
        let settle_steps = (scenario.run.settle_s / dt).round() as u64;
        let drive_steps = (scenario.run.drive_s / dt).round() as u64;
        let mut run = Run { scenario, world, settle_steps, drive_steps };
        if run.settle_steps == 0 {
            run.start_drive()?;
        }
        Ok(run)
    }

    /// A world built from the scenario but not filled (to restore a checkpoint into).
    pub fn empty(scenario: Scenario, file: &Path) -> Result<Run, LabError> {
        let cfg = scenario.world_config();
        let c = scenario.coefficient_values(file)?;
        let laws = cfg.laws_with(c, DynLaw::paper).map_err(|e| LabError::Config { file: file.to_path_buf(), source: e })?;
        let world = Box::new(LabWorld::new(cfg, laws).map_err(|e| LabError::Config { file: file.to_path_buf(), source: e })?);
        let dt = scenario.run.dt_s;
        let settle_steps = (scenario.run.settle_s / dt).round() as u64;
        let drive_steps = (scenario.run.drive_s / dt).round() as u64;
        Ok(Run { scenario, world, settle_steps, drive_steps })
    }

    pub fn total_steps(&self) -> u64 {
        self.settle_steps + self.drive_steps
    }

    pub fn phase(&self) -> Phase {
        if self.world.step_count() < self.settle_steps { Phase::Settle } else { Phase::Drive }
    }

    pub fn finished(&self) -> bool {
        self.world.step_count() >= self.total_steps()
    }

    fn start_drive(&mut self) -> Result<(), LabError> {
        self.world.reset_statistics();
        self.world.set_rpm(self.scenario.run.rpm).map_err(|e| LabError::Other(format!("run.rpm: {e}")))?;
        Ok(())
    }

    /// Advances by up to `n` steps, switching from settling to driving at the boundary.
    pub fn advance(&mut self, n: u64) -> Result<(), LabError> {
        let mut left = n.min(self.total_steps().saturating_sub(self.world.step_count()));
        while left > 0 {
            let now = self.world.step_count();
            let chunk = if now < self.settle_steps { left.min(self.settle_steps - now) } else { left };
            self.world.run(chunk)?;
            left -= chunk;
            if now < self.settle_steps && self.world.step_count() == self.settle_steps {
                self.start_drive()?;
            }
        }
        Ok(())
    }

    /// Simulated time since driving started [s].
    pub fn drive_time(&self) -> f64 {
        self.world.step_count().saturating_sub(self.settle_steps) as f64 * self.scenario.run.dt_s
    }
}

/// Builds the kernel world of a scenario and fills it with its balls.
pub fn build_world(s: &Scenario, file: &Path) -> Result<Box<LabWorld>, LabError> {
    let cfg = s.world_config();
    let c = s.coefficient_values(file)?;
    let config_err = |e| LabError::Config { file: file.to_path_buf(), source: e };
    let laws = cfg.laws_with(c, DynLaw::paper).map_err(config_err)?;
    let mut w = Box::new(LabWorld::new(cfg, laws).map_err(config_err)?);
    w.fill(s.ball_count(), s.balls.diameter_m, s.run.seed).map_err(config_err)?;
    Ok(w)
}

/// Runs `f` on a thread with a stack large enough for lab worlds, and returns its result.
pub fn with_big_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .name("millstone".into())
        .stack_size(512 << 20)
        .spawn(f)
        .expect("spawn the simulation thread")
        .join()
        .unwrap_or_else(|p| std::panic::resume_unwind(p))
}
