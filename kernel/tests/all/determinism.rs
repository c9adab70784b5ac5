//! Determinism: the same configuration and seed give the same bits — across runs (a golden hash
//! of the raw state after a fixed scene), on every SIMD path, twice in one process, across a
//! snapshot and for any thread count.
//!
//! The tests run on every path this CPU has, or on the one `MILLSTONE_SIMD` names
//! (`common::simd_paths_to_test`).

use millstone_kernel::fill::ball_count_for_fill;
use crate::common;
use common::{simd_paths_to_test, Tape};
use millstone_kernel::simd::SimdPath;
use millstone_kernel::{Coefficients, HertzMindlin, World, WorldConfig};

type Mill = World<64, 1024, HertzMindlin>;

/// 24 × 10 mm, calibrated, seed 11: 20 000 steps settling, then 600 rpm for 30 000 steps.
fn scene(path: SimdPath) -> Box<Mill> {
    let cfg = WorldConfig::default();
    let mut w = Box::new(Mill::new(cfg, cfg.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
    w.set_simd_path(path).unwrap();
    w.fill(ball_count_for_fill(0.1, cfg.jar.volume(), 0.01), 0.01, 11).unwrap();
    w.run(20_000).unwrap();
    w.set_rpm(600.0).unwrap();
    w
}

/// The hash of the fixed scene. A change of this value means the physics or its floating-point
/// order changed: if that was intended, say why in the commit and update the value.
const GOLDEN: u64 = 0x0a84_268f_59d5_d4c2;

/// The golden hash on every path, and the same ledger and collision statistics (every bit)
/// on every path.
#[test]
fn golden_state_hash() {
    let mut first: Option<(SimdPath, Box<Mill>)> = None;
    for path in simd_paths_to_test() {
        let mut w = scene(path);
        w.run(30_000).unwrap();
        let h = w.state_hash();
        println!("state hash after the fixed scene on the {path} path: {h:#018x}");
        assert_eq!(h, GOLDEN, "golden hash changed on the {path} path: {h:#018x}");
        if let Some((p0, w0)) = &mut first {
            assert_eq!(w.ledger().total, w0.ledger().total, "ledger differs between the {p0} and {path} paths");
            assert_eq!(w.collisions_with_open(), w0.collisions_with_open(), "collisions differ between the {p0} and {path} paths");
        } else {
            first = Some((path, w));
        }
    }
}

#[test]
fn same_run_twice_in_one_process() {
    let path = SimdPath::best();
    let mut a = scene(path);
    let mut b = scene(path);
    a.run(30_000).unwrap();
    b.run(30_000).unwrap();
    assert_eq!(a.state_hash(), b.state_hash());
    assert_eq!(a.ledger().total, b.ledger().total);
}

#[test]
fn snapshot_resume_is_bit_identical() {
    for path in simd_paths_to_test() {
        snapshot_resume_on(path);
    }
}

fn snapshot_resume_on(path: SimdPath) {
    let mut straight = scene(path);
    straight.run(30_000).unwrap();

    let mut first = scene(path);
    first.run(15_000).unwrap();
    let mut tape = Tape::default();
    first.visit_state(&mut tape).unwrap();
    first.run(15_000).unwrap(); // saving does not perturb the run either

    let cfg = WorldConfig::default();
    let mut resumed = Box::new(Mill::new(cfg, cfg.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
    resumed.set_simd_path(path).unwrap();
    tape.read = Some(0);
    resumed.visit_state(&mut tape).unwrap();
    assert_eq!(tape.read, Some(tape.values.len()));
    resumed.run(15_000).unwrap();

    assert_eq!(first.state_hash(), straight.state_hash());
    assert_eq!(resumed.state_hash(), straight.state_hash());
    assert_eq!(resumed.ledger().total, straight.ledger().total);
    assert_eq!(resumed.collisions(), straight.collisions());
}

/// Fused multiply-add rounds differently where the hardware has it: the solver must not use it.
#[test]
fn no_platform_divergent_float_operations() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/src");
    let mut stack = vec![std::path::PathBuf::from(dir)];
    while let Some(p) = stack.pop() {
        for e in std::fs::read_dir(&p).unwrap() {
            let path = e.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let text = std::fs::read_to_string(&path).unwrap();
                for bad in ["mul_add", "fma(", "fast_math", "fadd_fast", "fmul_fast"] {
                    assert!(!text.contains(bad), "{} uses {bad}", path.display());
                }
            }
        }
    }
}

/// Two threads from the host: each half on its own thread, joined per call (std's scoped
/// threads; slow, but a real second thread).
struct ScopedThreads;
impl millstone_kernel::Fork for ScopedThreads {
    fn join<A: FnOnce() + Send, B: FnOnce() + Send>(&self, a: A, b: B) {
        std::thread::scope(|s| {
            let other = s.spawn(b);
            a();
            other.join().unwrap();
        });
    }
}

/// The pool of a host that keeps its threads (rayon).
struct Pool;
impl millstone_kernel::Fork for Pool {
    fn join<A: FnOnce() + Send, B: FnOnce() + Send>(&self, a: A, b: B) {
        rayon::join(a, b);
    }
}

/// The same bits for any thread count and path: a dense 5 mm charge (enough open contacts that
/// the step splits) driven at 1200 rpm, stepped serially, on two scoped threads and on a pool,
/// on each path.
#[test]
fn two_threads_same_bits() {
    type Big = World<512, 4096, HertzMindlin>;
    let cfg = WorldConfig::default();
    let mut start = Box::new(Big::new(cfg, cfg.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
    start.fill(400, 0.005, 5).unwrap();
    start.run(40_000).unwrap();
    start.set_rpm(1200.0).unwrap();
    let mut tape = Tape::default();
    start.visit_state(&mut tape).unwrap();
    let fresh = |tape: &Tape, path: SimdPath| {
        let mut w = Box::new(Big::new(cfg, cfg.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
        w.set_simd_path(path).unwrap();
        let mut t = Tape { values: tape.values.clone(), read: Some(0) };
        w.visit_state(&mut t).unwrap();
        w
    };
    let mut reference = None;
    for path in simd_paths_to_test() {
        let (mut serial, mut scoped, mut pool) = (fresh(&tape, path), fresh(&tape, path), fresh(&tape, path));
        let mut most_open = 0;
        for _ in 0..600 {
            serial.step().unwrap();
            most_open = most_open.max(serial.counters().open_ball_ball as usize);
        }
        scoped.run_with(600, &ScopedThreads).unwrap();
        pool.run_with(600, &Pool).unwrap();
        assert!(most_open >= millstone_kernel::parallel::MIN_CONTACTS_TO_SPLIT, "the step never split: {most_open} open contacts");
        assert_eq!(serial.state_hash(), scoped.state_hash(), "{path}");
        assert_eq!(serial.state_hash(), pool.state_hash(), "{path}");
        assert_eq!(serial.ledger().total, scoped.ledger().total, "{path}");
        assert_eq!(serial.ledger().total, pool.ledger().total, "{path}");
        assert_eq!(serial.collisions_with_open(), pool.collisions_with_open(), "{path}");
        let r = reference.get_or_insert_with(|| (path, serial.state_hash(), serial.ledger().total, serial.collisions_with_open()));
        assert_eq!((r.1, r.2, r.3), (serial.state_hash(), serial.ledger().total, serial.collisions_with_open()), "{} and {path} paths differ", r.0);
    }
}

/// The kernel's own detection (CPUID, no `std`) agrees with `std`'s, and a path is refused by
/// name when this CPU cannot run it.
#[test]
fn simd_detection_agrees_with_std() {
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = ["avx2", "bmi1", "bmi2", "lzcnt", "popcnt"];
        let std_avx2 = is_x86_feature_detected!("avx2")
            && is_x86_feature_detected!("bmi1")
            && is_x86_feature_detected!("bmi2")
            && is_x86_feature_detected!("lzcnt")
            && is_x86_feature_detected!("popcnt");
        let std_avx512 = std_avx2
            && is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx512dq")
            && is_x86_feature_detected!("avx512cd")
            && is_x86_feature_detected!("avx512bw")
            && is_x86_feature_detected!("avx512vl");
        assert_eq!(SimdPath::Avx2.available(), std_avx2, "{avx2:?}");
        assert_eq!(SimdPath::Avx512.available(), std_avx512);
    }
    assert!(SimdPath::Baseline.available());
    assert_eq!(SimdPath::from_env_value(None), Ok(SimdPath::best()));
    assert_eq!(SimdPath::from_env_value(Some("")), Ok(SimdPath::best()));
    assert!(SimdPath::from_env_value(Some("sse9")).is_err());
    for p in SimdPath::ALL {
        assert_eq!(SimdPath::from_name(p.name()), Some(p));
        match SimdPath::from_env_value(Some(p.name())) {
            Ok(q) => assert!(p == q && p.available()),
            Err(e) => {
                assert!(!p.available());
                assert!(e.to_string().contains("lacks"), "{e}");
            }
        }
    }
}
