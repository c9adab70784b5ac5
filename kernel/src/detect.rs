//! Contact detection, broad phase: a Verlet neighbour list with a skin, built by sweep and
//! prune along x. The narrow phase (exact overlap) runs every step over the list's pairs in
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
    if len > C {
        return Err(len);
    }
    out.len = len;
    out.key[..len].sort_unstable();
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
            new.active[s] = old.active[a];
            new.history[s] = old.history[a];
            new.collision[s] = old.collision[a];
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
