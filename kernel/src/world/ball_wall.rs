//! Ball–wall contacts: which balls touch which wall, and the laws.

use super::World;
use crate::collisions::CollisionAccumulator;
use crate::error::StepError;
use crate::jar::Wall;
use crate::law::{ContactLaw, Kinematics};
use crate::ledger::Channels;
use crate::math::Vec3;
use super::ledger_pass::scratch_of;

impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    #[inline(always)]
    pub(super) fn ball_wall_contacts(
        &mut self,
        step_no: u64,
        ch: &mut Channels,
        elastic: &mut f64,
        wall_spring: &mut Vec3,
        wall_damp: &mut Vec3,
        torque_eq24: &mut f64,
    ) -> Result<(), StepError> {
        let dt = self.cfg.dt;
        let inv_dt = 1.0 / dt;
        let law = &self.laws.ball_wall;
        let jar = self.cfg.jar;
        let shape = self.cfg.walls;
        let x_jar = self.jar_position;
        let u = self.jar_drift_velocity;
        let centre = self.jar.orbit_centre;
        let b = &mut self.balls;
        let w = &mut self.walls;
        let mut open = 0u64;
        for i in 0..b.len {
            let x = b.position.get(i);
            let p = x - x_jar;
            let ri = b.radius[i];
            let was_open = w.active[i][0] | w.active[i][1] | w.active[i][2];
            if !was_open && shape.surely_clear(&jar, p, ri) {
                continue;
            }
            for (slot, &wall) in Wall::ALL.iter().enumerate() {
                let touching = shape.touching(&jar, wall, p, ri);
                let Some((dist, nrm)) = touching else {
                    if w.active[i][slot] {
                        w.active[i][slot] = false;
                        ch.spring_term += law.separate(&w.history[i][slot]).spring_term;
                        self.collisions.ball_wall.record(&w.collision[i][slot], step_no);
                        w.history[i][slot] = L::History::default();
                    }
                    continue;
                };
                let delta = ri - dist;
                if !(delta < ri) {
                    return Err(StepError::Escaped { ball: i, step: step_no });
                }
                let wi = b.angular_velocity.get(i);
                let v_rel = b.velocity.get(i) - u - (wi * ri).cross(nrm);
                let v_n = v_rel.dot(nrm);
                let kin = Kinematics {
                    delta_n: delta,
                    normal: nrm,
                    v_n,
                    v_t: v_rel - nrm * v_n,
                    omega_rel: wi,
                    r_eff: ri,
                    m_eff: b.mass[i],
                    lever_i: ri,
                    lever_j: 0.0,
                    inertia_eff: b.inertia[i],
                    dt,
                    inv_dt,
                };
                if !w.active[i][slot] {
                    w.active[i][slot] = true;
                    w.history[i][slot] = L::History::default();
                    w.collision[i][slot] = CollisionAccumulator { start_step: step_no, ..CollisionAccumulator::default() };
                }
                let out = law.evaluate(&mut w.history[i][slot], &kin);
                let f = nrm * out.f_normal() + out.tangential.force;
                b.force.add(i, f);
                let arm = nrm.cross(out.tangential.force);
                b.torque.add(i, arm * (-ri) + out.rolling.torque_i);
                let damp = nrm * out.normal.f_damping + out.tangential.damping;
                *wall_damp += damp;
                *wall_spring += f - damp;
                // Eq. (24): ball force on the jar (−f) at the contact point, about the orbit centre.
                let contact = x - nrm * ri;
                *torque_eq24 += (contact - centre).cross(-f).z;
                *elastic += out.stored();
                ch.sliding += out.tangential.slip;
                ch.spring_term += out.tangential.spring_term;
                w.collision[i][slot].sliding += out.tangential.slip;
                let k = open as usize;
                self.wall_open.as_flattened_mut()[k] = ((i as u32) << 2) | slot as u32;
                self.wall_scratch.as_flattened_mut()[k] = scratch_of(&out, nrm, ri, 0.0);
                open += 1;
            }
        }
        self.n_wall_open = open as usize;
        self.counters.open_ball_wall = open;
        Ok(())
    }
}
