//! `millstone-bridge CONFIG` — run the kernel and publish it over ROS 2 and iceoryx2.
//! `millstone-bridge --replay LOG` — re-run a logged run and compare the state hash.
//! `millstone-bridge CONFIG --ros-args -r __ns:=/left -p rpm:=900 …` — ROS 2's command line
//! (see `millstone_bridge::rosargs`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use clap::Parser;
use millstone_bridge::cmdlog::{CommandLog, Replay, parse_hash};
use millstone_bridge::engine::on_big_stack;
use millstone_bridge::rosargs::{RosArgs, split_args};
use millstone_bridge::runtime::{self, Options};

#[derive(Parser, Debug)]
#[command(
    name = "millstone-bridge",
    version,
    about = "Run the millstone kernel and publish it over ROS 2 and iceoryx2",
    after_help = "ROS 2 arguments follow --ros-args (until --): -r __ns:=/NS, -r __node:=NAME, \
-r FROM:=TO (topic remap), -p rpm:=VALUE, --params-file FILE (ROS 2 parameter YAML). \
ROS_DOMAIN_ID is used when the configuration sets no ros.domain_id."
)]
struct Cli {
    /// Bridge configuration (TOML), e.g. launch_configs/bridge.toml.
    #[arg(required_unless_present = "replay")]
    config: Option<PathBuf>,
    /// Re-run the command log LOG bit for bit and compare the final state hash.
    #[arg(long, value_name = "LOG", conflicts_with = "config")]
    replay: Option<PathBuf>,
    /// With --replay: stop after this many steps (default: the logged end step).
    #[arg(long, requires = "replay")]
    steps: Option<u64>,
    /// Output directory (must not hold an earlier run's results).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Simulated time follows wall time (lag is reported).
    #[arg(long)]
    realtime: bool,
    /// Stop after this much simulated time [s] (overrides run.duration_s; 0: until stopped).
    #[arg(long)]
    duration: Option<f64>,
    /// Print a status line every this many seconds (0: never).
    #[arg(long, default_value_t = 5.0)]
    status_every: f64,
}

fn main() -> ExitCode {
    let (own, ros) = split_args(millstone_bridge::rosargs::utf8_args_or_exit("millstone-bridge"));
    let ros_args = match ros.as_deref().map(RosArgs::parse).transpose() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("millstone-bridge: error: {e}");
            return ExitCode::from(2);
        }
    };
    // The SIMD path of the kernel: the CPU's best, or MILLSTONE_SIMD's.
    let forced = std::env::var(millstone_kernel::simd::ENV).ok();
    if let Err(e) = millstone_kernel::simd::select_from_env_value(forced.as_deref()) {
        eprintln!("millstone-bridge: error: {}={}: {e}", millstone_kernel::simd::ENV, forced.unwrap_or_default());
        return ExitCode::from(2);
    }
    let cli = Cli::parse_from(own);
    if let Some(log) = cli.replay {
        return replay(log, cli.steps);
    }
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // A second signal while the first is being handled ends the process at once.
        let _ = signal_hook::flag::register_conditional_shutdown(sig, 130, stop.clone());
        if let Err(e) = signal_hook::flag::register(sig, stop.clone()) {
            eprintln!("millstone-bridge: cannot handle signal {sig}: {e}");
            return ExitCode::FAILURE;
        }
    }
    let opts = Options {
        out: cli.out,
        realtime: cli.realtime.then_some(true),
        duration_s: cli.duration,
        status_every_s: cli.status_every,
        ros_args,
    };
    match runtime::run(cli.config.as_ref().unwrap(), &opts, stop) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("millstone-bridge: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn replay(path: PathBuf, steps: Option<u64>) -> ExitCode {
    let log = match CommandLog::read(&path) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("millstone-bridge: error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let target = match (steps, &log.end) {
        (Some(s), _) => s,
        (None, Some(end)) => end.end_step,
        (None, None) => {
            eprintln!(
                "millstone-bridge: error: {}: no end record (the run did not stop cleanly); give --steps N",
                path.display()
            );
            return ExitCode::FAILURE;
        }
    };
    let expected = match (steps, &log.end) {
        (None, Some(end)) => parse_hash(&end.state_hash),
        (Some(s), Some(end)) if s == end.end_step => parse_hash(&end.state_hash),
        _ => None,
    };
    let result = on_big_stack("replay", move || -> Result<u64, String> {
        let mut r = Replay::new(&log).map_err(|e| e.to_string())?;
        r.run_to(target, |_| {}).map_err(|e| e.to_string())?;
        Ok(r.engine.world.state_hash())
    });
    match result {
        Ok(hash) => {
            let matches = expected.map(|x| x == hash);
            println!(
                "{}",
                serde_json::json!({
                    "step": target,
                    "state_hash": format!("{hash:#018x}"),
                    "expected_state_hash": expected.map(|x| format!("{x:#018x}")),
                    "match": matches,
                })
            );
            if matches == Some(false) {
                eprintln!("millstone-bridge: replay DIFFERS from the logged run at step {target}");
                return ExitCode::FAILURE;
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("millstone-bridge: error: replay of {}: {e}", path.display());
            ExitCode::FAILURE
        }
    }
}
