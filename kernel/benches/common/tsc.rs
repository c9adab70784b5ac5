//! The CPU's time-stamp counter as a [`StageTimer`], for the stage examples (`stage_profile`,
//! `stage_repeat`).
use millstone_kernel::profile::{Stage, StageTimer};
use std::time::Instant;

#[cfg(target_arch = "x86_64")]
pub fn ticks() -> u64 {
    // SAFETY: rdtsc has no memory effects; every x86-64 CPU has it.
    unsafe { core::arch::x86_64::_rdtsc() }
}
#[cfg(not(target_arch = "x86_64"))]
pub fn ticks() -> u64 {
    use std::sync::OnceLock;
    static T0: OnceLock<Instant> = OnceLock::new();
    T0.get_or_init(Instant::now).elapsed().as_nanos() as u64
}

/// Ticks per nanosecond, from 50 ms of both clocks.
pub fn ticks_per_ns() -> f64 {
    let (t0, c0) = (Instant::now(), ticks());
    std::thread::sleep(std::time::Duration::from_millis(50));
    let (t1, c1) = (Instant::now(), ticks());
    (c1 - c0) as f64 / (t1 - t0).as_nanos() as f64
}

#[derive(Default)]
pub struct Tsc {
    pub sum: [u64; Stage::COUNT],
    current: Option<(Stage, u64)>,
}
impl StageTimer for Tsc {
    #[inline(always)]
    fn enter(&mut self, stage: Stage) {
        let now = ticks();
        if let Some((s, t)) = self.current {
            self.sum[s as usize] += now - t;
        }
        self.current = Some((stage, now));
    }
    #[inline(always)]
    fn exit(&mut self) {
        let now = ticks();
        if let Some((s, t)) = self.current.take() {
            self.sum[s as usize] += now - t;
        }
    }
}

