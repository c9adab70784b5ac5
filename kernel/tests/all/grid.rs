//! Occupancy and granular temperature (Eq. 26) on the jar-frame grid.

use millstone_kernel::fill::ball_count_for_fill;
use millstone_kernel::grid::{CellGrid, GRID_X, GRID_Y};
use millstone_kernel::{Coefficients, HertzMindlin, Stadium, Vec3, World, WorldConfig};

#[test]
fn granular_temperature_is_the_velocity_variance_over_three() {
    let mut g = CellGrid::new(&Stadium::EMAX_125ML);
    let p = Vec3::new(0.001, 0.002, 0.0);
    // Velocities ±(1, 2, 3) m/s around a mean of (0.5, 0, 0): variance per axis (1, 4, 9).
    for s in [-1.0, 1.0] {
        g.record(p, Vec3::new(0.5 + s, 2.0 * s, 3.0 * s));
    }
    let (c, r) = g.cell(p).unwrap();
    let theta = g.temperature(c, r).unwrap();
    assert!((theta - (1.0 + 4.0 + 9.0) / 3.0).abs() < 1e-12, "θ = {theta}");
    assert!((g.occupancy(c, r) - 1.0).abs() < 1e-12);
    assert_eq!(g.temperature((c + 1) % GRID_X, r), None);
    // A point off the grid is not recorded.
    assert!(g.cell(Vec3::new(1.0, 0.0, 0.0)).is_none());
}

#[test]
fn driven_mill_fills_the_grid() {
    let cfg = WorldConfig { grid_every: 50, ..WorldConfig::default() };
    let mut w = Box::new(World::<64, 1024, HertzMindlin>::new(cfg, cfg.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
    w.fill(ball_count_for_fill(0.1, cfg.jar.volume(), 0.01), 0.01, 2).unwrap();
    w.set_rpm(600.0).unwrap();
    w.run(100_000).unwrap();
    let g = w.grid();
    assert_eq!(g.instants, 2000);
    let total: f64 = (0..GRID_Y).flat_map(|r| (0..GRID_X).map(move |c| (c, r))).map(|(c, r)| g.occupancy(c, r)).sum();
    assert!((total - 1.0).abs() < 1e-9);
    let hot = (0..GRID_Y).flat_map(|r| (0..GRID_X).map(move |c| (c, r))).filter_map(|(c, r)| g.temperature(c, r)).filter(|&t| t > 0.0).count();
    assert!(hot > 10, "only {hot} cells with a temperature");
    // Samples only where balls can be: nothing in the corners outside the stadium.
    assert_eq!(g.samples[0][0], 0);
    assert_eq!(g.samples[GRID_Y - 1][GRID_X - 1], 0);
}
