//! Filling: Table 4's ball counts, and an overlap-free, seeded, deterministic placement for
//! every case of Table 4.

use millstone_kernel::fill::{ball_count_for_fill, TABLE4_JAR_VOLUME_M3};
use millstone_kernel::{Coefficients, ConfigError, HertzMindlin, Stadium, World, WorldConfig};

/// Table 4 of the paper: fill ratio, balls of 10 mm, balls of 5 mm.
const TABLE4: [(f64, usize, usize); 9] = [
    (0.04, 10, 76),
    (0.06, 14, 115),
    (0.08, 19, 153),
    (0.10, 24, 191),
    (0.12, 29, 229),
    (0.16, 38, 306),
    (0.20, 48, 382),
    (0.30, 72, 573),
    (0.40, 96, 764),
];

#[test]
fn table4_counts() {
    for (fr, n10, n5) in TABLE4 {
        assert_eq!(ball_count_for_fill(fr, TABLE4_JAR_VOLUME_M3, 0.010), n10, "10 mm at {fr}");
        assert_eq!(ball_count_for_fill(fr, TABLE4_JAR_VOLUME_M3, 0.005), n5, "5 mm at {fr}");
    }
    // Our stadium (124.99 ml) and the nominal 125 ml miss exactly one: 40 % of 10 mm balls.
    for v in [Stadium::EMAX_125ML.volume(), 125e-6] {
        let misses: Vec<_> = TABLE4
            .iter()
            .flat_map(|&(fr, n10, n5)| [(fr, 0.010, n10), (fr, 0.005, n5)])
            .filter(|&(fr, d, n)| ball_count_for_fill(fr, v, d) != n)
            .collect();
        assert_eq!(misses, vec![(0.40, 0.010, 96)], "at {v} m³");
    }
}

/// The jar volumes for which round(f_r V / V_ball) gives every count of Table 4.
#[test]
fn table4_volume_interval() {
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    for (fr, n10, n5) in TABLE4 {
        for (d, n) in [(0.010, n10), (0.005, n5)] {
            let vb = std::f64::consts::PI * d * d * d / 6.0;
            lo = lo.max((n as f64 - 0.5) * vb / fr);
            hi = hi.min((n as f64 + 0.5) * vb / fr);
        }
    }
    println!("Table 4 holds for V in [{:.3}, {:.3}) ml", lo * 1e6, hi * 1e6);
    assert!((lo * 1e6 - 125.01).abs() < 0.01 && (hi * 1e6 - 125.09).abs() < 0.01);
    assert!(lo <= TABLE4_JAR_VOLUME_M3 && TABLE4_JAR_VOLUME_M3 < hi);
}

type Big = World<1024, 16384, HertzMindlin>;

fn filled(n: usize, d: f64, seed: u64) -> Box<Big> {
    let cfg = WorldConfig::default();
    let mut w = Box::new(Big::new(cfg, cfg.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
    w.fill(n, d, seed).unwrap();
    w
}

#[test]
fn every_table4_case_is_placed_without_overlap() {
    let jar = Stadium::EMAX_125ML;
    for (_, n10, n5) in TABLE4 {
        for (n, d) in [(n10, 0.010), (n5, 0.005)] {
            let w = filled(n, d, 1);
            let b = w.balls();
            assert_eq!(b.len, n);
            // add_ball already refuses overlaps; check independently.
            for i in 0..n {
                assert!(jar.contains_ball(b.position.get(i) - w.jar_position(), 0.5 * d));
                for j in 0..i {
                    assert!((b.position.get(i) - b.position.get(j)).norm() > d);
                }
            }
            // Layers from the bottom (gravity −y): the lowest ball is within one lattice layer
            // (a/2 = d (1 + gap) / √2) of the floor.
            let lowest = (0..n).map(|i| b.position.y[i]).fold(f64::INFINITY, f64::min);
            let layer = d * 1.02 / 2f64.sqrt();
            assert!(lowest < -jar.end_radius_m + 0.5 * d + layer, "lowest ball at y = {lowest}");
        }
    }
}

#[test]
fn placement_is_seeded_and_deterministic() {
    let a = filled(100, 0.005, 5);
    let b = filled(100, 0.005, 5);
    let c = filled(100, 0.005, 6);
    assert_eq!(a.state_hash(), b.state_hash());
    assert_ne!(a.state_hash(), c.state_hash());
}

#[test]
fn too_many_balls_do_not_fit() {
    let cfg = WorldConfig::default();
    let mut w = Box::new(Big::new(cfg, cfg.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
    match w.fill(200, 0.010, 1) {
        Err(ConfigError::FillDoesNotFit { requested: 200, sites }) => assert!(sites < 200 && sites >= 96),
        other => panic!("expected FillDoesNotFit, got {other:?}"),
    }
}
