//! Determinism: the same configuration and seed give the same bits — across runs (a golden hash
//! of the raw state after a fixed scene), twice in one process, and across a snapshot.

use millstone_kernel::fill::ball_count_for_fill;
mod common;
use common::Tape;
use millstone_kernel::{Coefficients, HertzMindlin, World, WorldConfig};

type Mill = World<64, 1024, HertzMindlin>;

/// 24 × 10 mm, calibrated, seed 11: 20 000 steps settling, then 600 rpm for 30 000 steps.
fn scene() -> Box<Mill> {
    let cfg = WorldConfig::default();
    let mut w = Box::new(Mill::new(cfg, cfg.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
    w.fill(ball_count_for_fill(0.1, cfg.jar.volume(), 0.01), 0.01, 11).unwrap();
    w.run(20_000).unwrap();
    w.set_rpm(600.0).unwrap();
    w
}

/// The hash of the fixed scene. A change of this value means the physics or its floating-point
/// order changed: if that was intended, say why in the commit and update the value.
const GOLDEN: u64 = 0x0a84_268f_59d5_d4c2;

#[test]
fn golden_state_hash() {
    let mut w = scene();
    w.run(30_000).unwrap();
    let h = w.state_hash();
    println!("state hash after the fixed scene: {h:#018x}");
    assert_eq!(h, GOLDEN, "golden hash changed: {h:#018x}");
}

#[test]
fn same_run_twice_in_one_process() {
    let mut a = scene();
    let mut b = scene();
    a.run(30_000).unwrap();
    b.run(30_000).unwrap();
    assert_eq!(a.state_hash(), b.state_hash());
    assert_eq!(a.ledger().total, b.ledger().total);
}

#[test]
fn snapshot_resume_is_bit_identical() {
    let mut straight = scene();
    straight.run(30_000).unwrap();

    let mut first = scene();
    first.run(15_000).unwrap();
    let mut tape = Tape::default();
    first.visit_state(&mut tape).unwrap();
    first.run(15_000).unwrap(); // saving does not perturb the run either

    let cfg = WorldConfig::default();
    let mut resumed = Box::new(Mill::new(cfg, cfg.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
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

/// The same bits for any thread count: a dense 5 mm charge (enough open contacts that the
/// step splits) driven at 1200 rpm, stepped serially, on two scoped threads and on a pool.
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
    let fresh = |tape: &Tape| {
        let mut w = Box::new(Big::new(cfg, cfg.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap());
        let mut t = Tape { values: tape.values.clone(), read: Some(0) };
        w.visit_state(&mut t).unwrap();
        w
    };
    let (mut serial, mut scoped, mut pool) = (fresh(&tape), fresh(&tape), fresh(&tape));
    let mut most_open = 0;
    for _ in 0..600 {
        serial.step().unwrap();
        most_open = most_open.max(serial.counters().open_ball_ball as usize);
    }
    scoped.run_with(600, &ScopedThreads).unwrap();
    pool.run_with(600, &Pool).unwrap();
    assert!(most_open >= millstone_kernel::parallel::MIN_CONTACTS_TO_SPLIT, "the step never split: {most_open} open contacts");
    assert_eq!(serial.state_hash(), scoped.state_hash());
    assert_eq!(serial.state_hash(), pool.state_hash());
    assert_eq!(serial.ledger().total, scoped.ledger().total);
    assert_eq!(serial.ledger().total, pool.ledger().total);
    assert_eq!(serial.collisions_with_open(), pool.collisions_with_open());
}
