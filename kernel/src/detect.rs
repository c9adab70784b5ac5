//! Contact detection, broad phase: a Verlet neighbour list with a skin, built from a uniform
//! grid of cells as wide as the largest cutoff (each ball meets the balls of its own and the 26
//! neighbouring cells), or by sweep and prune along x when the balls spread over more cells
//! than the grid holds. Either way the list is the same: every pair within its cutoff, sorted
//! by key. The narrow phase (exact overlap) runs every step over the list's pairs in
//! [`crate::world`].
//!
//! The list holds every pair closer than R_i + R_j + skin when it was built; it is rebuilt as
//! soon as any ball has moved more than skin/2 since, so no contact can be missed.

use crate::contacts::{key_i, key_j, pair_key, PairTable};
use crate::material::effective;
use crate::state::Balls;

/// Sorts `order[..n]` by the balls' x coordinate. Insertion sort: the order of the last build
/// is nearly right, so this is close to O(n). Ties keep index order (stable), so the result is
/// a pure function of the positions.
pub fn sort_by_x(order: &mut [u32], x: &[f64]) {
    for a in 1..order.len() {
        let k = order[a];
        let xk = x[k as usize];
        let mut b = a;
        while b > 0 {
            let prev = order[b - 1];
            let xp = x[prev as usize];
            if xp > xk || (xp == xk && prev > k) {
                order[b] = prev;
                b -= 1;
            } else {
                break;
            }
        }
        order[b] = k;
    }
}

/// Cells of the broad-phase grid at most (16 KB of cell starts; the 125 ml jar with 5 mm balls
/// needs about 1 100).
pub const MAX_CELLS: usize = 4096;

/// The broad-phase grid's buffers: balls sorted by cell (a counting sort), fixed capacity.
#[derive(Clone, Copy, Debug)]
pub struct Bins<const N: usize> {
    /// Start of each cell's balls in `balls`; `start[c + 1] − start[c]` balls in cell c.
    start: [u32; MAX_CELLS + 1],
    /// Ball indices, cell by cell.
    balls: [u32; N],
    /// Cell of each ball.
    cell: [u32; N],
}

impl<const N: usize> Bins<N> {
    pub const EMPTY: Self = Bins { start: [0; MAX_CELLS + 1], balls: [0; N], cell: [0; N] };
}

/// Writes into `out` every pair (i < j) closer than R_i + R_j + skin, sorted by key, from a
/// grid of cells of edge 2 R_max + skin (a pair within its cutoff is in the same or
/// neighbouring cells). Falls back to [`build_pairs`] (sweep and prune over `order`, which it
/// sorts by x) when the balls span more than [`MAX_CELLS`] cells. Returns the number of pairs
/// needed if it exceeds the capacity.
pub fn build_pairs_binned<H: Copy + Default, const N: usize, const C: usize>(
    balls: &Balls<N>,
    order: &mut [u32],
    bins: &mut Bins<N>,
    skin: f64,
    r_max: f64,
    out: &mut PairTable<H, C>,
) -> Result<(), usize> {
    let n = order.len();
    let p = &balls.position;
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for i in 0..n {
        for (k, x) in [p.x[i], p.y[i], p.z[i]].into_iter().enumerate() {
            lo[k] = lo[k].min(x);
            hi[k] = hi[k].max(x);
        }
    }
    let edge = 2.0 * r_max + skin;
    let dims = [0, 1, 2].map(|k| {
        let span = (hi[k] - lo[k]) / edge;
        // Not a number (no balls, a non-finite position) or too many cells: the sweep below.
        if span >= 0.0 && span < MAX_CELLS as f64 { span as usize + 1 } else { usize::MAX }
    });
    let cells = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
    if n == 0 || !(edge > 0.0) || cells > MAX_CELLS {
        sort_by_x(order, &p.x);
        return build_pairs(balls, order, skin, r_max, out);
    }
    let inv = 1.0 / edge;
    let coord = |x: f64, k: usize| (((x - lo[k]) * inv) as usize).min(dims[k] - 1);
    // Counting sort of the balls by cell.
    bins.start[..=cells].fill(0);
    for i in 0..n {
        let c = (coord(p.z[i], 2) * dims[1] + coord(p.y[i], 1)) * dims[0] + coord(p.x[i], 0);
        bins.cell[i] = c as u32;
        bins.start[c + 1] += 1;
    }
    for c in 0..cells {
        bins.start[c + 1] += bins.start[c];
    }
    for i in 0..n {
        let c = bins.cell[i] as usize;
        // start[c] is the next free place of cell c while filling; shifted back below.
        bins.balls[bins.start[c] as usize] = i as u32;
        bins.start[c] += 1;
    }
    for c in (0..cells).rev() {
        bins.start[c + 1] = bins.start[c];
    }
    bins.start[0] = 0;
    let mut len = 0usize;
    for i in 0..n {
        let first = len;
        let c = bins.cell[i] as usize;
        let (cx, cy, cz) = (c % dims[0], (c / dims[0]) % dims[1], c / (dims[0] * dims[1]));
        let (xi, yi, zi, ri) = (p.x[i], p.y[i], p.z[i], balls.radius[i]);
        for z in cz.saturating_sub(1)..(cz + 2).min(dims[2]) {
            for y in cy.saturating_sub(1)..(cy + 2).min(dims[1]) {
                let row = (z * dims[1] + y) * dims[0];
                let (x0, x1) = (cx.saturating_sub(1), (cx + 2).min(dims[0]));
                let (from, to) = (bins.start[row + x0] as usize, bins.start[row + x1] as usize);
                // Branch-free: every candidate's key is written at `len`, which advances only
                // for a pair (j > i, within its cutoff). The two tests as branches were
                // mispredicted about 1 500 times per build in case (b) (callgrind), half the
                // candidates having j < i. (`len < C` is predicted: it fails only on overflow.)
                for &j in &bins.balls[from..to] {
                    let j = j as usize;
                    let (dx, dy, dz) = (p.x[j] - xi, p.y[j] - yi, p.z[j] - zi);
                    let cut = ri + balls.radius[j] + skin;
                    let pair = (j > i) & (dx * dx + dy * dy + dz * dz < cut * cut);
                    if len < C {
                        out.key[len] = pair_key(i, j);
                    }
                    len += pair as usize;
                }
            }
        }
        // Ball i's partners come cell by cell: sorting them (a few) sorts the list, whose
        // keys are in i order already.
        if len <= C {
            insertion_sort(&mut out.key[first..len]);
        }
    }
    finish(balls, len, out, true)
}

/// Sorts a short slice in place.
fn insertion_sort(keys: &mut [u32]) {
    for a in 1..keys.len() {
        let k = keys[a];
        let mut b = a;
        while b > 0 && keys[b - 1] > k {
            keys[b] = keys[b - 1];
            b -= 1;
        }
        keys[b] = k;
    }
}

/// Writes into `out` every pair (i < j) with |x_i − x_j| < R_i + R_j + skin, sorted by key.
/// Returns the number of pairs needed if it exceeds the capacity.
pub fn build_pairs<H: Copy + Default, const N: usize, const C: usize>(
    balls: &Balls<N>,
    order: &[u32],
    skin: f64,
    r_max: f64,
    out: &mut PairTable<H, C>,
) -> Result<(), usize> {
    let n = order.len();
    let p = &balls.position;
    let mut len = 0usize;
    for a in 0..n {
        let i = order[a] as usize;
        let (xi, yi, zi, ri) = (p.x[i], p.y[i], p.z[i], balls.radius[i]);
        let reach = ri + r_max + skin;
        for b in a + 1..n {
            let j = order[b] as usize;
            let dx = p.x[j] - xi;
            if dx > reach {
                break;
            }
            let dy = p.y[j] - yi;
            let dz = p.z[j] - zi;
            let cut = ri + balls.radius[j] + skin;
            if dx * dx + dy * dy + dz * dz < cut * cut {
                if len < C {
                    out.key[len] = if i < j { pair_key(i, j) } else { pair_key(j, i) };
                }
                len += 1;
            }
        }
    }
    finish(balls, len, out, false)
}

/// The list's length, its keys sorted (unless they are), and the pair constants.
fn finish<H: Copy + Default, const N: usize, const C: usize>(balls: &Balls<N>, len: usize, out: &mut PairTable<H, C>, sorted: bool) -> Result<(), usize> {
    if len > C {
        return Err(len);
    }
    out.len = len;
    if !sorted {
        out.key[..len].sort_unstable();
    }
    debug_assert!(out.key[..len].windows(2).all(|w| w[0] < w[1]));
    for s in 0..len {
        let (i, j) = (key_i(out.key[s]), key_j(out.key[s]));
        out.r_eff[s] = effective(balls.radius[i], balls.radius[j]);
        out.m_eff[s] = effective(balls.mass[i], balls.mass[j]);
        out.i_eff[s] = effective(balls.inertia[i], balls.inertia[j]);
    }
    Ok(())
}

/// Carries the open contacts of `old` over to the freshly built `new` (both sorted by key).
/// An open contact of `old` missing from `new` is passed to `lost` (cannot happen while the
/// skin rule holds; handled so a contact is never dropped silently).
pub fn merge_history<H: Copy + Default, const C: usize>(
    old: &PairTable<H, C>,
    new: &mut PairTable<H, C>,
    mut lost: impl FnMut(usize),
) {
    let mut a = 0usize;
    for s in 0..new.len {
        let k = new.key[s];
        while a < old.len && old.key[a] < k {
            if old.active[a] {
                lost(a);
            }
            a += 1;
        }
        if a < old.len && old.key[a] == k {
            // Only an open contact's history and collision are carried: a closed entry's are
            // never read (a contact that opens starts both afresh; a checkpoint keeps the open
            // ones only).
            let open = old.active[a];
            new.active[s] = open;
            if open {
                new.history[s] = old.history[a];
                new.collision[s] = old.collision[a];
            }
            a += 1;
        } else {
            new.active[s] = false;
        }
    }
    while a < old.len {
        if old.active[a] {
            lost(a);
        }
        a += 1;
    }
}
