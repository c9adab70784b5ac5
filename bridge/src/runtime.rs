//! `millstone-bridge CONFIG`: the kernel on its own big-stack thread, the ROS 2 side on
//! another, iceoryx2 ports on the kernel thread, and the main thread waiting for SIGINT or
//! SIGTERM.
//!
//! The kernel thread ([`KernelLoop`]) works in *ticks* of [`TICK_STEPS`] steps. At each tick
//! boundary, in this order: it checks for a stop; takes the pending rpm commands (ROS,
//! iceoryx2) and applies them ([`KernelLoop::take_commands`]); hands the due items to the ROS
//! thread, never waiting for it ([`KernelLoop::publish_due`]); paces itself with
//! `--realtime` and reports how it keeps up ([`KernelLoop::pace_and_report`], see
//! [`crate::pace`]). Then it steps the kernel through the tick, writing a ball frame to shared
//! memory every k steps ([`KernelLoop::run_tick`]). Serialising and sending ROS messages
//! happens on the ROS thread, so it does not cost the kernel steps.
//!
//! On a stop (signal, `run.duration_s`, or a kernel failure) [`KernelLoop::finish`] writes, in
//! this order: the command log's end record, `results.json`, and `checkpoint.bin`
//! (atomically).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use millstone_msgs::shm::{BallFrame, RpmAck};
use serde::Serialize;
use serde_json::json;

use crate::cmdlog::{End, Entry, LogWriter, Source};
use crate::config::BridgeConfig;
use crate::engine::Engine;
use crate::pace::{LagEvent, Pace};
use crate::ros::{BallSnapshot, Command, Health, Level, RosOut, RosSetup, RosStats};
use crate::rosargs::RosArgs;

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
    /// `--ros-args …` (node name and namespace, remaps, parameters).
    pub ros_args: Option<RosArgs>,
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

/// The configuration with the command line applied: `--realtime`, `--duration`, `--ros-args`
/// and `ROS_DOMAIN_ID`. Returns it with the text the command log embeds: the file itself, or,
/// when the command line changed what the kernel runs (`-p rpm:=…`, `--duration`), the
/// effective configuration, so that `--replay` rebuilds the same run.
fn effective_config(config_path: &Path, opts: &Options) -> Result<(BridgeConfig, String), BridgeError> {
    let (file_cfg, text) = BridgeConfig::load(config_path)?;
    let mut cfg = file_cfg.clone();
    if let Some(r) = opts.realtime {
        cfg.run.realtime = r;
    }
    if let Some(d) = opts.duration_s {
        cfg.run.duration_s = d;
    }
    if let Some(args) = &opts.ros_args {
        for note in cfg.apply_ros_args(args)? {
            eprintln!("millstone-bridge: {note}");
        }
    }
    // The frames as published: with their prefix (default: the node's namespace).
    cfg.ros.frames = cfg.ros.frames.prefixed(&cfg.ros.namespace);
    let env = std::env::var("ROS_DOMAIN_ID").ok();
    cfg.ros.domain_id = Some(
        crate::rosargs::domain_id(cfg.ros.domain_id, env.as_deref()).map_err(crate::config::ConfigError::RosArgs)?,
    );
    let text = if cfg.scenario != file_cfg.scenario {
        let mut embedded = cfg.clone();
        embedded.ros.domain_id = file_cfg.ros.domain_id;
        let body = toml::to_string(&embedded).map_err(|e| BridgeError::Write(format!("effective configuration: {e}")))?;
        format!("# {} with the command line's overrides applied\n{body}", config_path.display())
    } else {
        text
    };
    Ok((cfg, text))
}

/// The ROS thread and the kernel's end of its channel.
struct RosLink {
    thread: std::thread::JoinHandle<()>,
    node_name: String,
}

fn start_ros(
    cfg: &BridgeConfig,
    config_path: &Path,
    out_rx: async_channel::Receiver<RosOut>,
    cmd_tx: mpsc::Sender<Command>,
    stats: Arc<RosStats>,
) -> Result<RosLink, BridgeError> {
    let (ready_tx, ready_rx) = mpsc::channel();
    let setup = RosSetup {
        cfg: cfg.clone(),
        balls: crate::engine::ball_count(cfg),
        scenario: config_path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
    };
    let thread = std::thread::Builder::new()
        .name("ros".into())
        .spawn(move || crate::ros::run(setup, out_rx, cmd_tx, stats, ready_tx))
        .map_err(|e| BridgeError::Ros(e.to_string()))?;
    match ready_rx.recv_timeout(Duration::from_secs(60)) {
        Ok(Ok(node_name)) => Ok(RosLink { thread, node_name }),
        Ok(Err(e)) => Err(BridgeError::Ros(e)),
        Err(_) => Err(BridgeError::Ros("the ROS node did not come up within 60 s".into())),
    }
}

/// Waits (at most 5 s) for the ROS thread, so DDS can say goodbye to its peers.
fn stop_ros(link: RosLink) {
    let (done_tx, done_rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = link.thread.join();
        let _ = done_tx.send(());
    });
    let _ = done_rx.recv_timeout(Duration::from_secs(5));
}

/// Runs the bridge until `stop` is set (or the configured duration is reached).
pub fn run(config_path: &Path, opts: &Options, stop: Arc<AtomicBool>) -> Result<Outcome, BridgeError> {
    let (cfg, text) = effective_config(config_path, opts)?;
    let dir = out_dir(&cfg, opts)?;
    let log = LogWriter::create(&dir.join("commands.log"), config_path, &text, cfg.scenario_hash())?;

    let (cmd_tx, cmd_rx) = mpsc::channel::<Command>();
    let ros_stats = Arc::new(RosStats::default());
    let (out_tx, out_rx) = async_channel::bounded::<RosOut>(64);
    let ros = if cfg.ros.enabled {
        Some(start_ros(&cfg, config_path, out_rx, cmd_tx.clone(), ros_stats.clone())?)
    } else {
        drop(out_rx);
        None
    };
    drop(cmd_tx);

    let ctx = KernelContext {
        out: cfg.ros.enabled.then_some(out_tx),
        cfg,
        dir,
        log,
        cmd_rx,
        stop,
        ros_stats,
        node_name: ros.as_ref().map(|r| r.node_name.clone()),
        opts: opts.clone(),
    };
    let kernel = std::thread::Builder::new()
        .name("kernel".into())
        .stack_size(crate::engine::STACK_BYTES)
        .spawn(move || KernelLoop::new(ctx)?.run())
        .map_err(|e| BridgeError::Write(format!("kernel thread: {e}")))?;
    let result = kernel.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
    // The kernel thread dropped its sender: the ROS loop ends.
    if let Some(link) = ros {
        stop_ros(link);
    }
    result
}

/// A wall-clock schedule: due every `1/rate_hz` seconds (never, for a rate of 0).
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

/// What the kernel thread is started with.
struct KernelContext {
    cfg: BridgeConfig,
    dir: PathBuf,
    log: LogWriter,
    cmd_rx: mpsc::Receiver<Command>,
    /// To the ROS thread (None: ROS off).
    out: Option<async_channel::Sender<RosOut>>,
    stop: Arc<AtomicBool>,
    ros_stats: Arc<RosStats>,
    node_name: Option<String>,
    opts: Options,
}

/// The ROS topics the kernel thread feeds, each on its own wall-clock schedule.
struct Schedule {
    clock: Due,
    jar_pose: Due,
    tf: Due,
    joint_states: Due,
    balls: Due,
    ball_states: Due,
    dissipation: Due,
    diagnostics: Due,
}

impl Schedule {
    fn new(cfg: &BridgeConfig, now: Instant) -> Schedule {
        let r = &cfg.ros.rates_hz;
        let on = |hz: f64| Due::new(if cfg.ros.enabled { hz } else { 0.0 }, now);
        Schedule {
            clock: on(r.clock),
            jar_pose: on(r.jar_pose),
            tf: on(r.tf),
            joint_states: on(r.joint_states),
            balls: on(r.balls),
            ball_states: on(r.ball_states),
            dissipation: on(r.dissipation),
            diagnostics: on(r.diagnostics),
        }
    }
}

#[derive(Default)]
struct Counts {
    applied: u64,
    refused: u64,
    /// ROS items the kernel could not hand over (the ROS thread was behind).
    dropped: u64,
    frames: u64,
}

/// Where the kernel thread's wall time goes [s], measured with a clock read at each tick
/// boundary (every [`TICK_STEPS`] steps) and around each rarer item, never per step; written to
/// `results.json` (`kernel_thread_time_s`).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct KernelTime {
    /// The steps of the ticks ([`Engine::step`]: `World::step` and the window samples), less the
    /// shared-memory items written between them.
    pub stepping: f64,
    /// Of `stepping`: the dissipation-window samples and the settle reset ([`Engine::sample_time_s`]).
    pub window_samples: f64,
    /// Ball frames, jar states and dissipation windows written to shared memory.
    pub shm_frames: f64,
    /// Commands taken and applied (ROS channel, iceoryx2 rpm server, dead-node clean-up).
    pub commands: f64,
    /// Items handed to the ROS thread, snapshots included.
    pub ros_handoff: f64,
    /// Of `ros_handoff`: the `balls` snapshots (positions, radii).
    pub balls_snapshot: f64,
    /// Of `ros_handoff`: the `ball_states` snapshots (positions, velocities, spins, radii).
    pub ball_states_snapshot: f64,
    /// Pacing (its sleeps with `--realtime`), the once-a-second lag check, the status line.
    pub pacing: f64,
}

/// The kernel thread's state: the engine, its ports, and the schedules of a run.
struct KernelLoop {
    ctx: KernelContext,
    e: Engine,
    shm: Option<crate::shm::ShmPorts>,
    duration_steps: u64,
    start: Instant,
    cpu_start: f64,
    pace: Pace,
    schedule: Schedule,
    status: Due,
    /// Once a wall second: the real-time factor of that second and the lag check.
    second: Due,
    cleanup: Due,
    counts: Counts,
    /// (∫ T dt, covered time) of the drive at the last joint state, for its mean torque.
    drive_prev: (f64, f64),
    /// `step_end` of the last dissipation window handed to ROS (each window goes once).
    last_window_end: u64,
    failure: Option<String>,
    time: KernelTime,
}

impl KernelLoop {
    fn new(ctx: KernelContext) -> Result<KernelLoop, BridgeError> {
        let cfg = &ctx.cfg;
        let e = Engine::new(cfg)?;
        let shm = if cfg.shm.enabled { Some(crate::shm::ShmPorts::open(&cfg.service_prefix())?) } else { None };
        let duration_steps =
            if cfg.run.duration_s > 0.0 { (cfg.run.duration_s / cfg.scenario.dt_s).round() as u64 } else { u64::MAX };
        let start = Instant::now();
        let every = ctx.opts.status_every_s;
        Ok(KernelLoop {
            e,
            shm,
            duration_steps,
            start,
            cpu_start: thread_cpu_s(),
            pace: Pace::new(cfg.run.realtime),
            schedule: Schedule::new(cfg, start),
            status: Due::new(if every > 0.0 { 1.0 / every } else { 0.0 }, start + Duration::from_secs(1)),
            second: Due::new(1.0, start + Duration::from_secs(1)),
            cleanup: Due::new(0.5, start),
            counts: Counts::default(),
            drive_prev: (0.0, 0.0),
            last_window_end: 0,
            failure: None,
            time: KernelTime::default(),
            ctx,
        })
    }

    fn run(mut self) -> Result<Outcome, BridgeError> {
        self.announce();
        // The start of the last tick's steps, and what its shared-memory items took.
        let (mut tick_start, mut tick_shm): (Option<Instant>, f64) = (None, 0.0);
        loop {
            // Stop first: a command applied now would change the state (its setpoint) with
            // no step after it, which a replay could not reproduce.
            if self.ctx.stop.load(Ordering::SeqCst) || self.e.world.step_count() >= self.duration_steps {
                break;
            }
            let now = Instant::now();
            if let Some(tick_start) = tick_start {
                self.time.stepping += now.duration_since(tick_start).as_secs_f64() - tick_shm;
            }
            self.take_commands(now);
            let t1 = Instant::now();
            self.time.commands += t1.duration_since(now).as_secs_f64();
            self.publish_due(now);
            let t2 = Instant::now();
            self.time.ros_handoff += t2.duration_since(t1).as_secs_f64();
            self.pace_and_report(now);
            let t3 = Instant::now();
            self.time.pacing += t3.duration_since(t2).as_secs_f64();
            tick_start = Some(t3);
            let shm_before = self.time.shm_frames;
            let tick = self.run_tick();
            tick_shm = self.time.shm_frames - shm_before;
            if let Err(err) = tick {
                self.failure = Some(err);
                break;
            }
        }
        if let Some(tick_start) = tick_start {
            self.time.stepping += tick_start.elapsed().as_secs_f64() - tick_shm;
        }
        self.time.window_samples = self.e.sample_time_s();
        self.finish()
    }

    fn announce(&mut self) {
        let cfg = &self.ctx.cfg;
        eprintln!(
            "millstone-bridge: {} balls, dt {:e} s, {} rpm, {}; SIMD path {}; ROS node {} (domain {}); shm {}; {}; writing to {}",
            self.e.world.balls().len,
            cfg.scenario.dt_s,
            cfg.scenario.rpm,
            match cfg.scenario.paper_facets() {
                None => "analytic jar".to_string(),
                Some(n) => format!("the paper's jar ({n} facets per semicircle)"),
            },
            millstone_kernel::simd::describe(self.e.world.simd_path()),
            self.ctx.node_name.as_deref().unwrap_or("off"),
            cfg.ros.domain_id.unwrap_or(0),
            self.shm.as_ref().map(|s| s.names.join(", ")).unwrap_or_else(|| "off".into()),
            if cfg.run.realtime { "real time" } else { "free-running" },
            self.ctx.dir.display()
        );
        let c = self.e.world.jar().orbit_centre;
        self.send(RosOut::TfStatic { orbit_centre: [c.x, c.y, c.z] });
        let rpm = self.ctx.cfg.scenario.rpm;
        self.send(RosOut::Setpoint { rpm, from_parameter: true });
    }

    /// Hands an item to the ROS thread without waiting (dropped and counted when it is full).
    fn send(&mut self, item: RosOut) {
        if let Some(out) = &self.ctx.out
            && out.try_send(item).is_err()
        {
            self.counts.dropped += 1;
        }
    }

    /// A warning or notice: stderr and `/rosout`.
    fn say(&mut self, level: Level, text: String) {
        eprintln!("millstone-bridge: {text}");
        self.send(RosOut::Log { level, text });
    }

    /// Applies one command at this boundary; Ok(step) or Err(reason).
    fn apply(&mut self, rpm: f64, source: Source) -> Result<u64, String> {
        let step = self.e.world.step_count();
        match self.e.set_rpm(rpm) {
            Ok(()) => {
                self.counts.applied += 1;
                self.send(RosOut::Setpoint { rpm, from_parameter: source == Source::RosParam });
                if let Err(err) = self.ctx.log.command(&Entry { step, rpm, source }) {
                    eprintln!("millstone-bridge: command log: {err}");
                }
                Ok(step)
            }
            Err(err) => {
                self.counts.refused += 1;
                self.say(Level::Warn, format!("refused rpm command {rpm} from {source:?} at step {step}: {err}"));
                Err(err.to_string())
            }
        }
    }

    /// Command intake: ROS commands (topic, parameter), then iceoryx2 requests.
    fn take_commands(&mut self, now: Instant) {
        while let Ok(c) = self.ctx.cmd_rx.try_recv() {
            let v = self.apply(c.rpm, c.source);
            if let Some(r) = c.reply {
                let _ = r.send(v);
            }
        }
        if let Some(mut s) = self.shm.take() {
            s.serve_rpm(|req| {
                let v = self.apply(req.rpm, Source::Shm);
                let set = self.e.rpm().1;
                RpmAck::new(req.tag, self.e.world.step_count(), req.rpm, set, v.as_ref().err().map(|s| s.as_str()))
            });
            if self.cleanup.take(now) {
                s.cleanup();
            }
            self.shm = Some(s);
        }
    }

    /// Hands the due items to the ROS thread (small copies; the ROS thread builds the messages).
    fn publish_due(&mut self, now: Instant) {
        if self.ctx.out.is_none() {
            return;
        }
        let t = self.e.world.time();
        let p = self.e.world.jar_position();
        if self.schedule.clock.take(now) {
            self.send(RosOut::Clock { time_s: t });
        }
        if self.schedule.jar_pose.take(now) {
            self.send(RosOut::JarPose { time_s: t, position: [p.x, p.y, p.z] });
        }
        if self.schedule.tf.take(now) {
            let c = self.e.world.jar().orbit_centre;
            self.send(RosOut::Tf { time_s: t, jar: [p.x - c.x, p.y - c.y, p.z - c.z] });
        }
        if self.schedule.joint_states.take(now) {
            let item = self.joint_state();
            self.send(item);
        }
        if self.schedule.balls.take(now) {
            let t = Instant::now();
            let s = snapshot(&self.e, false);
            self.time.balls_snapshot += t.elapsed().as_secs_f64();
            self.send(RosOut::Balls(s));
        }
        if self.schedule.ball_states.take(now) {
            let t = Instant::now();
            let s = snapshot(&self.e, true);
            self.time.ball_states_snapshot += t.elapsed().as_secs_f64();
            self.send(RosOut::BallStates(s));
        }
        if self.schedule.dissipation.take(now)
            && let Some(w) = self.e.latest_window()
            && w.step_end > self.last_window_end
        {
            self.last_window_end = w.step_end;
            self.send(RosOut::Dissipation(w));
        }
        if self.schedule.diagnostics.take(now) {
            let h = Box::new(self.health(now));
            self.send(RosOut::Diagnostics(h));
        }
    }

    /// The orbit joint now; its effort is the mean drive torque since the previous one.
    fn joint_state(&mut self) -> RosOut {
        let w = &self.e.world;
        let (j, d) = (w.jar(), *w.drive());
        let (t0, s0) = self.drive_prev;
        // The statistics restart at the settle reset: then the integral starts anew.
        let (dt, ds) = if d.time < s0 { (d.torque_drive_z_dt, d.time) } else { (d.torque_drive_z_dt - t0, d.time - s0) };
        self.drive_prev = (d.torque_drive_z_dt, d.time);
        RosOut::Joint {
            time_s: w.time(),
            angle_rad: j.phase,
            omega_rad_s: j.omega,
            torque_n_m: if ds > 0.0 { dt / ds } else { 0.0 },
        }
    }

    fn health(&mut self, now: Instant) -> Health {
        let wall = now.duration_since(self.start).as_secs_f64();
        let (rpm, rpm_setpoint) = self.e.rpm();
        let ledger = self.e.world.ledger();
        let (residual, jar_work) = (ledger.residual(), ledger.total.jar_work);
        let w = &self.e.world;
        Health {
            step: w.step_count(),
            time_s: w.time(),
            wall_s: wall,
            balls: w.balls().len,
            realtime: self.pace.realtime(),
            real_time_factor: Pace::rtf_total(wall, w.time()),
            real_time_factor_last_second: self.pace.rtf_recent,
            lag_s: self.pace.lag_s,
            max_lag_s: self.pace.max_lag_s,
            lag_growth_s_per_s: self.pace.lag_growth,
            behind: self.pace.behind(),
            ledger_residual_j: residual,
            ledger_jar_work_j: jar_work,
            commands_applied: self.counts.applied,
            commands_refused: self.counts.refused,
            items_dropped: self.counts.dropped,
            rpm,
            rpm_setpoint,
        }
    }

    /// Pacing (`--realtime`: sleep while ahead), the once-a-second lag check with its
    /// warnings, and the status line.
    fn pace_and_report(&mut self, now: Instant) {
        let wall = now.duration_since(self.start).as_secs_f64();
        let sim = self.e.world.time();
        if let Some(sleep) = self.pace.tick(wall, sim) {
            std::thread::sleep(sleep);
        }
        if self.second.take(now)
            && let Some(event) = self.pace.sample(wall, sim)
        {
            let level = if matches!(event, LagEvent::Behind { .. }) { Level::Warn } else { Level::Info };
            self.say(level, format!("{event} (step {}, t = {sim:.4} s)", self.e.world.step_count()));
            if matches!(event, LagEvent::Behind { .. }) && self.ctx.out.is_some() {
                // /diagnostics turns to WARN at once, not at its next period.
                let h = Box::new(self.health(now));
                self.send(RosOut::Diagnostics(h));
            }
        }
        if self.status.take(now) {
            let (rpm, set) = self.e.rpm();
            eprintln!(
                "millstone-bridge: step {} t = {sim:.4} s, {rpm:.1} rpm (setpoint {set:.1}), {}",
                self.e.world.step_count(),
                self.pace.describe(wall, sim)
            );
        }
    }

    /// The steps of one tick, with the shared-memory frames and windows they produce.
    fn run_tick(&mut self) -> Result<(), String> {
        let k = self.ctx.cfg.shm.ball_frame_every_steps;
        for _ in 0..TICK_STEPS {
            let window = self.e.step().map_err(|err| err.to_string())?;
            let step = self.e.world.step_count();
            if let Some(s) = self.shm.as_mut() {
                if let Some(w) = window {
                    let t = Instant::now();
                    s.publish_dissipation(w);
                    self.time.shm_frames += t.elapsed().as_secs_f64();
                }
                if step.is_multiple_of(k) {
                    let t = Instant::now();
                    s.publish_frame(|f: &mut BallFrame| self.e.write_frame(f));
                    let wall = self.start.elapsed().as_secs_f64();
                    let mut j = self.e.jar_state();
                    j.wall_time_s = wall;
                    j.real_time_factor = Pace::rtf_total(wall, self.e.world.time());
                    j.lag_s = self.pace.lag_s;
                    s.publish_jar(j);
                    self.counts.frames += 1;
                    self.time.shm_frames += t.elapsed().as_secs_f64();
                }
            }
            if step >= self.duration_steps {
                break;
            }
        }
        Ok(())
    }

    /// Shutdown: the log's end record, `results.json`, `checkpoint.bin`.
    fn finish(mut self) -> Result<Outcome, BridgeError> {
        // Every sender must go for the ROS thread's loop to end.
        self.ctx.out = None;
        let wall = self.start.elapsed().as_secs_f64();
        let kernel_cpu_s = thread_cpu_s() - self.cpu_start;
        let (cfg, dir, failure) = (&self.ctx.cfg, self.ctx.dir.clone(), self.failure.take());
        let e = &mut self.e;
        let step = e.world.step_count();
        let hash = e.world.state_hash();
        let scenario_hash = cfg.scenario_hash();
        if failure.is_none() {
            self.ctx.log.end(&End { end_step: step, time_s: e.world.time(), state_hash: format!("{hash:#018x}") })?;
        }
        let (rpm, set) = e.rpm();
        let ledger = e.world.ledger().total;
        let residual = e.world.ledger().residual();
        let col = *e.world.collisions();
        let drive = *e.world.drive();
        let checkpoint = dir.join("checkpoint.bin");
        let ckpt = if failure.is_none() {
            crate::checkpoint::save(&checkpoint, &mut e.world, scenario_hash).map_err(|e| e.to_string())
        } else {
            Err("the kernel failed; its state is not saved".to_string())
        };
        let (shm, counts, st) = (&self.shm, &self.counts, &self.ctx.ros_stats);
        let results = json!({
            "format": "millstone-bridge-results",
            "version": 1,
            "config_scenario_hash": format!("{scenario_hash:#018x}"),
            "steps": step,
            "time_s": e.world.time(),
            "wall_s": wall,
            "kernel_thread_cpu_s": kernel_cpu_s,
            "kernel_thread_time_s": self.time,
            "real_time_factor": Pace::rtf_total(wall, e.world.time()),
            "realtime": cfg.run.realtime,
            "max_lag_s": self.pace.max_lag_s,
            "state_hash": format!("{hash:#018x}"),
            "ball_count": e.world.balls().len,
            "rpm": rpm,
            "rpm_setpoint": set,
            "settle_steps": e.settle_steps,
            "commands": { "applied": counts.applied, "refused": counts.refused,
                          "ros_received": st.commands_received.load(Ordering::Relaxed),
                          "ros_parameter_sets_refused": st.parameter_sets_refused.load(Ordering::Relaxed) },
            "ros": { "node": self.ctx.node_name, "domain_id": cfg.ros.domain_id,
                     "published": st.published.load(Ordering::Relaxed),
                     "publish_errors": st.publish_errors.load(Ordering::Relaxed), "dropped_by_kernel": counts.dropped },
            "shm": { "services": shm.as_ref().map(|s| s.names.clone()), "ball_frames": counts.frames,
                     "send_failures": shm.as_ref().map(|s| s.send_failures) },
            "statistics_since_reset": {
                "collisions_ball_ball": col.ball_ball.count, "collisions_ball_wall": col.ball_wall.count,
                "sum_e_n_j": col.ball_ball.sum_normal + col.ball_wall.sum_normal,
                "sum_e_t_j": col.ball_ball.sum_tangential + col.ball_wall.sum_tangential,
                "dissipated_j": ledger.dissipated(), "jar_work_j": ledger.jar_work, "ledger_residual_j": residual,
                "drive_mean_power_w": drive.mean_power(), "time_s": col.time,
            },
            "last_window": e.latest_window().map(|w| serde_json::to_value(millstone_msgs::ros::Dissipation::from_window(&w, &cfg.ros.frames.world)).ok()),
            "command_log": self.ctx.log.path(),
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
            "millstone-bridge: stopped at step {step} (t = {:.4} s, real-time factor {:.3}, largest lag {:.3} s); results in {}",
            e.world.time(),
            Pace::rtf_total(wall, e.world.time()),
            self.pace.max_lag_s,
            dir.display()
        );
        Ok(Outcome { dir, steps: step, state_hash: hash, results })
    }
}

/// CPU time of the calling thread [s].
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec we own.
    let r = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if r == 0 { ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9 } else { 0.0 }
}
