//! `millstone-controller` — a ROS 2 node (ros2-client) that steers the mill's rpm.
//!
//! ```text
//! millstone-controller --target-power 12 [--quantity p-dissipated|p-t|p-n]   # closed loop
//! millstone-controller --profile launch_configs/profile.toml                  # scheduled rpm
//! millstone-controller --target-power 12 --ros-args -r __ns:=/m2              # the bridge /m2/mill
//! ```
//!
//! The node `/millstone_controller` subscribes `<bridge>/dissipation` (and `/clock`, for a
//! profile) and publishes `<bridge>/cmd/rpm` (std_msgs/Float64; reliable, transient local, the
//! last 10 kept for late-joining readers), `<bridge>` being `--bridge`
//! (default `mill`, resolved in the controller's namespace as ROS resolves a relative name:
//! `/mill`, or `/m2/mill` with `-r __ns:=/m2`). `--ros-args` as the bridge takes them
//! (`-r __ns:=…`, `-r __node:=…`, `-r from:=to`, `--params-file`); the DDS domain is
//! `--domain`, else `ROS_DOMAIN_ID`, else 0. Before its first command the closed loop waits
//! for a driven, stationary window and says so on `/rosout` (see
//! `millstone_bridge::controller`). Prints one JSON line per decision on stdout. Stops on
//! SIGINT/SIGTERM, after `--duration` wall seconds, or with `--exit-when-settled N` once N fresh
//! windows in a row were within `--tolerance` of the target.

use std::path::PathBuf;
use std::pin::pin;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::Parser;
use futures::{FutureExt, StreamExt};
use millstone_bridge::config::ros_client_name;
use millstone_bridge::controller::{ClosedLoop, LoopConfig, Profile, Quantity, Startup};
use millstone_bridge::ros::{Level, rosout};
use millstone_bridge::rosargs::{ParamValue, RosArgs, domain_id, logger_name, remapped, resolve, split_args, split_fqn};
use millstone_msgs::ros::{Clock, Dissipation, Float64, RosType};
use ros2_client::{Context, ContextOptions, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};

#[derive(Parser, Debug)]
#[command(
    name = "millstone-controller",
    version,
    about = "Steer the millstone bridge's rpm over ROS 2",
    after_help = "ROS 2 arguments follow --ros-args (until --): -r __ns:=/NS, -r __node:=NAME, \
-r FROM:=TO (topic remap), --params-file FILE. The domain is --domain, else ROS_DOMAIN_ID, else 0."
)]
struct Cli {
    /// The bridge's node; a relative name is resolved in the controller's namespace.
    #[arg(long, alias = "namespace", default_value = "mill")]
    bridge: String,
    /// DDS domain (default: ROS_DOMAIN_ID, else 0).
    #[arg(long)]
    domain: Option<u16>,
    /// Closed loop: hold this power, in watts.
    #[arg(long, conflicts_with = "profile", required_unless_present = "profile")]
    target_power: Option<f64>,
    #[arg(long, value_enum, default_value = "p-dissipated")]
    quantity: Quantity,
    #[arg(long, default_value_t = 50.0)]
    rpm_min: f64,
    #[arg(long, default_value_t = 2000.0)]
    rpm_max: f64,
    /// Least relative error the loop acts on; the dead band also grows with the windows'
    /// measured scatter (--sigmas standard errors of the held windows' mean).
    #[arg(long, default_value_t = 0.03)]
    deadband: f64,
    /// Dead band in standard errors of the mean of the windows held at the setpoint.
    #[arg(long, default_value_t = 3.0)]
    sigmas: f64,
    /// Gain of corrections near the target (1: full cubic-law correction).
    #[arg(long, default_value_t = 0.3)]
    fine_gain: f64,
    /// Start-up: two successive driven windows within this (relative) of each other tell
    /// that the charge is stationary; the first command waits for them.
    #[arg(long, default_value_t = 0.15)]
    stationary_tolerance: f64,
    /// Scheduled rpm profile (TOML `[[step]] at_s = …, rpm = …`, simulated time).
    #[arg(long)]
    profile: Option<PathBuf>,
    /// Stop after this many wall seconds (0: run until stopped).
    #[arg(long, default_value_t = 0.0)]
    duration: f64,
    /// Closed loop: exit 0 once this many fresh windows in a row were within --tolerance.
    #[arg(long)]
    exit_when_settled: Option<u32>,
    #[arg(long, default_value_t = 0.05)]
    tolerance: f64,
}

/// The controller's own node name before `--ros-args`.
const NODE: &str = "/millstone_controller";

fn main() -> ExitCode {
    let (own, ros) = split_args(millstone_bridge::rosargs::utf8_args_or_exit("millstone-controller"));
    let ros_args = match ros.as_deref().map(RosArgs::parse).transpose() {
        Ok(r) => r.unwrap_or_default(),
        Err(e) => {
            eprintln!("millstone-controller: error: {e}");
            return ExitCode::from(2);
        }
    };
    let cli = Cli::parse_from(own);
    match run(cli, ros_args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("millstone-controller: error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The controller has no parameters of its own (its settings are options); `use_sim_time`
/// is taken and has no effect (it follows the bridge's simulated time by its messages).
fn check_params(args: &RosArgs, fqn: &str) -> Result<(), String> {
    for p in args.params_for(fqn).map_err(|e| e.to_string())? {
        match (p.name.as_str(), &p.value) {
            ("use_sim_time", ParamValue::Bool(_)) => {
                eprintln!("millstone-controller: {}: accepted; the controller acts on the bridge's simulated time", p.origin)
            }
            (name, _) => {
                return Err(format!(
                    "{}: node {fqn} has no parameter {name:?} (its settings are command-line options, \
                     e.g. --target-power; see --help)",
                    p.origin
                ));
            }
        }
    }
    Ok(())
}

fn run(cli: Cli, ros_args: RosArgs) -> Result<ExitCode, String> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone()).map_err(|e| e.to_string())?;
    }
    let fqn = ros_args.node_name(NODE);
    let (node_ns, node_base) =
        ros_client_name(&fqn).ok_or_else(|| format!("--ros-args: the node name {fqn:?} is not a valid ROS name"))?;
    check_params(&ros_args, &fqn)?;
    let bridge = resolve(&cli.bridge, &fqn);
    if ros_client_name(&bridge).is_none() {
        return Err(format!("--bridge {:?}: expected a ROS node name like mill or /lab/mill", cli.bridge));
    }
    let domain = match cli.domain {
        Some(d) if d <= 232 => d,
        Some(d) => return Err(format!("--domain {d}: expected a DDS domain id in 0..=232")),
        None => domain_id(None, std::env::var("ROS_DOMAIN_ID").ok().as_deref())?,
    };
    if let Some(t) = cli.target_power
        && !(t.is_finite() && t > 0.0)
    {
        return Err(format!("--target-power {t}: expected watts > 0"));
    }
    let profile = cli.profile.as_ref().map(|p| Profile::load(p)).transpose()?;
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).map_err(|e| format!("DDS: {e:?}"))?;
    let mut node = ctx
        .new_node(NodeName::new(&node_ns, &node_base).map_err(|e| format!("{fqn}: {e:?}"))?, NodeOptions::new().enable_rosout(true))
        .map_err(|e| format!("ROS node {fqn}: {e}"))?;
    let logger = logger_name(&fqn);
    let qos = QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 });
    let mut used = vec![false; ros_args.remaps.len()];
    // A topic by its ROS name (absolute here), remapped by --ros-args.
    let mut topic = |node: &mut ros2_client::Node, name: &str, pkg: &str, ty: &str| {
        let (full, rule) = remapped(name, &fqn, &ros_args.remaps);
        if let Some(i) = rule {
            used[i] = true;
        }
        let (ns, base) = split_fqn(&full);
        let n = Name::new(&ns, &base).map_err(|e| format!("topic name {full}: {e:?}"))?;
        node.create_topic(&n, MessageTypeName::new(pkg, ty), &qos).map_err(|e| format!("topic {full}: {e:?}"))
    };
    let t_diss = topic(&mut node, &format!("{bridge}/dissipation"), Dissipation::PACKAGE, Dissipation::NAME)?;
    let t_cmd = topic(&mut node, &format!("{bridge}/cmd/rpm"), Float64::PACKAGE, Float64::NAME)?;
    // Simulated time is the graph's /clock (absolute, as rclcpp's use_sim_time reads it).
    let t_clock = topic(&mut node, "/clock", Clock::PACKAGE, Clock::NAME)?;
    for ((from, to), _) in ros_args.remaps.iter().zip(&used).filter(|(_, u)| !**u) {
        eprintln!("millstone-controller: --ros-args -r {from}:={to}: matches none of the node's topics (nothing remapped)");
    }
    let diss = node.create_subscription::<Dissipation>(&t_diss, Some(qos.clone())).map_err(|e| format!("{e:?}"))?;
    let clock = node.create_subscription::<Clock>(&t_clock, None).map_err(|e| format!("{e:?}"))?;
    // Reliable, transient local, the last 10 kept: a reader that matches after a command was
    // sent (a recorder, a monitor started later) still gets it. The bridge's reader is volatile
    // (`cmd_rpm` in `[ros.qos]`), so a bridge started later never acts on an old command.
    let cmd_qos = qos.clone().durability(ros2_client::qos::Durability::TransientLocal);
    let cmd = node.create_publisher::<Float64>(&t_cmd, Some(cmd_qos)).map_err(|e| format!("{e:?}"))?;
    let ex = smol::LocalExecutor::new();
    if let Ok(s) = node.spinner() {
        ex.spawn(s.spin()).detach();
    }
    eprintln!(
        "millstone-controller: node {fqn} on domain {domain}, bridge {bridge}, {}",
        match (&profile, cli.target_power) {
            (Some(p), _) => format!("profile of {} steps", p.step.len()),
            (None, Some(t)) => format!("holding {:?} at {t} W", cli.quantity),
            _ => unreachable!(),
        }
    );

    let start = Instant::now();
    let mut lp = ClosedLoop::new(LoopConfig {
        target: cli.target_power.unwrap_or(1.0),
        quantity: cli.quantity,
        rpm_min: cli.rpm_min,
        rpm_max: cli.rpm_max,
        deadband: cli.deadband,
        fine_gain: cli.fine_gain,
        sigmas: cli.sigmas,
        stationary: cli.stationary_tolerance,
        ..LoopConfig::default()
    });
    let say = |level: Level, text: &str| {
        eprintln!("millstone-controller: {text}");
        rosout(&node, &logger, level, text);
    };
    // The start-up wait, said once per stage (see millstone_bridge::controller).
    let mut said: Option<std::mem::Discriminant<Startup>> = None;
    let mut settled = 0u32;
    let mut next_profile = 0usize;
    let mut pending_since: Option<Instant> = None;
    let code = smol::block_on(ex.run(async {
        let mut diss_s = pin!(diss.async_stream());
        let mut clock_s = pin!(clock.async_stream());
        loop {
            if stop.load(Ordering::SeqCst) || (cli.duration > 0.0 && start.elapsed().as_secs_f64() > cli.duration) {
                return ExitCode::SUCCESS;
            }
            let tick = FutureExt::fuse(smol::Timer::after(Duration::from_millis(100)));
            let mut tick = pin!(tick);
            futures::select! {
                m = diss_s.next() => {
                    let Some(Ok((w, _))) = m else { continue };
                    if profile.is_some() { continue; }
                    let decision = lp.on_window(&w);
                    let stage = std::mem::discriminant(lp.startup());
                    if said != Some(stage) {
                        said = Some(stage);
                        say(Level::Info, &lp.startup().describe(cli.quantity, cli.stationary_tolerance));
                    }
                    if let Some(d) = decision {
                        if let Some(rpm) = d.command {
                            if cmd.publish(Float64 { data: rpm }).is_err() {
                                eprintln!("millstone-controller: publishing cmd/rpm failed; will retry");
                                lp.abandon_pending();
                            }
                            pending_since = Some(Instant::now());
                        }
                        settled = if d.error.abs() <= cli.tolerance { settled + 1 } else { 0 };
                        println!("{}", serde_json::to_string(&serde_json::json!({"decision": d, "settled_windows": settled})).unwrap());
                        if cli.exit_when_settled.is_some_and(|n| settled >= n) {
                            return ExitCode::SUCCESS;
                        }
                    } else if let (Some(p), Some(t)) = (lp.pending(), pending_since) {
                        // A command lost before the bridge's reader matched ours: send it again.
                        if t.elapsed() > Duration::from_secs(3) && (w.rpm_setpoint - p).abs() > 1e-9 * p {
                            let _ = cmd.publish(Float64 { data: p });
                            pending_since = Some(Instant::now());
                        }
                    }
                }
                m = clock_s.next() => {
                    let (Some(Ok((c, _))), Some(p)) = (m, profile.as_ref()) else { continue };
                    let t = c.clock.to_nanos() as f64 * 1e-9;
                    while next_profile < p.step.len() && p.step[next_profile].at_s <= t {
                        let rpm = p.step[next_profile].rpm;
                        if cmd.get_subscription_count(&node) == 0 {
                            break; // the bridge has not matched our writer yet: try at the next tick
                        }
                        if cmd.publish(Float64 { data: rpm }).is_ok() {
                            println!("{}", serde_json::json!({"profile_step": next_profile, "sim_time_s": t, "rpm": rpm}));
                            next_profile += 1;
                        }
                    }
                }
                _ = tick => {}
            }
        }
    }));
    node.stop_spinner();
    Ok(code)
}
