//! `millstone-launch FILE` — start the processes of a launch file (e.g.
//! `launch_configs/closed_loop.toml`) and stop them all on Ctrl-C. The same as `millstone
//! launch FILE`.

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = millstone_bridge::rosargs::utf8_args_or_exit("millstone-launch").into_iter().skip(1).collect();
    if args.len() != 1 || args[0].starts_with('-') {
        eprintln!("usage: millstone-launch FILE   (e.g. launch_configs/closed_loop.toml)");
        return ExitCode::from(2);
    }
    match millstone_bridge::launch::run(&PathBuf::from(&args[0])) {
        Ok(o) => {
            for p in &o.processes {
                eprintln!(
                    "millstone launch: {}: {}{}",
                    p.name,
                    match (p.code, p.signal) {
                        (Some(c), _) => format!("exit {c}"),
                        (None, Some(s)) => format!("signal {s}"),
                        _ => "?".into(),
                    },
                    if p.killed { " (killed after the stop timeout)" } else { "" }
                );
            }
            eprintln!("millstone launch: stopped: {}", o.reason);
            ExitCode::from(o.exit_code().clamp(0, 255) as u8)
        }
        Err(e) => {
            eprintln!("millstone launch: error: {e}");
            ExitCode::FAILURE
        }
    }
}
