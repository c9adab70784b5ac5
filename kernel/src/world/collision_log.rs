//! The world's collision log (see [`crate::collision_log`]): switching it on, draining it, and
//! stepping with a sink that never lets it overflow.

use super::World;
use crate::collision_log::{CollisionLog, FinishedCollision, LogOverflow, LOG_CAPACITY};
use crate::error::StepError;
use crate::law::ContactLaw;

/// Why [`World::run_logging`] stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LoggedRunError {
    Step(StepError),
    /// More collisions could end in one step than the log holds (more open contacts than
    /// [`LOG_CAPACITY`]), and did.
    Overflow(LogOverflow),
}

impl core::fmt::Display for LoggedRunError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LoggedRunError::Step(e) => e.fmt(f),
            LoggedRunError::Overflow(e) => e.fmt(f),
        }
    }
}

impl core::error::Error for LoggedRunError {}

impl From<StepError> for LoggedRunError {
    fn from(e: StepError) -> Self {
        LoggedRunError::Step(e)
    }
}

impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    /// Switches the collision log on or off. Collisions already open when it goes on are
    /// logged when they end, with impact speeds 0 (they were not taken at their first step).
    pub fn set_collision_log(&mut self, on: bool) {
        self.collision_log.set_on(on);
    }

    pub fn collision_log(&self) -> &CollisionLog {
        &self.collision_log
    }

    /// Hands the finished collisions logged so far to `sink` and empties the log (see
    /// [`CollisionLog::drain`]).
    pub fn drain_collision_log(&mut self, sink: impl FnMut(&[FinishedCollision])) -> Result<(), LogOverflow> {
        self.collision_log.drain(sink)
    }

    /// Most collisions the next step can end: every contact open now.
    pub fn open_contacts(&self) -> usize {
        self.n_active_pairs + self.n_wall_open
    }

    /// Runs `n` steps with the log on, draining it into `sink` before any step that could fill
    /// it and at the end, so that no record is lost while the open contacts fit in
    /// [`LOG_CAPACITY`]; when they do not and the log overflows, an error.
    pub fn run_logging(&mut self, n: u64, mut sink: impl FnMut(&[FinishedCollision])) -> Result<(), LoggedRunError> {
        self.collision_log.set_on(true);
        for _ in 0..n {
            if self.collision_log.room() < self.open_contacts().min(LOG_CAPACITY).max(1) {
                self.collision_log.drain(&mut sink).map_err(LoggedRunError::Overflow)?;
            }
            self.step()?;
        }
        self.collision_log.drain(&mut sink).map_err(LoggedRunError::Overflow)
    }
}
