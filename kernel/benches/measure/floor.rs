//! The floor of the ball–ball contact stage on this CPU: the open contacts of a driven state
//! through less and less of the stage's work, on the world's SIMD path (W lanes, blocks of B
//! chunks as the world's stage runs them: 8 × 4 on AVX-512, 4 × 8 on AVX2, 2 × 16 on the
//! baseline), ns per open contact:
//!
//! - `(i) law`: the law and the force and torques made of its output, on kinematics already
//!   in lanes, histories in lanes (what `law_cost` measures, on this state's contacts);
//! - `(ii) gather+law+scatter`: per block, the kinematics from the per-axis ball arrays (the
//!   world's `Balls`) and the histories, then the laws, then the histories back and the forces
//!   and torques added to both balls in contact order; contacts a dense list (key, R*, m*, I*
//!   and history of contact a at index a); and its parts: the kinematics and histories alone
//!   (`gather + kinematics`), and those and the laws without the scatter;
//! - `(iii) + table slots`: (ii) with the contacts where the world keeps them, in the slots of
//!   the pair table of candidate pairs (key, R*, m*, I*, history of a slot; the open contacts
//!   a list of slots);
//! - `(iv) world stage`: the world's own ball–ball stage on the same state
//!   (`World::repeat_contact_stages`, the `stage_repeat` figure), which adds to (iii) the
//!   ledger's scratch of each chunk, the step's energy sums and each contact's collision sum.
//!
//! Each variant runs REPS times on the same state (forces and histories go on accumulating
//! over the passes and rounds, alike in every variant), at the instants `stage_repeat` uses;
//! the best of ROUNDS rounds, variants interleaved within a round. The kinematics are the
//! world's (`pair_laws` in `src/world/ball_ball.rs`), written out here so that the parts
//! around them can be left out.
//!
//! Usage: `cargo run --release -p millstone-kernel --features measure --example floor -- [CASES] [REPS] [ROUNDS]`
//! (CASES any of `abc`, default `bc`; REPS default 500; ROUNDS default 5; best run
//! `chrt -f 50 taskset -c 1 target/release/examples/floor …`; `MILLSTONE_SIMD` picks the path).
//! Instructions instead of time: a 4th argument `law`, `kin`, `kin+law`, `dense`, `table` or
//! `world` (the rows in order) collects that variant only, under
//! `MILLSTONE_SIMD=avx2 valgrind --tool=callgrind --collect-atstart=no` (valgrind 3.19 runs
//! no AVX-512); the program prints the contact evaluations collected, to divide callgrind's
//! `totals:` by.
#[path = "../common/mod.rs"]
mod common;
#[path = "../common/callgrind.rs"]
mod callgrind;
#[path = "../common/tsc.rs"]
mod tsc;

use millstone_kernel::contacts::{key_i, key_j, pair_key};
use millstone_kernel::law::lanes::{arr, fw, neg, KinematicsX, F, V};
use millstone_kernel::law::{ContactLaw, HertzMindlin};
use millstone_kernel::profile::{Stage, StageTimer};
use millstone_kernel::simd::{SimdPath, Task};
use millstone_kernel::state::Balls;
use std::hint::black_box;
use tsc::{ticks, ticks_per_ns, Tsc};

type H = <HertzMindlin as ContactLaw>::History;
type B1024 = Balls<1024>;

/// The instants: steps run after the cached driven state (those of `stage_repeat`).
const OFFSETS: [u64; 4] = [0, 1500, 3000, 4500];
const VARIANTS: [&str; 6] = ["law", "kin", "kin+law", "dense", "table", "world"];

/// Contacts as the pair table holds them: per slot the key (i < j), R*, m*, I* and history;
/// the open contacts are `open` (slots, in key order).
#[derive(Clone)]
struct Table {
    key: Vec<u32>,
    r_eff: Vec<f64>,
    m_eff: Vec<f64>,
    i_eff: Vec<f64>,
    history: Vec<H>,
    open: Vec<u32>,
}

impl Table {
    /// The pairs of `b` closer than R_i + R_j + `skin`, sorted by key (`skin` 0: the open
    /// contacts only, one slot each).
    fn of(b: &B1024, skin: f64) -> Table {
        let mut t = Table { key: vec![], r_eff: vec![], m_eff: vec![], i_eff: vec![], history: vec![], open: vec![] };
        let red = |a: f64, c: f64| a * c / (a + c);
        for (i, j, open) in common::pairs_within(b, skin) {
            if open {
                t.open.push(t.key.len() as u32);
            }
            t.key.push(pair_key(i, j));
            t.r_eff.push(red(b.radius[i], b.radius[j]));
            t.m_eff.push(red(b.mass[i], b.mass[j]));
            t.i_eff.push(red(b.inertia[i], b.inertia[j]));
            t.history.push(H::default());
        }
        t
    }
}

/// Where open contact a's data are: slot a (a dense list) or slot `open[a]` (the table).
trait Slots {
    fn slot(&self, t: &Table, a: usize) -> usize;
}
struct Dense;
impl Slots for Dense {
    #[inline(always)]
    fn slot(&self, _: &Table, a: usize) -> usize {
        a
    }
}
struct InTable;
impl Slots for InTable {
    #[inline(always)]
    fn slot(&self, t: &Table, a: usize) -> usize {
        t.open[a] as usize
    }
}

/// Force on i (−force on j), torque on i, torque on j of W contacts.
type Out<const W: usize> = (V<W>, V<W>, V<W>);

/// The law on W contacts and the force and torques made of its output (as the world's stage).
#[inline(always)]
fn law_out<const W: usize>(law: &HertzMindlin, h: &mut [H; W], k: &KinematicsX<W>) -> Out<W> {
    let o = law.evaluate_lanes(h, k);
    let f = k.normal.scale(o.f_normal()).add(o.tangential.force);
    let arm = k.normal.cross(o.tangential.force);
    (f, arm.scale(neg(k.lever_i)).add(o.rolling.torque_i), arm.scale(neg(k.lever_j)).add(o.rolling.torque_j))
}

/// Kinematics of contacts a … a+W−1 (`slot`, balls `bi`, `bj`) from the ball arrays.
#[inline(always)]
fn kinematics<const W: usize>(b: &B1024, t: &Table, slot: [usize; W], bi: [usize; W], bj: [usize; W], dt: f64) -> KinematicsX<W> {
    let g = |a: &millstone_kernel::state::Axes<1024>, i: [usize; W]| V { x: fw(|l| a.x[i[l]]), y: fw(|l| a.y[i[l]]), z: fw(|l| a.z[i[l]]) };
    let p = &b.position;
    let d = V { x: fw(|l| p.x[bi[l]] - p.x[bj[l]]), y: fw(|l| p.y[bi[l]] - p.y[bj[l]]), z: fw(|l| p.z[bi[l]] - p.z[bj[l]]) };
    let (ri, rj) = (fw(|l| b.radius[bi[l]]), fw(|l| b.radius[bj[l]]));
    let (vi, vj, wi, wj) = (g(&b.velocity, bi), g(&b.velocity, bj), g(&b.angular_velocity, bi), g(&b.angular_velocity, bj));
    let r = d.norm2().sqrt();
    let nrm = d.scale(F::ONE / r);
    let v_rel = vi.sub(vj).sub(wi.scale(ri).add(wj.scale(rj)).cross(nrm));
    let v_n = v_rel.dot(nrm);
    KinematicsX {
        delta_n: (ri + rj) - r,
        normal: nrm,
        v_n,
        v_t: v_rel.sub(nrm.scale(v_n)),
        omega_rel: wi.sub(wj),
        r_eff: fw(|l| t.r_eff[slot[l]]),
        m_eff: fw(|l| t.m_eff[slot[l]]),
        lever_i: ri,
        lever_j: rj,
        inertia_eff: fw(|l| t.i_eff[slot[l]]),
        dt,
        inv_dt: 1.0 / dt,
    }
}

/// `reps` passes over the open contacts as the world's stage makes them, without its ledger
/// scratch, energy sums and collision sums: per block of B chunks the kinematics and
/// histories, the laws (if LAW), the histories back and the scatter in contact order (if
/// SCATTER; what a part left out would have read is kept with `black_box`).
struct Pass<'a, S: Slots, const W: usize, const B: usize, const LAW: bool, const SCATTER: bool> {
    law: &'a HertzMindlin,
    b: &'a mut B1024,
    t: &'a mut Table,
    slots: S,
    dt: f64,
    reps: u32,
}

impl<S: Slots, const W: usize, const B: usize, const LAW: bool, const SCATTER: bool> Task for Pass<'_, S, W, B, LAW, SCATTER> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        let Pass { law, b, t, slots, dt, reps } = self;
        let n = t.open.len();
        let n_chunks = n.div_ceil(W);
        let mut kin = [KinematicsX::<W>::default(); B];
        let mut hist = [[H::default(); W]; B];
        let mut idx = [([0usize; W], [0usize; W], [0usize; W]); B];
        let mut out = [(V::<W>::ZERO, V::<W>::ZERO, V::<W>::ZERO); B];
        for _ in 0..reps {
            let mut c0 = 0;
            while c0 < n_chunks {
                let nb = (n_chunks - c0).min(B);
                for c in 0..nb {
                    let a = (c0 + c) * W;
                    let live = (n - a).min(W);
                    // Lanes past the last contact repeat it; their results are dropped.
                    let slot: [usize; W] = arr(|l| slots.slot(t, a + l.min(live - 1)));
                    let (bi, bj) = (arr(|l| key_i(t.key[slot[l]])), arr(|l| key_j(t.key[slot[l]])));
                    kin[c] = kinematics(b, t, slot, bi, bj, dt);
                    hist[c] = arr(|l| t.history[slot[l]]);
                    idx[c] = (slot, bi, bj);
                }
                if !LAW {
                    black_box((&kin, &hist));
                    c0 += nb;
                    continue;
                }
                for c in 0..nb {
                    out[c] = law_out(law, &mut hist[c], &kin[c]);
                }
                if !SCATTER {
                    black_box((&out, &hist));
                    c0 += nb;
                    continue;
                }
                for c in 0..nb {
                    let live = (n - (c0 + c) * W).min(W);
                    let (slot, bi, bj) = idx[c];
                    for l in 0..live {
                        t.history[slot[l]] = hist[c][l];
                        let (f, ti, tj) = (out[c].0.lane(l), out[c].1.lane(l), out[c].2.lane(l));
                        b.force.add(bi[l], f);
                        b.force.sub(bj[l], f);
                        b.torque.add(bi[l], ti);
                        b.torque.add(bj[l], tj);
                    }
                }
                c0 += nb;
            }
        }
    }
}

/// `reps` passes of the law over kinematics already in lanes.
struct LawOnly<'a, const W: usize> {
    law: &'a HertzMindlin,
    kin: &'a [KinematicsX<W>],
    hist: &'a mut [[H; W]],
    out: &'a mut [Out<W>],
    reps: u32,
}

impl<const W: usize> Task for LawOnly<'_, W> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        for _ in 0..self.reps {
            for ((k, h), o) in self.kin.iter().zip(self.hist.iter_mut()).zip(self.out.iter_mut()) {
                *o = law_out(self.law, h, k);
            }
        }
    }
}

/// A stage timer that collects instructions (callgrind) while the ball–ball laws run.
struct CollectPairLaws(bool);
impl StageTimer for CollectPairLaws {
    #[inline(always)]
    fn enter(&mut self, stage: Stage) {
        if (stage == Stage::BallBallLaws) != self.0 {
            callgrind::toggle_collect();
            self.0 = !self.0;
        }
    }
    #[inline(always)]
    fn exit(&mut self) {
        self.enter(Stage::Drift);
    }
}

/// One instant's state: the balls, the candidate table and the dense list of open contacts.
struct Moment {
    world: Box<common::Mill>,
    table: Table,
    dense: Table,
}

/// Ticks of `reps` passes of variant `v` on instant `s` (W lanes, blocks of B chunks);
/// collects instructions for callgrind around them when `collect`.
fn run_variant<const W: usize, const B: usize>(v: &str, s: &mut Moment, path: SimdPath, reps: u32, collect: bool) -> u64 {
    let law = s.world.laws().ball_ball;
    let law = &law;
    let dt = s.world.dt();
    let mut b = *s.world.balls();
    let toggle = || {
        if collect {
            callgrind::toggle_collect()
        }
    };
    match v {
        "law" => {
            // The kinematics of the same contacts, in lanes, made once.
            let t = &s.dense;
            let n = t.open.len();
            let kin: Vec<KinematicsX<W>> = (0..n.div_ceil(W))
                .map(|c| {
                    let slot = arr(|l| (c * W + l).min(n - 1));
                    kinematics(&b, t, slot, arr(|l| key_i(t.key[slot[l]])), arr(|l| key_j(t.key[slot[l]])), dt)
                })
                .collect();
            let mut hist = vec![[H::default(); W]; kin.len()];
            let mut out = vec![(V::ZERO, V::ZERO, V::ZERO); kin.len()];
            toggle();
            let t0 = ticks();
            path.run(LawOnly { law, kin: &kin, hist: &mut hist, out: &mut out, reps }).unwrap();
            let t1 = ticks();
            toggle();
            black_box(&out);
            t1 - t0
        }
        "kin" | "kin+law" | "dense" | "table" => {
            toggle();
            let t0 = ticks();
            let (b, dense, table) = (&mut b, &mut s.dense, &mut s.table);
            match v {
                "kin" => path.run(Pass::<_, W, B, false, false> { law, b, t: dense, slots: Dense, dt, reps }),
                "kin+law" => path.run(Pass::<_, W, B, true, false> { law, b, t: dense, slots: Dense, dt, reps }),
                "dense" => path.run(Pass::<_, W, B, true, true> { law, b, t: dense, slots: Dense, dt, reps }),
                _ => path.run(Pass::<_, W, B, true, true> { law, b, t: table, slots: InTable, dt, reps }),
            }
            .unwrap();
            let t1 = ticks();
            toggle();
            black_box(&b);
            t1 - t0
        }
        _ => {
            let w = &mut s.world;
            if collect {
                w.repeat_contact_stages(reps, &mut CollectPairLaws(false)).unwrap();
                return 0;
            }
            let mut tsc = Tsc::default();
            w.repeat_contact_stages(reps, &mut tsc).unwrap();
            tsc.sum[Stage::BallBallLaws as usize]
        }
    }
}

fn run_on_path(v: &str, s: &mut Moment, path: SimdPath, reps: u32, collect: bool) -> u64 {
    match path {
        SimdPath::Avx512 => run_variant::<8, 4>(v, s, path, reps, collect),
        SimdPath::Avx2 => run_variant::<4, 8>(v, s, path, reps, collect),
        SimdPath::Baseline => run_variant::<2, 16>(v, s, path, reps, collect),
    }
}

fn main() {
    std::thread::Builder::new()
        .stack_size(512 << 20)
        .spawn(|| {
            let args: Vec<String> = std::env::args().collect();
            let which = args.get(1).cloned().unwrap_or_else(|| "bc".into());
            let reps: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(500);
            let rounds: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(5);
            let only = args.get(4).cloned();
            if let Some(v) = &only {
                if !VARIANTS.contains(&v.as_str()) {
                    eprintln!("floor: the 4th argument is one of {VARIANTS:?}, not {v:?}");
                    std::process::exit(2);
                }
            }
            let tpn = ticks_per_ns();
            for (k, case) in common::CASES.iter().enumerate() {
                let tag = ["a", "b", "c"][k];
                if !which.contains(tag) {
                    continue;
                }
                let mut instants: Vec<Moment> = OFFSETS
                    .iter()
                    .map(|&off| {
                        let mut world = common::driven_cached(case, tag);
                        world.run(off).unwrap();
                        let b = world.balls();
                        let r_max = b.radius[..b.len].iter().fold(0.0f64, |m, &r| m.max(r));
                        let table = Table::of(b, world.config().skin_fraction * r_max);
                        assert_eq!(table.open.len() as u64, world.counters().open_ball_ball, "the open contacts of the world's last step");
                        Moment { table, dense: Table::of(b, 0.0), world }
                    })
                    .collect();
                let path = instants[0].world.simd_path();
                let open: usize = instants.iter().map(|s| s.table.open.len()).sum();
                let slots: usize = instants.iter().map(|s| s.table.key.len()).sum();
                let per = OFFSETS.len() as f64;
                if let Some(v) = &only {
                    for s in &mut instants {
                        run_on_path(v, s, path, reps, true);
                    }
                    println!("{} {v} on {path}: {} contact evaluations collected (callgrind totals / this = instructions per open contact)", case.name, open as u64 * reps as u64);
                    continue;
                }
                let mut best = [f64::INFINITY; VARIANTS.len()];
                for _ in 0..rounds {
                    for (bst, v) in best.iter_mut().zip(VARIANTS) {
                        let ticks: u64 = instants.iter_mut().map(|s| run_on_path(v, s, path, reps, false)).sum();
                        *bst = bst.min(ticks as f64 / tpn / (reps as f64 * open as f64));
                    }
                }
                let (w, b) = match path {
                    SimdPath::Avx512 => (8, 4),
                    SimdPath::Avx2 => (4, 8),
                    SimdPath::Baseline => (2, 16),
                };
                println!(
                    "\n{}: {} balls, {:.1} open ball-ball contacts in {:.0} candidate slots (mean of {} instants)",
                    case.name,
                    instants[0].world.balls().len,
                    open as f64 / per,
                    slots as f64 / per,
                    OFFSETS.len()
                );
                println!("path {path}, {w} lanes, blocks of {b} chunks; best of {rounds} rounds of {reps} passes; ns per open contact:");
                let names = [
                    "(i)   law, kinematics in lanes",
                    "      gather + kinematics",
                    "      gather + kinematics + law",
                    "(ii)  gather + law + scatter",
                    "(iii) (ii) + table slots",
                    "(iv)  the world's stage",
                ];
                for (name, t) in names.iter().zip(best) {
                    println!("  {name:<32} {t:7.2}");
                }
            }
        })
        .unwrap()
        .join()
        .unwrap();
}
