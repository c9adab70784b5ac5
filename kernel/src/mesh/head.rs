//! The head of a per-ball triangle list (the world's Verlet list of the wall, sorted by each
//! triangle's lower bound), cached for the query: the first [`HEAD`] triangles' planes side by
//! side, four to a group, so that their plane and edge tests run four at a time
//! ([`ListHead::test`], the scalar query's arithmetic in lanes), and the query's answer taken
//! from the cache when it is one face contact ([`ListHead::one_face`], the query's own steps).
//! The query itself over the tested entries is [`MeshWall::contacts_tested`]; the cache is
//! filled by [`MeshWall::fill_head`].

use super::contact::{HistoryCarry, MeshContact, Region, FOOT_TOLERANCE, SAME_POINT_M};
#[cfg(doc)]
use super::contact::MeshWall;
use crate::law::lanes::{F4, LANES};
use crate::math::Vec3;
use wide::{CmpGt, CmpLe, CmpLt};

/// Entries of a per-ball triangle list cached side by side ([`ListHead`]).
pub const HEAD: usize = 12;
const HEAD_GROUPS: usize = HEAD / LANES;

/// The first [`HEAD`] triangles of a per-ball list with their planes, four to a group, one
/// triangle per lane: tested four at a time by [`ListHead::test`], queried by [`MeshWall::contacts_tested`].
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct ListHead {
    /// Per group, 16 components of four triangles: the plane (n_x, n_y, n_z, n·v0), then the
    /// three edge planes ([`TriMesh`]'s `edge_planes`) in the same form; a component's four
    /// lanes are one aligned [`F4`] load.
    pub(super) lanes: [[[f64; LANES]; 16]; HEAD_GROUPS],
    /// The triangles and their patches (u32::MAX past the list's end).
    pub(super) triangle: [u32; HEAD],
    pub(super) patch: [u32; HEAD],
}

impl ListHead {
    /// Nothing cached: every lane fails the plane test.
    pub const EMPTY: ListHead = {
        let mut g = [[0.0; LANES]; 16];
        g[3] = [f64::NEG_INFINITY; LANES];
        ListHead { lanes: [g; HEAD_GROUPS], triangle: [u32::MAX; HEAD], patch: [u32::MAX; HEAD] }
    };

    /// The plane and edge tests of the first `groups` (1 to 3) groups of four cached triangles, four
    /// lanes at a time: the scalar query's tests (|dp| < r, then dp² + s_max² < r², s_max the
    /// largest positive edge-line distance) with the same arithmetic, so the same bits.
    /// Writes `t` (its entries past the groups tested keep stale values, never read: their
    /// bits are clear).
    #[inline(always)]
    pub fn test(&self, groups: usize, centre: Vec3, radius: f64, t: &mut HeadTest) {
        let c = [F4::splat(centre.x), F4::splat(centre.y), F4::splat(centre.z)];
        let r = [F4::splat(radius), F4::splat(radius * radius)];
        t.pass = 0;
        t.face = 0;
        self.test_group::<0>(c, r, t);
        if groups > 1 {
            self.test_group::<1>(c, r, t);
        }
        if groups > 2 {
            self.test_group::<2>(c, r, t);
        }
    }

    /// Group G of [`ListHead::test`] (r: radius and its square, in lanes).
    #[inline(always)]
    fn test_group<const G: usize>(&self, [cx, cy, cz]: [F4; 3], [r, r2]: [F4; 2], t: &mut HeadTest) {
        let lane = |c: usize| F4::from(self.lanes[G][c]);
        let plane = |k: usize| lane(4 * k) * cx + lane(4 * k + 1) * cy + lane(4 * k + 2) * cz - lane(4 * k + 3);
        let (dp, s0, s1, s2) = (plane(0), plane(1), plane(2), plane(3));
        let s_max = s0.fast_max(s1).fast_max(s2).fast_max(F4::ZERO);
        // (No NaN here: finite planes and centre; +∞ past the list's end fails.)
        let pass = dp.cmp_lt(r) & dp.cmp_gt(-r) & (dp * dp + s_max * s_max).cmp_lt(r2);
        // Every edge-line distance ≤ 0: the largest with 0 is ≤ 0.
        let face = s_max.cmp_le(F4::ZERO);
        t.pass |= (pass.move_mask() as u32) << (LANES * G);
        t.face |= (face.move_mask() as u32) << (LANES * G);
        let at = LANES * G..LANES * (G + 1);
        t.dp[at.clone()].copy_from_slice(&dp.to_array());
        t.s_max[at].copy_from_slice(&s_max.to_array());
    }

    /// The query's answer without the query, when it is one face contact: the entry whose
    /// face contact [`MeshWall::contacts_tested`] (with nothing past the cache) returns, or
    /// `None` when that needs the query. Every passing entry must be on one patch. The query's
    /// own steps in list order (`MeshWall::consider`): a face entry is skipped when the kept
    /// contact is nearer than its plane, else replaces the kept one when nearer (ties: the lower
    /// triangle id). An entry off its face region (edge-line distance s_max > 0) is decided
    /// without its closest point when its lower bound dp² + s_max² settles it: its nearest point
    /// q is then at least that far (|c − q|² ≥ dp² + s_max², and the lateral offset ≥ s_max,
    /// so it is not taken for the face's foot), so after the first face entry it cannot be
    /// nearer than the kept face contact, and before it that face entry replaces it. The bound
    /// is shrunk by 1e-13 r² against round-off (the tie width is 2r × 1e-12 m).
    #[inline(always)]
    pub fn one_face(&self, test: &HeadTest, radius: f64) -> Option<usize> {
        let face = test.pass & test.face;
        if face == 0 {
            return None;
        }
        let tie = 2.0 * radius * SAME_POINT_M;
        let foot = 2.0 * FOOT_TOLERANCE * radius;
        let margin = 1e-13 * radius * radius;
        // Lower bound of an off-face entry's squared distance, when it is off its face's foot.
        let bound = |u: usize| {
            let (dp, s_max) = (test.dp[u], test.s_max[u]);
            if s_max > foot { Some(dp * dp + s_max * s_max - margin) } else { None }
        };
        let first = face.trailing_zeros() as usize;
        let patch = self.patch[first];
        let d_first = test.dp[first];
        let mut before = test.pass & ((1 << first) - 1);
        while before != 0 {
            let u = before.trailing_zeros() as usize;
            before &= before - 1;
            match bound(u) {
                Some(lb) if self.patch[u] == patch && d_first * d_first <= lb + tie => {}
                _ => return None,
            }
        }
        let mut best = first;
        let mut bits = test.pass & !((2 << first) - 1);
        while bits != 0 {
            let u = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            if self.patch[u] != patch {
                return None;
            }
            let (db, du) = (test.dp[best], test.dp[u]);
            let (ko, lb) = (db * db.abs(), du * du);
            if ko < lb - tie || (ko <= lb + tie && self.triangle[best] < self.triangle[u]) {
                continue;
            }
            if face & (1 << u) == 0 {
                match bound(u) {
                    Some(lb) if lb >= ko - tie => continue,
                    _ => return None,
                }
            }
            let kc = du * du.abs();
            if kc < ko - tie || (kc <= ko + tie && self.triangle[u] < self.triangle[best]) {
                best = u;
            }
        }
        Some(best)
    }

    /// Entry k's face contact (it passed `test` with its centre's projection inside the
    /// triangle), as the query writes it.
    #[inline(always)]
    pub fn face_contact(&self, test: &HeadTest, k: usize, centre: Vec3) -> MeshContact {
        let (dp, nt) = self.face_distance(test, k);
        MeshContact { distance: dp, normal: nt, point: centre - nt * dp, triangle: self.triangle[k], patch: self.patch[k], region: Region::Face }
    }

    /// Entry k's face contact's distance and normal ([`ListHead::face_contact`]).
    #[inline(always)]
    pub fn face_distance(&self, test: &HeadTest, k: usize) -> (f64, Vec3) {
        let (g, l) = (k / LANES, k % LANES);
        (test.dp[k], Vec3::new(self.lanes[g][0][l], self.lanes[g][1][l], self.lanes[g][2][l]))
    }

    /// Entry k's [`MeshContact::history_key`].
    #[inline(always)]
    pub fn history_key(&self, k: usize, carry: HistoryCarry) -> u32 {
        match carry {
            HistoryCarry::WithinPatch => self.patch[k],
            HistoryCarry::PerTriangle => self.triangle[k],
        }
    }
}

/// The plane and edge tests of a [`ListHead`]'s entries ([`ListHead::test`]).
#[derive(Clone, Copy, Debug)]
pub struct HeadTest {
    /// Bit k: entry k passed (it may touch).
    pub pass: u32,
    /// Bit k: entry k's centre projection is inside its triangle (every edge-line distance ≤ 0).
    pub face: u32,
    /// Plane distance and largest edge-line distance (≥ 0) of each entry tested [m].
    pub(super) dp: [f64; HEAD],
    pub(super) s_max: [f64; HEAD],
}

impl HeadTest {
    /// The smallest lower bound dp² + s_max² of the squared distance to the first `k` entries'
    /// triangles (entries past the list's end: +∞).
    pub fn nearest2(&self, k: usize) -> f64 {
        let mut d2 = f64::INFINITY;
        for (dp, s) in self.dp[..k].iter().zip(&self.s_max[..k]) {
            d2 = d2.min(dp * dp + s * s);
        }
        d2
    }

    /// Nothing passed.
    pub const NONE: HeadTest = HeadTest { pass: 0, face: 0, dp: [0.0; HEAD], s_max: [0.0; HEAD] };
}
