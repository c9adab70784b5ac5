//! The command log: every applied rpm command with the step boundary it was applied at, in
//! JSON lines, flushed and synced line by line (a crash loses nothing already applied).
//!
//! ```text
//! {"format":"millstone-bridge-command-log","version":1,"scenario_hash":"0x…","config_file":"…","config":"<TOML text>"}
//! {"step":52113,"rpm":900.0,"source":"ros_param"}
//! …
//! {"end_step":1052631,"time_s":1.0,"state_hash":"0x…"}      (written on a clean stop)
//! ```
//!
//! The header embeds the whole configuration, so `millstone-bridge --replay LOG` needs nothing
//! else: it rebuilds the world, applies each command before the step it was logged at, runs to
//! the end step and compares the kernel's `state_hash()`.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::BridgeConfig;
use crate::engine::Engine;

pub const FORMAT: &str = "millstone-bridge-command-log";
pub const VERSION: u32 = 1;

/// Where a command came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The `cmd/rpm` topic.
    RosTopic,
    /// The `rpm` parameter.
    RosParam,
    /// The iceoryx2 rpm service.
    Shm,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Header {
    format: String,
    version: u32,
    scenario_hash: String,
    config_file: String,
    config: String,
}

/// One applied command.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Steps the kernel had done when the command was applied (it acts from step + 1 on).
    pub step: u64,
    pub rpm: f64,
    pub source: Source,
}

/// The record of a clean stop.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct End {
    pub end_step: u64,
    pub time_s: f64,
    pub state_hash: String,
}

#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("{}: {source}", file.display())]
    Io { file: PathBuf, source: std::io::Error },
    #[error("{}:{line}: {message}", file.display())]
    Format { file: PathBuf, line: usize, message: String },
    #[error("{}:1: the embedded configuration is invalid: {source}", file.display())]
    Config { file: PathBuf, source: crate::config::ConfigError },
}

/// Appends commands to a log file.
pub struct LogWriter {
    file: File,
    path: PathBuf,
}

impl LogWriter {
    /// Creates a new log (refuses to overwrite one).
    pub fn create(
        path: &Path,
        config_file: &Path,
        config_text: &str,
        scenario_hash: u64,
    ) -> Result<LogWriter, LogError> {
        let io = |source| LogError::Io { file: path.into(), source };
        let file = OpenOptions::new().write(true).create_new(true).open(path).map_err(io)?;
        let mut w = LogWriter { file, path: path.into() };
        let h = Header {
            format: FORMAT.into(),
            version: VERSION,
            scenario_hash: format!("{scenario_hash:#018x}"),
            config_file: config_file.display().to_string(),
            config: config_text.into(),
        };
        w.line(&serde_json::to_string(&h).expect("serialise"))?;
        Ok(w)
    }

    fn line(&mut self, s: &str) -> Result<(), LogError> {
        let io = |source| LogError::Io { file: self.path.clone(), source };
        self.file.write_all(s.as_bytes()).map_err(io)?;
        self.file.write_all(b"\n").map_err(io)?;
        self.file.sync_data().map_err(io)
    }

    pub fn command(&mut self, e: &Entry) -> Result<(), LogError> {
        self.line(&serde_json::to_string(e).expect("serialise"))
    }

    pub fn end(&mut self, e: &End) -> Result<(), LogError> {
        self.line(&serde_json::to_string(e).expect("serialise"))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// A parsed log.
#[derive(Clone, Debug)]
pub struct CommandLog {
    pub config: BridgeConfig,
    pub config_text: String,
    pub scenario_hash: u64,
    pub commands: Vec<Entry>,
    pub end: Option<End>,
}

/// `bytes` of the log `file` as text, or the line where they stop being UTF-8.
pub fn text_of<'a>(bytes: &'a [u8], file: &Path) -> Result<&'a str, LogError> {
    crate::config::utf8(bytes).map_err(|(line, column, m)| LogError::Format { file: file.into(), line, message: format!("column {column}: {m}") })
}

impl CommandLog {
    pub fn read(path: &Path) -> Result<CommandLog, LogError> {
        let io = |source| LogError::Io { file: path.into(), source };
        if !std::fs::metadata(path).map_err(io)?.is_file() {
            return Err(io(std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a regular file")));
        }
        let bytes = std::fs::read(path).map_err(io)?;
        CommandLog::parse(text_of(&bytes, path)?.lines(), path)
    }

    /// Parses the lines of a log; `path` names it in errors.
    pub fn parse<'a>(lines: impl IntoIterator<Item = &'a str>, path: &Path) -> Result<CommandLog, LogError> {
        let fmt = |line: usize, message: String| LogError::Format { file: path.into(), line, message: crate::config::visible(&message) };
        let mut lines = lines.into_iter();
        let first = lines.next().ok_or_else(|| fmt(1, "empty file".into()))?;
        let h: Header = serde_json::from_str(first).map_err(|e| fmt(1, format!("not a command log header: {e}")))?;
        if h.format != FORMAT {
            return Err(fmt(1, format!("format {:?}, expected {FORMAT:?}", crate::config::visible(&h.format))));
        }
        if h.version != VERSION {
            return Err(fmt(1, format!("version {}, this bridge reads version {VERSION}", h.version)));
        }
        let cfg_name = PathBuf::from(format!("{} (config of {})", crate::config::visible(&h.config_file), path.display()));
        let config = BridgeConfig::parse(&h.config, &cfg_name)
            .map_err(|source| LogError::Config { file: path.into(), source })?;
        let scenario_hash = config.scenario_hash();
        if format!("{scenario_hash:#018x}") != h.scenario_hash {
            return Err(fmt(
                1,
                format!("scenario hash {} does not match its embedded config ({scenario_hash:#018x})", crate::config::visible(&h.scenario_hash)),
            ));
        }
        let mut commands = Vec::new();
        let mut end = None;
        for (k, line) in lines.enumerate() {
            let n = k + 2;
            if line.trim().is_empty() {
                continue;
            }
            if end.is_some() {
                return Err(fmt(n, "record after the end record".into()));
            }
            if line.contains("\"end_step\"") {
                end = Some(serde_json::from_str::<End>(line).map_err(|e| fmt(n, e.to_string()))?);
            } else {
                let e: Entry = serde_json::from_str(line).map_err(|e| fmt(n, e.to_string()))?;
                if commands.last().is_some_and(|p: &Entry| p.step > e.step) {
                    return Err(fmt(n, format!("step {} is before the previous command's", e.step)));
                }
                commands.push(e);
            }
        }
        Ok(CommandLog { config, config_text: h.config, scenario_hash, commands, end })
    }
}

/// Re-runs a logged run: the same engine, the same commands at the same step boundaries.
pub struct Replay {
    pub engine: Engine,
    commands: Vec<Entry>,
    next: usize,
}

impl Replay {
    /// Builds the world (call on a big stack, see [`crate::engine::on_big_stack`]).
    pub fn new(log: &CommandLog) -> Result<Replay, crate::engine::BuildError> {
        Ok(Replay { engine: Engine::new(&log.config)?, commands: log.commands.clone(), next: 0 })
    }

    /// Steps until the kernel has done `step` steps, applying each logged command before the
    /// step it was logged at; `on_step` sees the engine after every step.
    pub fn run_to(&mut self, step: u64, mut on_step: impl FnMut(&mut Engine)) -> Result<(), ReplayError> {
        while self.engine.world.step_count() < step {
            self.apply_due()?;
            self.engine.step().map_err(ReplayError::Step)?;
            on_step(&mut self.engine);
        }
        Ok(())
    }

    fn apply_due(&mut self) -> Result<(), ReplayError> {
        let now = self.engine.world.step_count();
        while let Some(c) = self.commands.get(self.next) {
            if c.step > now {
                break;
            }
            if c.step < now {
                return Err(ReplayError::Missed { step: c.step, now });
            }
            self.engine.set_rpm(c.rpm).map_err(|e| ReplayError::Refused { step: c.step, reason: e.to_string() })?;
            self.next += 1;
        }
        Ok(())
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("kernel: {0}")]
    Step(millstone_kernel::StepError),
    #[error("logged command at step {step} lies before the replay's start (step {now})")]
    Missed { step: u64, now: u64 },
    #[error("logged command at step {step} is refused by the kernel: {reason}")]
    Refused { step: u64, reason: String },
}

/// Parses `0x…` hashes as written in the log and results.
pub fn parse_hash(s: &str) -> Option<u64> {
    u64::from_str_radix(s.strip_prefix("0x")?, 16).ok()
}
