//! The ledger pass after the kick: every open contact's dissipation at the mid-step velocities,
//! into the ledger's channels and the contact's collision accumulator.

use super::World;
use crate::collisions::CollisionAccumulator;
use crate::contacts::{key_i, key_j, Scratch};
use crate::law::lanes::{arr4, ContactOutputX4, F4, LANES, V4};
use crate::law::ContactLaw;
use crate::ledger::{Channels, Flows};
use crate::math::Vec3;

impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    /// Books the dissipative channels with mid-step velocities v̄ = v_after − ½ Δv_kick.
    #[inline(never)]
    pub(super) fn ledger_pass(&mut self, flows: &mut Flows, u: Vec3) {
        let dt = self.cfg.dt;
        let b = &self.balls;
        let (mv, mw) = (&self.mid_velocity, &self.mid_angular_velocity);
        let mid_v = |i: usize| mv.get(i);
        let mid_w = |i: usize| mw.get(i);
        if self.cfg.drag.is_on() {
            for i in 0..b.len {
                let f = self.drag_force.get(i);
                flows.drag -= f.dot(mid_v(i) - u) * dt;
                flows.jar_work += f.dot(u) * dt;
            }
        }
        let t = &mut self.pairs[self.current];
        for a in 0..self.n_active_pairs {
            let s = self.active_pairs[a] as usize;
            let k = t.key[s];
            let (i, j) = (key_i(k), key_j(k));
            let sc = &self.pair_scratch[a];
            let (wi, wj) = (mid_w(i), mid_w(j));
            let v_rel = mid_v(i) - mid_v(j) - (wi * sc.lever_i + wj * sc.lever_j).cross(sc.normal);
            let e = dissipation(sc, v_rel, wi, wj, dt);
            book(&mut flows.ball_ball, &mut t.collision[s], e);
        }
        let w = &mut self.walls;
        let keys = &self.wall_open.as_flattened()[..self.n_wall_open];
        let scratch = &self.wall_scratch.as_flattened()[..self.n_wall_open];
        for (&key, sc) in keys.iter().zip(scratch) {
            let (i, slot) = ((key >> 2) as usize, (key & 3) as usize);
            let wi = mid_w(i);
            let v_rel = mid_v(i) - u - (wi * sc.lever_i).cross(sc.normal);
            let e = dissipation(sc, v_rel, wi, Vec3::ZERO, dt);
            book(&mut flows.ball_wall, &mut w.collision[i][slot], e);
        }
    }
}

/// What the ledger pass needs of four contacts: geometry, and the dissipative forces and
/// torques they applied.
#[inline(always)]
pub(super) fn scratch_x4(out: &ContactOutputX4, normal: V4, lever_i: F4, lever_j: F4) -> [Scratch; LANES] {
    let (n, d, ti, tj) = (normal.lanes(), out.tangential.damping.lanes(), out.rolling.torque_i.lanes(), out.rolling.torque_j.lanes());
    let (li, lj, fd) = (lever_i.to_array(), lever_j.to_array(), out.normal.f_damping.to_array());
    arr4(|l| Scratch {
        normal: n[l],
        lever_i: li[l],
        lever_j: lj[l],
        f_damp_n: fd[l],
        f_damp_t: d[l],
        torque_i: ti[l],
        torque_j: tj[l],
    })
}

/// (normal damping, tangential damping, rolling) energy of one contact over the step [J].
#[inline(always)]
fn dissipation(sc: &Scratch, v_rel_mid: Vec3, wi_mid: Vec3, wj_mid: Vec3, dt: f64) -> (f64, f64, f64) {
    let v_n = v_rel_mid.dot(sc.normal);
    let v_t = v_rel_mid - sc.normal * v_n;
    let e_n = -sc.f_damp_n * v_n * dt;
    let e_t = -sc.f_damp_t.dot(v_t) * dt;
    let e_r = -(sc.torque_i.dot(wi_mid) + sc.torque_j.dot(wj_mid)) * dt;
    (e_n, e_t, e_r)
}

#[inline(always)]
fn book(ch: &mut Channels, acc: &mut CollisionAccumulator, (e_n, e_t, e_r): (f64, f64, f64)) {
    ch.normal_damping += e_n;
    ch.tangential_damping += e_t;
    ch.rolling += e_r;
    acc.normal_damping += e_n;
    acc.tangential_damping += e_t;
    acc.rolling += e_r;
}
