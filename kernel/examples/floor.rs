//! The floor of the ball–ball contact stage: how fast the open contacts of a driven state go
//! through gather → law → scatter on this machine with nothing else (no narrow phase, no
//! collision accounting, no ledger scratch, no energy sums, no history slots: each contact's
//! history in its own array entry), in several layouts:
//!
//! - `law alone`: the law on kinematics already in lanes (what `law_cost` measures, on this
//!   state's contacts);
//! - `SoA`: per-axis ball arrays (the world's layout), four contacts at a time, one fused loop,
//!   and in blocks of eight chunks (kinematics, laws, scatter);
//! - `AoS4`: each ball's position, velocity and angular velocity as one 32-byte record
//!   (x, y, z, w), gathered entry by entry, or with one aligned load per record and a 4 × 4
//!   transpose (`loads + shuffles`, the fastest layout we could write), forces and torques the
//!   same way back; and the records' gather with the per-axis scatter.
//!
//! Measured (2-core AMD EPYC, Zen 3, pinned, real-time priority, machine at load ≈ 8), ns per
//! open contact, cases (b) / (c): law alone 12.3–13.8; `loads + shuffles` 25.6–30.3; the
//! records' gather with per-axis scatter 31.9–35.6; the other variants 30–66 and sensitive to
//! code generation (the fused per-axis loop keeps one chunk's chain of square roots in flight;
//! the per-axis variants here compile worse than the world's own stage, 35–40 on the same
//! contacts with all its bookkeeping, `--example stage_repeat`). So gather + law + scatter
//! alone cost at least ≈ 26 ns per contact in any layout we could write, above the ≈ 20 ns per
//! open contact the kernel issue asks of the whole step. The world's ball state in records
//! (tried: gathers by transposes, scatter by record adds) gave no gain there: +8 % instructions
//! in the pair stage of case (b), the same time within noise, so the world keeps per-axis
//! arrays.
//!
//! Usage: `cargo run --release -p millstone-kernel --example floor -- [CASES] [REPS] [ROUNDS]`
//! (best run `chrt -f 50 taskset -c 1`).
#[path = "../benches/common/mod.rs"]
mod common;
#[path = "../benches/common/tsc.rs"]
#[allow(dead_code)]
mod tsc;

use millstone_kernel::law::lanes::{arr4, f4, neg, KinematicsX4, F4, LANES, V4};
use millstone_kernel::ContactLaw;
use std::hint::black_box;
use tsc::{ticks, ticks_per_ns};

type H = <millstone_kernel::HertzMindlin as ContactLaw>::History;

/// One ball quantity as a 32-byte record: (x, y, z, w).
#[derive(Clone, Copy, Default)]
#[repr(C, align(32))]
struct Rec([f64; 4]);

struct State {
    n: usize,
    // SoA
    p: [Vec<f64>; 3],
    v: [Vec<f64>; 3],
    w: [Vec<f64>; 3],
    r: Vec<f64>,
    f: [Vec<f64>; 3],
    t: [Vec<f64>; 3],
    // AoS4
    pr: Vec<Rec>,
    vr: Vec<Rec>,
    wr: Vec<Rec>,
    fr: Vec<Rec>,
    tr: Vec<Rec>,
    // contacts
    pairs: Vec<(u32, u32)>,
    r_eff: Vec<f64>,
    m_eff: Vec<f64>,
    i_eff: Vec<f64>,
}

fn state_of(w: &common::Mill) -> State {
    let b = w.balls();
    let n = b.len;
    let ax = |a: &millstone_kernel::state::Axes<1024>| [a.x[..n].to_vec(), a.y[..n].to_vec(), a.z[..n].to_vec()];
    let (p, v, om) = (ax(&b.position), ax(&b.velocity), ax(&b.angular_velocity));
    let r = b.radius[..n].to_vec();
    let rec = |a: &[Vec<f64>; 3], wv: &[f64]| (0..n).map(|i| Rec([a[0][i], a[1][i], a[2][i], wv[i]])).collect::<Vec<_>>();
    let zero = vec![0.0; n];
    let mut pairs = Vec::new();
    let (mut r_eff, mut m_eff, mut i_eff) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        for j in i + 1..n {
            let d2 = (0..3).map(|k| (p[k][i] - p[k][j]).powi(2)).sum::<f64>();
            if d2 < (r[i] + r[j]).powi(2) {
                pairs.push((i as u32, j as u32));
                r_eff.push(r[i] * r[j] / (r[i] + r[j]));
                m_eff.push(b.mass[i] * b.mass[j] / (b.mass[i] + b.mass[j]));
                i_eff.push(b.inertia[i] * b.inertia[j] / (b.inertia[i] + b.inertia[j]));
            }
        }
    }
    State {
        n,
        pr: rec(&p, &r),
        vr: rec(&v, &zero),
        wr: rec(&om, &zero),
        fr: vec![Rec::default(); n],
        tr: vec![Rec::default(); n],
        f: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        t: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        p,
        v,
        w: om,
        r,
        pairs,
        r_eff,
        m_eff,
        i_eff,
    }
}

/// Chunk c's contacts (lanes past the last repeat it) and their balls i and j.
#[inline(always)]
fn chunk(s: &State, c: usize) -> ([usize; 4], [usize; 4], [usize; 4]) {
    let (n, a) = (s.pairs.len(), c * LANES);
    let live = (n - a).min(LANES);
    let slot: [usize; 4] = arr4(|l| a + l.min(live - 1));
    (slot, arr4(|l| s.pairs[slot[l]].0 as usize), arr4(|l| s.pairs[slot[l]].1 as usize))
}

/// Four records → lanes (x, y, z, w).
#[inline(always)]
fn transpose_in(a: [Rec; 4]) -> (V4, F4) {
    (
        V4 { x: f4(|l| a[l].0[0]), y: f4(|l| a[l].0[1]), z: f4(|l| a[l].0[2]) },
        f4(|l| a[l].0[3]),
    )
}

#[inline(always)]
fn kin(s: &State, c: usize, slot: [usize; 4], d: V4, ri: F4, rj: F4, vi: V4, vj: V4, wi: V4, wj: V4, dt: f64) -> KinematicsX4 {
    let _ = c;
    let r = d.norm2().sqrt();
    let nrm = d.scale(F4::ONE / r);
    let v_rel = vi.sub(vj).sub(wi.scale(ri).add(wj.scale(rj)).cross(nrm));
    let v_n = v_rel.dot(nrm);
    KinematicsX4 {
        delta_n: (ri + rj) - r,
        normal: nrm,
        v_n,
        v_t: v_rel.sub(nrm.scale(v_n)),
        omega_rel: wi.sub(wj),
        r_eff: f4(|l| s.r_eff[slot[l]]),
        m_eff: f4(|l| s.m_eff[slot[l]]),
        lever_i: ri,
        lever_j: rj,
        inertia_eff: f4(|l| s.i_eff[slot[l]]),
        dt,
        inv_dt: 1.0 / dt,
    }
}

/// (force on i, torque on i, torque on j) of four contacts.
#[inline(always)]
fn law4(law: &millstone_kernel::HertzMindlin, h: &mut [H; 4], k: &KinematicsX4) -> (V4, V4, V4) {
    let o = law.evaluate_x4(h, k);
    let f = k.normal.scale(o.f_normal()).add(o.tangential.force);
    let arm = k.normal.cross(o.tangential.force);
    (f, arm.scale(neg(k.lever_i)).add(o.rolling.torque_i), arm.scale(neg(k.lever_j)).add(o.rolling.torque_j))
}

/// Contact (i, j)'s force and torques into the per-axis arrays.
#[inline(always)]
fn scatter_soa(s: &mut State, i: usize, j: usize, f: millstone_kernel::Vec3, ti: millstone_kernel::Vec3, tj: millstone_kernel::Vec3) {
    s.f[0][i] += f.x;
    s.f[1][i] += f.y;
    s.f[2][i] += f.z;
    s.f[0][j] -= f.x;
    s.f[1][j] -= f.y;
    s.f[2][j] -= f.z;
    s.t[0][i] += ti.x;
    s.t[1][i] += ti.y;
    s.t[2][i] += ti.z;
    s.t[0][j] += tj.x;
    s.t[1][j] += tj.y;
    s.t[2][j] += tj.z;
}

#[inline(never)]
fn pass_soa(s: &mut State, law: &millstone_kernel::HertzMindlin, hist: &mut [H], dt: f64) {
    let n = s.pairs.len();
    let mut a = 0;
    while a < n {
        let live = (n - a).min(LANES);
        let (slot, bi, bj) = chunk(s, a / LANES);
        let g = |q: &[Vec<f64>; 3], b: [usize; 4]| V4 { x: f4(|l| q[0][b[l]]), y: f4(|l| q[1][b[l]]), z: f4(|l| q[2][b[l]]) };
        let d = g(&s.p, bi).sub(g(&s.p, bj));
        let (ri, rj) = (f4(|l| s.r[bi[l]]), f4(|l| s.r[bj[l]]));
        let k = kin(s, a, slot, d, ri, rj, g(&s.v, bi), g(&s.v, bj), g(&s.w, bi), g(&s.w, bj), dt);
        let mut h: [H; 4] = arr4(|l| hist[slot[l]]);
        let (f, ti, tj) = law4(law, &mut h, &k);
        let (f, ti, tj) = (f.lanes(), ti.lanes(), tj.lanes());
        for l in 0..live {
            hist[a + l] = h[l];
            let (i, j) = (bi[l], bj[l]);
            scatter_soa(s, i, j, f[l], ti[l], tj[l]);
        }
        a += live;
    }
}

#[inline(never)]
fn pass_aos4(s: &mut State, law: &millstone_kernel::HertzMindlin, hist: &mut [H], dt: f64) {
    let n = s.pairs.len();
    let mut a = 0;
    while a < n {
        let live = (n - a).min(LANES);
        let (slot, bi, bj) = chunk(s, a / LANES);
        let (pi, ri) = transpose_in(arr4(|l| s.pr[bi[l]]));
        let (pj, rj) = transpose_in(arr4(|l| s.pr[bj[l]]));
        let (vi, _) = transpose_in(arr4(|l| s.vr[bi[l]]));
        let (vj, _) = transpose_in(arr4(|l| s.vr[bj[l]]));
        let (wi, _) = transpose_in(arr4(|l| s.wr[bi[l]]));
        let (wj, _) = transpose_in(arr4(|l| s.wr[bj[l]]));
        let k = kin(s, a, slot, pi.sub(pj), ri, rj, vi, vj, wi, wj, dt);
        let mut h: [H; 4] = arr4(|l| hist[slot[l]]);
        let (f, ti, tj) = law4(law, &mut h, &k);
        let (f, ti, tj) = (f.lanes(), ti.lanes(), tj.lanes());
        for l in 0..live {
            hist[a + l] = h[l];
            let (i, j) = (bi[l], bj[l]);
            let add = |r: &mut Rec, v: millstone_kernel::Vec3, sign: f64| {
                r.0[0] += sign * v.x;
                r.0[1] += sign * v.y;
                r.0[2] += sign * v.z;
            };
            add(&mut s.fr[i], f[l], 1.0);
            add(&mut s.fr[j], f[l], -1.0);
            add(&mut s.tr[i], ti[l], 1.0);
            add(&mut s.tr[j], tj[l], 1.0);
        }
        a += live;
    }
}


/// Kinematics of chunk c (contacts 4c … 4c+3) from the SoA arrays.
#[inline(always)]
fn kin_soa(s: &State, c: usize, dt: f64) -> (KinematicsX4, [usize; 4], [usize; 4]) {
    let a = c * LANES;
    let (slot, bi, bj) = chunk(s, c);
    let g = |q: &[Vec<f64>; 3], b: [usize; 4]| V4 { x: f4(|l| q[0][b[l]]), y: f4(|l| q[1][b[l]]), z: f4(|l| q[2][b[l]]) };
    let (ri, rj) = (f4(|l| s.r[bi[l]]), f4(|l| s.r[bj[l]]));
    (kin(s, a, slot, g(&s.p, bi).sub(g(&s.p, bj)), ri, rj, g(&s.v, bi), g(&s.v, bj), g(&s.w, bi), g(&s.w, bj), dt), bi, bj)
}

/// Kinematics of chunk c from the AoS4 records.
#[inline(always)]
fn kin_aos(s: &State, c: usize, dt: f64) -> (KinematicsX4, [usize; 4], [usize; 4]) {
    let a = c * LANES;
    let (slot, bi, bj) = chunk(s, c);
    let (pi, ri) = transpose_in(arr4(|l| s.pr[bi[l]]));
    let (pj, rj) = transpose_in(arr4(|l| s.pr[bj[l]]));
    let (vi, _) = transpose_in(arr4(|l| s.vr[bi[l]]));
    let (vj, _) = transpose_in(arr4(|l| s.vr[bj[l]]));
    let (wi, _) = transpose_in(arr4(|l| s.wr[bi[l]]));
    let (wj, _) = transpose_in(arr4(|l| s.wr[bj[l]]));
    (kin(s, a, slot, pi.sub(pj), ri, rj, vi, vj, wi, wj, dt), bi, bj)
}

const BLOCK: usize = 8;

/// How a block gathers its balls' state and scatters its forces.
#[derive(Clone, Copy, PartialEq)]
enum Layout {
    /// Per-axis arrays both ways.
    Soa,
    /// Records, entry by entry, both ways.
    Aos,
    /// Records by loads and transposes both ways.
    AosShuffled,
    /// Records gathered by transposes, forces into per-axis arrays.
    AosGatherSoaScatter,
}

/// Blocks of BLOCK chunks: kinematics of the block, then its laws, then its scatter.
#[inline(always)]
fn pass_blocked(s: &mut State, law: &millstone_kernel::HertzMindlin, hist: &mut [H], dt: f64, layout: Layout) {
    let n = s.pairs.len();
    let n_chunks = n.div_ceil(LANES);
    let mut kins = [KinematicsX4::default(); BLOCK];
    let mut idx = [([0usize; 4], [0usize; 4]); BLOCK];
    let mut hs = [[H::default(); 4]; BLOCK];
    let mut outs = [(V4::ZERO, V4::ZERO, V4::ZERO); BLOCK];
    let mut c0 = 0;
    while c0 < n_chunks {
        let nb = (n_chunks - c0).min(BLOCK);
        for c in 0..nb {
            let (k, bi, bj) = match layout {
                Layout::Soa => kin_soa(s, c0 + c, dt),
                Layout::Aos => kin_aos(s, c0 + c, dt),
                Layout::AosShuffled | Layout::AosGatherSoaScatter => kin_aos_t(s, c0 + c, dt),
            };
            kins[c] = k;
            idx[c] = (bi, bj);
            let a = (c0 + c) * LANES;
            hs[c] = arr4(|l| hist[(a + l).min(n - 1)]);
        }
        for c in 0..nb {
            outs[c] = law4(law, &mut hs[c], &kins[c]);
        }
        for c in 0..nb {
            let a = (c0 + c) * LANES;
            let live = (n - a).min(LANES);
            let (bi, bj) = idx[c];
            for l in 0..live {
                hist[a + l] = hs[c][l];
            }
            if layout == Layout::AosShuffled {
                let (f, ti, tj) = (simd::untranspose(outs[c].0), simd::untranspose(outs[c].1), simd::untranspose(outs[c].2));
                for l in 0..live {
                    simd::add_to(&mut s.fr, bi[l], f[l]);
                    simd::sub_from(&mut s.fr, bj[l], f[l]);
                    simd::add_to(&mut s.tr, bi[l], ti[l]);
                    simd::add_to(&mut s.tr, bj[l], tj[l]);
                }
                continue;
            }
            let (f, ti, tj) = (outs[c].0.lanes(), outs[c].1.lanes(), outs[c].2.lanes());
            for l in 0..live {
                let (i, j) = (bi[l], bj[l]);
                if layout == Layout::Aos {
                    let add = |r: &mut Rec, v: millstone_kernel::Vec3, sign: f64| {
                        r.0[0] += sign * v.x;
                        r.0[1] += sign * v.y;
                        r.0[2] += sign * v.z;
                    };
                    add(&mut s.fr[i], f[l], 1.0);
                    add(&mut s.fr[j], f[l], -1.0);
                    add(&mut s.tr[i], ti[l], 1.0);
                    add(&mut s.tr[j], tj[l], 1.0);
                } else {
                    scatter_soa(s, i, j, f[l], ti[l], tj[l]);
                }
            }
        }
        c0 += nb;
    }
}

#[inline(never)]
fn pass_soa_blocked(s: &mut State, law: &millstone_kernel::HertzMindlin, hist: &mut [H], dt: f64) {
    pass_blocked(s, law, hist, dt, Layout::Soa)
}

#[inline(never)]
fn pass_aos4_blocked(s: &mut State, law: &millstone_kernel::HertzMindlin, hist: &mut [H], dt: f64) {
    pass_blocked(s, law, hist, dt, Layout::Aos)
}


#[cfg(target_arch = "x86_64")]
mod simd {
    use super::*;
    use core::arch::x86_64::*;

    #[inline(always)]
    fn m(x: __m256d) -> F4 {
        unsafe { core::mem::transmute::<__m256d, F4>(x) }
    }
    #[inline(always)]
    fn u(x: F4) -> __m256d {
        unsafe { core::mem::transmute::<F4, __m256d>(x) }
    }

    /// Four records (x, y, z, w) → lanes, one load each and a 4 × 4 transpose.
    #[inline(always)]
    pub fn load_t(q: &[Rec], b: [usize; 4]) -> (V4, F4) {
        unsafe {
            let r0 = _mm256_load_pd(q.get_unchecked(b[0]).0.as_ptr());
            let r1 = _mm256_load_pd(q.get_unchecked(b[1]).0.as_ptr());
            let r2 = _mm256_load_pd(q.get_unchecked(b[2]).0.as_ptr());
            let r3 = _mm256_load_pd(q.get_unchecked(b[3]).0.as_ptr());
            let t0 = _mm256_unpacklo_pd(r0, r1);
            let t1 = _mm256_unpackhi_pd(r0, r1);
            let t2 = _mm256_unpacklo_pd(r2, r3);
            let t3 = _mm256_unpackhi_pd(r2, r3);
            (
                V4 { x: m(_mm256_permute2f128_pd(t0, t2, 0x20)), y: m(_mm256_permute2f128_pd(t1, t3, 0x20)), z: m(_mm256_permute2f128_pd(t0, t2, 0x31)) },
                m(_mm256_permute2f128_pd(t1, t3, 0x31)),
            )
        }
    }

    /// Lanes → four records (x, y, z, 0).
    #[inline(always)]
    pub fn untranspose(v: V4) -> [__m256d; 4] {
        unsafe {
            let (x, y, z, w) = (u(v.x), u(v.y), u(v.z), _mm256_setzero_pd());
            let t0 = _mm256_unpacklo_pd(x, y); // x0 y0 x2 y2
            let t1 = _mm256_unpackhi_pd(x, y); // x1 y1 x3 y3
            let t2 = _mm256_unpacklo_pd(z, w); // z0 0 z2 0
            let t3 = _mm256_unpackhi_pd(z, w);
            [
                _mm256_permute2f128_pd(t0, t2, 0x20),
                _mm256_permute2f128_pd(t1, t3, 0x20),
                _mm256_permute2f128_pd(t0, t2, 0x31),
                _mm256_permute2f128_pd(t1, t3, 0x31),
            ]
        }
    }

    #[inline(always)]
    pub fn add_to(q: &mut [Rec], i: usize, x: __m256d) {
        unsafe {
            let p = q.get_unchecked_mut(i).0.as_mut_ptr();
            _mm256_store_pd(p, _mm256_add_pd(_mm256_load_pd(p), x));
        }
    }
    #[inline(always)]
    pub fn sub_from(q: &mut [Rec], i: usize, x: __m256d) {
        unsafe {
            let p = q.get_unchecked_mut(i).0.as_mut_ptr();
            _mm256_store_pd(p, _mm256_sub_pd(_mm256_load_pd(p), x));
        }
    }
}

/// Kinematics of chunk c from the AoS4 records, transposed with shuffles.
#[inline(always)]
fn kin_aos_t(s: &State, c: usize, dt: f64) -> (KinematicsX4, [usize; 4], [usize; 4]) {
    let a = c * LANES;
    let (slot, bi, bj) = chunk(s, c);
    let (pi, ri) = simd::load_t(&s.pr, bi);
    let (pj, rj) = simd::load_t(&s.pr, bj);
    let (vi, _) = simd::load_t(&s.vr, bi);
    let (vj, _) = simd::load_t(&s.vr, bj);
    let (wi, _) = simd::load_t(&s.wr, bi);
    let (wj, _) = simd::load_t(&s.wr, bj);
    (kin(s, a, slot, pi.sub(pj), ri, rj, vi, vj, wi, wj, dt), bi, bj)
}


#[inline(never)]
fn pass_law(law: &millstone_kernel::HertzMindlin, kins: &[KinematicsX4], hist: &mut [[H; 4]], out: &mut [(V4, V4, V4)]) {
    for ((k, h), o) in kins.iter().zip(hist.iter_mut()).zip(out.iter_mut()) {
        *o = law4(law, h, k);
    }
}

fn best_ns(rounds: usize, reps: u32, tpn: f64, mut f: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..rounds {
        let t0 = ticks();
        for _ in 0..reps {
            f();
        }
        best = best.min((ticks() - t0) as f64 / tpn / reps as f64);
    }
    best
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).cloned().unwrap_or_else(|| "abc".into());
    let reps: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let rounds: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(5);
    let tpn = ticks_per_ns();
    std::thread::Builder::new()
        .stack_size(512 << 20)
        .spawn(move || {
            for (k, case) in common::CASES.iter().enumerate() {
                let tag = ["a", "b", "c"][k];
                if !which.contains(tag) {
                    continue;
                }
                let w = common::driven_cached(case, tag);
                let dt = w.config().dt;
                let law = w.laws().ball_ball;
                let mut s = state_of(&w);
                let n = s.pairs.len();
                // Histories as a driven contact has them: run the pass a few times first.
                let mut hist = vec![H::default(); n];
                let mut hist_b = hist.clone();
                for _ in 0..3 {
                    pass_soa(&mut s, &law, &mut hist, dt);
                }
                hist_b.copy_from_slice(&hist);
                let t_soa = best_ns(rounds, reps, tpn, || {
                    pass_soa(black_box(&mut s), &law, &mut hist, dt);
                    hist.copy_from_slice(&hist_b);
                });
                let t_copy = best_ns(rounds, reps, tpn, || hist.copy_from_slice(black_box(&hist_b)));
                let t_aos = best_ns(rounds, reps, tpn, || {
                    pass_aos4(black_box(&mut s), &law, &mut hist, dt);
                    hist.copy_from_slice(&hist_b);
                });
                let t_soa_b = best_ns(rounds, reps, tpn, || {
                    pass_soa_blocked(black_box(&mut s), &law, &mut hist, dt);
                    hist.copy_from_slice(&hist_b);
                });
                let t_aos_b = best_ns(rounds, reps, tpn, || {
                    pass_aos4_blocked(black_box(&mut s), &law, &mut hist, dt);
                    hist.copy_from_slice(&hist_b);
                });
                let t_aos_t = best_ns(rounds, reps, tpn, || {
                    pass_blocked(black_box(&mut s), &law, &mut hist, dt, Layout::AosShuffled);
                    hist.copy_from_slice(&hist_b);
                });
                let t_aos_g = best_ns(rounds, reps, tpn, || {
                    pass_blocked(black_box(&mut s), &law, &mut hist, dt, Layout::AosGatherSoaScatter);
                    hist.copy_from_slice(&hist_b);
                });
                // The law alone: the kinematics of the same contacts, in lanes, made once.
                let kins: Vec<KinematicsX4> = (0..n.div_ceil(LANES))
                    .map(|c| {
                        let a = c * LANES;
                        let live = (n - a).min(LANES);
                        let slot: [usize; 4] = arr4(|l| a + l.min(live - 1));
                        let bi = arr4(|l| s.pairs[slot[l]].0 as usize);
                        let bj = arr4(|l| s.pairs[slot[l]].1 as usize);
                        let g = |q: &[Vec<f64>; 3], b: [usize; 4]| V4 { x: f4(|l| q[0][b[l]]), y: f4(|l| q[1][b[l]]), z: f4(|l| q[2][b[l]]) };
                        let (ri, rj) = (f4(|l| s.r[bi[l]]), f4(|l| s.r[bj[l]]));
                        kin(&s, a, slot, g(&s.p, bi).sub(g(&s.p, bj)), ri, rj, g(&s.v, bi), g(&s.v, bj), g(&s.w, bi), g(&s.w, bj), dt)
                    })
                    .collect();
                let mut h4: Vec<[H; 4]> = (0..kins.len()).map(|c| arr4(|l| hist_b[(c * LANES + l).min(n - 1)])).collect();
                let h4_b = h4.clone();
                let mut out = vec![(V4::ZERO, V4::ZERO, V4::ZERO); kins.len()];
                let t_law = best_ns(rounds, reps, tpn, || {
                    pass_law(&law, black_box(&kins), &mut h4, &mut out);
                    h4.copy_from_slice(&h4_b);
                });
                black_box((&s.f, &s.t, &s.fr, &s.tr, &out));
                let per = |t: f64| (t - t_copy) / n as f64;
                println!("\n{}: {} balls, {n} open ball-ball contacts; best of {rounds} rounds of {reps}", case.name, s.n);
                println!("  law alone (kinematics in lanes)         {:7.2} ns/contact", per(t_law));
                println!("  gather+law+scatter, SoA, fused loop     {:7.2} ns/contact", per(t_soa));
                println!("  gather+law+scatter, AoS4, fused loop    {:7.2} ns/contact", per(t_aos));
                println!("  blocks of {BLOCK} chunks, SoA                {:7.2} ns/contact", per(t_soa_b));
                println!("  blocks of {BLOCK} chunks, AoS4               {:7.2} ns/contact", per(t_aos_b));
                println!("  blocks, AoS4, loads + shuffles        {:7.2} ns/contact", per(t_aos_t));
                println!("  blocks, AoS4 gather, SoA scatter      {:7.2} ns/contact", per(t_aos_g));
                println!("  (history reset between reps: {:.1} ns/pass, subtracted)", t_copy);
            }
        })
        .unwrap()
        .join()
        .unwrap();
}
