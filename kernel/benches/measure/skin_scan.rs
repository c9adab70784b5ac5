//! The whole step against the neighbour-list skin (`World::set_skin_fraction`): the same
//! driven state in one world per skin fraction, the worlds stepped in turn round by round, so
//! each round covers the same instants in every world (the skin changes the list, not the
//! trajectory: the program checks that every world ends in the same state hash). Prints per
//! skin the median and least ns per step over the rounds, the rebuilds per 1000 steps and the
//! candidate pairs at the end.
//!
//! Usage: `chrt -f 50 taskset -c 1 cargo run --release -p millstone-kernel --features measure
//! --example skin_scan -- CASE STEPS ROUNDS FRACTIONS` (CASE a, b or c; FRACTIONS comma-separated,
//! e.g. `0.1,0.2,0.4`; the default skin is 0.2 of the largest radius).
#[path = "../common/mod.rs"]
mod common;
use std::time::Instant;

fn main() {
    std::thread::Builder::new()
        .stack_size(1 << 30)
        .spawn(|| {
            let args: Vec<String> = std::env::args().collect();
            let usage = "usage: skin_scan CASE STEPS ROUNDS FRACTIONS (e.g. b 4000 10 0.1,0.2,0.4)";
            let tag = args.get(1).expect(usage).clone();
            let steps: u64 = args.get(2).and_then(|s| s.parse().ok()).expect(usage);
            let rounds: usize = args.get(3).and_then(|s| s.parse().ok()).expect(usage);
            let skins: Vec<f64> = args.get(4).expect(usage).split(',').map(|s| s.parse().expect(usage)).collect();
            let case = common::case_by_tag(&tag).unwrap_or_else(|| panic!("case {tag:?}: expected a, b or c"));
            let mut worlds: Vec<_> = skins
                .iter()
                .map(|&s| {
                    let mut w = common::driven_cached(case, &tag);
                    w.set_skin_fraction(s).unwrap();
                    w
                })
                .collect();
            let mut t = vec![Vec::new(); skins.len()];
            let mut rebuilds = vec![0u64; skins.len()];
            for _ in 0..rounds {
                for (k, w) in worlds.iter_mut().enumerate() {
                    let r0 = w.counters().neighbour_rebuilds;
                    let t0 = Instant::now();
                    w.run(steps).unwrap();
                    t[k].push(t0.elapsed().as_secs_f64() / steps as f64 * 1e9);
                    rebuilds[k] += w.counters().neighbour_rebuilds - r0;
                }
            }
            let hash = worlds[0].state_hash();
            assert!(worlds.iter().all(|w| w.state_hash() == hash), "a skin changed the trajectory");
            println!("{}: {rounds} rounds of {steps} steps per skin, worlds in turn; the same final state in every world", case.name);
            for (k, s) in skins.iter().enumerate() {
                let mut v = t[k].clone();
                v.sort_by(f64::total_cmp);
                println!(
                    "skin {s:.3} R: median {:.1} ns per step, least {:.1}; {:.1} rebuilds per 1000 steps; {} candidate pairs",
                    v[v.len() / 2],
                    v[0],
                    rebuilds[k] as f64 / (steps * rounds as u64) as f64 * 1000.0,
                    worlds[k].counters().candidate_pairs
                );
            }
        })
        .unwrap()
        .join()
        .unwrap();
}
