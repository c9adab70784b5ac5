//! Threads brought by the host: the kernel has none, and no allocation, so it exposes where a
//! step may split and the host runs the two halves.
//!
//! On a fork that runs both at once the split is fixed by the data, never by the threads: the
//! open ball–ball contacts of a step are cut at the chunk of four nearest their middle, each
//! half evaluates its laws into its own range of per-contact buffers (histories, forces,
//! torques, energies: disjoint slices), and the forces are then scattered to the balls and the
//! energies summed by one thread, in contact order. On [`Serial`] the step does not split. The results are the same bits for any [`Fork`]: serial, two threads, or more
//! (test `determinism::two_threads_same_bits`). After LAMMPS/Kokkos' per-range buffers summed in
//! a fixed order, not atomics (whose float sums depend on thread timing).

/// Runs two pieces of work, one after the other or at the same time.
pub trait Fork {
    /// Whether `join` may run its two pieces at the same time. A step on a fork that never
    /// does ([`Serial`]) does not split: the two halves' per-contact buffers and their second
    /// pass would only cost time (the results are the same bits either way).
    const PARALLEL: bool = true;
    /// Runs `a` and `b` and returns when both are done.
    fn join<A: FnOnce() + Send, B: FnOnce() + Send>(&self, a: A, b: B);
}

/// One thread: `a`, then `b`. What [`World::step`](crate::World::step) uses.
#[derive(Clone, Copy, Debug, Default)]
pub struct Serial;

impl Fork for Serial {
    const PARALLEL: bool = false;
    #[inline(always)]
    fn join<A: FnOnce() + Send, B: FnOnce() + Send>(&self, a: A, b: B) {
        a();
        b();
    }
}

/// Below this many open ball–ball contacts a step on a parallel [`Fork`] does not split (the hand-over would cost
/// more than the half it saves).
pub const MIN_CONTACTS_TO_SPLIT: usize = 256;
