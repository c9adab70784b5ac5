//! Which instruction set the step runs on, chosen at run time: one binary for every x86-64 CPU.
//!
//! The contact laws and the per-ball stages are written once, on lanes of W contacts
//! ([`crate::law::lanes`]); the step is compiled three times, each inside a function with its
//! own `#[target_feature]` set, and [`crate::World::step`] calls the one of its world's
//! [`SimdPath`]:
//!
//! | path | features | lanes per chunk |
//! | --- | --- | --- |
//! | [`SimdPath::Avx512`] | x86-64-v4: AVX-512 F, DQ, CD, BW, VL + the AVX2 set | 8 in the pair laws, 4 in the wall and ledger stages (where eight were measured slower) |
//! | [`SimdPath::Avx2`] | AVX2, BMI1, BMI2, LZCNT, POPCNT; **not** FMA | 4 |
//! | [`SimdPath::Baseline`] | the x86-64 baseline (SSE2), or any other target | 2 |
//!
//! Every path gives the same bits: each lane is the scalar law's IEEE operations in the same
//! order, square roots and divisions are correctly rounded (`vsqrtpd`, `vdivpd`), per-lane sums
//! are kept in four lanes on every path, and no fused multiply-add is ever formed (Rust never
//! contracts `a * b + c`; the AVX2 path does not even enable FMA, and CI checks the AVX-512
//! code for `vfmadd`). Tests `determinism` (the golden hash) and
//! `conformance::lanes_match_scalar_bit_for_bit` run on every path this CPU has
//! (`MILLSTONE_SIMD`, [`SimdPath::from_env_value`]).
//!
//! Why not a crate: `multiversion` clones single functions (the step is many, and its stages
//! must see one another's features), `pulp` writes every lane operation as a method of its
//! token and its AVX2 level includes FMA; the detection is CPUID and XGETBV (no `std`, so
//! the kernel stays `no_std`), cached in one atomic.
//!
//! After `memchr` and `simd-json`: detect once, cache the choice, call through
//! `#[target_feature]` functions.

use core::fmt;
use core::sync::atomic::{AtomicU8, Ordering};

/// The name of the environment variable a host reads to force a path ([`SimdPath::from_env_value`]).
pub const ENV: &str = "MILLSTONE_SIMD";

/// An instruction set the step can run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SimdPath {
    /// The target's baseline: SSE2 on x86-64, scalar lanes elsewhere.
    Baseline,
    /// AVX2 without FMA: four f64 lanes in one register.
    Avx2,
    /// AVX-512 (x86-64-v4): eight f64 lanes in one register.
    Avx512,
}

impl SimdPath {
    /// Every path, slowest first.
    pub const ALL: [SimdPath; 3] = [SimdPath::Baseline, SimdPath::Avx2, SimdPath::Avx512];

    /// The name hosts print and `MILLSTONE_SIMD` takes: `baseline`, `avx2`, `avx512`.
    pub const fn name(self) -> &'static str {
        match self {
            SimdPath::Baseline => "baseline",
            SimdPath::Avx2 => "avx2",
            SimdPath::Avx512 => "avx512",
        }
    }

    /// The path of a name ([`SimdPath::name`]).
    pub fn from_name(name: &str) -> Option<SimdPath> {
        SimdPath::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Whether this CPU (and its operating system) can run the path.
    pub fn available(self) -> bool {
        self.missing().is_none()
    }

    /// The first feature this CPU lacks for the path, if any.
    pub fn missing(self) -> Option<&'static str> {
        match self {
            SimdPath::Baseline => None,
            SimdPath::Avx2 => detect().avx2_missing,
            SimdPath::Avx512 => detect().avx512_missing,
        }
    }

    /// The fastest path this CPU runs.
    pub fn best() -> SimdPath {
        let mut best = SimdPath::Baseline;
        for p in SimdPath::ALL {
            if p.available() {
                best = p;
            }
        }
        best
    }

    /// The paths this CPU runs, slowest first.
    pub fn available_paths() -> impl Iterator<Item = SimdPath> {
        SimdPath::ALL.into_iter().filter(|p| p.available())
    }

    /// The path a host's `MILLSTONE_SIMD` asks for: unset or empty gives [`SimdPath::best`];
    /// a name the CPU cannot run, or no path's name, is refused.
    pub fn from_env_value(value: Option<&str>) -> Result<SimdPath, SimdError> {
        match value.map(str::trim) {
            None | Some("") => Ok(SimdPath::best()),
            Some(v) => {
                let path = SimdPath::from_name(v).ok_or(SimdError::UnknownName)?;
                path.check()?;
                Ok(path)
            }
        }
    }

    /// `Ok(self)` if this CPU runs the path.
    pub fn check(self) -> Result<SimdPath, SimdError> {
        match self.missing() {
            None => Ok(self),
            Some(feature) => Err(SimdError::Unavailable { path: self, feature }),
        }
    }

    /// Runs `task` inside a function compiled with this path's target features, if the CPU has
    /// them: for code outside the step, such as a test of the lane laws on every path. The
    /// task's lanes must be of a width the path runs ([`crate::law::lanes`]: 2 on the
    /// baseline, 4 on AVX2, 4 or 8 on AVX-512; other widths are loops): four-lane operations
    /// are AVX instructions and eight-lane ones AVX-512, whatever path runs them.
    #[inline(always)]
    pub fn run<T: Task>(self, task: T) -> Result<T::Output, SimdError> {
        self.check()?;
        Ok(run_checked(self, task))
    }
}

/// Work to run on a SIMD path ([`SimdPath::run`]). Its [`Task::run`] must be
/// `#[inline(always)]`, and so must what it calls on the hot path: the code is then compiled
/// inside the path's function, with its features. (A closure would do for small work, but the
/// compiler does not inline a large closure into its one caller: a struct's method it must.)
pub trait Task {
    type Output;
    fn run(self) -> Self::Output;
}

/// The path new worlds take: [`select`]ed, or else [`SimdPath::best`].
pub fn selected() -> SimdPath {
    match SELECTED.load(Ordering::Relaxed) {
        1 => SimdPath::Baseline,
        2 => SimdPath::Avx2,
        3 => SimdPath::Avx512,
        _ => SimdPath::best(),
    }
}

/// Sets the path of the worlds built from now on (a host does this once, at its start, from
/// `MILLSTONE_SIMD`). Refused if this CPU cannot run it.
pub fn select(path: SimdPath) -> Result<SimdPath, SimdError> {
    path.check()?;
    let code = match path {
        SimdPath::Baseline => 1,
        SimdPath::Avx2 => 2,
        SimdPath::Avx512 => 3,
    };
    SELECTED.store(code, Ordering::Relaxed);
    Ok(path)
}

/// [`select`] of what `MILLSTONE_SIMD` asks for ([`SimdPath::from_env_value`]): what a host
/// calls with the variable's value at its start.
pub fn select_from_env_value(value: Option<&str>) -> Result<SimdPath, SimdError> {
    select(SimdPath::from_env_value(value)?)
}

/// `PATH (this CPU runs: baseline avx2 avx512)`: what hosts print with their version and start.
pub fn describe(path: SimdPath) -> impl fmt::Display {
    struct Describe(SimdPath);
    impl fmt::Display for Describe {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "{} (this CPU runs:", self.0)?;
            for p in SimdPath::available_paths() {
                write!(f, " {p}")?;
            }
            f.write_str(")")
        }
    }
    Describe(path)
}

/// 0: none selected; 1 + the path's index.
static SELECTED: AtomicU8 = AtomicU8::new(0);

impl fmt::Display for SimdPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// `task` inside the function of `path`'s target features. The caller has checked that the
/// CPU runs `path` (a world's path is checked when it is set).
#[inline(always)]
pub(crate) fn run_checked<T: Task>(path: SimdPath, task: T) -> T::Output {
    match path {
        SimdPath::Baseline => task.run(),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the caller checked that this CPU has every feature of the path.
        #[allow(unsafe_code)]
        SimdPath::Avx2 => unsafe { x86::with_avx2(task) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        #[allow(unsafe_code)]
        SimdPath::Avx512 => unsafe { x86::with_avx512(task) },
        #[cfg(not(target_arch = "x86_64"))]
        _ => task.run(),
    }
}

/// `task` in the function of the path whose lanes are W wide (8: AVX-512, 4: AVX2, else the
/// baseline), for work handed to a host's thread from inside the step. The caller runs on that
/// path (a world's lane width is its path's), so the CPU has its features; only the one
/// path's function is compiled for each W.
#[inline(always)]
pub(crate) fn run_for_width<const W: usize, T: Task>(task: T) -> T::Output {
    match W {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: eight-lane work runs only in worlds on the AVX-512 path (checked when set).
        #[allow(unsafe_code)]
        8 => unsafe { x86::with_avx512(task) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: four-lane work runs only in worlds on the AVX2 path (checked when set).
        #[allow(unsafe_code)]
        4 => unsafe { x86::with_avx2(task) },
        _ => task.run(),
    }
}

/// Why a path cannot be chosen (a host names the variable and value it read before this).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SimdError {
    /// The CPU (or its operating system) lacks a feature of the path.
    Unavailable { path: SimdPath, feature: &'static str },
    /// Not the name of a path.
    UnknownName,
}

impl fmt::Display for SimdError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimdError::Unavailable { path, feature } => {
                write!(f, "the {path} path needs {feature}, which this CPU lacks (it runs:")?;
                for p in SimdPath::available_paths() {
                    write!(f, " {p}")?;
                }
                f.write_str(")")
            }
            SimdError::UnknownName => f.write_str("not a SIMD path (expected baseline, avx2 or avx512)"),
        }
    }
}

impl core::error::Error for SimdError {}

/// What the detection found: for each path the first missing feature.
#[derive(Clone, Copy)]
struct Detected {
    avx2_missing: Option<&'static str>,
    avx512_missing: Option<&'static str>,
}

/// 0: not yet detected; else 1 + (avx2 ok) + 2 (avx512 ok) … packed below.
static DETECTED: AtomicU8 = AtomicU8::new(0);

/// The detection, once per process (a race only repeats it: CPUID gives the same answer).
fn detect() -> Detected {
    let code = DETECTED.load(Ordering::Relaxed);
    let code = if code != 0 {
        code
    } else {
        let d = detect_now();
        let code = 0x80 | encode(d.avx2_missing) | encode(d.avx512_missing) << 3;
        DETECTED.store(code, Ordering::Relaxed);
        code
    };
    Detected { avx2_missing: decode(code & 7), avx512_missing: decode((code >> 3) & 7) }
}

/// The features a detection can name as missing, numbered 1 … 7 (0: none missing).
const NAMES: [&str; 7] = ["avx2", "bmi1, bmi2", "lzcnt, popcnt", "OS support of AVX state", "avx512f, avx512dq", "avx512cd, avx512bw, avx512vl", "OS support of AVX-512 state"];

fn encode(m: Option<&'static str>) -> u8 {
    match m {
        None => 0,
        Some(name) => NAMES.iter().position(|n| *n == name).map_or(1, |k| k as u8 + 1),
    }
}

fn decode(c: u8) -> Option<&'static str> {
    if c == 0 { None } else { Some(NAMES[c as usize - 1]) }
}

#[cfg(not(target_arch = "x86_64"))]
fn detect_now() -> Detected {
    Detected { avx2_missing: Some(NAMES[0]), avx512_missing: Some(NAMES[4]) }
}

#[cfg(target_arch = "x86_64")]
fn detect_now() -> Detected {
    x86::detect()
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    //! CPUID and XGETBV, and the functions that carry each path's features.
    use super::{Detected, Task, NAMES};
    use core::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};

    /// The AVX2 path's features (not FMA: this path cannot form a fused multiply-add).
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    #[inline]
    pub(super) fn with_avx2<T: Task>(task: T) -> T::Output {
        task.run()
    }

    /// The AVX-512 path's features (x86-64-v4 without relying on FMA: Rust never contracts).
    #[target_feature(enable = "avx512f,avx512dq,avx512cd,avx512bw,avx512vl,avx2,bmi1,bmi2,lzcnt,popcnt")]
    #[inline]
    pub(super) fn with_avx512<T: Task>(task: T) -> T::Output {
        task.run()
    }

    const fn bit(r: u32, b: u32) -> bool {
        (r >> b) & 1 == 1
    }

    /// Intel SDM vol. 2A, CPUID; vol. 1 §13.3 (XCR0: bit 1 SSE, 2 AVX, 5–7 AVX-512 state).
    pub(super) fn detect() -> Detected {
        let max_leaf = __cpuid(0).eax;
        let max_ext = __cpuid(0x8000_0000).eax;
        let l1 = __cpuid(1);
        let l7 = if max_leaf >= 7 { __cpuid_count(7, 0).ebx } else { 0 };
        let e1 = if max_ext >= 0x8000_0001 { __cpuid(0x8000_0001).ecx } else { 0 };
        let osxsave = bit(l1.ecx, 27);
        // SAFETY: XGETBV exists when the OS has enabled XSAVE (CPUID.1:ECX.OSXSAVE, checked).
        #[allow(unsafe_code)]
        let xcr0 = if osxsave { unsafe { _xgetbv(0) } } else { 0 };
        let os_avx = xcr0 & 0b110 == 0b110;
        let os_avx512 = os_avx && xcr0 & 0b1110_0000 == 0b1110_0000;
        let avx = bit(l1.ecx, 28);
        let avx2_missing = if !(avx && bit(l7, 5)) {
            Some(NAMES[0])
        } else if !(bit(l7, 3) && bit(l7, 8)) {
            Some(NAMES[1])
        } else if !(bit(e1, 5) && bit(l1.ecx, 23)) {
            Some(NAMES[2])
        } else if !os_avx {
            Some(NAMES[3])
        } else {
            None
        };
        let avx512_missing = if avx2_missing.is_some() {
            avx2_missing
        } else if !(bit(l7, 16) && bit(l7, 17)) {
            Some(NAMES[4])
        } else if !(bit(l7, 28) && bit(l7, 30) && bit(l7, 31)) {
            Some(NAMES[5])
        } else if !os_avx512 {
            Some(NAMES[6])
        } else {
            None
        };
        Detected { avx2_missing, avx512_missing }
    }
}
