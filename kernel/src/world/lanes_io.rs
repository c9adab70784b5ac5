//! Between the ball arrays and the lanes: the gather of four balls' state into lanes, and what
//! the law stages leave the ledger pass of each chunk of four contacts.

use crate::contacts::ScratchX4;
use crate::law::lanes::{f4, ContactOutputX4, F4, LANES, V4};
use crate::state::Axes;

/// Entries i_0 … i_3 of three per-axis arrays, in lanes.
#[inline(always)]
pub(super) fn gather<const N: usize>(a: &Axes<N>, i: [usize; LANES]) -> V4 {
    V4 {
        x: f4(|l| a.x[i[l]]),
        y: f4(|l| a.y[i[l]]),
        z: f4(|l| a.z[i[l]]),
    }
}

/// What the ledger pass needs of four contacts: geometry, and the dissipative forces and
/// torques they applied.
#[inline(always)]
pub(super) fn scratch_x4(out: &ContactOutputX4, normal: V4, lever_i: F4, lever_j: F4) -> ScratchX4 {
    ScratchX4 {
        normal,
        lever_i,
        lever_j,
        f_damp_n: out.normal.f_damping,
        f_damp_t: out.tangential.damping,
        torque_i: out.rolling.torque_i,
        torque_j: out.rolling.torque_j,
    }
}
