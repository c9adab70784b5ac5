//! The CPU's time-stamp counter as a [`StageTimer`], for the stage examples (`stage_profile`,
//! `stage_repeat`).
use millstone_kernel::profile::{PairPart, Stage, StageTimer};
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

/// Ticks per stage, and per part of the ball–ball stage (within its stage's ticks) when
/// `parts` is set.
#[derive(Default)]
pub struct Tsc {
    pub sum: [u64; Stage::COUNT],
    pub part_sum: [u64; 3],
    pub parts: bool,
    current: Option<(Stage, u64)>,
    current_part: Option<(PairPart, u64)>,
}
impl Tsc {
    /// A timer of the stages and of the ball–ball stage's parts.
    #[allow(dead_code)]
    pub fn with_parts() -> Tsc {
        Tsc { parts: true, ..Tsc::default() }
    }
    #[inline(always)]
    fn end_part(&mut self, now: u64) {
        if let Some((p, t)) = self.current_part.take() {
            self.part_sum[p as usize] += now - t;
        }
    }
}
impl StageTimer for Tsc {
    #[inline(always)]
    fn enter(&mut self, stage: Stage) {
        let now = ticks();
        self.end_part(now);
        if let Some((s, t)) = self.current {
            self.sum[s as usize] += now - t;
        }
        self.current = Some((stage, now));
    }
    #[inline(always)]
    fn part(&mut self, part: PairPart) {
        if self.parts {
            let now = ticks();
            self.end_part(now);
            self.current_part = Some((part, now));
        }
    }
    #[inline(always)]
    fn exit(&mut self) {
        let now = ticks();
        self.end_part(now);
        if let Some((s, t)) = self.current.take() {
            self.sum[s as usize] += now - t;
        }
    }
}

