//! A second thread that spins for work: the host's [`Fork`] for the two-thread bench and
//! profile cases. `rayon::join` costs ~10 µs per call on these 2-core VMs (the idle worker
//! sleeps and is woken by the kernel's scheduler); a step of case (c) forks once, so that is
//! more than the half of the laws it moves. This worker never sleeps while the pool lives: one
//! hand-over is two cache-line transfers (~0.2 µs). It burns its core, which is what a
//! real-time host that pins two threads to two cores wants; it is no pool for a shared machine.
//!
//! Host code (std, `unsafe` for the lifetime of the borrowed job); the kernel stays `no_std`
//! and safe.
use millstone_kernel::Fork;
use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

const IDLE: u32 = 0;
const POSTED: u32 = 1;
const DONE: u32 = 2;
const PANICKED: u32 = 3;
const STOP: u32 = 4;

/// The job slot: a borrowed `FnMut` whose lifetime `join` guarantees (it waits for DONE).
struct Slot(UnsafeCell<Option<*mut (dyn FnMut() + Send)>>);
// SAFETY: the slot is written by `join` before POSTED (Release) and read by the worker after
// it sees POSTED (Acquire); the pointee is Send and outlives the hand-over (join waits).
unsafe impl Sync for Slot {}
unsafe impl Send for Slot {}

struct Shared {
    state: AtomicU32,
    job: Slot,
}

/// Two threads: the caller's and one spinning worker.
pub struct SpinPair {
    shared: Arc<Shared>,
    worker: Option<JoinHandle<()>>,
}

impl SpinPair {
    pub fn new() -> Self {
        let shared = Arc::new(Shared { state: AtomicU32::new(IDLE), job: Slot(UnsafeCell::new(None)) });
        let s = shared.clone();
        let worker = std::thread::Builder::new()
            .name("spin-fork".into())
            .stack_size(64 << 20)
            .spawn(move || loop {
                match s.state.load(Ordering::Acquire) {
                    POSTED => {
                        // SAFETY: see Slot; join keeps the closure alive until DONE/PANICKED.
                        let f = unsafe { (*s.job.0.get()).take().unwrap() };
                        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| unsafe { (*f)() }));
                        s.state.store(if r.is_ok() { DONE } else { PANICKED }, Ordering::Release);
                    }
                    STOP => return,
                    _ => std::hint::spin_loop(),
                }
            })
            .unwrap();
        SpinPair { shared, worker: Some(worker) }
    }
}

impl Default for SpinPair {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for SpinPair {
    fn drop(&mut self) {
        self.shared.state.store(STOP, Ordering::Release);
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

impl Fork for SpinPair {
    fn join<A: FnOnce() + Send, B: FnOnce() + Send>(&self, a: A, b: B) {
        let mut b = Some(b);
        let mut run_b = move || (b.take().unwrap())();
        let job: &mut (dyn FnMut() + Send) = &mut run_b;
        // SAFETY: the pointer is used only until the worker reports DONE or PANICKED, which
        // this function waits for before `run_b` goes out of scope.
        let job: *mut (dyn FnMut() + Send + 'static) = unsafe { std::mem::transmute(job) };
        unsafe { *self.shared.job.0.get() = Some(job) };
        self.shared.state.store(POSTED, Ordering::Release);
        a();
        loop {
            match self.shared.state.load(Ordering::Acquire) {
                DONE => break,
                PANICKED => {
                    self.shared.state.store(IDLE, Ordering::Release);
                    panic!("SpinPair: the second half panicked");
                }
                _ => std::hint::spin_loop(),
            }
        }
        self.shared.state.store(IDLE, Ordering::Release);
    }
}
