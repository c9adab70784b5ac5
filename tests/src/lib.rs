//! Shared helpers of the workspace integration tests.
//!
//! [`fuzz`]: the short, in-tree version of the fuzz targets (docs/robustness.md): a seeded
//! mutation fuzzer (bit flips, byte edits, truncations, splices, TOML/CSV/number tokens) that
//! feeds a target function the mutants of a few valid files, and fails on a panic, on a
//! property the target reports broken, or on an input that runs longer than [`HANG`] (CPU time
//! of the target's thread, watched while it runs). The documented runs of 10⁶ inputs per
//! target are these with `MILLSTONE_FUZZ_INPUTS=1000000` (docs/robustness.md).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

/// Tokens the mutator splices in: what the formats are made of and the numbers parsers trip
/// on.
const TOKENS: &[&str] = &[
    "\n", "\r\n", " ", "\t", "=", "\"", "'", "[", "]", "[[", "]]", "{", "}", ",", ".", "#", ":", ":=", "-", "+", "_", "/", "\\",
    "0", "1", "-1", "0.0", "-0.0", "1e308", "-1e308", "1e-320", "nan", "inf", "-inf", "NaN", "4294967296", "18446744073709551616",
    "9223372036854775807", "-9223372036854775808", "0x10", "1_000", "true", "false", "\"\"", "[]", "{}", "\u{0}", "\u{feff}", "é",
    "solid", "endsolid", "facet normal", "outer loop", "vertex", "endloop", "endfacet", "--ros-args", "-r", "-p", "--params-file",
    "__ns:=/x", "__node:=n", "rpm:=900", "ros__parameters", "/**",
];

/// A reproducible stream of mutants of `seeds`.
pub struct Mutator {
    state: u64,
    seeds: Vec<Vec<u8>>,
}

impl Mutator {
    pub fn new(seed: u64, seeds: &[&[u8]]) -> Mutator {
        Mutator { state: seed | 1, seeds: seeds.iter().map(|s| s.to_vec()).collect() }
    }

    /// xorshift64*.
    fn next_u64(&mut self) -> u64 {
        self.state ^= self.state >> 12;
        self.state ^= self.state << 25;
        self.state ^= self.state >> 27;
        self.state.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn below(&mut self, n: usize) -> usize {
        if n == 0 { 0 } else { (self.next_u64() % n as u64) as usize }
    }

    /// The next input: a seed with one to eight mutations.
    pub fn next_input(&mut self) -> Vec<u8> {
        let k = self.below(self.seeds.len());
        let mut x = self.seeds[k].clone();
        for _ in 0..1 + self.below(8) {
            self.mutate(&mut x);
        }
        x
    }

    fn mutate(&mut self, x: &mut Vec<u8>) {
        let at = self.below(x.len() + 1);
        match self.below(10) {
            0 if !x.is_empty() => {
                let i = self.below(x.len());
                x[i] ^= 1 << self.below(8);
            }
            1 if !x.is_empty() => {
                let i = self.below(x.len());
                x[i] = [0u8, 0xff, 0x7f, 0x80, b'\n', b'"', b'=', b'[', b'.', b'-', b'9', b'e'][self.below(12)];
            }
            2 => {
                let b = self.next_u64() as u8;
                x.insert(at, b);
            }
            3 if !x.is_empty() => {
                let i = at.min(x.len() - 1);
                let n = 1 + self.below(16);
                x.drain(i..(i + n).min(x.len()));
            }
            4 => x.truncate(at),
            5 if !x.is_empty() => {
                // Duplicate a piece (repeated keys, tables, records).
                let i = self.below(x.len());
                let n = 1 + self.below((x.len() - i).min(64));
                let piece = x[i..i + n].to_vec();
                let j = self.below(x.len() + 1);
                x.splice(j..j, piece);
            }
            6 => {
                // Splice in a piece of another seed.
                let k = self.below(self.seeds.len());
                let other = self.seeds[k].clone();
                if !other.is_empty() {
                    let i = self.below(other.len());
                    let n = 1 + self.below((other.len() - i).min(128));
                    x.splice(at..at, other[i..i + n].iter().copied());
                }
            }
            7 => {
                // Replace a number with one parsers trip on.
                if let Some((i, j)) = self.number_at(x) {
                    let t = ["0", "-0", "1e308", "-1e308", "1e-320", "nan", "inf", "-1", "0.0", "18446744073709551616", "1e3", "3"][self.below(12)];
                    x.splice(i..j, t.bytes());
                } else {
                    x.splice(at..at, b"0".iter().copied());
                }
            }
            8 if x.len() >= 4 => {
                // Overwrite four bytes with an interesting little-endian word (binary formats).
                let i = self.below(x.len() - 3);
                let w: u32 = [0, 1, 2, 3, 4, 5, 0x7fff_ffff, 0xffff_ffff, 50, 84][self.below(10)];
                x[i..i + 4].copy_from_slice(&w.to_le_bytes());
            }
            _ => {
                let t = TOKENS[self.below(TOKENS.len())];
                x.splice(at..at, t.bytes());
            }
        }
    }

    /// A run of ASCII digits (with sign, point, exponent) somewhere in `x`.
    fn number_at(&mut self, x: &[u8]) -> Option<(usize, usize)> {
        let start = self.below(x.len().max(1));
        let i = (start..x.len()).chain(0..start).find(|&i| x[i].is_ascii_digit())?;
        let is_num = |b: u8| b.is_ascii_digit() || b"+-.eE_".contains(&b);
        let mut a = i;
        while a > 0 && is_num(x[a - 1]) {
            a -= 1;
        }
        let mut b = i;
        while b < x.len() && is_num(x[b]) {
            b += 1;
        }
        Some((a, b))
    }
}

/// When an input is a hang. CPU time is the target thread's own (`CLOCK_THREAD_CPUTIME_ID`):
/// on a loaded machine an input can wait for a core many times longer than it runs, and wall
/// time would call that a hang; an input that computes for more than `cpu` is one on any
/// machine. `wall` catches what uses no CPU at all (a read that blocks forever).
#[derive(Clone, Copy, Debug)]
pub struct HangLimits {
    /// CPU time of the target's thread for one input.
    pub cpu: Duration,
    /// Wall time of one input.
    pub wall: Duration,
}

/// The limits of the fuzz runs: 2 s of CPU time, or 60 s of wall time. The slowest input
/// found, a scenario of a 1.4 m jar of 10 mm balls (6.5·10⁴ of the lab's at most 10⁵
/// fill-lattice cells), takes 0.25 s of CPU time (AMD EPYC); under a load of 10 on 2 cores it
/// took 4 s of wall time.
pub const HANG: HangLimits = HangLimits { cpu: Duration::from_secs(2), wall: Duration::from_secs(60) };

/// What a fuzz run did (all inputs passed: no panic, hang or broken property).
#[derive(Clone, Copy, Debug)]
pub struct FuzzSummary {
    pub inputs: usize,
    /// Inputs the target accepted (`Ok(true)`).
    pub accepted: usize,
    /// Inputs refused with a good one-line error (`Ok(false)`).
    pub refused: usize,
    pub wall: Duration,
    /// CPU time of the target's thread over the run.
    pub cpu: Duration,
    /// The most CPU time one input took.
    pub slowest_cpu: Duration,
}

/// CPU time of a thread's CPU clock ([`libc::CLOCK_THREAD_CPUTIME_ID`] for the caller's own,
/// `pthread_getcpuclockid` for another, living thread's).
fn cpu_time(clock: libc::clockid_t) -> Duration {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `t` is a valid timespec to write into; the clock is one of a living thread.
    let rc = unsafe { libc::clock_gettime(clock, &mut t) };
    assert_eq!(rc, 0, "clock_gettime of a thread's CPU clock: {}", std::io::Error::last_os_error());
    Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
}

/// Input `k` of a run (the seeds first, then the mutants), made again from the run's seed.
fn input(seed: u64, seeds: &[Vec<u8>], k: usize) -> Vec<u8> {
    if k < seeds.len() {
        return seeds[k].clone();
    }
    let refs: Vec<&[u8]> = seeds.iter().map(Vec::as_slice).collect();
    let mut m = Mutator::new(seed, &refs);
    (0..=k - seeds.len()).map(|_| m.next_input()).last().expect("at least one mutant")
}

/// The input the target's thread is in: its number and when it started.
struct Current {
    input: Option<usize>,
    cpu0: Duration,
    wall0: Instant,
}

/// `inputs` mutants of `seeds` (the seeds themselves first), each given to `target`; fails on
/// the first panic, broken property (`Err`) or hang ([`HANG`]), naming the target, the input's
/// number and the run's seed and writing the input to the temporary folder. `MILLSTONE_FUZZ_INPUTS`
/// and `MILLSTONE_FUZZ_SEED` override the count and the seed (the seed is otherwise from the clock
/// and printed). Returns how many of the inputs the target accepted (`Ok(true)`).
pub fn fuzz(name: &str, seeds: &[&[u8]], inputs: usize, target: impl Fn(&[u8]) -> Result<bool, String> + Send + 'static) -> usize {
    let inputs = std::env::var("MILLSTONE_FUZZ_INPUTS").ok().and_then(|v| v.parse().ok()).unwrap_or(inputs);
    fuzz_with(name, seeds, inputs, HANG, target).accepted
}

/// [`fuzz`] with other hang limits and exactly `inputs` inputs. The target runs on a thread of its own (512 MiB of stack,
/// as the lab's simulation thread), watched by the caller's: an input still running past a
/// limit is reported while it runs (its thread is left to the process's end).
pub fn fuzz_with(name: &str, seeds: &[&[u8]], inputs: usize, limits: HangLimits, target: impl Fn(&[u8]) -> Result<bool, String> + Send + 'static) -> FuzzSummary {
    use std::sync::{mpsc, Arc, Mutex};
    let seed = std::env::var("MILLSTONE_FUZZ_SEED").ok().and_then(|v| v.parse::<u64>().ok()).unwrap_or_else(|| {
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(1)
    });
    eprintln!("fuzz {name}: {inputs} inputs, MILLSTONE_FUZZ_SEED={seed}");
    let seeds: Vec<Vec<u8>> = seeds.iter().map(|s| s.to_vec()).collect();
    let current = Arc::new(Mutex::new(Current { input: None, cpu0: Duration::ZERO, wall0: Instant::now() }));
    let (tx, rx) = mpsc::channel::<Result<FuzzSummary, (usize, Vec<u8>, String)>>();
    let worker = {
        let (seeds, current) = (seeds.clone(), Arc::clone(&current));
        std::thread::Builder::new()
            .name(format!("fuzz-{name}"))
            .stack_size(512 << 20)
            .spawn(move || {
                let own = libc::CLOCK_THREAD_CPUTIME_ID;
                let refs: Vec<&[u8]> = seeds.iter().map(Vec::as_slice).collect();
                let mut m = Mutator::new(seed, &refs);
                let (started, cpu_started) = (Instant::now(), cpu_time(own));
                let mut s = FuzzSummary { inputs, accepted: 0, refused: 0, wall: Duration::ZERO, cpu: Duration::ZERO, slowest_cpu: Duration::ZERO };
                for k in 0..inputs {
                    let x = if k < seeds.len() { seeds[k].clone() } else { m.next_input() };
                    let cpu0 = cpu_time(own);
                    *current.lock().unwrap_or_else(|p| p.into_inner()) = Current { input: Some(k), cpu0, wall0: Instant::now() };
                    let r = catch_unwind(AssertUnwindSafe(|| target(&x)));
                    let cpu = cpu_time(own) - cpu0;
                    current.lock().unwrap_or_else(|p| p.into_inner()).input = None;
                    s.slowest_cpu = s.slowest_cpu.max(cpu);
                    let fail = match r {
                        Ok(Ok(_)) if cpu > limits.cpu => format!("took {cpu:?} of CPU time (a hang: more than {:?})", limits.cpu),
                        Ok(Ok(true)) => {
                            s.accepted += 1;
                            continue;
                        }
                        Ok(Ok(false)) => {
                            s.refused += 1;
                            continue;
                        }
                        Ok(Err(e)) => e,
                        Err(p) => format!("panicked: {}", p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default()),
                    };
                    let _ = tx.send(Err((k, x, fail)));
                    return;
                }
                (s.wall, s.cpu) = (started.elapsed(), cpu_time(own) - cpu_started);
                let _ = tx.send(Ok(s));
            })
            .expect("spawn the fuzz target's thread")
    };
    let clock = {
        use std::os::unix::thread::JoinHandleExt;
        let mut c: libc::clockid_t = 0;
        // SAFETY: the thread is alive until it has sent its result (it is joined only then).
        let rc = unsafe { libc::pthread_getcpuclockid(worker.as_pthread_t(), &mut c) };
        assert_eq!(rc, 0, "pthread_getcpuclockid of the fuzz target's thread");
        c
    };
    let fail = |k: usize, x: &[u8], why: String| -> ! {
        let file = std::env::temp_dir().join(format!("millstone-fuzz-{name}-{seed}-{k}.bin"));
        let _ = std::fs::write(&file, x);
        let shown: String = String::from_utf8_lossy(x).chars().take(1500).collect();
        panic!("fuzz {name}: input {k} (MILLSTONE_FUZZ_SEED={seed}, saved in {}): {why}\ninput: {shown:?}", file.display());
    };
    loop {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(Ok(s)) => {
                let _ = worker.join();
                eprintln!(
                    "fuzz {name}: {} inputs in {:.1} s wall, {:.1} s CPU (slowest input {:.3} s), {} accepted, {} refused in one line, no panic, hang or broken property",
                    s.inputs,
                    s.wall.as_secs_f64(),
                    s.cpu.as_secs_f64(),
                    s.slowest_cpu.as_secs_f64(),
                    s.accepted,
                    s.refused
                );
                return s;
            }
            Ok(Err((k, x, why))) => fail(k, &x, why),
            Err(mpsc::RecvTimeoutError::Timeout) => {
                // Under the lock the thread cannot leave its input (nor end): its clock is valid.
                let c = current.lock().unwrap_or_else(|p| p.into_inner());
                let Some(k) = c.input else { continue };
                let (cpu, wall) = (cpu_time(clock) - c.cpu0, c.wall0.elapsed());
                if cpu > limits.cpu || wall > limits.wall {
                    drop(c);
                    fail(k, &input(seed, &seeds, k), format!("a hang: still running after {cpu:?} of CPU time and {wall:?} of wall time (limits {:?}, {:?})", limits.cpu, limits.wall));
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => match worker.join() {
                Err(p) => std::panic::resume_unwind(p),
                Ok(()) => panic!("fuzz {name}: the target's thread ended without a result"),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_mutator_is_reproducible_and_changes_its_seeds() {
        let seeds: &[&[u8]] = &[b"name = \"a\"\n[run]\nrpm = 600.0\n", b"solid x\nendsolid x\n"];
        let a: Vec<Vec<u8>> = { let mut m = super::Mutator::new(7, seeds); (0..100).map(|_| m.next_input()).collect() };
        let b: Vec<Vec<u8>> = { let mut m = super::Mutator::new(7, seeds); (0..100).map(|_| m.next_input()).collect() };
        assert_eq!(a, b);
        let changed = a.iter().filter(|x| !seeds.contains(&x.as_slice())).count();
        assert!(changed > 90, "{changed}");
    }

    use super::{fuzz_with, HangLimits};
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::Duration;

    /// The message of the panic of `f` (a failed fuzz run).
    fn failure(f: impl FnOnce() + std::panic::UnwindSafe) -> String {
        let p = std::panic::catch_unwind(f).expect_err("the fuzz run fails");
        p.downcast_ref::<String>().cloned().unwrap_or_default()
    }

    /// The input a failure message says it saved, read and removed.
    fn take_saved(msg: &str) -> Vec<u8> {
        let file = msg.split("saved in ").nth(1).and_then(|r| r.split("):").next()).expect("the saved input's path");
        let saved = std::fs::read(file).expect("the saved input");
        let _ = std::fs::remove_file(file);
        saved
    }

    const SEEDS: &[&[u8]] = &[b"a = 1\n", b"b = 2\n"];

    #[test]
    fn an_input_that_computes_forever_is_a_hang_caught_while_it_runs() {
        static STOP: AtomicBool = AtomicBool::new(false);
        let limits = HangLimits { cpu: Duration::from_millis(300), wall: Duration::from_secs(600) };
        let msg = failure(|| {
            fuzz_with("spin", SEEDS, 100, limits, |_| {
                // The 4th input (the 2nd mutant) never returns on its own.
                static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
                if CALLS.fetch_add(1, Ordering::SeqCst) == 3 {
                    while !STOP.load(Ordering::Relaxed) {
                        std::hint::spin_loop();
                    }
                }
                Ok(true)
            });
        });
        STOP.store(true, Ordering::Relaxed);
        assert!(msg.contains("fuzz spin: input 3 ") && msg.contains("a hang: still running after"), "{msg}");
        // The input saved is the one that hung, made again from the run's seed.
        let saved = take_saved(&msg);
        let seed: u64 = msg.split("MILLSTONE_FUZZ_SEED=").nth(1).and_then(|r| r.split(',').next()).and_then(|v| v.parse().ok()).expect("the seed");
        let seeds: Vec<Vec<u8>> = SEEDS.iter().map(|s| s.to_vec()).collect();
        assert_eq!(saved, super::input(seed, &seeds, 3));
        let mut m = super::Mutator::new(seed, SEEDS);
        m.next_input();
        assert_eq!(saved, m.next_input());
    }

    #[test]
    fn an_input_blocked_forever_is_a_hang_by_wall_time() {
        static STOP: AtomicBool = AtomicBool::new(false);
        let limits = HangLimits { cpu: Duration::from_secs(600), wall: Duration::from_millis(500) };
        let msg = failure(|| {
            fuzz_with("block", SEEDS, 10, limits, |x| {
                while x == SEEDS[1] && !STOP.load(Ordering::Relaxed) {
                    std::thread::park_timeout(Duration::from_millis(20));
                }
                Ok(false)
            });
        });
        STOP.store(true, Ordering::Relaxed);
        assert!(msg.contains("fuzz block: input 1 ") && msg.contains("a hang"), "{msg}");
        assert_eq!(take_saved(&msg), SEEDS[1]);
    }

    /// Time without a core (a loaded machine; here a sleep) is no hang: only the target's own
    /// CPU time counts.
    #[test]
    fn waiting_is_not_a_hang_but_computing_past_the_limit_is() {
        let limits = HangLimits { cpu: Duration::from_millis(100), wall: Duration::from_secs(60) };
        let s = fuzz_with("wait", SEEDS, 3, limits, |_| {
            std::thread::sleep(Duration::from_millis(250));
            Ok(true)
        });
        assert_eq!((s.inputs, s.accepted, s.refused), (3, 3, 0));
        assert!(s.wall >= Duration::from_millis(750) && s.slowest_cpu < limits.cpu, "{s:?}");
        // An input that returns after 150 ms of computing is a hang all the same (caught while
        // it runs or when it returns).
        let msg = failure(|| {
            fuzz_with("compute", SEEDS, 3, limits, |x| {
                let own = super::cpu_time(libc::CLOCK_THREAD_CPUTIME_ID);
                while x == SEEDS[1] && super::cpu_time(libc::CLOCK_THREAD_CPUTIME_ID) - own < Duration::from_millis(150) {
                    std::hint::spin_loop();
                }
                Ok(true)
            });
        });
        assert!(msg.contains("fuzz compute: input 1 ") && msg.contains("a hang"), "{msg}");
        assert_eq!(take_saved(&msg), SEEDS[1]);
    }
}
