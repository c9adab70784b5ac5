//! `millstone-monitor` — watch a running bridge through its shared-memory services: a live
//! table in the terminal (redrawn in place only on a terminal; into a pipe or a file, one
//! plain table after another), or JSON lines with `--json`.
//!
//! ```text
//! millstone-monitor [--bridge mill | --prefix millstone/mill] [--json] [--interval 1] [--count N]
//! millstone-monitor --ros-args -r __ns:=/m2        # the bridge /m2/mill: prefix millstone/m2/mill
//! ```
//!
//! It is not a DDS participant (no `ROS_DOMAIN_ID`); of `--ros-args` it takes `-r __ns:=…`,
//! which places it, like the controller, beside the bridge it watches: the bridge's node is
//! `--bridge` resolved in that namespace, and its services' prefix `millstone<node>`, the
//! bridge's default.

use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::Parser;
use iceoryx2::prelude::*;
use millstone_msgs::shm::{DissipationWindow, JarState};

#[derive(Parser, Debug)]
#[command(name = "millstone-monitor", version, about = "Live view of a millstone bridge over shared memory")]
struct Cli {
    /// The bridge's node; a relative name is resolved in the namespace of `-r __ns:=…`.
    #[arg(long, default_value = "mill")]
    bridge: String,
    /// Service prefix of the bridge (its shm.service_prefix; default `millstone` + its node).
    #[arg(long)]
    prefix: Option<String>,
    /// One JSON object per line instead of the table.
    #[arg(long)]
    json: bool,
    /// Seconds between two outputs.
    #[arg(long, default_value_t = 1.0)]
    interval: f64,
    /// Stop after this many outputs (default: until Ctrl-C).
    #[arg(long)]
    count: Option<u64>,
}

type Sub<T> = iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>;

fn open<T: std::fmt::Debug + ZeroCopySend>(node: &Node<ipc::Service>, name: &str) -> Option<Sub<T>> {
    let n = ServiceName::new(name).ok()?;
    node.service_builder(&n).publish_subscribe::<T>().open().ok()?.subscriber_builder().create().ok()
}

/// The service prefix: `--prefix`, else `millstone` + the bridge's node as `--ros-args` places it.
fn prefix(cli: &Cli, ros: Option<&[String]>) -> Result<String, String> {
    let args = ros.map(millstone_bridge::rosargs::RosArgs::parse).transpose().map_err(|e| e.to_string())?;
    let args = args.unwrap_or_default();
    if !args.remaps.is_empty() || args.node.is_some() || !args.params_for("/").map_err(|e| e.to_string())?.is_empty() {
        eprintln!("millstone-monitor: reads shared memory, not ROS topics: of --ros-args only -r __ns:=… is used");
    }
    if let Some(p) = &cli.prefix {
        return Ok(p.clone());
    }
    let me = args.node_name("/millstone_monitor");
    let node = millstone_bridge::rosargs::resolve(&cli.bridge, &me);
    if millstone_bridge::config::ros_client_name(&node).is_none() {
        return Err(format!("--bridge {:?}: expected a ROS node name like mill or /lab/mill", cli.bridge));
    }
    Ok(format!("millstone{node}"))
}

fn main() -> ExitCode {
    let (own, ros) = millstone_bridge::rosargs::split_args(millstone_bridge::rosargs::utf8_args_or_exit("millstone-monitor"));
    let cli = Cli::parse_from(own);
    let prefix = match prefix(&cli, ros.as_deref()) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("millstone-monitor: error: {e}");
            return ExitCode::from(2);
        }
    };
    // Clear the screen and redraw in place only on a terminal.
    let redraw = std::io::IsTerminal::is_terminal(&std::io::stdout());
    if !(cli.interval.is_finite() && cli.interval > 0.0) {
        eprintln!("millstone-monitor: --interval {}: expected seconds > 0", cli.interval);
        return ExitCode::from(2);
    }
    set_log_level_from_env_or(LogLevel::Error);
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register(sig, stop.clone());
    }
    let node = match NodeBuilder::new().signal_handling_mode(SignalHandlingMode::Disabled).create::<ipc::Service>() {
        Ok(n) => n,
        Err(e) => {
            eprintln!("millstone-monitor: iceoryx2 node: {e:?}");
            return ExitCode::FAILURE;
        }
    };
    let (mut jar_sub, mut diss_sub): (Option<Sub<JarState>>, Option<Sub<DissipationWindow>>) = (None, None);
    let mut jar: Option<JarState> = None;
    let mut win: Option<DissipationWindow> = None;
    let mut last_seen = Instant::now();
    let mut next = Instant::now() + Duration::from_secs_f64(cli.interval);
    let mut shown = 0u64;
    let mut waiting_said = false;
    while !stop.load(Ordering::SeqCst) {
        if jar_sub.is_none() {
            jar_sub = open(&node, &format!("{prefix}/jar_state"));
        }
        if diss_sub.is_none() {
            diss_sub = open(&node, &format!("{prefix}/dissipation"));
        }
        if let Some(s) = &jar_sub {
            while let Ok(Some(x)) = s.receive() {
                jar = Some(*x);
                last_seen = Instant::now();
            }
        }
        if let Some(s) = &diss_sub {
            while let Ok(Some(x)) = s.receive() {
                win = Some(*x);
            }
        }
        if Instant::now() >= next {
            next += Duration::from_secs_f64(cli.interval);
            match &jar {
                None => {
                    if !waiting_said {
                        eprintln!("millstone-monitor: waiting for a millstone-bridge on '{prefix}' ...");
                        waiting_said = true;
                    }
                }
                Some(j) => {
                    let stale = last_seen.elapsed().as_secs_f64();
                    if cli.json {
                        println!("{}", json_line(j, win.as_ref(), stale));
                    } else if redraw {
                        print!("\x1b[2J\x1b[H{}", table(&prefix, j, win.as_ref(), stale));
                    } else {
                        println!("{}", table(&prefix, j, win.as_ref(), stale));
                    }
                    use std::io::Write;
                    let _ = std::io::stdout().flush();
                    shown += 1;
                    if cli.count.is_some_and(|c| shown >= c) {
                        break;
                    }
                }
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    ExitCode::SUCCESS
}

fn rpm(rad_s: f64) -> f64 {
    rad_s * 60.0 / std::f64::consts::TAU
}

fn json_line(j: &JarState, w: Option<&DissipationWindow>, stale_s: f64) -> String {
    let mut v = serde_json::json!({
        "step": j.step,
        "sim_time_s": j.time_s,
        "ball_count": j.ball_count,
        "real_time_factor": j.real_time_factor,
        "lag_s": j.lag_s,
        "rpm": rpm(j.omega_rad_s),
        "rpm_setpoint": rpm(j.omega_setpoint_rad_s),
        "seconds_since_update": stale_s,
    });
    if let Some(w) = w {
        v["window"] = serde_json::json!({
            "step_start": w.step_start, "step_end": w.step_end, "window_s": w.time_end_s - w.time_start_s,
            "collision_rate_hz": w.collision_frequency_hz,
            "collisions_ball_ball": w.collisions_ball_ball, "collisions_ball_wall": w.collisions_ball_wall,
            "mean_e_n_j": w.mean_e_n_j, "mean_e_t_j": w.mean_e_t_j, "p_n_w": w.p_n_w, "p_t_w": w.p_t_w,
            "power_w": {
                "normal_damping": w.p_normal_damping_w, "tangential_damping": w.p_tangential_damping_w,
                "sliding": w.p_sliding_w, "rolling": w.p_rolling_w, "cohesion": w.p_cohesion_w, "drag": w.p_drag_w,
                "total": w.p_dissipated_w, "drive": w.drive_power_w,
            },
            "granular_temperature_m2_s2": w.granular_temperature_m2_s2,
        });
    }
    v.to_string()
}

fn table(prefix: &str, j: &JarState, w: Option<&DissipationWindow>, stale_s: f64) -> String {
    let mut s = String::new();
    use std::fmt::Write;
    let _ = writeln!(
        s,
        "millstone-monitor  {prefix}{}",
        if stale_s > 2.0 { format!("   (no update for {stale_s:.0} s)") } else { String::new() }
    );
    let _ = writeln!(s, "{:-<58}", "");
    let _ = writeln!(s, "{:<28}{:>14}", "balls", j.ball_count);
    let _ = writeln!(s, "{:<28}{:>14.4} s   step {}", "simulated time", j.time_s, j.step);
    let _ = writeln!(s, "{:<28}{:>14.3}", "real-time factor", j.real_time_factor);
    if j.lag_s > 0.0 {
        let _ = writeln!(s, "{:<28}{:>14.3} s", "behind wall time", j.lag_s);
    }
    let _ = writeln!(
        s,
        "{:<28}{:>14.1} rpm (setpoint {:.1})",
        "jar speed",
        rpm(j.omega_rad_s),
        rpm(j.omega_setpoint_rad_s)
    );
    match w {
        None => {
            let _ = writeln!(s, "\n(no dissipation window yet)");
        }
        Some(w) => {
            let _ =
                writeln!(s, "\nwindow {:.4} s (steps {}..{})", w.time_end_s - w.time_start_s, w.step_start, w.step_end);
            for (name, v) in [
                ("normal damping", w.p_normal_damping_w),
                ("tangential damping", w.p_tangential_damping_w),
                ("sliding", w.p_sliding_w),
                ("rolling", w.p_rolling_w),
                ("cohesion", w.p_cohesion_w),
                ("drag", w.p_drag_w),
                ("total dissipated", w.p_dissipated_w),
                ("drive power", w.drive_power_w),
            ] {
                let _ = writeln!(s, "  {:<26}{:>14.5} W", name, v);
            }
            let _ = writeln!(
                s,
                "  {:<26}{:>14.1} 1/s  ({} ball-ball, {} ball-wall)",
                "collision rate", w.collision_frequency_hz, w.collisions_ball_ball, w.collisions_ball_wall
            );
            let _ = writeln!(s, "  {:<26}{:>14.4e} J / {:.4e} J", "mean E_n / E_t", w.mean_e_n_j, w.mean_e_t_j);
            let _ = writeln!(s, "  {:<26}{:>14.4e} m²/s²", "granular temperature", w.granular_temperature_m2_s2);
        }
    }
    s
}
