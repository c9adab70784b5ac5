//! Building a world and stepping it 10 000 steps allocates nothing.

use millstone_kernel::fill::ball_count_for_fill;
use millstone_kernel::{Coefficients, HertzMindlin, World, WorldConfig};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn build_and_step_allocate_nothing() {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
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
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(steps, 10_000);
    assert!(w.counters().neighbour_rebuilds >= 1 && hash != 0);
    assert_eq!(after - before, 0, "the kernel allocated {} times", after - before);
    // The counter works: this allocates.
    let v = vec![1u8; 10];
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > after && v.len() == 10);
}
