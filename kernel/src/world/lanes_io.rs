//! Between the ball arrays and the lanes: the gather of W balls' state into lanes, and what
//! the law stages leave the ledger pass of each chunk of contacts.

use crate::contacts::{ScratchX, ScratchX4};
use crate::law::lanes::{fw, select, ContactOutputX, F, F4, LANES, V};
use crate::math::Vec3;
use crate::state::Axes;

/// Entries i_0 … i_{W−1} of three per-axis arrays, in lanes.
#[inline(always)]
pub(super) fn gather<const N: usize, const W: usize>(a: &Axes<N>, i: [usize; W]) -> V<W> {
    V {
        x: fw(|l| a.x[i[l]]),
        y: fw(|l| a.y[i[l]]),
        z: fw(|l| a.z[i[l]]),
    }
}

/// What the ledger pass needs of W contacts: geometry, and the dissipative forces and
/// torques they applied.
#[inline(always)]
pub(super) fn scratch_lanes<const W: usize>(out: &ContactOutputX<W>, normal: V<W>, lever_i: F<W>, lever_j: F<W>) -> ScratchX<W> {
    ScratchX {
        normal,
        lever_i,
        lever_j,
        f_damp_n: out.normal.f_damping,
        f_damp_t: out.tangential.damping,
        f_damp_t_trial: out.tangential.damping_trial,
        trial_scale: out.tangential.trial_scale,
        torque_i: out.rolling.torque_i,
        torque_j: out.rolling.torque_j,
    }
}

/// Stores the scratch of the W contacts from contact a on (a a multiple of W, W = 2, 4 or 8)
/// in the four-lane chunks that hold one of the first `live` contacts: a two-lane chunk is
/// half of chunk a/4, an eight-lane chunk chunks a/4 and a/4 + 1.
#[inline(always)]
pub(super) fn store_scratch<const W: usize>(dst: &mut [ScratchX4], a: usize, live: usize, s: &ScratchX<W>) {
    const { assert!(W == 2 || W == 4 || W == 8) };
    if W == 2 {
        let (d, h) = (&mut dst[a / LANES], a % LANES);
        let f = |d: &mut F4, x: &F<W>| d.0[h..h + W].copy_from_slice(&x.0);
        let v = |d: &mut V<4>, x: &V<W>| {
            f(&mut d.x, &x.x);
            f(&mut d.y, &x.y);
            f(&mut d.z, &x.z);
        };
        v(&mut d.normal, &s.normal);
        f(&mut d.lever_i, &s.lever_i);
        f(&mut d.lever_j, &s.lever_j);
        f(&mut d.f_damp_n, &s.f_damp_n);
        v(&mut d.f_damp_t, &s.f_damp_t);
        v(&mut d.f_damp_t_trial, &s.f_damp_t_trial);
        f(&mut d.trial_scale, &s.trial_scale);
        v(&mut d.torque_i, &s.torque_i);
        v(&mut d.torque_j, &s.torque_j);
        return;
    }
    dst[a / LANES] = s.quarter(0);
    if W == 8 && live > LANES {
        dst[a / LANES + 1] = s.quarter(1);
    }
}

/// The scratch of the W contacts from contact a on, as [`store_scratch`] left it (the lanes of
/// an eight-lane chunk's second half repeat its first when it holds no contact).
#[inline(always)]
pub(super) fn load_scratch<const W: usize>(src: &[ScratchX4], a: usize, live: usize) -> ScratchX<W> {
    const { assert!(W == 2 || W == 4 || W == 8) };
    let lo = &src[a / LANES];
    let hi = if W == 8 && live > LANES { &src[a / LANES + 1] } else { lo };
    // Lane l of the chunk: lane h + l of `lo` (h: where a two-lane chunk starts in it), or of
    // `hi` past the first four.
    let h = if W == 2 { a % LANES } else { 0 };
    let f = |g: fn(&ScratchX4) -> F4| -> F<W> { F::join(g(lo), g(hi), h) };
    let v = |g: fn(&ScratchX4) -> V<4>| -> V<W> {
        let (x, y) = (g(lo), g(hi));
        V { x: F::join(x.x, y.x, h), y: F::join(x.y, y.y, h), z: F::join(x.z, y.z, h) }
    };
    ScratchX {
        normal: v(|s| s.normal),
        lever_i: f(|s| s.lever_i),
        lever_j: f(|s| s.lever_j),
        f_damp_n: f(|s| s.f_damp_n),
        f_damp_t: v(|s| s.f_damp_t),
        f_damp_t_trial: v(|s| s.f_damp_t_trial),
        trial_scale: f(|s| s.trial_scale),
        torque_i: v(|s| s.torque_i),
        torque_j: v(|s| s.torque_j),
    }
}

/// A mask of the first `live` lanes (all bits set).
#[inline(always)]
pub(super) fn live_mask<const W: usize>(live: usize) -> F<W> {
    fw(|l| if l < live { f64::from_bits(u64::MAX) } else { 0.0 })
}

/// A sum over contacts kept per lane: contact a adds to lane a mod 4, and the lanes are added
/// at the end, (s₀ + s₁) + (s₂ + s₃): one vector add per four contacts instead of four scalar
/// adds and the lane extractions (lanes past the last contact add +0, a no-op on a sum that
/// starts at +0 and so is never −0). Four lanes on every path: an eight-lane chunk adds its
/// two halves in turn, as two four-lane chunks would, so the sums are the same bits. The wall
/// laws' six sums: 4010 → 3166 instructions per call in case (a), 23 740 → 18 198 in (b)
/// (callgrind, `--example stage_repeat`). Not used for the pair laws' three sums: there the
/// mask and blends cost more than the scalar adds they replace (+3–4 % instructions, measured).
#[derive(Clone, Copy, Debug)]
pub(super) struct LaneSum(pub(super) F4);

impl LaneSum {
    pub(super) const ZERO: LaneSum = LaneSum(F4::ZERO);

    /// Adds the live lanes (`mask` from [`live_mask`]) of the chunk of contacts a … a + W − 1,
    /// four at a time; a two-lane chunk into lanes a mod 4 and the next (the same lanes, in
    /// the same order, as four-lane chunks: the same bits).
    #[inline(always)]
    pub(super) fn add<const W: usize>(&mut self, a: usize, v: F<W>, mask: F<W>) {
        if W < LANES {
            let h = a % LANES;
            for l in 0..W {
                self.0 .0[h + l] += if mask.0[l].to_bits() != 0 { v.0[l] } else { 0.0 };
            }
            return;
        }
        for q in 0..W / LANES {
            self.0 += select(mask.quarter(q), v.quarter(q), F4::ZERO);
        }
    }

    /// The sum of the lanes.
    #[inline(always)]
    pub(super) fn total(self) -> f64 {
        let s = self.0.to_array();
        (s[0] + s[1]) + (s[2] + s[3])
    }
}

/// [`LaneSum`] of a 3-vector.
#[derive(Clone, Copy, Debug)]
pub(super) struct LaneSumV([LaneSum; 3]);

impl LaneSumV {
    pub(super) const ZERO: LaneSumV = LaneSumV([LaneSum::ZERO; 3]);

    #[inline(always)]
    pub(super) fn add<const W: usize>(&mut self, a: usize, v: V<W>, mask: F<W>) {
        self.0[0].add(a, v.x, mask);
        self.0[1].add(a, v.y, mask);
        self.0[2].add(a, v.z, mask);
    }

    #[inline(always)]
    pub(super) fn total(self) -> Vec3 {
        Vec3::new(self.0[0].total(), self.0[1].total(), self.0[2].total())
    }
}
