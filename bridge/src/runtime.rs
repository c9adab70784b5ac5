//! `millstone-bridge CONFIG`: the kernel on its own big-stack thread, the ROS 2 side on
//! another, iceoryx2 ports on the kernel thread, and the main thread waiting for SIGINT or
//! SIGTERM.
//!
//! The kernel thread works in *ticks* of [`TICK_STEPS`] steps. At each tick boundary it
//! applies pending rpm commands (from ROS and iceoryx2), answers iceoryx2 rpm requests, hands
//! due items to the ROS thread (never waiting for it), paces itself with `--realtime`, and
//! checks for a stop. Between ticks it only steps the kernel (and writes a ball frame to
//! shared memory every k steps), which is what keeps publishing cheap.
//!
//! On a stop (signal, `run.duration_s`, or a kernel failure) it writes, in this order: the
//! command log's end record, `results.json`, and `checkpoint.bin` (atomically).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use millstone_msgs::shm::{BallFrame, RpmAck};
use serde_json::json;

use crate::cmdlog::{End, Entry, LogWriter, Source};
use crate::config::BridgeConfig;
use crate::engine::Engine;
use crate::ros::{BallSnapshot, Command, RosOut, RosStats};

/// Steps between two tick boundaries (command application, ROS hand-off, pacing).
pub const TICK_STEPS: u64 = 64;

/// Command-line overrides of the configuration.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Write into exactly this directory (else a new `run-…` directory under `run.out_dir`).
    pub out: Option<PathBuf>,
    pub realtime: Option<bool>,
    pub duration_s: Option<f64>,
    /// Print a status line to stderr every this many wall seconds (0: never).
    pub status_every_s: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    #[error(transparent)]
    Log(#[from] crate::cmdlog::LogError),
    #[error("{dir}: {source}")]
    OutDir { dir: PathBuf, source: std::io::Error },
    #[error("{0}: refusing to overwrite the results of an earlier run; choose an empty --out directory")]
    NotEmpty(PathBuf),
    #[error("ROS 2: {0}")]
    Ros(String),
    #[error(transparent)]
    Build(#[from] crate::engine::BuildError),
    #[error(transparent)]
    Shm(#[from] crate::shm::ShmError),
    #[error("the kernel stopped at step {step}: {error} (results and command log were written to {dir})")]
    Kernel { step: u64, error: String, dir: PathBuf },
    #[error("{0}")]
    Write(String),
}

/// What a run leaves behind.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub dir: PathBuf,
    pub steps: u64,
    pub state_hash: u64,
    pub results: serde_json::Value,
}

fn out_dir(cfg: &BridgeConfig, opts: &Options) -> Result<PathBuf, BridgeError> {
    let dir = match &opts.out {
        Some(d) => d.clone(),
        None => {
            let secs =
                std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
            cfg.run.out_dir.join(format!("run-{secs}-{}", std::process::id()))
        }
    };
    std::fs::create_dir_all(&dir).map_err(|source| BridgeError::OutDir { dir: dir.clone(), source })?;
    for f in ["commands.log", "results.json", "checkpoint.bin"] {
        if dir.join(f).exists() {
            return Err(BridgeError::NotEmpty(dir.join(f)));
        }
    }
    Ok(dir)
}

/// Runs the bridge until `stop` is set (or the configured duration is reached).
pub fn run(config_path: &Path, opts: &Options, stop: Arc<AtomicBool>) -> Result<Outcome, BridgeError> {
    let (mut cfg, text) = BridgeConfig::load(config_path)?;
    if let Some(r) = opts.realtime {
        cfg.run.realtime = r;
    }
    if let Some(d) = opts.duration_s {
        cfg.run.duration_s = d;
    }
    let dir = out_dir(&cfg, opts)?;
    let log = LogWriter::create(&dir.join("commands.log"), config_path, &text, cfg.scenario_hash())?;

    let (cmd_tx, cmd_rx) = mpsc::channel::<Command>();
    let ros_stats = Arc::new(RosStats::default());
    let (out_tx, out_rx) = async_channel::bounded::<RosOut>(64);
    let mut ros_thread = None;
    let mut node_name = None;
    if cfg.ros.enabled {
        let (ready_tx, ready_rx) = mpsc::channel();
        let (c, t, s) = (cfg.clone(), cmd_tx.clone(), ros_stats.clone());
        let h = std::thread::Builder::new()
            .name("ros".into())
            .spawn(move || crate::ros::run(c, out_rx, t, s, ready_tx))
            .map_err(|e| BridgeError::Ros(e.to_string()))?;
        match ready_rx.recv_timeout(Duration::from_secs(60)) {
            Ok(Ok(name)) => node_name = Some(name),
            Ok(Err(e)) => return Err(BridgeError::Ros(e)),
            Err(_) => return Err(BridgeError::Ros("the ROS node did not come up within 60 s".into())),
        }
        ros_thread = Some(h);
    } else {
        drop(out_rx);
    }
    drop(cmd_tx);

    let kcfg = cfg.clone();
    let kdir = dir.clone();
    let kstats = ros_stats.clone();
    let kopts = opts.clone();
    let kernel = std::thread::Builder::new()
        .name("kernel".into())
        .stack_size(crate::engine::STACK_BYTES)
        .spawn(move || kernel_thread(kcfg, kdir, log, cmd_rx, out_tx, stop, kstats, node_name, kopts))
        .map_err(|e| BridgeError::Write(format!("kernel thread: {e}")))?;
    let result = kernel.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
    // The kernel thread dropped its sender: the ROS loop ends. Give DDS a moment to say goodbye.
    if let Some(h) = ros_thread {
        let (done_tx, done_rx) = mpsc::channel();
        std::thread::spawn(move || {
            let _ = h.join();
            let _ = done_tx.send(());
        });
        let _ = done_rx.recv_timeout(Duration::from_secs(5));
    }
    result
}

struct Due {
    period: Option<Duration>,
    next: Instant,
}
impl Due {
    fn new(rate_hz: f64, now: Instant) -> Due {
        Due { period: (rate_hz > 0.0).then(|| Duration::from_secs_f64(1.0 / rate_hz)), next: now }
    }
    fn take(&mut self, now: Instant) -> bool {
        match self.period {
            Some(p) if now >= self.next => {
                self.next += p;
                if self.next < now {
                    self.next = now + p;
                }
                true
            }
            _ => false,
        }
    }
}

fn snapshot(e: &Engine, full: bool) -> Box<BallSnapshot> {
    let w = &e.world;
    let b = w.balls();
    let n = b.len;
    let p = w.jar_position();
    let v3 = |a: &millstone_kernel::state::Axes<{ crate::engine::N_BALLS }>| -> Vec<[f64; 3]> {
        (0..n).map(|i| [a.x[i], a.y[i], a.z[i]]).collect()
    };
    Box::new(BallSnapshot {
        step: w.step_count(),
        time_s: w.time(),
        jar_position: [p.x, p.y, p.z],
        radius: b.radius[..n].to_vec(),
        position: v3(&b.position),
        velocity: if full { v3(&b.velocity) } else { Vec::new() },
        angular_velocity: if full { v3(&b.angular_velocity) } else { Vec::new() },
    })
}

#[allow(clippy::too_many_arguments)]
fn kernel_thread(
    cfg: BridgeConfig,
    dir: PathBuf,
    mut log: LogWriter,
    cmd_rx: mpsc::Receiver<Command>,
    out: async_channel::Sender<RosOut>,
    stop: Arc<AtomicBool>,
    ros_stats: Arc<RosStats>,
    node_name: Option<String>,
    opts: Options,
) -> Result<Outcome, BridgeError> {
    let mut e = Engine::new(&cfg)?;
    let mut shm = if cfg.shm.enabled { Some(crate::shm::ShmPorts::open(&cfg.service_prefix())?) } else { None };
    let scenario_hash = cfg.scenario_hash();
    let duration_steps =
        if cfg.run.duration_s > 0.0 { (cfg.run.duration_s / cfg.scenario.dt_s).round() as u64 } else { u64::MAX };
    let k = cfg.shm.ball_frame_every_steps;
    eprintln!(
        "millstone-bridge: {} balls, dt {:e} s, {} rpm; ROS node {} (domain {}); shm {}; {}; writing to {}",
        e.world.balls().len,
        cfg.scenario.dt_s,
        cfg.scenario.rpm,
        node_name.as_deref().unwrap_or("off"),
        cfg.ros.domain_id,
        shm.as_ref().map(|s| s.names.join(", ")).unwrap_or_else(|| "off".into()),
        if cfg.run.realtime { "real time" } else { "free-running" },
        dir.display()
    );

    let start = Instant::now();
    let cpu_start = thread_cpu_s();
    let r = &cfg.ros.rates_hz;
    let ros_on = cfg.ros.enabled;
    let mut due = [
        Due::new(if ros_on { r.clock } else { 0.0 }, start),
        Due::new(if ros_on { r.jar_pose } else { 0.0 }, start),
        Due::new(if ros_on { r.balls } else { 0.0 }, start),
        Due::new(if ros_on { r.ball_states } else { 0.0 }, start),
        Due::new(if ros_on { r.dissipation } else { 0.0 }, start),
    ];
    let mut status = Due::new(
        if opts.status_every_s > 0.0 { 1.0 / opts.status_every_s } else { 0.0 },
        start + Duration::from_secs(1),
    );
    let mut cleanup = Due::new(0.5, start);
    let (mut applied, mut refused, mut dropped) = (0u64, 0u64, 0u64);
    let mut lag_s = 0.0f64;
    let mut max_lag_s = 0.0f64;
    let mut frames = 0u64;
    let mut failure: Option<String> = None;

    // Applies one command at this boundary; Ok(step) or Err(reason).
    let mirror = out.clone();
    let mut apply = |e: &mut Engine, rpm: f64, source: Source, log: &mut LogWriter| -> Result<u64, String> {
        let step = e.world.step_count();
        match e.set_rpm(rpm) {
            Ok(()) => {
                applied += 1;
                if ros_on && source != Source::RosParam {
                    let _ = mirror.try_send(RosOut::Setpoint { rpm });
                }
                if let Err(err) = log.command(&Entry { step, rpm, source }) {
                    eprintln!("millstone-bridge: command log: {err}");
                }
                Ok(step)
            }
            Err(err) => {
                refused += 1;
                eprintln!("millstone-bridge: refused rpm command {rpm} from {source:?} at step {step}: {err}");
                Err(err.to_string())
            }
        }
    };

    'run: loop {
        // ---- tick boundary. Stop first: a command applied now would change the state (its
        // setpoint) with no step after it, which a replay could not reproduce.
        if stop.load(Ordering::SeqCst) || e.world.step_count() >= duration_steps {
            break 'run;
        }
        let now = Instant::now();
        while let Ok(c) = cmd_rx.try_recv() {
            let v = apply(&mut e, c.rpm, c.source, &mut log);
            if let Some(r) = c.reply {
                let _ = r.send(v);
            }
        }
        if let Some(s) = shm.as_mut() {
            s.serve_rpm(|req| {
                let v = apply(&mut e, req.rpm, Source::Shm, &mut log);
                let set = e.rpm().1;
                RpmAck::new(req.tag, e.world.step_count(), req.rpm, set, v.as_ref().err().map(|s| s.as_str()))
            });
            if cleanup.take(now) {
                s.cleanup();
            }
        }
        if ros_on {
            let t = e.world.time();
            let mut send = |item: RosOut| {
                if out.try_send(item).is_err() {
                    dropped += 1;
                }
            };
            if due[0].take(now) {
                send(RosOut::Clock { time_s: t });
            }
            if due[1].take(now) {
                let p = e.world.jar_position();
                send(RosOut::JarPose { time_s: t, position: [p.x, p.y, p.z] });
            }
            if due[2].take(now) {
                send(RosOut::Balls(snapshot(&e, false)));
            }
            if due[3].take(now) {
                send(RosOut::BallStates(snapshot(&e, true)));
            }
            if due[4].take(now)
                && let Some(w) = e.latest_window()
            {
                send(RosOut::Dissipation(w));
            }
        }
        let wall = now.duration_since(start).as_secs_f64();
        if cfg.run.realtime {
            let ahead = e.world.time() - wall;
            lag_s = (-ahead).max(0.0);
            max_lag_s = max_lag_s.max(lag_s);
            if ahead > 0.001 {
                std::thread::sleep(Duration::from_secs_f64(ahead.min(0.02)));
            }
        }
        if status.take(now) {
            let (rpm, set) = e.rpm();
            eprintln!(
                "millstone-bridge: step {} t = {:.4} s, {:.1} rpm (setpoint {:.1}), real-time factor {:.3}{}",
                e.world.step_count(),
                e.world.time(),
                rpm,
                set,
                e.world.time() / wall.max(1e-9),
                if cfg.run.realtime { format!(", lag {lag_s:.3} s") } else { String::new() }
            );
        }

        // ---- steps between ticks
        for _ in 0..TICK_STEPS {
            match e.step() {
                Ok(window) => {
                    if let (Some(w), Some(s)) = (window, shm.as_mut()) {
                        s.publish_dissipation(w);
                    }
                }
                Err(err) => {
                    failure = Some(err.to_string());
                    break 'run;
                }
            }
            let step = e.world.step_count();
            if step % k == 0
                && let Some(s) = shm.as_mut()
            {
                s.publish_frame(|f: &mut BallFrame| e.write_frame(f));
                let wall = start.elapsed().as_secs_f64();
                let mut j = e.jar_state();
                j.wall_time_s = wall;
                j.real_time_factor = e.world.time() / wall.max(1e-9);
                j.lag_s = lag_s;
                s.publish_jar(j);
                frames += 1;
            }
            if step >= duration_steps {
                break;
            }
        }
    }
    // Every sender must go for the ROS thread's loop to end.
    drop(mirror);
    drop(out);

    // ---- final results
    let wall = start.elapsed().as_secs_f64();
    let kernel_cpu_s = thread_cpu_s() - cpu_start;
    let step = e.world.step_count();
    let hash = e.world.state_hash();
    if failure.is_none() {
        log.end(&End { end_step: step, time_s: e.world.time(), state_hash: format!("{hash:#018x}") })?;
    }
    let (rpm, set) = e.rpm();
    let ledger = e.world.ledger().total;
    let col = *e.world.collisions();
    let drive = *e.world.drive();
    let checkpoint = dir.join("checkpoint.bin");
    let ckpt = if failure.is_none() {
        crate::checkpoint::save(&checkpoint, &mut e.world, scenario_hash).map_err(|e| e.to_string())
    } else {
        Err("the kernel failed; its state is not saved".to_string())
    };
    let results = json!({
        "format": "millstone-bridge-results",
        "version": 1,
        "config_scenario_hash": format!("{scenario_hash:#018x}"),
        "steps": step,
        "time_s": e.world.time(),
        "wall_s": wall,
        "kernel_thread_cpu_s": kernel_cpu_s,
        "real_time_factor": e.world.time() / wall.max(1e-9),
        "realtime": cfg.run.realtime,
        "max_lag_s": max_lag_s,
        "state_hash": format!("{hash:#018x}"),
        "ball_count": e.world.balls().len,
        "rpm": rpm,
        "rpm_setpoint": set,
        "settle_steps": e.settle_steps,
        "commands": { "applied": applied, "refused": refused,
                      "ros_received": ros_stats.commands_received.load(Ordering::Relaxed),
                      "ros_parameter_sets_refused": ros_stats.parameter_sets_refused.load(Ordering::Relaxed) },
        "ros": { "node": node_name, "published": ros_stats.published.load(Ordering::Relaxed),
                 "publish_errors": ros_stats.publish_errors.load(Ordering::Relaxed), "dropped_by_kernel": dropped },
        "shm": { "services": shm.as_ref().map(|s| s.names.clone()), "ball_frames": frames,
                 "send_failures": shm.as_ref().map(|s| s.send_failures) },
        "statistics_since_reset": {
            "collisions_ball_ball": col.ball_ball.count, "collisions_ball_wall": col.ball_wall.count,
            "sum_e_n_j": col.ball_ball.sum_normal + col.ball_wall.sum_normal,
            "sum_e_t_j": col.ball_ball.sum_tangential + col.ball_wall.sum_tangential,
            "dissipated_j": ledger.dissipated(), "jar_work_j": ledger.jar_work,
            "drive_mean_power_w": drive.mean_power(), "time_s": col.time,
        },
        "last_window": e.latest_window().map(|w| serde_json::to_value(millstone_msgs::ros::Dissipation::from_window(&w, &cfg.ros.frame_id)).ok()),
        "command_log": log.path(),
        "checkpoint": ckpt.as_ref().map(|_| checkpoint.clone()).ok(),
        "checkpoint_error": ckpt.as_ref().err(),
        "failure": failure,
    });
    let text = serde_json::to_string_pretty(&results).expect("json") + "\n";
    crate::files::write_atomic(&dir.join("results.json"), text.as_bytes())
        .map_err(|err| BridgeError::Write(format!("{}: {err}", dir.join("results.json").display())))?;
    if let Some(error) = failure {
        return Err(BridgeError::Kernel { step, error, dir });
    }
    if let Err(err) = ckpt {
        return Err(BridgeError::Write(format!("{}: {err}", checkpoint.display())));
    }
    eprintln!(
        "millstone-bridge: stopped at step {step} (t = {:.4} s, real-time factor {:.3}); results in {}",
        e.world.time(),
        e.world.time() / wall.max(1e-9),
        dir.display()
    );
    Ok(Outcome { dir, steps: step, state_hash: hash, results })
}

/// CPU time of the calling thread [s].
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec we own.
    let r = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if r == 0 { ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9 } else { 0.0 }
}
