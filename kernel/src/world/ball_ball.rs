//! Ball–ball contacts: the neighbour list rebuild, the narrow phase and the laws.

use super::lanes_io::{gather, scratch_lanes, store_scratch};
use super::World;
use crate::collisions::CollisionAccumulator;
use crate::contacts::{key_i, key_j, PairTable, ScratchX4};
use crate::detect;
use crate::error::StepError;
use crate::law::lanes::{arr, fw, neg, KinematicsX, F, LANES, V};
use crate::law::ContactLaw;
use crate::ledger::Channels;
use crate::math::Vec3;
use crate::parallel::{Fork, MIN_CONTACTS_TO_SPLIT};
use crate::profile::{PairPart, Stage, StageTimer};
use crate::state::{Axes, Balls};


impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    pub(super) fn rebuild(&mut self, step_no: u64, ch: &mut Channels) -> Result<(), StepError> {
        let n = self.balls.len;
        let (old, new) = if self.current == 0 {
            let (a, b) = self.pairs.split_at_mut(1);
            (&a[0], &mut b[0])
        } else {
            let (a, b) = self.pairs.split_at_mut(1);
            (&b[0], &mut a[0])
        };
        if let Err(needed) = detect::build_pairs_binned(&self.balls, &mut self.order[..n], &mut self.bins, self.skin, self.r_max, new) {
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
        // Only the balls' entries (drift reads no other), not the whole capacity.
        self.build_position.copy_first(&self.balls.position, n);
        self.needs_rebuild = false;
        self.counters.neighbour_rebuilds += 1;
        self.counters.candidate_pairs = self.pairs[self.current].len as u64;
        Ok(())
    }

    /// The narrow phase and the pair laws, W contacts side by side, in blocks of B chunks.
    #[inline(always)]
    pub(super) fn ball_ball_contacts<Fk: Fork, const W: usize, const B: usize>(
        &mut self,
        step_no: u64,
        ch: &mut Channels,
        elastic: &mut f64,
        timer: &mut impl StageTimer,
        fork: &Fk,
    ) where
        PairBlocks<L::History>: BlocksOf<L::History, W, B>,
    {
        let dt = self.cfg.dt;
        let law = &self.laws.ball_ball;
        let b = &mut self.balls;
        let t = &mut self.pairs[self.current];
        // Narrow phase: which candidate pairs overlap (a tight loop), ending the collisions of
        // those that separated. The overlap test is a branch the predictor learns (the list and
        // its contacts change little from step to step). Measured slower, and not kept: four
        // pairs side by side with lane masks (case (c) 63-66 -> 65-67 us per step, (b)
        // 11.3-11.9 -> 12.1-12.2); branch-free loops, touching slots from the front and ended
        // ones from the back (3.5 against 2.8 ns per pair), or every slot written and the count
        // advanced by the test (case (b) 715 -> 817 ns per step, stage_profile minima of 25).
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
        // Contact laws over the overlapping pairs, in key order, four side by side, in blocks
        // (kinematics, then laws, then the scatter of each block); in two halves (cut at a
        // chunk boundary) when the host brings a second thread.
        timer.enter(Stage::BallBallLaws);
        // (At a multiple of four as well: the ledger scratch is stored in four-contact chunks.)
        // One thread does not split: on case (c) the halves' buffers and second scatter cost
        // 26.4 against 21.7 ns per open contact (AVX-512) and 346 against 303 instructions
        // (AVX2, callgrind) (`--example floor`).
        let unit = W.max(LANES);
        let split = if Fk::PARALLEL && n_touch >= MIN_CONTACTS_TO_SPLIT { (n_touch / 2) / unit * unit } else { n_touch };
        let touching = &self.active_pairs[..n_touch];
        let PairTable { key, history, collision, r_eff, m_eff, i_eff, .. } = t;
        let pc = PairConstants { key, r_eff, m_eff, i_eff };
        let Balls { position, velocity, angular_velocity, radius, force, torque, .. } = b;
        let state = BallsIn { position, velocity, angular_velocity, radius };
        let mut sums = Sums { elastic: *elastic, sliding: ch.sliding, spring_term: ch.spring_term };
        if split == n_touch {
            // One thread: each block's results go straight to the balls. On eight lanes, a
            // last chunk of four contacts or fewer runs on four lanes (the same bits: a lane's
            // result does not depend on the width; the scratch is in four-lane chunks). Case
            // (a), 3–8 open pairs: the stage 261 → 241 ns per step, (b) 2 412 → 2 388 (medians
            // of 12 and 10 interleaved `stage_profile` runs, AVX-512, 2-core EPYC Zen 5).
            let n_wide = if cfg!(target_arch = "x86_64") && W == 8 && n_touch % 8 <= 4 { n_touch / 8 * 8 } else { n_touch };
            let (wide, tail) = touching.split_at(n_wide);
            let mut scatter = Scatter { key: pc.key, touching: wide, force, torque, collision, sums: &mut sums };
            let blk = &mut self.pair_blocks.get()[0];
            pair_laws(law, &state, &pc, wide, &mut history[..], 0, &mut self.pair_scratch, blk, dt, &mut scatter, timer);
            #[cfg(target_arch = "x86_64")]
            if !tail.is_empty() {
                let Scatter { force, torque, collision, sums, .. } = scatter;
                let mut scatter = Scatter { key: pc.key, touching: tail, force, torque, collision, sums };
                let blk = &mut BlocksOf::<L::History, 4, 8>::get(&mut self.pair_blocks)[0];
                let scratch = &mut self.pair_scratch[n_wide / LANES..];
                pair_laws(law, &state, &pc, tail, &mut history[..], 0, scratch, blk, dt, &mut scatter, timer);
            }
            #[cfg(not(target_arch = "x86_64"))]
            let _ = tail; // (empty: eight lanes are an x86-64 path)
        } else {
            // Two halves into per-contact buffers (disjoint slices), then one scatter in contact
            // order: every ball receives its additions in the same order as on one thread.
            let (lo, hi) = touching.split_at(split);
            // History slots of the two halves are disjoint and ordered (the list is in key order).
            let s_cut = hi[0] as usize;
            let (h_lo, h_hi) = history.split_at_mut(s_cut);
            let (o_lo, o_hi) = self.pair_out.split_at_mut(split);
            let (sc_lo, sc_hi) = self.pair_scratch.split_at_mut(split.div_ceil(LANES));
            let (state, pc) = (&state, &pc);
            let [blk_lo, blk_hi] = self.pair_blocks.get();
            // Each half in the function of this world's SIMD path (the host's threads call the
            // closures from code that was not compiled for it).
            let half_lo = PairHalf { law, b: state, pc, touching: lo, history: h_lo, s0: 0, scratch: sc_lo, blk: blk_lo, dt, out: o_lo };
            let half_hi = PairHalf { law, b: state, pc, touching: hi, history: h_hi, s0: s_cut, scratch: sc_hi, blk: blk_hi, dt, out: o_hi };
            fork.join(|| crate::simd::run_for_width::<W, _>(half_lo), || crate::simd::run_for_width::<W, _>(half_hi));
            let mut scatter = Scatter { key: pc.key, touching, force, torque, collision, sums: &mut sums };
            for (a, out) in self.pair_out[..n_touch].iter().enumerate() {
                scatter.one(a, out);
            }
        }
        *elastic = sums.elastic;
        ch.sliding = sums.sliding;
        ch.spring_term = sums.spring_term;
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

/// [`PairOut`] of W contacts, in lanes (what the law pass leaves the scatter of its block).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PairOutX<const W: usize> {
    force: V<W>,
    torque_i: V<W>,
    torque_j: V<W>,
    stored: F<W>,
    slip: F<W>,
    spring_term: F<W>,
}

impl<const W: usize> PairOutX<W> {
    #[inline(always)]
    fn lane(&self, l: usize) -> PairOut {
        PairOut {
            force: self.force.lane(l),
            torque_i: self.torque_i.lane(l),
            torque_j: self.torque_j.lane(l),
            stored: self.stored.0[l],
            slip: self.slip.0[l],
            spring_term: self.spring_term.0[l],
        }
    }
}

/// The pair table's read-only columns.
struct PairConstants<'a, const C: usize> {
    key: &'a [u32; C],
    r_eff: &'a [f64; C],
    m_eff: &'a [f64; C],
    i_eff: &'a [f64; C],
}

/// The ball state the laws read (the forces and torques they write are the scatter's).
struct BallsIn<'a, const N: usize> {
    position: &'a Axes<N>,
    velocity: &'a Axes<N>,
    angular_velocity: &'a Axes<N>,
    radius: &'a [f64; N],
}

/// The step's sums over the open pairs: stored elastic energy, slip and spring terms [J].
struct Sums {
    elastic: f64,
    sliding: f64,
    spring_term: f64,
}

/// The scatter of the pair laws' results to the balls, in contact order.
struct Scatter<'a, const N: usize, const C: usize> {
    key: &'a [u32; C],
    touching: &'a [u32],
    force: &'a mut Axes<N>,
    torque: &'a mut Axes<N>,
    collision: &'a mut [CollisionAccumulator; C],
    sums: &'a mut Sums,
}

impl<const N: usize, const C: usize> Scatter<'_, N, C> {
    /// Contact a (index into `touching`).
    #[inline(always)]
    fn one(&mut self, a: usize, out: &PairOut) {
        let s = self.touching[a] as usize;
        let k = self.key[s];
        let (i, j) = (key_i(k), key_j(k));
        self.force.add(i, out.force);
        self.force.sub(j, out.force);
        self.torque.add(i, out.torque_i);
        self.torque.add(j, out.torque_j);
        self.sums.elastic += out.stored;
        self.sums.sliding += out.slip;
        self.sums.spring_term += out.spring_term;
        self.collision[s].sliding += out.slip;
    }
}

/// Where [`pair_laws`] leaves each block's results (a trait, not a closure: the compiler need
/// not inline a closure, and one left out of line is compiled for the baseline).
trait PairSink<const W: usize> {
    /// The contacts of a block, from contact a0 on.
    fn block(&mut self, a0: usize, out: &[PairOutX<W>]);
}

impl<const N: usize, const C: usize, const W: usize> PairSink<W> for Scatter<'_, N, C> {
    #[inline(always)]
    fn block(&mut self, a0: usize, out: &[PairOutX<W>]) {
        let n = self.touching.len();
        for (c, o) in out.iter().enumerate() {
            let a = a0 + c * W;
            for l in 0..(n - a).min(W) {
                self.one(a + l, &o.lane(l));
            }
        }
    }
}

/// The lanes of each block into per-contact buffers (the two-thread path).
struct Keep<'a>(&'a mut [PairOut]);

impl<const W: usize> PairSink<W> for Keep<'_> {
    #[inline(always)]
    fn block(&mut self, a0: usize, out: &[PairOutX<W>]) {
        let n = self.0.len();
        for (c, o) in out.iter().enumerate() {
            let a = a0 + c * W;
            for l in 0..(n - a).min(W) {
                self.0[a + l] = o.lane(l);
            }
        }
    }
}

/// One half of the pair laws on a host thread ([`pair_laws`] into per-contact buffers).
struct PairHalf<'a, 'b, L: ContactLaw, const N: usize, const C: usize, const W: usize, const B: usize> {
    law: &'a L,
    b: &'a BallsIn<'b, N>,
    pc: &'a PairConstants<'b, C>,
    touching: &'a [u32],
    history: &'a mut [L::History],
    s0: usize,
    scratch: &'a mut [ScratchX4],
    blk: &'a mut PairBlock<L::History, W, B>,
    dt: f64,
    out: &'a mut [PairOut],
}

impl<L: ContactLaw, const N: usize, const C: usize, const W: usize, const B: usize> crate::simd::Task for PairHalf<'_, '_, L, N, C, W, B> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        let out = self.out;
        pair_laws(self.law, self.b, self.pc, self.touching, self.history, self.s0, self.scratch, self.blk, self.dt, &mut Keep(out), &mut ());
    }
}

/// The working buffers of one block of B chunks of W contacts of the pair laws (one per
/// thread; in the world, so a step does not clear them). B chunks per block: the kinematics,
/// histories and results of a block stay in L1 between its passes, and each pass is a short
/// loop whose chunks the core overlaps (one loop with everything in it keeps a single chunk's
/// chain of square roots and divisions in flight).
#[derive(Clone, Copy, Debug)]
pub(super) struct PairBlock<H: Copy, const W: usize, const B: usize> {
    kin: [KinematicsX<W>; B],
    hist: [[H; W]; B],
    slots: [[usize; W]; B],
    out: [PairOutX<W>; B],
}

impl<H: Copy + Default, const W: usize, const B: usize> PairBlock<H, W, B> {
    pub(super) fn new() -> Self {
        PairBlock {
            kin: [KinematicsX::default(); B],
            hist: [[H::default(); W]; B],
            slots: [[0; W]; B],
            out: [PairOutX::default(); B],
        }
    }
}

/// The block buffers of both widths, one pair (a block per half) each.
#[derive(Clone, Copy, Debug)]
pub(super) struct PairBlocks<H: Copy> {
    x2: [PairBlock<H, 2, 16>; 2],
    #[cfg(target_arch = "x86_64")]
    x4: [PairBlock<H, 4, 8>; 2],
    #[cfg(target_arch = "x86_64")]
    x8: [PairBlock<H, 8, 4>; 2],
}

impl<H: Copy + Default> PairBlocks<H> {
    pub(super) fn new() -> Self {
        PairBlocks {
            x2: [PairBlock::new(); 2],
            #[cfg(target_arch = "x86_64")]
            x4: [PairBlock::new(); 2],
            #[cfg(target_arch = "x86_64")]
            x8: [PairBlock::new(); 2],
        }
    }
}

/// The block buffers of W lanes and B chunks.
pub(super) trait BlocksOf<H: Copy, const W: usize, const B: usize> {
    fn get(&mut self) -> &mut [PairBlock<H, W, B>; 2];
}

impl<H: Copy> BlocksOf<H, 2, 16> for PairBlocks<H> {
    #[inline(always)]
    fn get(&mut self) -> &mut [PairBlock<H, 2, 16>; 2] {
        &mut self.x2
    }
}

#[cfg(target_arch = "x86_64")]
impl<H: Copy> BlocksOf<H, 4, 8> for PairBlocks<H> {
    #[inline(always)]
    fn get(&mut self) -> &mut [PairBlock<H, 4, 8>; 2] {
        &mut self.x4
    }
}

#[cfg(target_arch = "x86_64")]
impl<H: Copy> BlocksOf<H, 8, 4> for PairBlocks<H> {
    #[inline(always)]
    fn get(&mut self) -> &mut [PairBlock<H, 8, 4>; 2] {
        &mut self.x8
    }
}

/// Laws of the open contacts `touching` (pair-table slots, in key order), W side by side,
/// a block of B chunks at a time: kinematics of the block's chunks, then their laws, then `sink.block(a0, out)`
/// with the block's results (a0: the block's first contact). Histories in `history` (the
/// table's slots from `s0` on), the ledger's scratch in `scratch` (one per chunk). `timer` is
/// told as each block enters each [`PairPart`] (`()`: nothing).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pair_laws<L: ContactLaw, const N: usize, const C: usize, const W: usize, const B: usize>(
    law: &L,
    b: &BallsIn<'_, N>,
    pc: &PairConstants<'_, C>,
    touching: &[u32],
    history: &mut [L::History],
    s0: usize,
    scratch: &mut [ScratchX4],
    blk: &mut PairBlock<L::History, W, B>,
    dt: f64,
    sink: &mut impl PairSink<W>,
    timer: &mut impl StageTimer,
) {
    let inv_dt = 1.0 / dt;
    let n = touching.len();
    let n_chunks = n.div_ceil(W);
    let PairBlock { kin, hist, slots, out } = blk;
    let mut c0 = 0usize;
    while c0 < n_chunks {
        let nb = (n_chunks - c0).min(B);
        // Kinematics and histories of the block's chunks.
        timer.part(PairPart::Gather);
        for c in 0..nb {
            let a = (c0 + c) * W;
            let live = (n - a).min(W);
            // Lanes past the last contact repeat it; their results are dropped. One load per
            // lane: AVX-512's `vgatherdpd` for the full chunks' ball state and pair constants
            // was faster alone (`--example gather_cost`: 6.1 → 5.2 ns per contact for the
            // twenty ball values) but slower here, the same bits: the stage 18 310 → 19 920 ns
            // per step in (c), 3 490 → 3 640 in (b) (medians of 10 interleaved `stage_profile`
            // runs, 2-core EPYC Zen 5).
            let slot: [usize; W] = arr(|l| touching[a + l.min(live - 1)] as usize);
            let key: [u32; W] = arr(|l| pc.key[slot[l]]);
            let (bi, bj) = (arr(|l| key_i(key[l])), arr(|l| key_j(key[l])));
            let p = b.position;
            let d = V {
                x: fw(|l| p.x[bi[l]] - p.x[bj[l]]),
                y: fw(|l| p.y[bi[l]] - p.y[bj[l]]),
                z: fw(|l| p.z[bi[l]] - p.z[bj[l]]),
            };
            let ri = fw(|l| b.radius[bi[l]]);
            let rj = fw(|l| b.radius[bj[l]]);
            let vi = gather(b.velocity, bi);
            let vj = gather(b.velocity, bj);
            let wi = gather(b.angular_velocity, bi);
            let wj = gather(b.angular_velocity, bj);
            let r = d.norm2().sqrt();
            let nrm = d.scale(F::ONE / r);
            let v_rel = vi.sub(vj).sub(wi.scale(ri).add(wj.scale(rj)).cross(nrm));
            let v_n = v_rel.dot(nrm);
            kin[c] = KinematicsX {
                delta_n: (ri + rj) - r,
                normal: nrm,
                v_n,
                v_t: v_rel.sub(nrm.scale(v_n)),
                omega_rel: wi.sub(wj),
                r_eff: fw(|l| pc.r_eff[slot[l]]),
                m_eff: fw(|l| pc.m_eff[slot[l]]),
                lever_i: ri,
                lever_j: rj,
                inertia_eff: fw(|l| pc.i_eff[slot[l]]),
                dt,
                inv_dt,
            };
            hist[c] = arr(|l| history[slot[l] - s0]);
            slots[c] = slot;
        }
        // Laws, and what the scatter and the ledger pass need of them.
        timer.part(PairPart::Laws);
        for c in 0..nb {
            let k = &kin[c];
            let o = law.evaluate_lanes(&mut hist[c], k);
            let nrm = k.normal;
            let f = nrm.scale(o.f_normal()).add(o.tangential.force);
            let arm = nrm.cross(o.tangential.force);
            out[c] = PairOutX {
                force: f,
                torque_i: arm.scale(neg(k.lever_i)).add(o.rolling.torque_i),
                torque_j: arm.scale(neg(k.lever_j)).add(o.rolling.torque_j),
                stored: o.stored(),
                slip: o.tangential.slip,
                spring_term: o.tangential.spring_term,
            };
            let live = (n - (c0 + c) * W).min(W);
            store_scratch(scratch, (c0 + c) * W, live, &scratch_lanes(&o, nrm, k.lever_i, k.lever_j));
        }
        timer.part(PairPart::Scatter);
        for c in 0..nb {
            let live = (n - (c0 + c) * W).min(W);
            for l in 0..live {
                history[slots[c][l] - s0] = hist[c][l];
            }
        }
        sink.block(c0 * W, &out[..nb]);
        c0 += nb;
    }
}
