//! The broad phase's grid gives the same neighbour list as sweep and prune: every pair within
//! its cutoff, sorted by key, for dense and sparse sets of balls of mixed sizes, and when the
//! balls spread over more cells than the grid holds (the fallback).
use millstone_kernel::contacts::PairTable;
use millstone_kernel::detect::{build_pairs, build_pairs_binned, sort_by_x, Bins};
use millstone_kernel::rng::SplitMix64;
use millstone_kernel::state::Balls;

const N: usize = 512;
const C: usize = 16384;

fn lists(balls: &Balls<N>, skin: f64, r_max: f64) -> (Vec<u32>, Vec<u32>) {
    let n = balls.len;
    let mut order: Vec<u32> = (0..n as u32).collect();
    sort_by_x(&mut order, &balls.position.x);
    let mut swept = Box::new(PairTable::<(), C>::new());
    build_pairs(balls, &order, skin, r_max, &mut swept).unwrap();
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut bins = Box::new(Bins::<N>::EMPTY);
    let mut binned = Box::new(PairTable::<(), C>::new());
    build_pairs_binned(balls, &mut order, &mut bins, skin, r_max, &mut binned).unwrap();
    (swept.key[..swept.len].to_vec(), binned.key[..binned.len].to_vec())
}

#[test]
fn grid_and_sweep_give_the_same_list() {
    let mut rng = SplitMix64(0xb175);
    for (case, (n, extent, r_lo, r_hi)) in [(400, 0.06, 0.0025, 0.0025), (300, 0.05, 0.001, 0.004), (50, 0.2, 0.002, 0.005), (2, 50.0, 0.005, 0.005), (1, 0.0, 0.005, 0.005)].into_iter().enumerate() {
        let mut balls = Box::new(Balls::<N>::EMPTY);
        balls.len = n;
        let mut r_max: f64 = 0.0;
        for i in 0..n {
            balls.position.x[i] = (rng.next_f64() - 0.5) * extent;
            balls.position.y[i] = (rng.next_f64() - 0.5) * extent * 0.6;
            balls.position.z[i] = (rng.next_f64() - 0.5) * extent * 0.7;
            balls.radius[i] = r_lo + (r_hi - r_lo) * rng.next_f64();
            balls.mass[i] = 1.0;
            balls.inertia[i] = 1.0;
            r_max = r_max.max(balls.radius[i]);
        }
        let skin = 0.2 * r_max;
        let (swept, binned) = lists(&balls, skin, r_max);
        assert_eq!(swept, binned, "case {case}: {n} balls in {extent} m");
        assert!(binned.windows(2).all(|w| w[0] < w[1]), "case {case}: not sorted");
        if case < 3 {
            assert!(!binned.is_empty(), "case {case}: no pairs, the test tests nothing");
        }
    }
}
