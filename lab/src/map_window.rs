//! The occupancy and temperature maps over the measured window, not the whole drive.
//!
//! The kernel's grid (`CellGrid`) sums its samples from the start of driving; the window is
//! found only after the run, from the series. So the run keeps a copy of the grid's sums at
//! the end of every revolution of the drive (every `rows_per_revolution` driven series
//! rows, the unit the window's start is chosen in), and the window's maps are the final sums
//! less the copy at the window's start. The copies are written to `maps.bin` beside the
//! series before each checkpoint (atomically: a checkpoint never refers to copies its file
//! lacks), so a resumed run has them and gives the same bits as an uninterrupted one.
//!
//! File layout (little endian): magic `MSTNMAPS`, version (u32), GRID_X and GRID_Y (u32 each),
//! then per copy: its step (u64), its simulated time (f64 bits), the grid's sampling instants
//! (u64), and per cell, row-major,
//! the sample count (u64) and the sums Σv_x, Σv_y, Σv_z, Σ|v|² (f64 bits); then an FNV-1a
//! checksum of everything before it.

use crate::error::LabError;
use crate::scenario::{fnv1a, Scenario};
use millstone_kernel::grid::{CellGrid, GRID_X, GRID_Y};
use millstone_kernel::Vec3;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"MSTNMAPS";
const VERSION: u32 = 1;
/// Bytes of one copy.
const COPY_BYTES: usize = 24 + GRID_X * GRID_Y * 40;

/// The grid's sums at the end of each revolution of the drive so far.
pub struct MapCopies {
    path: PathBuf,
    /// (step, simulated time [s], grid) in step order.
    copies: Vec<(u64, f64, CellGrid)>,
    /// Copies written to the file.
    published: usize,
    /// Steps between series rows, the step of the first driven row and rows per revolution.
    series_every: u64,
    first_drive_row: u64,
    rev_rows: u64,
    /// False when a resumed run found no copies for part of its drive (a checkpoint written
    /// before the copies existed): its maps then cover the whole drive.
    complete: bool,
}

impl MapCopies {
    /// Copies of a run of `s` whose drive starts at step `drive_start`, written to `path`.
    pub fn new(path: &Path, s: &Scenario, drive_start: u64) -> MapCopies {
        let series_every = ((s.output.series_every_s / s.run.dt_s).round() as u64).max(1);
        MapCopies {
            path: path.to_path_buf(),
            copies: Vec::new(),
            published: 0,
            series_every,
            first_drive_row: drive_start.div_ceil(series_every).max(1) * series_every,
            rev_rows: crate::window::rows_per_revolution(s) as u64,
            complete: true,
        }
    }

    /// The copies made up to step `now` by the run that wrote `from` (beside the checkpoint
    /// being resumed), to be continued in `self`'s file.
    pub fn resume(mut self, from: &Path, now: u64) -> MapCopies {
        let expected = self.due_steps_up_to(now);
        let read = std::fs::read(from).ok().and_then(|b| decode(&b));
        match read {
            Some(copies) if copies.iter().take(expected.len()).map(|c| c.0).eq(expected.iter().copied()) && copies.len() >= expected.len() => {
                self.copies = copies;
                self.copies.truncate(expected.len());
                self.published = if from == self.path { self.copies.len() } else { 0 };
            }
            _ => self.complete = expected.is_empty(),
        }
        self
    }

    /// The steps up to `now` at which a copy is made.
    fn due_steps_up_to(&self, now: u64) -> Vec<u64> {
        let every = self.rev_rows * self.series_every;
        let first = self.first_drive_row + (self.rev_rows - 1) * self.series_every;
        (0..).map(|k| first + k * every).take_while(|&s| s <= now).collect()
    }

    /// Takes a copy of `grid` if `step` (a series row's, at simulated time `time`) ends a
    /// revolution of the drive.
    pub fn after_row(&mut self, step: u64, time: f64, grid: &CellGrid) {
        if step < self.first_drive_row {
            return;
        }
        let row = (step - self.first_drive_row) / self.series_every;
        if (row + 1) % self.rev_rows == 0 && self.copies.last().is_none_or(|c| c.0 < step) {
            self.copies.push((step, time, *grid));
        }
    }

    /// Writes the copies to the file atomically (nothing when nothing is new).
    pub fn publish(&mut self) -> Result<(), LabError> {
        if self.published != self.copies.len() || (self.copies.is_empty() && !self.path.exists()) {
            crate::fsutil::write_atomic(&self.path, &encode(&self.copies))?;
            self.published = self.copies.len();
        }
        Ok(())
    }

    /// The grid over the window that starts at simulated time `start_s` (a series row's time,
    /// as the window gives it) and ends with `end` (the grid at the run's end), and the time
    /// its sums start at: the start of driving (`drive_start_s`) when the window starts
    /// there, else the first copy at or after `start_s` (the window starts at the end of a
    /// revolution when the drive has ten or more of them: that copy). Times within half a
    /// series row are the same row. `None` when the copies are incomplete.
    pub fn window(&self, start_s: f64, drive_start_s: f64, series_every_s: f64, end: &CellGrid) -> Option<(CellGrid, f64)> {
        let same = 0.5 * series_every_s;
        if !self.complete {
            return None;
        }
        if start_s <= drive_start_s + same {
            return Some((*end, drive_start_s));
        }
        let (_, time, at) = self.copies.iter().find(|c| c.1 >= start_s - same)?;
        Some((difference(end, at), *time))
    }
}

/// `end` less `start`, cell by cell: the samples taken between the two.
pub fn difference(end: &CellGrid, start: &CellGrid) -> CellGrid {
    let mut d = *end;
    d.instants = end.instants - start.instants;
    for r in 0..GRID_Y {
        for c in 0..GRID_X {
            d.samples[r][c] = end.samples[r][c] - start.samples[r][c];
            d.sum_v[r][c] = end.sum_v[r][c] - start.sum_v[r][c];
            d.sum_v2[r][c] = end.sum_v2[r][c] - start.sum_v2[r][c];
        }
    }
    d
}

fn encode(copies: &[(u64, f64, CellGrid)]) -> Vec<u8> {
    let mut b = Vec::with_capacity(24 + copies.len() * COPY_BYTES);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&(GRID_X as u32).to_le_bytes());
    b.extend_from_slice(&(GRID_Y as u32).to_le_bytes());
    for (step, time, g) in copies {
        b.extend_from_slice(&step.to_le_bytes());
        b.extend_from_slice(&time.to_bits().to_le_bytes());
        b.extend_from_slice(&g.instants.to_le_bytes());
        for r in 0..GRID_Y {
            for c in 0..GRID_X {
                let v = g.sum_v[r][c];
                b.extend_from_slice(&g.samples[r][c].to_le_bytes());
                for x in [v.x, v.y, v.z, g.sum_v2[r][c]] {
                    b.extend_from_slice(&x.to_bits().to_le_bytes());
                }
            }
        }
    }
    let sum = fnv1a(&b);
    b.extend_from_slice(&sum.to_le_bytes());
    b
}

/// How many copies of the grid the bytes of a `maps.bin` hold, or `None` if they are not
/// one whole file (cut, corrupt, another grid).
pub fn copies_in(bytes: &[u8]) -> Option<usize> {
    decode(bytes).map(|c| c.len())
}

/// The copies of a file [`encode`] wrote, or `None` if it is not one (cut, corrupt, another
/// grid).
fn decode(bytes: &[u8]) -> Option<Vec<(u64, f64, CellGrid)>> {
    let head = 8 + 12;
    if bytes.len() < head + 8 || &bytes[..8] != MAGIC {
        return None;
    }
    let (body, tail) = bytes.split_at(bytes.len() - 8);
    if fnv1a(body) != u64::from_le_bytes(tail.try_into().ok()?) {
        return None;
    }
    let u32_at = |k: usize| u32::from_le_bytes(body[k..k + 4].try_into().unwrap());
    if u32_at(8) != VERSION || u32_at(12) as usize != GRID_X || u32_at(16) as usize != GRID_Y || (body.len() - head) % COPY_BYTES != 0 {
        return None;
    }
    let u64_at = |k: usize| u64::from_le_bytes(body[k..k + 8].try_into().unwrap());
    let f64_at = |k: usize| f64::from_bits(u64_at(k));
    let mut copies = Vec::new();
    for at in (head..body.len()).step_by(COPY_BYTES) {
        // Only the sums are read back; the extent is the run's own (the same jar).
        let mut g = CellGrid::new(&millstone_kernel::jar::Stadium::EMAX_125ML);
        g.instants = u64_at(at + 16);
        for r in 0..GRID_Y {
            for c in 0..GRID_X {
                let k = at + 24 + (r * GRID_X + c) * 40;
                g.samples[r][c] = u64_at(k);
                g.sum_v[r][c] = Vec3::new(f64_at(k + 8), f64_at(k + 16), f64_at(k + 24));
                g.sum_v2[r][c] = f64_at(k + 32);
            }
        }
        copies.push((u64_at(at), f64_at(at + 8), g));
    }
    Some(copies)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(k: u64) -> CellGrid {
        let mut g = CellGrid::new(&millstone_kernel::jar::Stadium::EMAX_125ML);
        g.instants = 10 * k;
        g.samples[3][5] = 7 * k;
        g.sum_v[3][5] = Vec3::new(0.1 * k as f64, -0.2, 1e-3);
        g.sum_v2[3][5] = 0.5 * k as f64;
        g
    }

    #[test]
    fn copies_read_back_bit_for_bit_and_a_cut_file_is_refused() {
        let copies = vec![(100, 0.1, grid(1)), (200, 0.2, grid(2))];
        let bytes = encode(&copies);
        let back = decode(&bytes).unwrap();
        assert_eq!(back.len(), 2);
        for ((s, ts, g), (t, tt, h)) in copies.iter().zip(&back) {
            assert_eq!((s, ts.to_bits(), g.instants, g.samples, g.sum_v2), (t, tt.to_bits(), h.instants, h.samples, h.sum_v2));
            assert_eq!(g.sum_v, h.sum_v);
        }
        assert!(decode(&bytes[..bytes.len() - 1]).is_none());
        let mut flipped = bytes.clone();
        flipped[40] ^= 1;
        assert!(decode(&flipped).is_none());
    }

    #[test]
    fn the_window_is_the_end_less_the_copy_at_its_start() {
        let end = grid(5);
        let d = difference(&end, &grid(2));
        assert_eq!((d.instants, d.samples[3][5]), (30, 21));
        assert_eq!(d.sum_v2[3][5], 1.5);
    }
}
