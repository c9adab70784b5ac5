//! The fuzz targets of the bridge's inputs (docs/robustness.md): the configuration TOML, the
//! `--ros-args` command line and its parameters file, the checkpoint and the `--replay` command
//! log. Called by the `cargo fuzz` targets in `fuzz/` and, a few thousand inputs each, by
//! `tests/fuzz.rs`. Each checks: no panic and no hang (the callers catch and time them), a
//! rejection is one line that starts with the input's name and names the place (a line, a key,
//! a rule, a byte range), and what is accepted survives its own writer where there is one.
//!
//! `Ok(true)`: accepted, `Ok(false)`: refused as it should be, `Err`: a property is broken.

use std::path::Path;

use crate::config::BridgeConfig;
use crate::rosargs::RosArgs;

/// A small valid configuration: the seed of the config target, the base of the others.
pub const SEED_CONFIG: &str = "[scenario]\nball_diameter_m = 0.01\nball_count = 8\ncoefficients = \"calibrated\"\nrpm = 900\n\
settle_s = 0.002\n[run]\nduration_s = 0.01\n[dissipation]\nwindow_s = 0.002\nsamples_per_window = 4\n[ros.qos.ball_states]\nreliability = \"reliable\"\n";

/// Checks that `e` is a good rejection of `file`'s content.
pub fn check_rejection(e: &str, file: &str) -> Result<bool, String> {
    if e.contains('\n') || e.contains('\r') {
        return Err(format!("a rejection on more than one line: {e:?}"));
    }
    let Some(rest) = e.strip_prefix(file) else {
        return Err(format!("a rejection that does not start with `{file}`: {e}"));
    };
    let line = rest.strip_prefix(':').is_some_and(|r| r.starts_with(|c: char| c.is_ascii_digit()));
    if !(line || rest.contains(" = ") || rest.contains('`') || rest.contains("byte") || rest.contains(":=") || rest.contains(".ros__parameters") || rest.contains('"')) {
        return Err(format!("a rejection that names no place: {e}"));
    }
    // ` { ` of a struct's debug text; not inside the user's text the message quotes (a YAML key
    // `/mill { ros__parameters`, an argument "{ { ").
    if e.contains("Some(") || e.contains("String(") || e.contains("Double(") || e.contains("Integer(") || unquoted(e).contains(" { ") {
        return Err(format!("Rust debug text in a rejection: {e}"));
    }
    Ok(false)
}

/// `e` without what it quotes: `…` spans and "…" strings (with their `\"` escapes).
fn unquoted(e: &str) -> String {
    let (mut out, mut quote, mut escaped) = (String::new(), None, false);
    for c in e.chars() {
        match quote {
            None if c == '`' || c == '"' => quote = Some(c),
            None => out.push(c),
            Some('"') if escaped => escaped = false,
            Some('"') if c == '\\' => escaped = true,
            Some(q) if c == q => quote = None,
            Some(_) => {}
        }
    }
    out
}

/// The bridge configuration ([`BridgeConfig::parse`]); an accepted one is written back as
/// TOML and read again unchanged.
pub fn bridge_config(data: &[u8]) -> Result<bool, String> {
    let file = "fuzz-input.toml";
    let text = match crate::config::text_of(data, Path::new(file)) {
        Ok(t) => t,
        Err(e) => return check_rejection(&e.to_string(), file),
    };
    match BridgeConfig::parse(text, Path::new(file)) {
        Ok(c) => {
            let written = toml::to_string(&c).map_err(|e| format!("an accepted configuration cannot be written: {e}"))?;
            let again = BridgeConfig::parse(&written, Path::new(file)).map_err(|e| format!("its own TOML is refused: {e}"))?;
            if again != c {
                return Err(format!("written and read back it differs: {written}"));
            }
            Ok(true)
        }
        Err(e) => check_rejection(&e.to_string(), file),
    }
}

/// `--ros-args`: the input's lines are the arguments (one per line, as a shell passes them),
/// parsed ([`RosArgs::parse`]) and applied to the seed configuration; a `--params-file` names
/// a file that does not exist (the parameters file has its own target, [`params_yaml`]).
pub fn ros_args(data: &[u8]) -> Result<bool, String> {
    // The arguments as the programs read them (`rosargs::utf8_args`).
    use std::os::unix::ffi::OsStringExt;
    let args = match crate::rosargs::utf8_args(data.split(|&b| b == b'\n').map(|a| std::ffi::OsString::from_vec(a.to_vec()))) {
        Ok(a) => a,
        Err(e) if e.contains('\n') || e.contains('\r') => return Err(format!("a rejection on more than one line: {e:?}")),
        Err(e) if e.starts_with("argument ") => return Ok(false),
        Err(e) => return Err(format!("a rejection of an argument that names none: {e}")),
    };
    let args: Vec<String> = {
        let mut out = Vec::new();
        let mut it = args.into_iter();
        while let Some(a) = it.next() {
            out.push(a.clone());
            if a == "--params-file" {
                it.next();
                out.push("/nonexistent/millstone-fuzz/params.yaml".into());
            }
        }
        out
    };
    let parsed = RosArgs::parse(&args).map_err(|e| e.to_string()).and_then(|a| {
        let mut c = BridgeConfig::parse(SEED_CONFIG, Path::new("seed.toml")).expect("the seed configuration parses");
        c.apply_ros_args(&a).map(|_| c).map_err(|e| e.to_string())
    });
    match parsed {
        Ok(c) => {
            if crate::config::ros_client_name(&c.ros.namespace).is_none() {
                return Err(format!("accepted a node name that is not a ROS name: {}", c.ros.namespace));
            }
            Ok(true)
        }
        Err(e) => check_ros_args_rejection(&e),
    }
}

/// A `--ros-args` rejection: one line naming the rule (`--ros-args: …`, `-p …`, `-r …`) or the
/// parameters file.
fn check_ros_args_rejection(e: &str) -> Result<bool, String> {
    if e.contains('\n') || e.contains('\r') {
        return Err(format!("a rejection on more than one line: {e:?}"));
    }
    // The parameters file given does not exist: refused naming it, as it should be.
    if e.starts_with("/nonexistent/millstone-fuzz/params.yaml: cannot read: ") {
        return Ok(false);
    }
    let named = ["--ros-args", "-p ", "-r "].iter().any(|p| e.starts_with(p));
    if !named {
        return Err(format!("a rejection that names neither the rule nor the file: {e}"));
    }
    check_rejection(e, "").map(|_| false)
}

/// A ROS 2 parameters file ([`crate::rosargs::params_text`]) for the bridge's node, then
/// applied as `--params-file` would be.
pub fn params_yaml(data: &[u8]) -> Result<bool, String> {
    let file = "fuzz-input.yaml";
    let text = match crate::rosargs::params_file_text(data, Path::new(file)) {
        Ok(t) => t,
        Err(e) => return check_rejection(&e.to_string(), file),
    };
    match crate::rosargs::params_text(text, Path::new(file), "/mill") {
        Ok(params) => {
            for p in &params {
                if !p.origin.starts_with(file) {
                    return Err(format!("a parameter whose origin does not name the file: {}", p.origin));
                }
                let shown = p.value.to_string();
                if shown.contains("Some(") || shown.contains("Array(") || shown.contains("Hash(") {
                    return Err(format!("Rust debug text in a value: {shown}"));
                }
            }
            Ok(true)
        }
        Err(e) => check_rejection(&e.to_string(), file),
    }
}

/// The bridge checkpoint ([`crate::checkpoint::decode`]) into the seed configuration's world:
/// truncated, bit-flipped, of another version, or with a valid checksum over changed values
/// (the first byte of the input picks: odd, the checksum is recomputed). An accepted one is
/// encoded again to the same bytes. Needs a large stack ([`crate::engine::on_big_stack`]).
pub fn bridge_checkpoint(data: &[u8]) -> Result<bool, String> {
    let Some((&mode, rest)) = data.split_first() else { return Ok(false) };
    let mut bytes = rest.to_vec();
    const HEADER: usize = 56;
    if mode & 1 == 1 && bytes.len() >= HEADER + 8 {
        let n = bytes.len() - 8;
        let sum = crate::config::fnv1a(&bytes[HEADER..n]);
        bytes[n..].copy_from_slice(&sum.to_le_bytes());
    }
    // One world for every input (a decode writes every value of its state): building one costs
    // a hundred decodes.
    static ENGINE: std::sync::Mutex<Option<(crate::engine::Engine, u64)>> = std::sync::Mutex::new(None);
    let mut slot = ENGINE.lock().unwrap_or_else(|p| p.into_inner());
    if slot.is_none() {
        let cfg = BridgeConfig::parse(SEED_CONFIG, Path::new("seed.toml")).expect("the seed configuration parses");
        let hash = cfg.scenario_hash();
        let engine = crate::engine::on_big_stack("fuzz-world", move || crate::engine::Engine::new(&cfg).map_err(|e| e.to_string()));
        *slot = Some((engine.map_err(|e| format!("the seed world: {e}"))?, hash));
    }
    let (e, hash) = slot.as_mut().expect("built above");
    let hash = *hash;
    let file = "fuzz-input.ckpt";
    match crate::checkpoint::decode(&bytes, file, &mut e.world, hash) {
        Ok(()) => {
            let again = crate::checkpoint::encode(&mut e.world, hash).map_err(|e| format!("an accepted checkpoint cannot be encoded: {e}"))?;
            if again != bytes {
                return Err("decoded and encoded again it differs".into());
            }
            Ok(true)
        }
        Err(err) => check_rejection(&err.to_string(), file),
    }
}

/// A valid bridge checkpoint of the seed configuration (the checkpoint target's seed). Needs a
/// large stack.
pub fn seed_checkpoint() -> Vec<u8> {
    let cfg = BridgeConfig::parse(SEED_CONFIG, Path::new("seed.toml")).expect("the seed configuration parses");
    let mut e = crate::engine::Engine::new(&cfg).expect("the seed world");
    for _ in 0..200 {
        e.step().expect("a step");
    }
    crate::checkpoint::encode(&mut e.world, cfg.scenario_hash()).expect("encode")
}

/// A valid command log of the seed configuration (the command log target's seed).
pub fn seed_command_log() -> String {
    let header = serde_json::json!({
        "format": crate::cmdlog::FORMAT,
        "version": crate::cmdlog::VERSION,
        "scenario_hash": format!("{:#018x}", BridgeConfig::parse(SEED_CONFIG, Path::new("seed.toml")).unwrap().scenario_hash()),
        "config_file": "seed.toml",
        "config": SEED_CONFIG,
    });
    format!(
        "{header}\n{{\"step\":10,\"rpm\":600.0,\"source\":\"ros_param\"}}\n{{\"step\":25,\"rpm\":1200.0,\"source\":\"shm\"}}\n{{\"end_step\":40,\"time_s\":3.8e-5,\"state_hash\":\"0x0123456789abcdef\"}}\n"
    )
}

/// The `--replay` command log ([`crate::cmdlog::CommandLog::parse`]).
pub fn command_log(data: &[u8]) -> Result<bool, String> {
    let file = "fuzz-input.jsonl";
    let text = match crate::cmdlog::text_of(data, Path::new(file)) {
        Ok(t) => t,
        Err(e) => return check_rejection(&e.to_string(), file),
    };
    match crate::cmdlog::CommandLog::parse(text.lines(), Path::new(file)) {
        Ok(log) => {
            if log.commands.windows(2).any(|w| w[0].step > w[1].step) {
                return Err("accepted commands out of step order".into());
            }
            Ok(true)
        }
        Err(e) => check_rejection(&e.to_string(), file),
    }
}
