//! A global allocator that counts the allocations of each thread (the test's own), for the
//! no-allocation tests. Counting every thread's allocations made those tests flaky on a loaded
//! machine: the test harness's main thread allocates while the test runs when it is scheduled
//! late (seen: "allocated 4 times" in 1 of 4 runs at load 17).
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

/// Allocations (and reallocations) made so far by the calling thread.
pub fn allocations() -> usize {
    COUNT.with(|c| c.get())
}

pub struct Counting;

fn count() {
    // A const-initialised Cell has no destructor: reachable on every thread, at any time.
    let _ = COUNT.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;
