//! Occupancy and granular temperature on a fixed grid of cells in the jar frame (Figs. 9–10).

use crate::jar::Stadium;
use crate::math::Vec3;

/// Cells along the jar's x axis (along the straight walls).
pub const GRID_X: usize = 36;
/// Cells along the jar's y axis (across).
pub const GRID_Y: usize = 20;

/// Per-cell sums over samples of the balls whose centre lies in the cell, projected through the
/// depth (z). Velocities are relative to the jar.
///
/// Granular temperature, Eq. (26): θ = ⅓ (⟨|V|²⟩ − |⟨V⟩|²) [m²/s²], the average over all
/// samples of the cell. Occupancy: the fraction of ball samples that fell in the cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellGrid {
    /// Extent of the grid in the jar frame [m]: x ∈ [−half_x, half_x], y ∈ [−half_y, half_y].
    pub half_x: f64,
    pub half_y: f64,
    pub samples: [[u64; GRID_X]; GRID_Y],
    pub sum_v: [[Vec3; GRID_X]; GRID_Y],
    pub sum_v2: [[f64; GRID_X]; GRID_Y],
    /// Number of sampling instants.
    pub instants: u64,
}

impl CellGrid {
    pub fn new(jar: &Stadium) -> Self {
        CellGrid {
            half_x: 0.5 * jar.straight_length_m + jar.end_radius_m,
            half_y: jar.end_radius_m,
            samples: [[0; GRID_X]; GRID_Y],
            sum_v: [[Vec3::ZERO; GRID_X]; GRID_Y],
            sum_v2: [[0.0; GRID_X]; GRID_Y],
            instants: 0,
        }
    }

    pub fn clear(&mut self) {
        *self = CellGrid { half_x: self.half_x, half_y: self.half_y, ..CellGrid::new(&Stadium::EMAX_125ML) };
    }

    /// Cell (column, row) of a jar-frame position, if on the grid.
    #[inline]
    pub fn cell(&self, p: Vec3) -> Option<(usize, usize)> {
        let u = (p.x + self.half_x) / (2.0 * self.half_x) * GRID_X as f64;
        let v = (p.y + self.half_y) / (2.0 * self.half_y) * GRID_Y as f64;
        if u >= 0.0 && v >= 0.0 && u < GRID_X as f64 && v < GRID_Y as f64 {
            Some((u as usize, v as usize))
        } else {
            None
        }
    }

    #[inline]
    pub fn record(&mut self, p_jar: Vec3, v_rel: Vec3) {
        if let Some((c, r)) = self.cell(p_jar) {
            self.samples[r][c] += 1;
            self.sum_v[r][c] += v_rel;
            self.sum_v2[r][c] += v_rel.norm2();
        }
    }

    /// Granular temperature of a cell [m²/s²]; `None` without samples.
    pub fn temperature(&self, col: usize, row: usize) -> Option<f64> {
        let n = self.samples[row][col];
        if n == 0 {
            return None;
        }
        let inv = 1.0 / n as f64;
        let mean = self.sum_v[row][col] * inv;
        let t = (self.sum_v2[row][col] * inv - mean.norm2()) / 3.0;
        Some(if t > 0.0 { t } else { 0.0 })
    }

    /// Fraction of all ball samples that fell in a cell.
    pub fn occupancy(&self, col: usize, row: usize) -> f64 {
        let total: u64 = self.samples.iter().flatten().sum();
        if total == 0 { 0.0 } else { self.samples[row][col] as f64 / total as f64 }
    }
}
