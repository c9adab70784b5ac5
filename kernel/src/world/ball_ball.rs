//! Ball–ball contacts: the neighbour list rebuild, the narrow phase and the laws.

use super::World;
use crate::collisions::CollisionAccumulator;
use crate::contacts::{key_i, key_j};
use crate::detect;
use crate::error::StepError;
use crate::law::{ContactLaw, Kinematics};
use crate::ledger::Channels;
use crate::math::{sqrt, Vec3};
use crate::profile::{Stage, StageTimer};
use super::ledger_pass::scratch_of;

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
        let stats = &mut self.collisions.ball_ball;
        let mut lost_spring = 0.0;
        detect::merge_history(old, new, |a| {
            // Cannot happen while the skin rule holds; end the collision rather than drop it.
            lost_spring += laws.ball_ball.separate(&old.history[a]).spring_term;
            stats.record(&old.collision[a], step_no);
        });
        ch.spring_term += lost_spring;
        self.current = 1 - self.current;
        self.build_position = self.balls.position;
        self.needs_rebuild = false;
        self.counters.neighbour_rebuilds += 1;
        self.counters.candidate_pairs = self.pairs[self.current].len as u64;
        Ok(())
    }

    #[inline(always)]
    pub(super) fn ball_ball_contacts(&mut self, step_no: u64, ch: &mut Channels, elastic: &mut f64, timer: &mut impl StageTimer) {
        let dt = self.cfg.dt;
        let inv_dt = 1.0 / dt;
        let law = &self.laws.ball_ball;
        let b = &mut self.balls;
        let t = &mut self.pairs[self.current];
        let mut open = 0u64;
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
                self.collisions.ball_ball.record(&t.collision[s], step_no);
                t.history[s] = L::History::default();
            }
        }
        self.n_active_pairs = n_touch;
        // Contact laws over the overlapping pairs, in key order.
        timer.enter(Stage::BallBallLaws);
        for a in 0..n_touch {
            let s = self.active_pairs[a] as usize;
            let k = t.key[s];
            let (i, j) = (key_i(k), key_j(k));
            let dx = b.position.x[i] - b.position.x[j];
            let dy = b.position.y[i] - b.position.y[j];
            let dz = b.position.z[i] - b.position.z[j];
            let r2 = dx * dx + dy * dy + dz * dz;
            let (ri, rj) = (b.radius[i], b.radius[j]);
            let rsum = ri + rj;
            let r = sqrt(r2);
            let nrm = Vec3::new(dx, dy, dz) * (1.0 / r);
            let delta = rsum - r;
            let wi = b.angular_velocity.get(i);
            let wj = b.angular_velocity.get(j);
            let v_rel = b.velocity.get(i) - b.velocity.get(j) - (wi * ri + wj * rj).cross(nrm);
            let v_n = v_rel.dot(nrm);
            let kin = Kinematics {
                delta_n: delta,
                normal: nrm,
                v_n,
                v_t: v_rel - nrm * v_n,
                omega_rel: wi - wj,
                r_eff: t.r_eff[s],
                m_eff: t.m_eff[s],
                lever_i: ri,
                lever_j: rj,
                inertia_eff: t.i_eff[s],
                dt,
                inv_dt,
            };
            if !t.active[s] {
                t.active[s] = true;
                t.history[s] = L::History::default();
                t.collision[s] = CollisionAccumulator { start_step: step_no, ..CollisionAccumulator::default() };
            }
            let out = law.evaluate(&mut t.history[s], &kin);
            let f = nrm * out.f_normal() + out.tangential.force;
            b.force.add(i, f);
            b.force.sub(j, f);
            let arm = nrm.cross(out.tangential.force);
            b.torque.add(i, arm * (-ri) + out.rolling.torque_i);
            b.torque.add(j, arm * (-rj) + out.rolling.torque_j);
            *elastic += out.stored();
            ch.sliding += out.tangential.slip;
            ch.spring_term += out.tangential.spring_term;
            t.collision[s].sliding += out.tangential.slip;
            self.pair_scratch[a] = scratch_of(&out, nrm, ri, rj);
            open += 1;
        }
        self.counters.open_ball_ball = open;
    }
}
