//! Starting a set of processes from a TOML launch file, for users without ROS 2's `ros2
//! launch` (`millstone launch FILE`, `millstone-launch FILE`):
//!
//! ```toml
//! [launch]
//! stop_timeout_s = 10         # SIGTERM/SIGINT → SIGKILL after this long
//!
//! [[process]]
//! name = "bridge"
//! command = ["millstone-bridge", "launch_configs/bridge.toml"]
//! required = true             # when it ends, everything stops (default true)
//!
//! [[process]]
//! name = "controller"
//! command = ["millstone-controller", "--target-power", "12"]
//! delay_s = 1.0               # start this long after the previous one
//! ```
//!
//! A bare program name is looked up next to the running executable first (so a `cargo build`
//! tree works without installing), then on `PATH`. Each process gets its own process group;
//! its output lines are prefixed with `[name]`. Ctrl-C (SIGINT) or SIGTERM to the launcher is
//! forwarded to every process; a required process that ends, or any process that fails, stops
//! the others. Processes that do not stop within `stop_timeout_s` are killed.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::Deserialize;

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaunchFile {
    #[serde(default)]
    pub launch: LaunchSettings,
    pub process: Vec<ProcessSpec>,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LaunchSettings {
    pub stop_timeout_s: f64,
}

impl Default for LaunchSettings {
    fn default() -> Self {
        LaunchSettings { stop_timeout_s: 10.0 }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessSpec {
    pub name: String,
    pub command: Vec<String>,
    #[serde(default = "yes")]
    pub required: bool,
    #[serde(default)]
    pub delay_s: f64,
    /// Working directory (default: the launcher's).
    pub cwd: Option<PathBuf>,
}

fn yes() -> bool {
    true
}

#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    #[error("{file}: {message}")]
    File { file: PathBuf, message: String },
    #[error("{file}: process '{name}': cannot start {program:?}: {source}")]
    Spawn { file: PathBuf, name: String, program: String, source: std::io::Error },
    #[error("cannot handle signals: {0}")]
    Signals(std::io::Error),
}

/// How one process ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ended {
    pub name: String,
    /// Exit code, if it exited.
    pub code: Option<i32>,
    /// Signal that ended it, if any.
    pub signal: Option<i32>,
    /// It had to be killed after the stop timeout.
    pub killed: bool,
    /// It ended on the SIGINT/SIGTERM the launcher forwarded after a stop request (an
    /// orderly stop, even if the program does not catch the signal and exit 0 itself).
    pub stopped_by_request: bool,
}

/// What a launch ended with.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub processes: Vec<Ended>,
    /// Why the set was stopped.
    pub reason: String,
}

impl Outcome {
    /// Success: every process exited with 0 (after a stop request or on its own), or ended on
    /// the stop signal the launcher forwarded.
    pub fn success(&self) -> bool {
        self.processes.iter().all(|p| p.code == Some(0) || (p.stopped_by_request && !p.killed))
    }
    /// A process exit code for the launcher: 0 on success, else the code of the first process
    /// that exited with a non-zero code, else 1 (a process ended by a signal).
    pub fn exit_code(&self) -> i32 {
        if self.success() {
            return 0;
        }
        self.processes.iter().filter_map(|p| p.code).find(|&c| c != 0).unwrap_or(1)
    }
}

impl LaunchFile {
    pub fn load(path: &Path) -> Result<LaunchFile, LaunchError> {
        let err = |message: String| LaunchError::File { file: path.into(), message };
        let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
        let f: LaunchFile = toml::from_str(&text).map_err(|e| err(e.to_string().trim_end().to_string()))?;
        if f.process.is_empty() {
            return Err(err("process: expected at least one [[process]]".into()));
        }
        for (i, p) in f.process.iter().enumerate() {
            if p.command.is_empty() || p.command[0].is_empty() {
                return Err(err(format!("process[{i}].command = {:?}: expected [program, args...]", p.command)));
            }
            if !(p.delay_s.is_finite() && p.delay_s >= 0.0) {
                return Err(err(format!("process[{i}].delay_s = {}: expected seconds >= 0", p.delay_s)));
            }
            if f.process[..i].iter().any(|q| q.name == p.name) {
                return Err(err(format!("process[{i}].name = {:?}: names must be unique", p.name)));
            }
        }
        let t = f.launch.stop_timeout_s;
        if !(t.is_finite() && t > 0.0) {
            return Err(err(format!("launch.stop_timeout_s = {t}: expected seconds > 0")));
        }
        Ok(f)
    }
}

/// The program to run for `name`: next to the current executable if it is there, else as given.
pub fn resolve_program(name: &str) -> PathBuf {
    if !name.contains('/')
        && let Some(dir) = std::env::current_exe().ok().and_then(|p| p.parent().map(Path::to_path_buf))
    {
        let cand = dir.join(name);
        if cand.is_file() {
            return cand;
        }
    }
    PathBuf::from(name)
}

fn forward(child: &Child, sig: i32) {
    // SAFETY: kill(2) with a pid we spawned and have not reaped.
    unsafe {
        libc::kill(child.id() as libc::pid_t, sig);
    }
}

fn pipe_lines(name: String, r: impl std::io::Read + Send + 'static, to_stderr: bool) {
    std::thread::spawn(move || {
        for line in BufReader::new(r).lines().map_while(Result::ok) {
            if to_stderr {
                let _ = writeln!(std::io::stderr().lock(), "[{name}] {line}");
            } else {
                let _ = writeln!(std::io::stdout().lock(), "[{name}] {line}");
            }
        }
    });
}

/// Starts every process of the launch file and supervises them until all have ended.
pub fn run(path: &Path) -> Result<Outcome, LaunchError> {
    let file = LaunchFile::load(path)?;
    let got_int = Arc::new(AtomicBool::new(false));
    let got_term = Arc::new(AtomicBool::new(false));
    let ids = [
        signal_hook::flag::register(signal_hook::consts::SIGINT, got_int.clone()).map_err(LaunchError::Signals)?,
        signal_hook::flag::register(signal_hook::consts::SIGTERM, got_term.clone()).map_err(LaunchError::Signals)?,
    ];
    let result = supervise(path, &file, &got_int, &got_term);
    for id in ids {
        signal_hook::low_level::unregister(id);
    }
    result
}

struct Running {
    spec: ProcessSpec,
    child: Option<Child>,
    ended: Option<Ended>,
}

fn supervise(
    path: &Path,
    file: &LaunchFile,
    got_int: &AtomicBool,
    got_term: &AtomicBool,
) -> Result<Outcome, LaunchError> {
    use std::os::unix::process::{CommandExt, ExitStatusExt};
    let mut procs: Vec<Running> = Vec::new();
    // (since, reason, the processes were already asked to stop)
    let mut stop: Option<(Instant, String, bool)> = None;
    let timeout = Duration::from_secs_f64(file.launch.stop_timeout_s);
    let mut to_start = file.process.iter().cloned();
    let mut next_start: Option<(Instant, ProcessSpec)> =
        to_start.next().map(|s| (Instant::now() + Duration::from_secs_f64(s.delay_s), s));

    loop {
        // Start the next process when due (unless stopping).
        if stop.is_none()
            && let Some((at, _)) = &next_start
            && Instant::now() >= *at
        {
            let (_, spec) = next_start.take().unwrap();
            let program = resolve_program(&spec.command[0]);
            let mut cmd = Command::new(&program);
            cmd.args(&spec.command[1..])
                .stdin(Stdio::null())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .process_group(0);
            if let Some(d) = &spec.cwd {
                cmd.current_dir(d);
            }
            match cmd.spawn() {
                Ok(mut child) => {
                    eprintln!(
                        "millstone launch: started {} (pid {}): {}",
                        spec.name,
                        child.id(),
                        spec.command.join(" ")
                    );
                    pipe_lines(spec.name.clone(), child.stdout.take().unwrap(), false);
                    pipe_lines(spec.name.clone(), child.stderr.take().unwrap(), true);
                    procs.push(Running { spec, child: Some(child), ended: None });
                }
                Err(source) => {
                    // Stop what already runs, then report.
                    let e = LaunchError::Spawn {
                        file: path.into(),
                        name: spec.name.clone(),
                        program: program.display().to_string(),
                        source,
                    };
                    for p in procs.iter_mut() {
                        if let Some(c) = p.child.as_mut() {
                            forward(c, libc::SIGTERM);
                            let _ = c.wait();
                        }
                    }
                    return Err(e);
                }
            }
            next_start = to_start.next().map(|s| (Instant::now() + Duration::from_secs_f64(s.delay_s), s));
        }

        // Reap.
        for p in procs.iter_mut() {
            let Some(c) = p.child.as_mut() else { continue };
            if let Ok(Some(status)) = c.try_wait() {
                let asked = matches!(&stop, Some((_, _, true)));
                let by_signal = matches!(status.signal(), Some(libc::SIGINT) | Some(libc::SIGTERM));
                let e = Ended {
                    name: p.spec.name.clone(),
                    code: status.code(),
                    signal: status.signal(),
                    killed: false,
                    stopped_by_request: asked && by_signal,
                };
                eprintln!("millstone launch: {} ended ({})", e.name, status);
                if stop.is_none() && (p.spec.required || e.code != Some(0)) {
                    let why = if e.code == Some(0) { "ended" } else { "failed" };
                    stop = Some((Instant::now(), format!("{} {why}", e.name), false));
                }
                p.ended = Some(e);
                p.child = None;
            }
        }

        // A stop request: forward the signal once.
        let sig = if got_int.swap(false, Ordering::SeqCst) {
            Some((libc::SIGINT, "SIGINT"))
        } else if got_term.swap(false, Ordering::SeqCst) {
            Some((libc::SIGTERM, "SIGTERM"))
        } else {
            None
        };
        if let Some((s, name)) = sig {
            match &mut stop {
                None => stop = Some((Instant::now(), format!("{name} received"), true)),
                Some(st) => st.2 = true,
            }
            for p in procs.iter() {
                if let Some(c) = &p.child {
                    forward(c, s);
                }
            }
            next_start = None;
        }
        if let Some((since, reason, asked)) = &mut stop {
            next_start = None;
            let ask = !*asked;
            *asked = true;
            let running: Vec<&mut Running> = procs.iter_mut().filter(|p| p.child.is_some()).collect();
            if running.is_empty() {
                let reason = reason.clone();
                return Ok(Outcome { processes: procs.into_iter().filter_map(|p| p.ended).collect(), reason });
            }
            let elapsed = since.elapsed();
            for p in running {
                let c = p.child.as_mut().unwrap();
                if ask {
                    // A process ended or failed: ask the others to end.
                    forward(c, libc::SIGTERM);
                } else if elapsed > timeout {
                    eprintln!("millstone launch: {} did not stop within {:?}: killing it", p.spec.name, timeout);
                    let _ = c.kill();
                    let status = c.wait().ok();
                    p.ended = Some(Ended {
                        name: p.spec.name.clone(),
                        code: status.and_then(|s| s.code()),
                        signal: status.and_then(|s| s.signal()),
                        killed: true,
                        stopped_by_request: false,
                    });
                    p.child = None;
                }
            }
        } else if next_start.is_none() && procs.iter().all(|p| p.child.is_none()) {
            return Ok(Outcome {
                processes: procs.into_iter().filter_map(|p| p.ended).collect(),
                reason: "all ended".into(),
            });
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("millstone-launch-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("l.toml");
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn a_failing_process_stops_the_others() {
        let p = write(
            "fail",
            "[[process]]\nname = \"sleeper\"\ncommand = [\"sleep\", \"30\"]\n\
             [[process]]\nname = \"failer\"\ncommand = [\"sh\", \"-c\", \"exit 3\"]\nrequired = false\n",
        );
        let t = Instant::now();
        let o = run(&p).unwrap();
        assert!(t.elapsed() < Duration::from_secs(10));
        assert_eq!(o.reason, "failer failed");
        let sleeper = o.processes.iter().find(|e| e.name == "sleeper").unwrap();
        assert_eq!(sleeper.signal, Some(libc::SIGTERM), "{o:?}");
        assert_eq!(o.exit_code(), 3, "{o:?}");
    }

    #[test]
    fn bad_files_name_the_key() {
        let p = write("bad", "[[process]]\nname = \"a\"\ncommand = []\n");
        let e = LaunchFile::load(&p).unwrap_err().to_string();
        assert!(e.contains("process[0].command = []"), "{e}");
        let p = write("bad2", "[[process]]\nname = \"a\"\ncommand = [\"x\"]\ncmd = 1\n");
        assert!(LaunchFile::load(&p).unwrap_err().to_string().contains("unknown field `cmd`"));
    }
}
