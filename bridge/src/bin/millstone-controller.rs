//! `millstone-controller` — a ROS 2 node (ros2-client) that steers the mill's rpm.
//!
//! ```text
//! millstone-controller --target-power 12 [--quantity p-dissipated|p-t|p-n]   # closed loop
//! millstone-controller --profile launch_configs/profile.toml                  # scheduled rpm
//! ```
//!
//! Subscribes `<ns>/dissipation` (and the bridge's `clock`, `/clock` for `/mill`, for a profile), publishes `<ns>/cmd/rpm`
//! (std_msgs/Float64). Prints one JSON line per decision on stdout. Stops on SIGINT/SIGTERM,
//! after `--duration` wall seconds, or with `--exit-when-settled N` once N fresh windows in a
//! row were within `--tolerance` of the target.

use std::path::PathBuf;
use std::pin::pin;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::Parser;
use futures::{FutureExt, StreamExt};
use millstone_bridge::config::ros_client_name;
use millstone_bridge::controller::{ClosedLoop, LoopConfig, Profile, Quantity};
use millstone_msgs::ros::{Clock, Dissipation, Float64, RosType};
use ros2_client::{Context, ContextOptions, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};

#[derive(Parser, Debug)]
#[command(name = "millstone-controller", version, about = "Steer the millstone bridge's rpm over ROS 2")]
struct Cli {
    /// The bridge's namespace.
    #[arg(long, default_value = "/mill")]
    namespace: String,
    /// DDS domain.
    #[arg(long, default_value_t = 0)]
    domain: u16,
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("millstone-controller: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode, String> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone()).map_err(|e| e.to_string())?;
    }
    if ros_client_name(&cli.namespace).is_none() {
        return Err(format!("--namespace {:?}: expected an absolute ROS name like /mill", cli.namespace));
    }
    if let Some(t) = cli.target_power
        && !(t.is_finite() && t > 0.0)
    {
        return Err(format!("--target-power {t}: expected watts > 0"));
    }
    let profile = cli.profile.as_ref().map(|p| Profile::load(p)).transpose()?;
    let ctx = Context::with_options(ContextOptions::new().domain_id(cli.domain)).map_err(|e| format!("DDS: {e:?}"))?;
    let mut node = ctx
        .new_node(NodeName::new("/", "millstone_controller").unwrap(), NodeOptions::new().enable_rosout(true))
        .map_err(|e| format!("ROS node: {e}"))?;
    let ns = cli.namespace.trim_end_matches('/');
    let qos = QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 });
    let topic = |node: &mut ros2_client::Node, ns: &str, base: &str, pkg: &str, ty: &str| {
        node.create_topic(&Name::new(ns, base).unwrap(), MessageTypeName::new(pkg, ty), &qos)
            .map_err(|e| format!("topic {ns}/{base}: {e:?}"))
    };
    let t_diss = topic(&mut node, ns, "dissipation", Dissipation::PACKAGE, Dissipation::NAME)?;
    let t_cmd = topic(&mut node, &format!("{ns}/cmd"), "rpm", Float64::PACKAGE, Float64::NAME)?;
    // The bridge's clock is `clock` relative to its namespace: /clock for /mill, /lab/clock for /lab/mill.
    let (clock_ns, _) = millstone_bridge::rosargs::split_fqn(ns);
    let t_clock = topic(&mut node, &clock_ns, "clock", Clock::PACKAGE, Clock::NAME)?;
    let diss = node.create_subscription::<Dissipation>(&t_diss, Some(qos.clone())).map_err(|e| format!("{e:?}"))?;
    let clock = node.create_subscription::<Clock>(&t_clock, None).map_err(|e| format!("{e:?}"))?;
    let cmd = node.create_publisher::<Float64>(&t_cmd, None).map_err(|e| format!("{e:?}"))?;
    let ex = smol::LocalExecutor::new();
    if let Ok(s) = node.spinner() {
        ex.spawn(s.spin()).detach();
    }
    eprintln!(
        "millstone-controller: node /millstone_controller on domain {}, {}",
        cli.domain,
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
        ..LoopConfig::default()
    });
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
                    if let Some(d) = lp.on_window(&w) {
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
