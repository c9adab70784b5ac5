//! Ball–ball contacts: the neighbour list rebuild, the narrow phase and the laws.

use super::lanes_io::{gather, scratch_x4};
use super::World;
use crate::contacts::{key_i, key_j, PairTable, ScratchX4};
use crate::detect;
use crate::error::StepError;
use crate::law::lanes::{arr4, f4, neg, KinematicsX4, F4, LANES, V4};
use crate::law::ContactLaw;
use crate::ledger::Channels;
use crate::math::Vec3;
use crate::parallel::{Fork, MIN_CONTACTS_TO_SPLIT};
use crate::profile::{Stage, StageTimer};
use crate::state::Balls;


impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    pub(super) fn rebuild(&mut self, step_no: u64, ch: &mut Channels) -> Result<(), StepError> {
        let n = self.balls.len;
        detect::sort_by_x(&mut self.order[..n], &self.balls.position.x);
        let (old, new) = if self.current == 0 {
            let (a, b) = self.pairs.split_at_mut(1);
            (&a[0], &mut b[0])
        } else {
            let (a, b) = self.pairs.split_at_mut(1);
            (&b[0], &mut a[0])
        };
        if let Err(needed) = detect::build_pairs(&self.balls, &self.order[..n], self.skin, self.r_max, new) {
            return Err(StepError::ContactCapacity { needed, capacity: C, step: step_no });
        }
        let laws = &self.laws;
        let (stats, log) = (&mut self.collisions.ball_ball, &mut self.collision_log);
        let mut lost_spring = 0.0;
        detect::merge_history(old, new, |a| {
            // Cannot happen while the skin rule holds; end the collision rather than drop it.
            lost_spring += laws.ball_ball.separate(&old.history[a]).spring_term;
            log.end_pair(stats, &old.collision[a], step_no, old.key[a]);
        });
        ch.spring_term += lost_spring;
        self.current = 1 - self.current;
        self.build_position = self.balls.position;
        self.needs_rebuild = false;
        self.counters.neighbour_rebuilds += 1;
        self.counters.candidate_pairs = self.pairs[self.current].len as u64;
        Ok(())
    }

    #[inline(never)]
    pub(super) fn ball_ball_contacts<F: Fork>(&mut self, step_no: u64, ch: &mut Channels, elastic: &mut f64, timer: &mut impl StageTimer, fork: &F) {
        let dt = self.cfg.dt;
        let law = &self.laws.ball_ball;
        let b = &mut self.balls;
        let t = &mut self.pairs[self.current];
        // Narrow phase: which candidate pairs overlap (a tight loop), ending the collisions of
        // those that separated.
        timer.enter(Stage::NarrowPhase);
        let mut n_touch = 0usize;
        for s in 0..t.len {
            let k = t.key[s];
            let (i, j) = (key_i(k), key_j(k));
            let dx = b.position.x[i] - b.position.x[j];
            let dy = b.position.y[i] - b.position.y[j];
            let dz = b.position.z[i] - b.position.z[j];
            let r2 = dx * dx + dy * dy + dz * dz;
            let rsum = b.radius[i] + b.radius[j];
            if r2 < rsum * rsum {
                self.active_pairs[n_touch] = s as u32;
                n_touch += 1;
            } else if t.active[s] {
                t.active[s] = false;
                ch.spring_term += law.separate(&t.history[s]).spring_term;
                self.collision_log.end_pair(&mut self.collisions.ball_ball, &t.collision[s], step_no, k);
                t.history[s] = L::History::default();
            }
        }
        self.n_active_pairs = n_touch;
        // New contacts: fresh history, a new collision.
        for &s in &self.active_pairs[..n_touch] {
            let s = s as usize;
            if !t.active[s] {
                t.active[s] = true;
                t.history[s] = L::History::default();
                t.collision[s] = self.collision_log.open_pair(step_no, b, t.key[s]);
            }
        }
        // Contact laws over the overlapping pairs, in key order, four side by side; in two
        // halves (cut at a chunk boundary) when the host brings a second thread.
        timer.enter(Stage::BallBallLaws);
        let split = if n_touch >= MIN_CONTACTS_TO_SPLIT { (n_touch / 2) / LANES * LANES } else { n_touch };
        let touching = &self.active_pairs[..n_touch];
        let (lo, hi) = touching.split_at(split);
        // History slots of the two halves are disjoint and ordered (the list is in key order).
        let s_cut = if split < n_touch { hi[0] as usize } else { t.len };
        let PairTable { key, history, r_eff, m_eff, i_eff, .. } = t;
        let (h_lo, h_hi) = history.split_at_mut(s_cut);
        let pc = PairConstants { key, r_eff, m_eff, i_eff };
        let o = &mut self.pair_out;
        let (o_lo, o_hi) = o.split_at_mut(split);
        let (sc_lo, sc_hi) = self.pair_scratch.split_at_mut(split.div_ceil(LANES));
        let balls = &*b;
        if hi.is_empty() {
            pair_laws(law, balls, &pc, lo, h_lo, 0, o_lo, sc_lo, dt);
        } else {
            fork.join(
                || pair_laws(law, balls, &pc, lo, h_lo, 0, o_lo, sc_lo, dt),
                || pair_laws(law, balls, &pc, hi, h_hi, s_cut, o_hi, sc_hi, dt),
            );
        }
        // Scatter in contact order: every ball receives its additions in the same order,
        // whatever the split.
        for (a, &s) in touching.iter().enumerate() {
            let (s, k) = (s as usize, t.key[s as usize]);
            let (i, j) = (key_i(k), key_j(k));
            let out = &self.pair_out[a];
            b.force.add(i, out.force);
            b.force.sub(j, out.force);
            b.torque.add(i, out.torque_i);
            b.torque.add(j, out.torque_j);
            *elastic += out.stored;
            ch.sliding += out.slip;
            ch.spring_term += out.spring_term;
            t.collision[s].sliding += out.slip;
        }
        self.counters.open_ball_ball = n_touch as u64;
    }
}

/// What one open ball–ball contact gives the scatter after its law.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairOut {
    /// Force on i (−force on j) [N].
    pub force: Vec3,
    /// Torques on i and j [N m].
    pub torque_i: Vec3,
    pub torque_j: Vec3,
    /// Stored elastic energy, slip and spring-term energy of the step [J].
    pub stored: f64,
    pub slip: f64,
    pub spring_term: f64,
}

/// The pair table's read-only columns.
struct PairConstants<'a, const C: usize> {
    key: &'a [u32; C],
    r_eff: &'a [f64; C],
    m_eff: &'a [f64; C],
    i_eff: &'a [f64; C],
}

/// Laws of the open contacts `touching` (pair-table slots, in key order), four side by side:
/// histories in `history` (the table's slots from `s0` on), results in `out` and `scratch`
/// (one entry per contact, one chunk per four).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pair_laws<L: ContactLaw, const N: usize, const C: usize>(
    law: &L,
    b: &Balls<N>,
    pc: &PairConstants<'_, C>,
    touching: &[u32],
    history: &mut [L::History],
    s0: usize,
    out: &mut [PairOut],
    scratch: &mut [ScratchX4],
    dt: f64,
) {
    let inv_dt = 1.0 / dt;
    let n = touching.len();
    let mut a = 0usize;
    while a < n {
        let live = (n - a).min(LANES);
        // Lanes past the last contact repeat it; their results are dropped.
        let slot: [usize; LANES] = arr4(|l| touching[a + l.min(live - 1)] as usize);
        let key = arr4(|l| pc.key[slot[l]]);
        let (bi, bj) = (arr4(|l| key_i(key[l])), arr4(|l| key_j(key[l])));
        let p = &b.position;
        let d = V4 {
            x: f4(|l| p.x[bi[l]] - p.x[bj[l]]),
            y: f4(|l| p.y[bi[l]] - p.y[bj[l]]),
            z: f4(|l| p.z[bi[l]] - p.z[bj[l]]),
        };
        let ri = f4(|l| b.radius[bi[l]]);
        let rj = f4(|l| b.radius[bj[l]]);
        let vi = gather(&b.velocity, bi);
        let vj = gather(&b.velocity, bj);
        let wi = gather(&b.angular_velocity, bi);
        let wj = gather(&b.angular_velocity, bj);
        let r2 = d.norm2();
        let rsum = ri + rj;
        let r = r2.sqrt();
        let nrm = d.scale(F4::ONE / r);
        let v_rel = vi.sub(vj).sub(wi.scale(ri).add(wj.scale(rj)).cross(nrm));
        let v_n = v_rel.dot(nrm);
        let kin = KinematicsX4 {
            delta_n: rsum - r,
            normal: nrm,
            v_n,
            v_t: v_rel.sub(nrm.scale(v_n)),
            omega_rel: wi.sub(wj),
            r_eff: f4(|l| pc.r_eff[slot[l]]),
            m_eff: f4(|l| pc.m_eff[slot[l]]),
            lever_i: ri,
            lever_j: rj,
            inertia_eff: f4(|l| pc.i_eff[slot[l]]),
            dt,
            inv_dt,
        };
        let mut hist = arr4(|l| history[slot[l] - s0]);
        let o = law.evaluate_x4(&mut hist, &kin);
        let f = nrm.scale(o.f_normal()).add(o.tangential.force);
        let arm = nrm.cross(o.tangential.force);
        let torque_i = arm.scale(neg(ri)).add(o.rolling.torque_i);
        let torque_j = arm.scale(neg(rj)).add(o.rolling.torque_j);
        let (f, torque_i, torque_j) = (f.lanes(), torque_i.lanes(), torque_j.lanes());
        let (stored, slip, spring) = (o.stored().to_array(), o.tangential.slip.to_array(), o.tangential.spring_term.to_array());
        scratch[a / LANES] = scratch_x4(&o, nrm, ri, rj);
        for l in 0..live {
            history[slot[l] - s0] = hist[l];
            out[a + l] = PairOut { force: f[l], torque_i: torque_i[l], torque_j: torque_j[l], stored: stored[l], slip: slip[l], spring_term: spring[l] };
        }
        a += live;
    }
}
