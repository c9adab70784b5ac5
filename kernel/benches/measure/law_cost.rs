//! How long one evaluation of the paper's contact law takes, alone (ns per contact): the static
//! law one at a time, and W side by side at each SIMD path's widths (baseline 2, AVX2 4, AVX-512
//! 4 and 8) on every path this CPU runs (or the one
//! `MILLSTONE_SIMD` names), for the static law and the lab's run-time law (DynLaw).
//!
//! `cargo run --release -p millstone-kernel --features measure --example law_cost` (`REPS`: passes over the 1000
//! contacts per timing, default 2000; the median of five timings is printed).
use millstone_kernel::law::dynamic::DynLaw;
use millstone_kernel::law::lanes::KinematicsX;
use millstone_kernel::law::{ContactLaw, HertzMindlin, Kinematics};
use millstone_kernel::simd::{SimdPath, Task};
use millstone_kernel::{Coefficients, Vec3, WorldConfig};
use std::time::Instant;

const N: usize = 1000;

/// `reps` passes of the law over the contacts, W at a time, compiled for a path.
struct Lanes<'a, L: ContactLaw, const W: usize> {
    law: &'a L,
    kin: &'a [KinematicsX<W>],
    hist: &'a mut [[L::History; W]],
    reps: usize,
}

impl<L: ContactLaw, const W: usize> Task for Lanes<'_, L, W> {
    type Output = f64;
    #[inline(always)]
    fn run(self) -> f64 {
        let mut acc = 0.0;
        for _ in 0..self.reps {
            for (k, h) in self.kin.iter().zip(self.hist.iter_mut()) {
                let o = self.law.evaluate_lanes(h, k);
                acc += (o.f_normal() + o.tangential.force.x + o.rolling.torque_i.y).0.iter().sum::<f64>();
            }
        }
        acc
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time_lanes<L: ContactLaw, const W: usize>(name: &str, law: &L, kin: &[Kinematics], path: SimdPath, reps: usize, acc: &mut f64) {
    let k: Vec<KinematicsX<W>> = kin.chunks(W).map(|c| KinematicsX::from_lanes(&core::array::from_fn(|l| c[l]))).collect();
    let mut h = vec![[L::History::default(); W]; N / W];
    let ns: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            *acc += path.run(Lanes { law, kin: &k, hist: &mut h, reps }).unwrap();
            t.elapsed().as_secs_f64() * 1e9 / (reps * N) as f64
        })
        .collect();
    println!("{path:8} {W} lanes, {name:7}: {:.2} ns per contact", median(ns));
}

fn main() {
    let cfg = WorldConfig::default();
    let laws = cfg.paper_laws(Coefficients::CALIBRATED).unwrap();
    let law: HertzMindlin = laws.ball_ball;
    let dyn_law = cfg.laws_with(Coefficients::CALIBRATED, DynLaw::paper).unwrap().ball_ball;
    let reps: usize = std::env::var("REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(2000);
    let mut kin = Vec::new();
    let mut s = 12345u64;
    let mut rnd = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
        ((s >> 11) as f64) / (1u64 << 53) as f64
    };
    for _ in 0..N {
        let nrm = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5);
        let nrm = nrm * (1.0 / nrm.norm());
        let vt = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5);
        let vt = vt - nrm * vt.dot(nrm);
        kin.push(Kinematics {
            delta_n: 1e-5 * rnd(),
            normal: nrm,
            v_n: rnd() - 0.5,
            v_t: vt,
            omega_rel: Vec3::new(rnd(), rnd(), rnd()) * 10.0,
            r_eff: 0.0025,
            m_eff: 0.002,
            lever_i: 0.005,
            lever_j: 0.005,
            inertia_eff: 1e-8,
            dt: 9.5e-7,
            inv_dt: 1.0 / 9.5e-7,
        });
    }
    let mut acc = 0.0;
    let mut hist = vec![<HertzMindlin as ContactLaw>::History::default(); N];
    let ns: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..reps {
                for k in 0..N {
                    let o = law.evaluate(&mut hist[k], &kin[k]);
                    acc += o.f_normal() + o.tangential.force.x + o.rolling.torque_i.y;
                }
            }
            t.elapsed().as_secs_f64() * 1e9 / (reps * N) as f64
        })
        .collect();
    println!("scalar (baseline), static : {:.2} ns per contact", median(ns));
    let paths: Vec<SimdPath> = match std::env::var(millstone_kernel::simd::ENV) {
        Ok(v) if !v.is_empty() => vec![SimdPath::from_env_value(Some(&v)).expect("MILLSTONE_SIMD")],
        _ => SimdPath::available_paths().collect(),
    };
    for path in paths {
        // Each path at the widths its step runs: 2 lanes (SSE2), 4 (AVX), 4 and 8 (AVX-512).
        match path {
            SimdPath::Baseline => {
                time_lanes::<_, 2>("static", &law, &kin, path, reps, &mut acc);
                time_lanes::<_, 2>("DynLaw", &dyn_law, &kin, path, reps, &mut acc);
            }
            SimdPath::Avx2 => {
                time_lanes::<_, 4>("static", &law, &kin, path, reps, &mut acc);
                time_lanes::<_, 4>("DynLaw", &dyn_law, &kin, path, reps, &mut acc);
            }
            _ => {
                time_lanes::<_, 4>("static", &law, &kin, path, reps, &mut acc);
                time_lanes::<_, 8>("static", &law, &kin, path, reps, &mut acc);
                time_lanes::<_, 4>("DynLaw", &dyn_law, &kin, path, reps, &mut acc);
                time_lanes::<_, 8>("DynLaw", &dyn_law, &kin, path, reps, &mut acc);
            }
        }
    }
    println!("{acc:e}");
}
