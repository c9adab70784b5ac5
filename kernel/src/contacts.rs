//! Contact tables with per-contact history: ball–ball pairs (the neighbour list, whose entries
//! carry the history of the contacts among them) and the [`WALL_SLOTS`] wall slots of every ball.

use crate::collisions::CollisionAccumulator;
use crate::law::lanes::{F, V};

/// What the ledger pass needs of W contacts after the kick (one lane each, in contact
/// order): their geometry and the dissipative forces and torques they applied this step.
/// Stored as [`ScratchX4`], chunk k holding contacts 4k … 4k+3 (an eight-lane chunk is two).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ScratchX<const W: usize> {
    /// Normal from partner to ball i.
    pub normal: V<W>,
    /// Lever arms R_i, R_j [m].
    pub lever_i: F<W>,
    pub lever_j: F<W>,
    /// Normal damping force along n [N].
    pub f_damp_n: F<W>,
    /// Tangential damping force [N].
    pub f_damp_t: V<W>,
    /// The tangential damping term before the Coulomb limit, −γ_t V_t [N], and the factor that
    /// scales the trial force to the limit (the paper's view of Eq. 18, `PaperTangential`).
    pub f_damp_t_trial: V<W>,
    pub trial_scale: F<W>,
    /// Rolling torques on i and j [N m].
    pub torque_i: V<W>,
    pub torque_j: V<W>,
}

/// [`ScratchX`] of four contacts: the stored unit.
pub type ScratchX4 = ScratchX<4>;

impl<const W: usize> ScratchX<W> {
    /// Lanes 4q … 4q + 3.
    #[inline(always)]
    pub fn quarter(&self, q: usize) -> ScratchX4 {
        ScratchX {
            normal: self.normal.quarter(q),
            lever_i: self.lever_i.quarter(q),
            lever_j: self.lever_j.quarter(q),
            f_damp_n: self.f_damp_n.quarter(q),
            f_damp_t: self.f_damp_t.quarter(q),
            f_damp_t_trial: self.f_damp_t_trial.quarter(q),
            trial_scale: self.trial_scale.quarter(q),
            torque_i: self.torque_i.quarter(q),
            torque_j: self.torque_j.quarter(q),
        }
    }
}

/// Key of a ball–ball pair, i < j: (i << 16) | j.
#[inline(always)]
pub fn pair_key(i: usize, j: usize) -> u32 {
    ((i as u32) << 16) | j as u32
}
#[inline(always)]
pub fn key_i(k: u32) -> usize {
    (k >> 16) as usize
}
#[inline(always)]
pub fn key_j(k: u32) -> usize {
    (k & 0xFFFF) as usize
}

/// Candidate ball–ball pairs within the neighbour cutoff, sorted by key; an entry is an open
/// contact when `active`.
///
/// Struct of arrays with one `len`: the seven arrays share it (entry s of each is pair s), so
/// they are plain arrays rather than a `heapless::Vec` each.
#[derive(Clone, Copy, Debug)]
pub struct PairTable<H: Copy, const C: usize> {
    pub len: usize,
    pub key: [u32; C],
    pub active: [bool; C],
    pub history: [H; C],
    pub collision: [CollisionAccumulator; C],
    /// Pair constants, computed when the list is built: R*, m* and I* (1/I* = 1/I_i + 1/I_j).
    pub r_eff: [f64; C],
    pub m_eff: [f64; C],
    pub i_eff: [f64; C],
}

impl<H: Copy + Default, const C: usize> PairTable<H, C> {
    pub fn new() -> Self {
        PairTable {
            len: 0,
            key: [0; C],
            r_eff: [0.0; C],
            m_eff: [0.0; C],
            i_eff: [0.0; C],
            active: [false; C],
            history: [H::default(); C],
            collision: [CollisionAccumulator::default(); C],
        }
    }
}

impl<H: Copy + Default, const C: usize> Default for PairTable<H, C> {
    fn default() -> Self {
        Self::new()
    }
}

/// Wall slots per ball: the analytic wall uses the first three (slot k: `Wall::ALL[k]`), a mesh
/// wall up to all eight (one de-duplicated mesh contact each: in case lc on the 64-segment
/// stadium with LIGGGHTS' per-facet rule a 10 mm ball touches five patches at once in a hard
/// impact: with four slots two of three seeds stopped). The open contacts are keyed [`wall_key`].
pub const WALL_SLOTS: usize = 8;
/// Bits of the slot in a [`wall_key`].
const SLOT_BITS: u32 = WALL_SLOTS.trailing_zeros();
const _: () = assert!(1 << SLOT_BITS == WALL_SLOTS && (65_536u64 << SLOT_BITS) <= 1u64 << 32);

/// Key of an open wall contact, ball `i`, slot `s`: (i << 3) | s.
#[inline(always)]
pub fn wall_key(i: usize, s: usize) -> u32 {
    ((i as u32) << SLOT_BITS) | s as u32
}
/// The ball and the slot of a [`wall_key`].
#[inline(always)]
pub fn wall_key_parts(k: u32) -> (usize, usize) {
    ((k >> SLOT_BITS) as usize, (k & (WALL_SLOTS as u32 - 1)) as usize)
}

/// The wall contacts of every ball: slot k of ball i is its contact with `Wall::ALL[k]` (analytic
/// wall), or one mesh contact (mesh wall).
#[derive(Clone, Copy, Debug)]
pub struct WallTable<H: Copy, const N: usize> {
    pub active: [[bool; WALL_SLOTS]; N],
    pub history: [[H; WALL_SLOTS]; N],
    pub collision: [[CollisionAccumulator; WALL_SLOTS]; N],
}

impl<H: Copy + Default, const N: usize> WallTable<H, N> {
    pub fn new() -> Self {
        WallTable {
            active: [[false; WALL_SLOTS]; N],
            history: [[H::default(); WALL_SLOTS]; N],
            collision: [[CollisionAccumulator::default(); WALL_SLOTS]; N],
        }
    }
}

impl<H: Copy + Default, const N: usize> Default for WallTable<H, N> {
    fn default() -> Self {
        Self::new()
    }
}
