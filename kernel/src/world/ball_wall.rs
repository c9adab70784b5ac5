//! Ball–wall contacts: which balls touch which wall (the distances of W balls at a time,
//! then the bookkeeping of the lanes that touch or had a contact), and the laws on the open
//! contacts, W side by side, with the jar's force and torque.

use super::lanes_io::{gather, live_mask, scratch_lanes, store_scratch, LaneSum, LaneSumV};
use super::World;
use crate::contacts::{wall_key, wall_key_parts, ScratchX};
use crate::error::StepError;
use crate::law::lanes::{arr, fw, neg, KinematicsX, F, V};
use crate::law::ContactLaw;
use crate::ledger::Channels;
use crate::math::Vec3;
use crate::profile::{Stage, StageTimer};

impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    /// Wall tests: fills the open wall contacts of this step (ball then slot order) with their
    /// overlap and normal, opens new contacts and ends those that separated. The distances of
    /// W balls to the three walls side by side; the bookkeeping only for the lanes that
    /// touch a wall or had a contact.
    #[inline(always)]
    pub(super) fn wall_tests<const W: usize>(&mut self, step_no: u64, ch: &mut Channels) -> Result<(), StepError> {
        let law = &self.laws.ball_wall;
        let jar = self.cfg.jar;
        let shape = self.cfg.walls;
        let x_jar = V::splat(self.jar_position);
        let b = &self.balls;
        let w = &mut self.walls;
        let n = b.len;
        let mut open = 0usize;
        let mut a = 0usize;
        while a < n {
            let live = (n - a).min(W);
            // Lanes past the last ball repeat it; they are never booked.
            let ball: [usize; W] = arr(|l| a + l.min(live - 1));
            let p = gather(&b.position, ball).sub(x_jar);
            let r = fw(|l| b.radius[ball[l]]);
            let walls = shape.distances_lanes(&jar, p);
            // `arr`, not `[T; 3]::map`: the compiler does not inline `map`, and the lanes' operations
            // in it were compiled for the baseline and called (the AVX-512 wall tests 4× slower).
            let touch: [u32; 3] = arr(|k| walls[k].0.cmp_lt(r).move_mask());
            // Per lane, the slots that touch or had a contact (bit k: slot k).
            let busy: [u32; W] = arr(|l| {
                let open_before = &w.active[ball[l]];
                let t = ((touch[0] >> l) & 1) | ((touch[1] >> l) & 1) << 1 | ((touch[2] >> l) & 1) << 2;
                t | (open_before[0] as u32) | (open_before[1] as u32) << 1 | (open_before[2] as u32) << 2
            });
            if busy.iter().fold(0, |acc, b| acc | b) == 0 {
                a += live;
                continue;
            }
            let dist: [[f64; W]; 3] = arr(|k| walls[k].0.to_array());
            let nrm: [[Vec3; W]; 3] = arr(|k| walls[k].1.lanes());
            for l in 0..live {
                let i = a + l;
                let ri = b.radius[i];
                let mut bits = busy[l];
                while bits != 0 {
                    let slot = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let d = dist[slot][l];
                    if !(d < ri) {
                        if w.active[i][slot] {
                            w.active[i][slot] = false;
                            ch.spring_term += law.separate(&w.history[i][slot]).spring_term;
                            self.collision_log.end_wall(&mut self.collisions.ball_wall, &w.collision[i][slot], step_no, i, slot);
                            w.history[i][slot] = L::History::default();
                        }
                        continue;
                    }
                    let delta = ri - d;
                    if !(delta < ri) {
                        return Err(StepError::Escaped { ball: i, step: step_no });
                    }
                    if !w.active[i][slot] {
                        w.active[i][slot] = true;
                        w.history[i][slot] = L::History::default();
                        w.collision[i][slot] = self.collision_log.open_wall(step_no, b, i, nrm[slot][l], self.jar_drift_velocity);
                    }
                    push_open(&mut self.wall_open, &mut self.wall_delta, &mut self.wall_normal, &mut open, wall_key(i, slot), delta, nrm[slot][l]);
                }
            }
            a += live;
        }
        self.n_wall_open = open;
        self.counters.open_ball_wall = open as u64;
        Ok(())
    }

    /// Wall laws on the open wall contacts, W side by side; forces and torques scattered in
    /// contact order; the jar's spring and damping force and the Eq. (24) torque summed.
    #[inline(always)]
    pub(super) fn wall_laws<const W: usize>(
        &mut self,
        ch: &mut Channels,
        elastic: &mut f64,
        wall_spring: &mut Vec3,
        wall_damp: &mut Vec3,
        torque_eq24: &mut f64,
        timer: &mut impl StageTimer,
    ) {
        timer.enter(Stage::WallLaws);
        let n_open = self.n_wall_open;
        let mut s = WallSums::ZERO;
        // The full chunks with `live` a constant (no lane masked or repeated, the scatter a
        // fixed four lanes), then the last, partial one. Instructions per open contact
        // (callgrind, `mesh_profile CASE 2000 1 mesh|analytic`, the same bits): mesh (a)
        // 266 → 263, (b) 229 → 213; analytic (a) 258 → 250, (b) 228 → 212. Tried and
        // dropped: the last one or two contacts through the scalar law (the same bits, mesh
        // (a) 241 → 229 instructions per contact, (b) 196 → 192), slower in time (wall laws
        // over wall tests, `mesh_profile ab 20000 3`, medians of 5 interleaved runs: (a)
        // analytic 1.65 → 1.81, mesh 0.53 → 0.57; the scalar law's branches).
        let mut a = 0usize;
        while a < n_open {
            let live = (n_open - a).min(W);
            self.wall_chunk::<W>(a, live, &mut s);
            a += live;
        }
        *wall_damp += s.damp.total();
        *wall_spring += s.spring.total();
        *torque_eq24 += s.eq24.total();
        *elastic += s.stored.total();
        ch.sliding += s.slip.total();
        ch.spring_term += s.spring_term.total();
    }

    /// The wall laws on the open wall contacts a … a + live − 1 (live ≤ W), side by side; the
    /// lanes past the last contact repeat it and are neither summed nor scattered.
    #[inline(always)]
    fn wall_chunk<const W: usize>(&mut self, a: usize, live: usize, s: &mut WallSums) {
        let dt = self.cfg.dt;
        let inv_dt = 1.0 / dt;
        let law = &self.laws.ball_wall;
        let u = V::splat(self.jar_drift_velocity);
        let c4 = V::splat(self.jar.orbit_centre);
        let b = &mut self.balls;
        let w = &mut self.walls;
        let k: [usize; W] = arr(|l| a + l.min(live - 1));
        let key: [u32; W] = arr(|l| self.wall_open.as_flattened()[k[l]]);
        let ball = arr(|l| wall_key_parts(key[l]).0);
        // The key i·WALL_SLOTS + s is the index of ball i's slot s in the flattened wall
        // table: one index instead of two (callgrind, per open contact: mesh (a) 263 → 251,
        // (b) 213 → 204; analytic (a) 250 → 239, (b) 212 → 203).
        let entry: [usize; W] = arr(|l| key[l] as usize);
        let nrm = V::from_lanes(arr(|l| self.wall_normal.as_flattened()[k[l]]));
        let ri = fw(|l| b.radius[ball[l]]);
        let wi = gather(&b.angular_velocity, ball);
        let v_rel = gather(&b.velocity, ball).sub(u).sub(wi.scale(ri).cross(nrm));
        let v_n = v_rel.dot(nrm);
        let kin = KinematicsX {
            delta_n: fw(|l| self.wall_delta.as_flattened()[k[l]]),
            normal: nrm,
            v_n,
            v_t: v_rel.sub(nrm.scale(v_n)),
            omega_rel: wi,
            r_eff: ri,
            m_eff: fw(|l| b.mass[ball[l]]),
            lever_i: ri,
            lever_j: F::ZERO,
            inertia_eff: fw(|l| b.inertia[ball[l]]),
            dt,
            inv_dt,
        };
        let mut hist: [L::History; W] = arr(|l| w.history.as_flattened()[entry[l]]);
        let out = law.evaluate_lanes(&mut hist, &kin);
        let f = nrm.scale(out.f_normal()).add(out.tangential.force);
        let arm = nrm.cross(out.tangential.force);
        let torque = arm.scale(neg(ri)).add(out.rolling.torque_i);
        let damp = nrm.scale(out.normal.f_damping).add(out.tangential.damping);
        // Eq. (24): the ball's force on the jar (−f) at the contact point, about the orbit
        // centre: ((x − n R) − c) × (−f), its z component.
        let arm24 = gather(&b.position, ball).sub(nrm.scale(ri)).sub(c4);
        let eq24 = arm24.x * neg(f.y) - arm24.y * neg(f.x);
        let mask = live_mask(live);
        s.damp.add(a, damp, mask);
        s.spring.add(a, f.sub(damp), mask);
        s.eq24.add(a, eq24, mask);
        s.stored.add(a, out.stored(), mask);
        s.slip.add(a, out.tangential.slip, mask);
        s.spring_term.add(a, out.tangential.spring_term, mask);
        // The wall does not turn: the ledger pass dots torque_j with a zero angular velocity
        // (±0 for any finite torque_j, which only the sign of a zero term can tell, and the
        // ledger's sums start at +0 and so are never −0: the same bits), so it is stored as
        // zero and the law's torque_j is never computed. Per open contact: mesh (a) 251 →
        // 241, (b) 204 → 196; analytic (a) 239 → 230, (b) 203 → 195.
        store_scratch(&mut self.wall_scratch, a, live, &ScratchX { torque_j: V::ZERO, ..scratch_lanes(&out, nrm, ri, F::ZERO) });
        // The sliding work goes into the contacts' collisions in the ledger pass, which reads
        // those collisions anyway (callgrind, case (b): 71 L1 data misses a step fewer here).
        self.wall_slip.as_flattened_mut()[a..a + W].copy_from_slice(&out.tangential.slip.0);
        let (f, torque) = (f.lanes(), torque.lanes());
        for l in 0..live {
            let (i, e) = (ball[l], entry[l]);
            w.history.as_flattened_mut()[e] = hist[l];
            b.force.add(i, f[l]);
            b.torque.add(i, torque[l]);
        }
    }
}

/// Appends an open wall contact (its wall key, overlap δ [m] and normal) to this step's list,
/// the wall tests' output (ball then slot order), read by the wall laws and the ledger pass.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn push_open<const N: usize>(
    keys: &mut [[u32; crate::contacts::WALL_SLOTS]; N],
    deltas: &mut [[f64; crate::contacts::WALL_SLOTS]; N],
    normals: &mut [[Vec3; crate::contacts::WALL_SLOTS]; N],
    open: &mut usize,
    key: u32,
    delta: f64,
    normal: Vec3,
) {
    keys.as_flattened_mut()[*open] = key;
    deltas.as_flattened_mut()[*open] = delta;
    normals.as_flattened_mut()[*open] = normal;
    *open += 1;
}

/// The wall laws' per-lane sums (lanes_io::LaneSum), added to the step's totals at the end.
struct WallSums {
    damp: LaneSumV,
    spring: LaneSumV,
    eq24: LaneSum,
    stored: LaneSum,
    slip: LaneSum,
    spring_term: LaneSum,
}

impl WallSums {
    const ZERO: WallSums = WallSums {
        damp: LaneSumV::ZERO,
        spring: LaneSumV::ZERO,
        eq24: LaneSum::ZERO,
        stored: LaneSum::ZERO,
        slip: LaneSum::ZERO,
        spring_term: LaneSum::ZERO,
    };
}
