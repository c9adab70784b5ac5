//! Building a world and stepping it 10 000 steps allocates nothing.

use millstone_kernel::fill::ball_count_for_fill;
use millstone_kernel::{Coefficients, HertzMindlin, World, WorldConfig};
use crate::counting_alloc;
use counting_alloc::allocations;

#[test]
fn build_and_step_allocate_nothing() {
    let before = allocations();
    let cfg = WorldConfig::default();
    let laws = cfg.paper_laws(Coefficients::CALIBRATED).unwrap();
    let mut w = World::<32, 512, HertzMindlin>::new(cfg, laws).unwrap();
    w.fill(ball_count_for_fill(0.1, cfg.jar.volume(), 0.01), 0.01, 3).unwrap();
    w.set_rpm(600.0).unwrap();
    let mut steps = 0;
    for _ in 0..10_000 {
        w.step().unwrap();
        steps += 1;
    }
    let hash = w.state_hash();
    let after = allocations();
    assert_eq!(steps, 10_000);
    assert!(w.counters().neighbour_rebuilds >= 1 && hash != 0);
    assert_eq!(after - before, 0, "the kernel allocated {} times", after - before);
    // The counter works: this allocates.
    let v = vec![1u8; 10];
    assert!(allocations() > after && v.len() == 10);
}
