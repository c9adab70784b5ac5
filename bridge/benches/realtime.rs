//! The bridge's real-time headroom: its real-time factor against the kernel's own, for the
//! reference charge (`launch_configs/bridge.toml`: 24 balls of 10 mm, 10 % fill, calibrated,
//! 600 rpm), measured interleaved in one run because the machine's speed drifts.
//!
//! Each pair runs the same [`SIM_S`] simulated seconds from the same filled world twice:
//! - **kernel**: `World::step` alone, in a loop, on a thread like the bridge's kernel thread;
//! - **bridge**: `millstone-bridge` unthrottled, every publisher on at its default rate (ROS 2
//!   and iceoryx2, `/clock` from the start), with a real rclpy node (Fast DDS, another process)
//!   subscribed to every topic it publishes (`benches/subscribe_all.py`).
//!
//! The pairs alternate which runs first. Both end in the same state (asserted: the same
//! `state_hash()`), and every topic must have reached the rclpy node in every bridge run. It
//! prints each pair, the medians of both real-time factors and of their ratio, the same ratio
//! per second of the stepping thread's CPU time (what the bridge adds to that thread's work,
//! whatever share of a core the machine's load leaves it), and where the bridge's kernel
//! thread spent its time (`results.json` → `kernel_thread_time_s`) in µs per step. Everything runs inside a private network namespace (DDS never sees the host network).
//!
//! ```text
//! cargo bench -p millstone-bridge --bench realtime          # MILLSTONE_BENCH_PAIRS=15 by default
//! MILLSTONE_BENCH_JAR=paper cargo bench -p millstone-bridge --bench realtime   # the paper's jar
//! ```
//!
//! `MILLSTONE_BENCH_JAR=paper` runs the same charge in the paper's jar (`[scenario] jar =
//! "paper"`: the stadium faceted as Table 1, 12 facets per semicircle, on the mesh wall).

mod netns;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use millstone_bridge::config::{BridgeConfig, JarShape};
use millstone_bridge::engine::{Engine, on_big_stack};
use millstone_bridge::runtime::{self, Options};

/// Simulated time of each run [s]: long enough that the once-a-second `/diagnostics` reaches
/// the peer in every run even at 2× real time (at 2 s a run near real time could end before the
/// peer had matched it: seen on an idle machine, real-time factor 1.01, none received).
const SIM_S: f64 = 5.0;
/// Pairs of runs unless `MILLSTONE_BENCH_PAIRS` says otherwise.
const PAIRS: usize = 15;
/// The topics the bridge publishes in every run (`/rosout` and `/parameter_events` only on events).
const EVERY_RUN: [&str; 10] = [
    "/clock",
    "/tf",
    "/tf_static",
    "/mill/jar_pose",
    "/mill/joint_states",
    "/mill/rpm_setpoint",
    "/mill/balls",
    "/mill/ball_states",
    "/mill/dissipation",
    "/diagnostics",
];
/// The items of `kernel_thread_time_s`, in print order.
const ITEMS: [&str; 8] = [
    "stepping",
    "window_samples",
    "shm_frames",
    "commands",
    "ros_handoff",
    "balls_snapshot",
    "ball_states_snapshot",
    "pacing",
];

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// The rclpy node of `subscribe_all.py`, asked for its counts over its stdin.
struct Peer {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
}

impl Peer {
    fn start() -> Peer {
        let setup = Command::new("bash").arg(repo().join("tests/interop/setup.sh")).output().expect("setup.sh");
        assert!(setup.status.success(), "tests/interop/setup.sh failed:\n{}", String::from_utf8_lossy(&setup.stderr));
        let cache = String::from_utf8(setup.stdout).unwrap().trim().lines().last().unwrap().to_string();
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/subscribe_all.py");
        // In a session of its own (`setsid`), as a node started elsewhere is: with autogroup
        // scheduling, a child in the bench's session would share the bench's CPU share.
        let mut child = Command::new("setsid")
            .arg("bash")
            .arg("-c")
            .arg(format!("source {cache}/env.sh && exec python {}", script.display()))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("start the rclpy peer");
        let stdin = child.stdin.take().unwrap();
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        stdout.read_line(&mut line).unwrap();
        assert_eq!(line.trim(), "ready", "the rclpy peer did not start");
        Peer { child, stdin, stdout }
    }

    /// Messages received per topic since the peer started.
    fn counts(&mut self) -> serde_json::Value {
        writeln!(self.stdin, "count").unwrap();
        let mut line = String::new();
        self.stdout.read_line(&mut line).unwrap();
        serde_json::from_str(&line).unwrap_or_else(|e| panic!("peer said {line:?}: {e}"))
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The reference charge of `launch_configs/bridge.toml`, run for [`SIM_S`], unthrottled, every
/// publisher on, `/clock` published from the start, on an iceoryx2 prefix of its own.
fn config(dir: &Path) -> (PathBuf, BridgeConfig) {
    let (mut cfg, _) = BridgeConfig::load(&repo().join("launch_configs/bridge.toml")).unwrap();
    cfg.scenario.jar = match std::env::var("MILLSTONE_BENCH_JAR").as_deref() {
        Err(_) | Ok("analytic") => JarShape::Analytic,
        Ok("paper") => JarShape::Paper,
        Ok(other) => panic!("MILLSTONE_BENCH_JAR = {other:?}: expected \"analytic\" or \"paper\""),
    };
    cfg.run.duration_s = SIM_S;
    cfg.run.realtime = false;
    cfg.ros.enabled = true;
    cfg.ros.publish_clock = Some(true);
    cfg.shm.enabled = true;
    cfg.shm.service_prefix = Some(format!("millstone_bench/realtime_{}", std::process::id()));
    let path = dir.join("bridge.toml");
    std::fs::write(&path, toml::to_string(&cfg).unwrap()).unwrap();
    (path, cfg)
}

/// CPU time of the calling thread [s].
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec we own.
    assert_eq!(unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) }, 0);
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// A run's simulated time per wall second and per second of its thread's CPU time.
#[derive(Clone, Copy)]
struct Rtf {
    wall: f64,
    cpu: f64,
}

/// The kernel alone: real-time factors and final state hash.
fn kernel_run(cfg: &BridgeConfig) -> (Rtf, u64) {
    let cfg = cfg.clone();
    on_big_stack("kernel", move || {
        let mut e = Engine::new(&cfg).unwrap();
        let steps = (cfg.run.duration_s / cfg.scenario.dt_s).round() as u64;
        let (t, cpu) = (Instant::now(), thread_cpu_s());
        for _ in 0..steps {
            e.world.step().unwrap();
        }
        let (wall, cpu) = (t.elapsed().as_secs_f64(), thread_cpu_s() - cpu);
        (Rtf { wall: e.world.time() / wall, cpu: e.world.time() / cpu }, e.world.state_hash())
    })
}

/// One bridge run: its results.json.
fn bridge_run(path: &Path, dir: &Path, n: usize) -> serde_json::Value {
    let out = dir.join(format!("run-{n}"));
    let opts = Options { out: Some(out.clone()), ..Options::default() };
    let o = runtime::run(path, &opts, Arc::new(AtomicBool::new(false))).expect("bridge run");
    let _ = std::fs::remove_dir_all(&out);
    o.results
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len().is_multiple_of(2) { 0.5 * (v[m - 1] + v[m]) } else { v[m] }
}

fn main() {
    netns::enter();
    let pairs = std::env::var("MILLSTONE_BENCH_PAIRS").ok().and_then(|s| s.parse().ok()).unwrap_or(PAIRS);
    let dir = std::env::temp_dir().join(format!("millstone-bench-realtime-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (path, cfg) = config(&dir);
    let mut peer = Peer::start();
    eprintln!(
        "reference charge in the {} jar, {SIM_S} s simulated per run ({} steps), {pairs} interleaved pairs, rclpy peer on every topic",
        if cfg.scenario.jar == JarShape::Paper { "paper's" } else { "analytic" },
        (SIM_S / cfg.scenario.dt_s).round()
    );
    let (mut rtf_k, mut rtf_b, mut ratio, mut cpu_ratio) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut items: Vec<Vec<f64>> = vec![Vec::new(); ITEMS.len() + 1];
    for i in 0..pairs {
        let before = peer.counts();
        let (k, b) = if i % 2 == 0 {
            let k = kernel_run(&cfg);
            (k, bridge_run(&path, &dir, i))
        } else {
            let b = bridge_run(&path, &dir, i);
            (kernel_run(&cfg), b)
        };
        let after = peer.counts();
        for t in EVERY_RUN {
            let got = after[t].as_u64().unwrap() - before[t].as_u64().unwrap();
            assert!(got > 0, "pair {i}: the rclpy peer received nothing on {t}: {after}");
        }
        let hash = u64::from_str_radix(b["state_hash"].as_str().unwrap().trim_start_matches("0x"), 16).unwrap();
        assert_eq!(hash, k.1, "pair {i}: the bridge's final state differs from the kernel's");
        let (k, steps, wall) = (k.0, b["steps"].as_f64().unwrap(), b["wall_s"].as_f64().unwrap());
        let t = &b["kernel_thread_time_s"];
        let us = |key: &str| t[key].as_f64().unwrap() / steps * 1e6;
        for (j, key) in ITEMS.iter().enumerate() {
            items[j].push(us(key));
        }
        items[ITEMS.len()].push(wall / steps * 1e6);
        // The items cover the kernel thread's wall time (announce and the stop's first lines
        // aside), and none is counted twice.
        let accounted: f64 = ["stepping", "shm_frames", "commands", "ros_handoff", "pacing"]
            .iter()
            .map(|key| t[key].as_f64().unwrap())
            .sum();
        assert!(
            (0.97 * wall..=wall).contains(&accounted),
            "pair {i}: the kernel thread's items add up to {accounted} s of its {wall} s: {t}"
        );
        let rb = Rtf { wall: b["real_time_factor"].as_f64().unwrap(), cpu: b["time_s"].as_f64().unwrap() / b["kernel_thread_cpu_s"].as_f64().unwrap() };
        eprintln!(
            "pair {i} ({} first): real-time factor kernel {:.3}, bridge {:.3}, bridge/kernel {:.3}; per CPU second \
             {:.3}, {:.3}, {:.3}; bridge's kernel thread {:.4} µs/step, beyond stepping {:.4}, on a CPU {:.0} % of the \
             time; ROS items dropped {}, the peer received {}",
            if i % 2 == 0 { "kernel" } else { "bridge" },
            k.wall,
            rb.wall,
            rb.wall / k.wall,
            k.cpu,
            rb.cpu,
            rb.cpu / k.cpu,
            wall / steps * 1e6,
            (wall / steps * 1e6) - us("stepping"),
            100.0 * b["kernel_thread_cpu_s"].as_f64().unwrap() / wall,
            b["ros"]["dropped_by_kernel"],
            EVERY_RUN.iter().map(|t| after[t].as_u64().unwrap() - before[t].as_u64().unwrap()).sum::<u64>()
        );
        rtf_k.push(k.wall);
        rtf_b.push(rb.wall);
        ratio.push(rb.wall / k.wall);
        cpu_ratio.push(rb.cpu / k.cpu);
    }
    let (mk, mb, mr) = (median(rtf_k), median(rtf_b), median(ratio.clone()));
    println!("real-time factor, medians of {pairs} interleaved pairs: kernel {mk:.3}, bridge {mb:.3}");
    ratio.sort_by(f64::total_cmp);
    println!("bridge / kernel: median {mr:.3} ({:+.1} %), pairs {ratio:.3?}", (mr - 1.0) * 100.0);
    let mc = median(cpu_ratio.clone());
    cpu_ratio.sort_by(f64::total_cmp);
    println!(
        "bridge / kernel per second of the stepping thread's CPU time: median {mc:.3} ({:+.1} %), pairs {cpu_ratio:.3?}",
        (mc - 1.0) * 100.0
    );
    println!("bridge's kernel thread, µs per step (medians):");
    let med: Vec<f64> = items.into_iter().map(median).collect();
    println!("  {:<26} {:>8.4}", "wall time", med[ITEMS.len()]);
    for (j, key) in ITEMS.iter().enumerate() {
        let (indent, w) = if matches!(*key, "window_samples" | "balls_snapshot" | "ball_states_snapshot") { ("    ", 24) } else { ("  ", 26) };
        println!("{indent}{key:<w$} {:>8.4}", med[j]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
