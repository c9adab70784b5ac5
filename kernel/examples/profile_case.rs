//! Profiling aid: builds a driven bench case once, snapshots it to /tmp, and on later runs
//! restores the snapshot and runs N steps (for perf/callgrind).
//! Usage: cargo run --release --example profile_case -- CASE STEPS   (CASE = a | b | c)
#[path = "../benches/common/mod.rs"]
mod common;
use millstone_kernel::snapshot::StateVisitor;
use std::time::Instant;

struct W(Vec<u64>);
impl StateVisitor for W {
    fn f64(&mut self, x: &mut f64) { self.0.push(x.to_bits()); }
    fn u64(&mut self, x: &mut u64) { self.0.push(*x); }
}
struct R(Vec<u64>, usize);
impl StateVisitor for R {
    fn f64(&mut self, x: &mut f64) { *x = f64::from_bits(self.0[self.1]); self.1 += 1; }
    fn u64(&mut self, x: &mut u64) { *x = self.0[self.1]; self.1 += 1; }
}

fn main() {
    std::thread::Builder::new().stack_size(512 << 20).spawn(|| {
        let args: Vec<String> = std::env::args().collect();
        let which = args.get(1).map(|s| s.as_str()).unwrap_or("c");
        let steps: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20000);
        let k = match which { "a" => 0, "b" => 1, _ => 2 };
        let case = &common::CASES[k];
        let path = format!("/tmp/millstone-profile-{which}.bin");
        let mut w;
        if let Ok(bytes) = std::fs::read(&path) {
            let vals: Vec<u64> = bytes.chunks(8).map(|c| u64::from_le_bytes(c.try_into().unwrap())).collect();
            let cfg = millstone_kernel::WorldConfig::default();
            w = Box::new(common::Mill::new(cfg, cfg.paper_laws(millstone_kernel::Coefficients::CALIBRATED).unwrap()).unwrap());
            w.visit_state(&mut R(vals, 0)).unwrap();
        } else {
            w = common::driven(case);
            let mut t = W(Vec::new());
            w.visit_state(&mut t).unwrap();
            let bytes: Vec<u8> = t.0.iter().flat_map(|v| v.to_le_bytes()).collect();
            std::fs::write(&path, bytes).unwrap();
        }
        let t = Instant::now();
        w.run(steps).unwrap();
        let us = t.elapsed().as_secs_f64() * 1e6 / steps as f64;
        println!("{}: {us:.3} µs/step over {steps} steps (contacts {} + {}, pairs {})", case.name, w.counters().open_ball_ball, w.counters().open_ball_wall, w.counters().candidate_pairs);
    }).unwrap().join().unwrap();
}
