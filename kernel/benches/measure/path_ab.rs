//! Interleaved A/B timing of the SIMD paths on a driven bench case, in one process: one copy of
//! the driven state per path (each the same bits, so the same work), stepped in blocks of
//! BLOCK steps in turn, ROUNDS times; prints the median µs per step of each path and its ratio
//! to the first. Interleaving keeps a loaded machine's drift out of the comparison.
//!
//! Usage: `cargo run --release -p millstone-kernel --features measure --example path_ab -- CASE [ROUNDS] [BLOCK] [PATHS]`
//! (PATHS: comma-separated, default every path this CPU runs; `mesh` as a 5th argument: the
//! mesh wall's worlds).
#[path = "../common/mod.rs"]
mod common;
use millstone_kernel::simd::SimdPath;
use std::time::Instant;

fn main() {
    std::thread::Builder::new()
        .stack_size(1 << 30)
        .spawn(|| {
            let args: Vec<String> = std::env::args().collect();
            let tag = args.get(1).map(String::as_str).unwrap_or("b");
            let rounds: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(15);
            let block: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(500);
            let paths: Vec<SimdPath> = match args.get(4).filter(|s| !s.is_empty() && *s != "all") {
                Some(list) => list.split(',').map(|n| SimdPath::from_name(n).expect("a path name").check().expect("a path this CPU runs")).collect(),
                None => SimdPath::available_paths().collect(),
            };
            let mesh = args.get(5).is_some_and(|a| a == "mesh");
            let case = common::case_by_tag(tag).expect("case a, b, c, lc or d");
            let mut worlds: Vec<_> = paths
                .iter()
                .map(|&p| {
                    let mut w = if mesh { common::driven_mesh_cached(case, tag) } else { common::driven_cached(case, tag) };
                    w.set_simd_path(p).unwrap();
                    w
                })
                .collect();
            let mut us: Vec<Vec<f64>> = vec![Vec::new(); paths.len()];
            for _ in 0..rounds {
                for (k, w) in worlds.iter_mut().enumerate() {
                    let t = Instant::now();
                    w.run(block).unwrap();
                    us[k].push(t.elapsed().as_secs_f64() * 1e6 / block as f64);
                }
            }
            let h0 = worlds[0].state_hash();
            assert!(worlds.iter().all(|w| w.state_hash() == h0), "the paths' states differ");
            let med = |v: &mut Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            let m0 = med(&mut us[0]);
            for (k, p) in paths.iter().enumerate() {
                let m = med(&mut us[k]);
                println!("{tag} {p:8} median {m:.3} µs/step (min {:.3}), {:.3} of {}", us[k][0], m / m0, paths[0]);
            }
        })
        .unwrap()
        .join()
        .unwrap();
}
