//! `millstone run --collisions FILE`: every finished collision of the run, one CSV row each,
//! from the kernel's collision log ([`millstone_kernel::collision_log`]).
//!
//! Columns: `kind` (`ball_ball`, `ball_wall`), `ball`, `other` (the second ball's index, or the
//! wall: `back`, `front`, `side`), `phase` (where the collision ended: `settle`, `ramp`, `drive`),
//! `start_s`, `end_s` (the step of first touch and the step it was found separated, × dt, the
//! times of series.csv's `t_s`), `duration_s`, `impact_normal_m_s` (approach speed at the contact
//! point at the first step), `impact_tangential_m_s`, `normal_j` (E_n, normal damping),
//! `tangential_j` (E_t, tangential damping), `sliding_j`, `rolling_j`.
//!
//! results.json counts a collision in its window when it ended in it: the rows with `phase` =
//! `drive` and `steady_state.start_s` < `end_s` ≤ `steady_state.end_s` are the collisions its
//! counts, means, frequency and spreads are made of.

use crate::error::{io, LabError};
use millstone_kernel::collision_log::FinishedCollision;
use std::io::Write;
use std::path::{Path, PathBuf};

pub const HEADER: &str = "kind,ball,other,phase,start_s,end_s,duration_s,impact_normal_m_s,impact_tangential_m_s,normal_j,tangential_j,sliding_j,rolling_j\n";

const WALLS: [&str; 3] = ["back", "front", "side"];

/// The CSV being written and the records waiting for it.
pub struct CollisionCsv {
    path: PathBuf,
    out: std::io::BufWriter<std::fs::File>,
    /// Filled by the kernel's drains, written by [`CollisionCsv::write_pending`].
    pub pending: Vec<FinishedCollision>,
    rows: u64,
    dt: f64,
    settle_steps: u64,
    drive_start: u64,
}

impl CollisionCsv {
    /// Creates (truncates) `path` and writes the header.
    pub fn create(path: &Path, dt: f64, settle_steps: u64, drive_start: u64) -> Result<CollisionCsv, LabError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io(dir))?;
        }
        let f = std::fs::File::create(path).map_err(io(path))?;
        let mut out = std::io::BufWriter::new(f);
        out.write_all(HEADER.as_bytes()).map_err(io(path))?;
        Ok(CollisionCsv { path: path.to_path_buf(), out, pending: Vec::new(), rows: 0, dt, settle_steps, drive_start })
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes the records the kernel handed over since the last call.
    pub fn write_pending(&mut self) -> Result<(), LabError> {
        use std::fmt::Write as _;
        let mut text = String::with_capacity(160 * self.pending.len());
        for r in self.pending.drain(..) {
            let other = if r.wall { WALLS.get(r.other as usize).copied().unwrap_or("?").to_string() } else { r.other.to_string() };
            let phase = if r.end_step > self.drive_start {
                "drive"
            } else if r.end_step > self.settle_steps {
                "ramp"
            } else {
                "settle"
            };
            let _ = writeln!(
                text,
                "{},{},{},{},{:.9},{:.9},{:.9e},{:.9e},{:.9e},{:.12e},{:.12e},{:.12e},{:.12e}",
                if r.wall { "ball_wall" } else { "ball_ball" },
                r.ball,
                other,
                phase,
                r.start_step as f64 * self.dt,
                r.end_step as f64 * self.dt,
                (r.end_step - r.start_step) as f64 * self.dt,
                r.impact_normal_m_s,
                r.impact_tangential_m_s,
                r.normal_j,
                r.tangential_j,
                r.sliding_j,
                r.rolling_j
            );
            self.rows += 1;
        }
        self.out.write_all(text.as_bytes()).map_err(io(&self.path))
    }

    pub fn finish(&mut self) -> Result<(), LabError> {
        self.write_pending()?;
        self.out.flush().map_err(io(&self.path))
    }
}
