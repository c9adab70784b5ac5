//! The ledger pass after the kick: every open contact's dissipation at the mid-step velocities,
//! into the ledger's channels and the contact's collision accumulator (for a wall contact also
//! the sliding work its law gave this step).

use super::lanes_io::{gather, live_mask, load_scratch, LaneSum};
use super::World;
use crate::collisions::CollisionAccumulator;
use crate::contacts::{key_i, key_j, wall_key_parts, ScratchX};
use crate::law::lanes::{arr, neg, F, V};
use crate::law::ContactLaw;
use crate::ledger::{Channels, Flows};
use crate::math::Vec3;

impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    /// Books the dissipative channels with mid-step velocities v̄ = v_after − ½ Δv_kick, W
    /// contacts side by side.
    #[inline(always)]
    pub(super) fn ledger_pass<const W: usize>(&mut self, flows: &mut Flows, u: Vec3) {
        let dt = self.cfg.dt;
        let b = &self.balls;
        let (mv, mw) = (&self.mid_velocity, &self.mid_angular_velocity);
        let mid_v = |i: usize| mv.get(i);
        if self.cfg.drag.is_on() {
            for i in 0..b.len {
                let f = self.drag_force.get(i);
                flows.drag -= f.dot(mid_v(i) - u) * dt;
                flows.jar_work += f.dot(u) * dt;
            }
        }
        let t = &mut self.pairs[self.current];
        let n_pairs = self.n_active_pairs;
        let mut sums = [LaneSum::ZERO; 3];
        let mut a = 0usize;
        while a < n_pairs {
            let live = (n_pairs - a).min(W);
            let slot: [usize; W] = arr(|l| self.active_pairs[a + l.min(live - 1)] as usize);
            let key: [u32; W] = arr(|l| t.key[slot[l]]);
            let (bi, bj) = (arr(|l| key_i(key[l])), arr(|l| key_j(key[l])));
            let sc = &load_scratch::<W>(&self.pair_scratch, a, live);
            let (wi, wj) = (gather(mw, bi), gather(mw, bj));
            let v_rel = gather(mv, bi).sub(gather(mv, bj)).sub(wi.scale(sc.lever_i).add(wj.scale(sc.lever_j)).cross(sc.normal));
            let e = dissipation(sc, v_rel, wi, wj, dt);
            book_lanes(&mut sums, a, e, live);
            for l in 0..live {
                book(&mut t.collision[slot[l]], e, l);
            }
            a += live;
        }
        add_sums(&mut flows.ball_ball, sums);
        let mut sums = [LaneSum::ZERO; 3];
        let w = &mut self.walls;
        let uu = V::splat(u);
        let n_wall = self.n_wall_open;
        let mut a = 0usize;
        while a < n_wall {
            let live = (n_wall - a).min(W);
            let key: [u32; W] = arr(|l| self.wall_open.as_flattened()[a + l.min(live - 1)]);
            let (ball, slot): ([usize; W], [usize; W]) = (arr(|l| wall_key_parts(key[l]).0), arr(|l| wall_key_parts(key[l]).1));
            let sc = &load_scratch::<W>(&self.wall_scratch, a, live);
            let wi = gather(mw, ball);
            let v_rel = gather(mv, ball).sub(uu).sub(wi.scale(sc.lever_i).cross(sc.normal));
            let e = dissipation(sc, v_rel, wi, V::ZERO, dt);
            book_lanes(&mut sums, a, e, live);
            let slip = self.wall_slip.as_flattened();
            for l in 0..live {
                let acc = &mut w.collision[ball[l]][slot[l]];
                acc.sliding += slip[a + l];
                book(acc, e, l);
            }
            a += live;
        }
        add_sums(&mut flows.ball_wall, sums);
    }
}

/// Energies of W contacts over the step [J]: normal damping −F_n,d V̄_n dt, tangential
/// damping −F_t,d·V̄_t dt, rolling −(τ_i·ω̄_i + τ_j·ω̄_j) dt (the ledger's three channels), and
/// the paper's two other readings of Eq. (18) ([`crate::collisions::PaperTangential`]): the
/// damping term before the Coulomb limit −F_t,d^trial·V̄_t dt (the same bits as E_t while the
/// contact sticks) and that term scaled with the trial force to the limit.
#[inline(always)]
fn dissipation<const W: usize>(sc: &ScratchX<W>, v_rel_mid: V<W>, wi_mid: V<W>, wj_mid: V<W>, dt: f64) -> [F<W>; 5] {
    let dt = F::splat(dt);
    let v_n = v_rel_mid.dot(sc.normal);
    let v_t = v_rel_mid.sub(sc.normal.scale(v_n));
    let e_n = neg(sc.f_damp_n) * v_n * dt;
    let e_t = neg(sc.f_damp_t.dot(v_t)) * dt;
    let e_r = neg(sc.torque_i.dot(wi_mid) + sc.torque_j.dot(wj_mid)) * dt;
    let e_t_uncapped = neg(sc.f_damp_t_trial.dot(v_t)) * dt;
    let e_t_scaled = sc.trial_scale * e_t_uncapped;
    [e_n, e_t, e_r, e_t_uncapped, e_t_scaled]
}

/// The live lanes of a chunk's energies into the channels' per-lane sums.
#[inline(always)]
fn book_lanes<const W: usize>(sums: &mut [LaneSum; 3], a: usize, e: [F<W>; 5], live: usize) {
    let mask = live_mask(live);
    // The first three energies are the ledger's channels; the paper's readings go to collisions only.
    for (s, e) in sums.iter_mut().zip(e) {
        s.add(a, e, mask);
    }
}

/// The channels' sums of the pass (normal, tangential damping, rolling) into `ch`.
#[inline(always)]
fn add_sums(ch: &mut Channels, sums: [LaneSum; 3]) {
    ch.normal_damping += sums[0].total();
    ch.tangential_damping += sums[1].total();
    ch.rolling += sums[2].total();
}

/// Lane l of the energies into the contact's collision.
#[inline(always)]
fn book<const W: usize>(acc: &mut CollisionAccumulator, e: [F<W>; 5], l: usize) {
    let (e_n, e_t, e_r) = (e[0].0[l], e[1].0[l], e[2].0[l]);
    acc.normal_damping += e_n;
    acc.tangential_damping += e_t;
    acc.rolling += e_r;
    acc.tangential_uncapped += e[3].0[l];
    acc.tangential_scaled += e[4].0[l];
}
