//! What publishing costs the kernel: the bridge's free-running step rate with everything off,
//! against the same run publishing at the default rates over ROS 2 (with a ROS 2 subscriber
//! of every topic in another DDS participant) and over iceoryx2 (a ball frame every 1000 steps).
//!
//! Each sample is one bridge run of the reference charge (24 balls of 10 mm, 10 % fill,
//! 600 rpm) for `STEPS` steps; the time measured is the kernel thread's own wall time from its
//! first step to its stop (`results.json` → `wall_s`), so start-up (DDS discovery, building the
//! world) is not counted. DDS must not touch the host network: the bench re-executes itself in
//! a private network namespace (`unshare -n`, loopback only).
//!
//! A second group asks whether a crashing peer slows the kernel: the same publishing run (of
//! [`CRASH_STEPS`] steps) with no subscriber at all, against one with a ROS 2 subscriber in
//! another *process* that is `kill -9`ed as soon as it has received its first message, i.e.
//! mid-run; the bridge's reliable writers then keep a dead reader until its lease ends.
//!
//! ```text
//! cargo bench -p millstone-bridge --bench publishing
//! ```

use std::path::{Path, PathBuf};
use std::pin::pin;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

mod netns;

use criterion::{Criterion, SamplingMode, Throughput, criterion_group};
use futures::StreamExt;
use millstone_bridge::runtime::{self, Options};
use millstone_msgs::ros::{BallStates, Clock, Dissipation, MarkerArray, PoseStamped, RosType};
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};

const DT: f64 = 9.5e-7;
const STEPS: u64 = 200_000;
/// Long enough (about 2.5 s) for a subscriber process to start, match and be killed mid-run.
const CRASH_STEPS: u64 = 1_000_000;

fn config(dir: &Path, publish: bool, n: u64, steps: u64) -> PathBuf {
    let p = dir.join(format!("bench-{publish}-{n}.toml"));
    let text = format!(
        "[scenario]\nball_diameter_m = 0.010\nfill_ratio = 0.10\ncoefficients = \"calibrated\"\nrpm = 600\n\
         [run]\nduration_s = {}\n[ros]\nenabled = {publish}\n[shm]\nenabled = {publish}\nservice_prefix = \"millstone_bench/{}\"\n",
        steps as f64 * DT,
        std::process::id()
    );
    std::fs::write(&p, text).unwrap();
    p
}

fn one_run(dir: &Path, publish: bool, n: u64) -> Duration {
    run_steps(dir, publish, n, STEPS)
}

fn run_steps(dir: &Path, publish: bool, n: u64, steps: u64) -> Duration {
    let out = dir.join(format!("run-{publish}-{n}"));
    let _ = std::fs::remove_dir_all(&out);
    let opts = Options { out: Some(out.clone()), ..Options::default() };
    let o = runtime::run(&config(dir, publish, n, steps), &opts, Arc::new(AtomicBool::new(false))).expect("bridge run");
    assert_eq!(o.steps, steps, "ran to the end");
    let _ = std::fs::remove_dir_all(&out);
    Duration::from_secs_f64(o.results["wall_s"].as_f64().unwrap())
}

/// A ROS 2 node in its own DDS participant that takes every message the bridge publishes.
fn start_subscriber(stop: Arc<AtomicBool>, received: Arc<AtomicU64>) {
    std::thread::spawn(move || {
        let ctx = Context::new().unwrap();
        let mut node = ctx.new_node(NodeName::new("/", "bench_listener").unwrap(), NodeOptions::new()).unwrap();
        let q = QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 });
        macro_rules! sub {
            ($t:ty, $ns:expr, $name:expr) => {{
                let topic = node
                    .create_topic(&Name::new($ns, $name).unwrap(), MessageTypeName::new(<$t>::PACKAGE, <$t>::NAME), &q)
                    .unwrap();
                node.create_subscription::<$t>(&topic, Some(q.clone())).unwrap()
            }};
        }
        let s1 = sub!(Clock, "/", "clock");
        let s2 = sub!(PoseStamped, "/mill", "jar_pose");
        let s3 = sub!(MarkerArray, "/mill", "balls");
        let s4 = sub!(BallStates, "/mill", "ball_states");
        let s5 = sub!(Dissipation, "/mill", "dissipation");
        let ex = smol::LocalExecutor::new();
        ex.spawn(node.spinner().unwrap().spin()).detach();
        smol::block_on(ex.run(async {
            let r = &received;
            let count = || {
                r.fetch_add(1, Ordering::Relaxed);
            };
            let a = pin!(s1.async_stream().for_each(|_| async move { count() }));
            let b = pin!(s2.async_stream().for_each(|_| async move { count() }));
            let c = pin!(s3.async_stream().for_each(|_| async move { count() }));
            let d = pin!(s4.async_stream().for_each(|_| async move { count() }));
            let e = pin!(s5.async_stream().for_each(|_| async move { count() }));
            let stopper = pin!(async {
                while !stop.load(Ordering::Relaxed) {
                    smol::Timer::after(Duration::from_millis(100)).await;
                }
            });
            futures::future::select(stopper, futures::future::join5(a, b, c, d, e)).await;
        }));
    });
}

/// Times `iters` bridge runs; `n` numbers them (each run writes its own directory).
fn timed_runs(iters: u64, n: &mut u64, mut run: impl FnMut(u64) -> Duration) -> Duration {
    (0..iters)
        .map(|_| {
            *n += 1;
            run(*n)
        })
        .sum()
}

/// `pairs` interleaved runs of `a` then `b`: machine drift (this is a shared 2-core machine)
/// hits both members of a pair alike, so the median of the per-pair ratios b / a is the robust
/// number. Returns it and the sorted ratios.
fn paired_ratios(
    pairs: usize,
    n: &mut u64,
    mut a: impl FnMut(u64) -> Duration,
    mut b: impl FnMut(u64) -> Duration,
) -> (f64, Vec<f64>) {
    let mut ratios: Vec<f64> = (0..pairs)
        .map(|_| {
            *n += 2;
            let x = a(*n).as_secs_f64();
            b(*n + 1).as_secs_f64() / x
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    let m = pairs / 2;
    (if pairs.is_multiple_of(2) { 0.5 * (ratios[m - 1] + ratios[m]) } else { ratios[m] }, ratios)
}

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("millstone-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let received = Arc::new(AtomicU64::new(0));
    start_subscriber(stop.clone(), received.clone());
    let mut g = c.benchmark_group("bridge_reference_24_balls");
    g.sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(20));
    g.throughput(Throughput::Elements(STEPS));
    let mut n = 0u64;
    g.bench_function("free_running_publishing_off", |b| {
        b.iter_custom(|iters| timed_runs(iters, &mut n, |k| one_run(&dir, false, k)))
    });
    let before = received.load(Ordering::Relaxed);
    g.bench_function("free_running_default_rates_ros2_and_iceoryx2", |b| {
        b.iter_custom(|iters| timed_runs(iters, &mut n, |k| one_run(&dir, true, k)))
    });
    g.finish();
    if n > 0 {
        let (median, ratios) = paired_ratios(8, &mut n, |k| one_run(&dir, false, k), |k| one_run(&dir, true, k));
        eprintln!(
            "publishing at default rates / off, kernel wall time per {STEPS} steps, 8 interleaved pairs: \
             median ratio {median:.3} (overhead {:+.1} %), all: {ratios:.3?}",
            (median - 1.0) * 100.0
        );
        let got = received.load(Ordering::Relaxed) - before;
        eprintln!("bench listener received {got} ROS 2 messages while publishing was on");
        assert!(got > 0, "the ROS 2 subscriber received nothing: the publishing case did not publish");
    }
    stop.store(true, Ordering::Relaxed);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The pieces of per-step work publishing adds to the kernel thread, each timed alone: a step
/// of the kernel, a ball frame + jar state written to shared memory (every k = 1000 steps), and
/// one tick's idle rpm-server poll (every 64 steps). Their ratio is the overhead.
fn parts(c: &mut Criterion) {
    use millstone_bridge::config::BridgeConfig;
    use millstone_bridge::engine::Engine;
    let text = "[scenario]\nball_diameter_m = 0.010\nfill_ratio = 0.10\ncoefficients = \"calibrated\"\nrpm = 600\nsettle_s = 0.0\n";
    let cfg = BridgeConfig::parse(text, Path::new("bench.toml")).unwrap();
    let mut e = Engine::new(&cfg).unwrap();
    for _ in 0..100_000 {
        e.step().unwrap();
    }
    let mut shm =
        millstone_bridge::shm::ShmPorts::open(&format!("millstone_bench/parts_{}", std::process::id())).unwrap();
    let mut g = c.benchmark_group("bridge_parts_24_balls");
    g.sample_size(30).measurement_time(Duration::from_secs(5));
    g.bench_function("kernel_step", |b| b.iter(|| e.step().unwrap()));
    g.bench_function("shm_ball_frame_and_jar_state", |b| {
        b.iter(|| {
            shm.publish_frame(|f| e.write_frame(f));
            shm.publish_jar(e.jar_state());
        })
    });
    g.bench_function("tick_rpm_server_poll", |b| b.iter(|| shm.serve_rpm(|_| unreachable!())));
    g.finish();
}

/// With this variable set, the bench executable is only a ROS 2 listener of every topic that
/// prints one line once it has received a message, then waits to be killed.
const LISTENER_ENV: &str = "MILLSTONE_BENCH_LISTENER";

fn listener_main() -> ! {
    let received = Arc::new(AtomicU64::new(0));
    start_subscriber(Arc::new(AtomicBool::new(false)), received.clone());
    while received.load(Ordering::Relaxed) == 0 {
        std::thread::sleep(Duration::from_millis(5));
    }
    println!("receiving");
    loop {
        std::thread::sleep(Duration::from_secs(1));
    }
}

/// Counts of the killed-subscriber runs: (runs, listener killed before the kernel stopped).
static KILLED: (AtomicU64, AtomicU64) = (AtomicU64::new(0), AtomicU64::new(0));

/// One publishing run of `CRASH_STEPS` with a listener process that is killed -9 (by its id,
/// `Child::kill`) as soon as it has received a message.
fn run_with_killed_listener(dir: &Path, n: u64) -> Duration {
    use std::io::BufRead;
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .env(LISTENER_ENV, "1")
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("listener process");
    let stdout = child.stdout.take().unwrap();
    let child = Arc::new(std::sync::Mutex::new(child));
    let c2 = child.clone();
    let killer = std::thread::spawn(move || {
        let mut line = String::new();
        let _ = std::io::BufReader::new(stdout).read_line(&mut line);
        let mut c = c2.lock().unwrap();
        let alive = c.try_wait().ok().flatten().is_none();
        let _ = c.kill();
        let _ = c.wait();
        (alive && !line.is_empty()).then(std::time::Instant::now)
    });
    let d = run_steps(dir, true, n, CRASH_STEPS);
    let stopped = std::time::Instant::now();
    {
        // Not received by now: end it anyway (the pipe closes and the killer thread returns).
        let mut c = child.lock().unwrap();
        let _ = c.kill();
        let _ = c.wait();
    }
    let killed_at = killer.join().unwrap();
    KILLED.0.fetch_add(1, Ordering::Relaxed);
    if killed_at.is_some_and(|t| t < stopped) {
        KILLED.1.fetch_add(1, Ordering::Relaxed);
    }
    d
}

/// Publishing with no subscriber vs a subscriber process killed mid-run.
fn killed_subscriber(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("millstone-bench-crash-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut g = c.benchmark_group("bridge_reference_24_balls_peer_crash");
    g.sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(30));
    g.throughput(Throughput::Elements(CRASH_STEPS));
    let mut n = 0u64;
    g.bench_function("publishing_no_subscriber", |b| {
        b.iter_custom(|iters| timed_runs(iters, &mut n, |k| run_steps(&dir, true, k, CRASH_STEPS)))
    });
    g.bench_function("publishing_subscriber_killed_mid_run", |b| {
        b.iter_custom(|iters| timed_runs(iters, &mut n, |k| run_with_killed_listener(&dir, k)))
    });
    g.finish();
    if n > 0 {
        let (median, ratios) =
            paired_ratios(6, &mut n, |k| run_steps(&dir, true, k, CRASH_STEPS), |k| run_with_killed_listener(&dir, k));
        let (runs, mid) = (KILLED.0.load(Ordering::Relaxed), KILLED.1.load(Ordering::Relaxed));
        eprintln!(
            "subscriber killed mid-run / no subscriber, kernel wall time per {CRASH_STEPS} steps, 6 interleaved \
             pairs: median ratio {median:.3} ({:+.1} %), all: {ratios:.3?}; the listener was killed before the \
             kernel stopped in {mid} of {runs} runs",
            (median - 1.0) * 100.0
        );
        assert!(mid * 2 > runs, "the listener was mostly not killed mid-run: the case did not happen");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, parts, killed_subscriber, bench);

fn main() {
    // DDS only inside a private network namespace.
    netns::enter();
    if std::env::var_os(LISTENER_ENV).is_some() {
        listener_main();
    }
    // A world is megabytes large: build it on a big stack.
    std::thread::Builder::new()
        .stack_size(millstone_bridge::engine::STACK_BYTES)
        .spawn(|| {
            benches();
            Criterion::default().configure_from_args().final_summary();
        })
        .unwrap()
        .join()
        .unwrap();
}
