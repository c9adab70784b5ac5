//! The liquid-bridge stage ([`crate::law::liquid_bridge::LiquidBridge`], `WorldConfig::bridge`):
//! after the wall laws and before the kick, every bridge between a ball and an analytic wall or
//! two balls pushes along its normal; after the ledger pass its work is booked.
//!
//! A bridge exists from the step its gap first falls to the film thickness until the step its
//! gap exceeds the rupture distance: one bit per ball and wall slot, and the sorted keys of the
//! bridged ball pairs. Pairs are found by a sweep along x over the balls sorted by x (insertion
//! sort of last step's order, nearly sorted, so O(N) a step plus the pairs in reach), applied in
//! key order: the same bits for any thread count, and from a snapshot.

use super::World;
use crate::contacts::{key_i, key_j, pair_key};
use crate::error::StepError;
use crate::law::ContactLaw;
use crate::ledger::Flows;
use crate::math::Vec3;
use crate::snapshot::{SnapshotError, StateVisitor};

/// The bridges of a world with at most `N` balls and `C` bridged pairs.
pub(super) struct Bridges<const N: usize, const C: usize> {
    /// Bit k of `wall[i]`: ball i has a bridge to wall slot k (of [`crate::jar::Wall::ALL`]).
    wall: [u8; N],
    /// The sum of ball i's wall bridges' forces and torques this step [N], [N m] (for the ledger).
    wall_force: [Vec3; N],
    wall_torque: [Vec3; N],
    /// The bridged pairs' keys, sorted, in two buffers: `pairs[current]` is this step's.
    pairs: [[u32; C]; 2],
    current: usize,
    n_pairs: usize,
    /// Each bridged pair's force on ball i (key i < j) this step [N], and n × F_t of its
    /// tangential part [N] (the torques are −R_i n × F_t on i, −R_j n × F_t on j).
    pair_force: [Vec3; C],
    pair_moment: [Vec3; C],
    /// This step's pairs within the rupture distance.
    candidates: [u32; C],
    /// The balls by their x, from the last step.
    order: [u32; N],
    n_order: usize,
}

impl<const N: usize, const C: usize> Bridges<N, C> {
    pub(super) const fn new() -> Self {
        Bridges {
            wall: [0; N],
            wall_force: [Vec3::ZERO; N],
            wall_torque: [Vec3::ZERO; N],
            pairs: [[0; C]; 2],
            current: 0,
            n_pairs: 0,
            pair_force: [Vec3::ZERO; C],
            pair_moment: [Vec3::ZERO; C],
            candidates: [0; C],
            order: [0; N],
            n_order: 0,
        }
    }

    /// Saves or restores the bridges (wall bits of the first `balls` balls, the bridged pairs).
    pub(super) fn visit(&mut self, v: &mut impl StateVisitor, balls: usize) -> Result<(), SnapshotError> {
        for bits in self.wall[..balls].iter_mut() {
            let mut b = *bits as u64;
            v.u64(&mut b);
            if b > 0b111 {
                return Err(SnapshotError::Corrupt { what: "bridge wall bits" });
            }
            *bits = b as u8;
        }
        v.usize(&mut self.n_pairs);
        if self.n_pairs > C {
            let len = self.n_pairs;
            self.n_pairs = 0;
            return Err(SnapshotError::Capacity { what: "bridges", len, capacity: C });
        }
        let keys = &mut self.pairs[self.current];
        for s in 0..self.n_pairs {
            let mut k = keys[s] as u64;
            v.u64(&mut k);
            let (i, j) = ((k >> 16) as usize, (k & 0xFFFF) as usize);
            if k > u32::MAX as u64 || i >= j || j >= balls || (s > 0 && k as u32 <= keys[s - 1]) {
                self.n_pairs = 0;
                return Err(SnapshotError::Corrupt { what: "bridge key" });
            }
            keys[s] = k as u32;
        }
        self.n_order = 0;
        Ok(())
    }
}

impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    /// Every bridge's force this step, added to the balls' forces and torques: wall bridges ball
    /// by ball and slot by slot, then pair bridges in key order. A bridge forms at gap ≤ h_f and
    /// breaks at gap > d_r (`LiquidBridge::exists`); its normal n is the wall's inward normal, or
    /// from ball j to ball i; V_n and the slip V_t are those of the contact point (centre − R n)
    /// relative to the wall (which moves with the jar) or to ball j's; R*, m* those of the contact
    /// laws (R, m for a wall), the tangential mass 1/m_t = Σ (1/m + R²/I) over the bodies.
    #[inline(never)]
    pub(super) fn bridge_forces(&mut self, step_no: u64) -> Result<(), StepError> {
        let lb = self.cfg.bridge;
        let dt = self.cfg.dt;
        let (jar, shape, x_jar, u) = (self.cfg.jar, self.cfg.walls, self.jar_position, self.jar_drift_velocity);
        let b = &mut self.balls;
        let br = &mut self.bridges;
        let n = b.len;
        for i in 0..n {
            let (r, m) = (b.radius[i], b.mass[i]);
            let m_t = 1.0 / (b.inv_mass[i] + r * r * b.inv_inertia[i]);
            let (v, w) = (b.velocity.get(i) - u, b.angular_velocity.get(i));
            let mut bits = br.wall[i];
            let (mut f, mut torque) = (Vec3::ZERO, Vec3::ZERO);
            for (slot, (d, nrm)) in shape.distances(&jar, b.position.get(i) - x_jar).into_iter().enumerate() {
                let bit = 1u8 << slot;
                let gap = d - r;
                if !lb.exists(gap, bits & bit != 0) {
                    bits &= !bit;
                    continue;
                }
                bits |= bit;
                let v_cp = v + w.cross(nrm * -r);
                let v_n = v_cp.dot(nrm);
                let f_t = lb.tangential_force(gap, v_cp - nrm * v_n, r, m_t, dt);
                f += nrm * lb.force(gap, v_n, r, m, dt).total() + f_t;
                torque += (nrm * -r).cross(f_t);
            }
            br.wall[i] = bits;
            br.wall_force[i] = f;
            br.wall_torque[i] = torque;
            b.force.add(i, f);
            b.torque.add(i, torque);
        }
        if n < 2 {
            br.n_pairs = 0;
            return Ok(());
        }
        // The balls by x: last step's order, insertion-sorted (new balls appended).
        if br.n_order != n {
            for (k, o) in br.order[..n].iter_mut().enumerate() {
                *o = k as u32;
            }
            br.n_order = n;
        }
        let px = &b.position.x;
        for a in 1..n {
            let o = br.order[a];
            let mut c = a;
            while c > 0 && px[br.order[c - 1] as usize] > px[o as usize] {
                br.order[c] = br.order[c - 1];
                c -= 1;
            }
            br.order[c] = o;
        }
        // Pairs within the rupture distance: a sweep along x.
        let reach = 2.0 * self.r_max + lb.rupture_distance_m;
        let mut nc = 0usize;
        for a in 0..n {
            let i = br.order[a] as usize;
            let pi = b.position.get(i);
            for &oj in &br.order[a + 1..n] {
                let j = oj as usize;
                if px[j] - pi.x > reach {
                    break;
                }
                let gap = (b.position.get(j) - pi).norm() - b.radius[i] - b.radius[j];
                if gap > lb.rupture_distance_m {
                    continue;
                }
                if nc == C {
                    return Err(StepError::ContactCapacity { needed: nc + 1, capacity: C, step: step_no });
                }
                br.candidates[nc] = if i < j { pair_key(i, j) } else { pair_key(j, i) };
                nc += 1;
            }
        }
        br.candidates[..nc].sort_unstable();
        // This step's bridges: the candidates whose bridge holds or forms, in key order.
        let (old, new) = if br.current == 0 {
            let (a, c) = br.pairs.split_at_mut(1);
            (&a[0][..br.n_pairs], &mut c[0])
        } else {
            let (a, c) = br.pairs.split_at_mut(1);
            (&c[0][..br.n_pairs], &mut a[0])
        };
        let mut k = 0usize;
        let mut at_old = 0usize;
        for &key in &br.candidates[..nc] {
            while at_old < old.len() && old[at_old] < key {
                at_old += 1;
            }
            let before = at_old < old.len() && old[at_old] == key;
            let (i, j) = (key_i(key), key_j(key));
            let d = b.position.get(i) - b.position.get(j);
            let dist = d.norm();
            let (ri, rj) = (b.radius[i], b.radius[j]);
            let gap = dist - ri - rj;
            if !lb.exists(gap, before) {
                continue;
            }
            let nrm = d * (1.0 / dist);
            let v_cp = b.velocity.get(i) - b.velocity.get(j) + b.angular_velocity.get(i).cross(nrm * -ri) - b.angular_velocity.get(j).cross(nrm * rj);
            let v_n = v_cp.dot(nrm);
            let (mi, mj) = (b.mass[i], b.mass[j]);
            let r_eff = ri * rj / (ri + rj);
            let m_t = 1.0 / (b.inv_mass[i] + b.inv_mass[j] + ri * ri * b.inv_inertia[i] + rj * rj * b.inv_inertia[j]);
            let f_t = lb.tangential_force(gap, v_cp - nrm * v_n, r_eff, m_t, dt);
            let f = nrm * lb.force(gap, v_n, r_eff, mi * mj / (mi + mj), dt).total() + f_t;
            let moment = nrm.cross(f_t);
            b.force.add(i, f);
            b.force.sub(j, f);
            b.torque.add(i, moment * -ri);
            b.torque.add(j, moment * -rj);
            new[k] = key;
            br.pair_force[k] = f;
            br.pair_moment[k] = moment;
            k += 1;
        }
        br.n_pairs = k;
        br.current = 1 - br.current;
        Ok(())
    }

    /// Books this step's bridge forces with the mid-step velocities: −(F·(v̄_i − u) + τ·ω̄_i) dt
    /// per ball's wall bridges and −(F·(v̄_i − v̄_j) + τ_i·ω̄_i + τ_j·ω̄_j) dt per pair into the
    /// cohesion channels (exactly the work of the kick), F·u dt into the jar's work (the walls
    /// move with the jar).
    #[inline(never)]
    pub(super) fn book_bridges(&mut self, flows: &mut Flows, u: Vec3) {
        let dt = self.cfg.dt;
        let br = &self.bridges;
        let (mv, mw) = (&self.mid_velocity, &self.mid_angular_velocity);
        let r = &self.balls.radius;
        for i in 0..self.balls.len {
            let f = br.wall_force[i];
            if br.wall[i] != 0 {
                flows.ball_wall.cohesion -= (f.dot(mv.get(i) - u) + br.wall_torque[i].dot(mw.get(i))) * dt;
                flows.jar_work += f.dot(u) * dt;
            }
        }
        let keys = &br.pairs[br.current];
        for (k, &key) in keys[..br.n_pairs].iter().enumerate() {
            let (i, j) = (key_i(key), key_j(key));
            let m = br.pair_moment[k];
            let spin = (m * -r[i]).dot(mw.get(i)) + (m * -r[j]).dot(mw.get(j));
            flows.ball_ball.cohesion -= (br.pair_force[k].dot(mv.get(i) - mv.get(j)) + spin) * dt;
        }
    }

    /// Ball pairs and ball–wall slots that have a liquid bridge after the last step.
    pub fn bridge_count(&self) -> (usize, usize) {
        let br = &self.bridges;
        (br.n_pairs, br.wall[..self.balls.len].iter().map(|b| b.count_ones() as usize).sum())
    }
}
