//! The kernel on a Cortex-M4F, emulated: the firmware `kernel/embedded` steps the reference charge
//! under QEMU's `mps2-an386` board, this test steps the same scenario (the same source file) on
//! the host, built as the workspace builds the kernel, and the two must agree bit for bit: the
//! state hash and the trajectory hash (of the state after every step) at every checkpoint, and
//! the ledger's residual and channels at the end.
//!
//! The test installs what it needs when missing (`kernel/embedded/install.sh`: the Rust target
//! and the Debian package qemu-system-arm), builds the firmware with its own workspace and
//! profile, and gives QEMU [`QEMU_TIMEOUT`] to finish.

// The firmware's figures of memory and its output line are not used here.
#[allow(dead_code)]
#[path = "../../kernel/embedded/src/scenario.rs"]
mod scenario;

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use scenario::{Checkpoint, Outcome, ReferenceWorld};

/// The emulated run takes 17 s on the machine of docs/embedded.md when it is quiet and 150 s
/// at load 18 (2 cores); this bounds it.
const QEMU_TIMEOUT: Duration = Duration::from_secs(900);

fn embedded_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join("kernel/embedded")
}

/// The scenario on the host, on the SIMD path MILLSTONE_SIMD names (the CPU's best when unset):
/// its checkpoints and outcome.
fn host_run() -> (Vec<Checkpoint>, Outcome) {
    let forced = std::env::var(millstone_kernel::simd::ENV).ok();
    millstone_kernel::simd::select_from_env_value(forced.as_deref()).expect("MILLSTONE_SIMD");
    let (cfg, laws) = scenario::config().unwrap();
    let mut w = Box::new(ReferenceWorld::new(cfg, laws).unwrap());
    scenario::fill(&mut w).unwrap();
    let mut checkpoints = Vec::new();
    let outcome = scenario::settle_and_drive(&mut w, |c| checkpoints.push(c)).unwrap();
    (checkpoints, outcome)
}

/// A command without the outer cargo's environment (its RUSTFLAGS, target directory and
/// package variables are the host build's, not the firmware's).
fn clean(mut c: Command) -> Command {
    for (key, _) in std::env::vars_os() {
        let k = key.to_string_lossy();
        if (k.starts_with("CARGO_") && k != "CARGO_HOME") || k.starts_with("RUSTFLAGS") || k == "RUSTDOCFLAGS" || k == "RUSTC_WRAPPER" {
            c.env_remove(&key);
        }
    }
    c
}

/// Installs the target and QEMU if either is missing, then builds the firmware; its path.
fn build_firmware() -> PathBuf {
    let dir = embedded_dir();
    let out = Command::new("bash").arg(dir.join("install.sh")).output().expect("run kernel/embedded/install.sh");
    assert!(
        out.status.success(),
        "kernel/embedded/install.sh failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut build = clean(Command::new(cargo));
    // From its own directory, so that its .cargo/config.toml (target, linker script) applies.
    build.current_dir(&dir).args(["build", "--release", "--locked"]);
    let out = build.output().expect("run cargo build for kernel/embedded");
    assert!(out.status.success(), "building kernel/embedded failed:\n{}", String::from_utf8_lossy(&out.stderr));
    dir.join("target/thumbv7em-none-eabihf/release/millstone-embedded")
}

/// Runs the firmware under QEMU (the runner of kernel/embedded/.cargo/config.toml), bounded by
/// [`QEMU_TIMEOUT`]; its semihosting output.
fn run_on_qemu(firmware: &Path) -> String {
    let mut child = Command::new("qemu-system-arm")
        .args(["-machine", "mps2-an386", "-cpu", "cortex-m4", "-display", "none", "-monitor", "none", "-serial", "none"])
        .args(["-semihosting-config", "enable=on,target=native", "-kernel"])
        .arg(firmware)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start qemu-system-arm");
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        stdout.read_to_string(&mut s).map(|_| s)
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for qemu") {
            break status;
        }
        if start.elapsed() > QEMU_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            let partial = reader.join().unwrap().unwrap_or_default();
            panic!("the firmware did not finish within {QEMU_TIMEOUT:?} under QEMU; its output so far:\n{partial}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let output = reader.join().unwrap().expect("read qemu's output");
    let mut stderr = String::new();
    child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
    println!("firmware output ({:.1} s under QEMU):\n{output}", start.elapsed().as_secs_f64());
    assert!(status.success(), "the firmware failed ({status}):\n{output}\n{stderr}");
    output
}

/// The `key=value` fields of the output's lines that start with `tag`.
fn fields<'a>(output: &'a str, tag: &str) -> Vec<BTreeMap<&'a str, &'a str>> {
    output
        .lines()
        .filter_map(|l| l.strip_prefix(tag)?.strip_prefix(' '))
        .map(|rest| rest.split_whitespace().filter_map(|kv| kv.split_once('=')).collect())
        .collect()
}

fn hex(s: &str) -> u64 {
    u64::from_str_radix(s.trim_start_matches("0x"), 16).unwrap_or_else(|_| panic!("not a hex number: {s}"))
}

#[test]
fn cortex_m4f_steps_the_same_bits_as_the_host() {
    let (host_checkpoints, host) = host_run();
    // The comparison means something only if the run exercises the contact laws and the jar.
    assert!(host.collisions_ball_ball > 0 && host.collisions_ball_wall > 0, "{host:?}");
    assert!(host.jar_work_j > 0.0 && host.sliding_j > 0.0 && host.rolling_j > 0.0, "{host:?}");
    assert!(host.tangential_damping_j > 0.0 && host.normal_damping_j > 0.0, "{host:?}");

    let output = run_on_qemu(&build_firmware());

    let target_checkpoints: Vec<Checkpoint> = fields(&output, "checkpoint")
        .iter()
        .map(|f| Checkpoint {
            step: f["step"].parse().unwrap(),
            state_hash: hex(f["state_hash"]),
            trajectory_hash: hex(f["trajectory_hash"]),
        })
        .collect();
    let mut since = 0;
    for (h, t) in host_checkpoints.iter().zip(&target_checkpoints) {
        assert_eq!(
            h,
            t,
            "checkpoint at step {}: host state {:#018x} trajectory {:#018x}, Cortex-M4F state {:#018x} trajectory {:#018x} (step {}): the runs part after step {since}",
            h.step,
            h.state_hash,
            h.trajectory_hash,
            t.state_hash,
            t.trajectory_hash,
            t.step
        );
        since = h.step;
    }
    assert_eq!(host_checkpoints.len(), target_checkpoints.len(), "checkpoints");

    let outcomes = fields(&output, "outcome");
    assert_eq!(outcomes.len(), 1, "one outcome line:\n{output}");
    let t = &outcomes[0];
    assert_eq!(t["steps"].parse::<u64>().unwrap(), host.steps);
    assert_eq!(hex(t["state_hash"]), host.state_hash, "state hash: Cortex-M4F {}, host {:#018x}", t["state_hash"], host.state_hash);
    assert_eq!(hex(t["trajectory_hash"]), host.trajectory_hash, "trajectory hash");
    for (key, v) in host.energies() {
        let bits = hex(t[format!("{key}_bits").as_str()]);
        assert_eq!(bits, v.to_bits(), "{key}: Cortex-M4F {:e}, host {v:e}", f64::from_bits(bits));
    }
    assert_eq!(t["collisions_ball_ball"].parse::<u64>().unwrap(), host.collisions_ball_ball);
    assert_eq!(t["collisions_ball_wall"].parse::<u64>().unwrap(), host.collisions_ball_wall);
}
