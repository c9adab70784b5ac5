//! Shared by the bridge's integration tests: the interop peers' install, private network
//! namespaces for everything that speaks DDS, temporary run directories, and replays.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use millstone_bridge::cmdlog::{CommandLog, Replay};
use millstone_bridge::engine::{Engine, on_big_stack};

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

pub fn interop_dir() -> PathBuf {
    repo().join("tests/interop")
}

/// Installs (once, cached) the Python venv with rclpy / Cyclone DDS / iceoryx2 and `iox2`.
pub fn peers() -> &'static Path {
    static CACHE: OnceLock<PathBuf> = OnceLock::new();
    CACHE.get_or_init(|| {
        let out =
            Command::new("bash").arg(interop_dir().join("setup.sh")).output().expect("run tests/interop/setup.sh");
        assert!(
            out.status.success(),
            "tests/interop/setup.sh failed:\n{}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        PathBuf::from(String::from_utf8(out.stdout).unwrap().trim().lines().last().unwrap())
    })
}

pub fn python() -> PathBuf {
    peers().join("venv/bin/python")
}

pub fn bridge_exe() -> &'static str {
    env!("CARGO_BIN_EXE_millstone-bridge")
}

/// A fresh directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("millstone-it-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A unique iceoryx2 prefix per test and process.
pub fn prefix(name: &str) -> String {
    format!("millstone_test/{name}_{}", std::process::id())
}

/// One live run at a time. The bridge tests share one test binary, whose tests run on two
/// threads; a live run (a bridge in real time with its peers, discovery and pacing on the
/// clock) beside another on the 2 cores slows both past what the tests allow (a peer that
/// matched after the only command). Held for the whole run by [`in_netns`] and [`on_host`].
static LIVE_RUN: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn live_run() -> std::sync::MutexGuard<'static, ()> {
    // A test that panicked while holding it left nothing shared behind: go on.
    LIVE_RUN.lock().unwrap_or_else(|e| e.into_inner())
}

/// Runs a bash script inside a new private network namespace (loopback only), bounded by
/// `timeout_s`, one live run at a time. Returns (success, combined output).
pub fn in_netns(dir: &Path, script: &str, timeout_s: u32) -> (bool, String) {
    let _live = live_run();
    let path = dir.join("netns.sh");
    std::fs::write(&path, format!("set -u\ncd {}\n{script}", dir.display())).unwrap();
    let out = Command::new("timeout")
        .args(["-k", "5", &timeout_s.to_string(), "unshare", "-n", "bash"])
        .arg(interop_dir().join("run_in_netns.sh"))
        .arg("bash")
        .arg(&path)
        .output()
        .expect("unshare (the tests run as root)");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    (out.status.success(), text)
}

/// Runs a bash script on the host (for iceoryx2-only tests: no DDS participant), bounded, one
/// live run at a time.
pub fn on_host(dir: &Path, script: &str, timeout_s: u32) -> (bool, String) {
    let _live = live_run();
    let path = dir.join("host.sh");
    std::fs::write(&path, format!("set -u\ncd {}\n{script}", dir.display())).unwrap();
    let out = Command::new("timeout").args(["-k", "5", &timeout_s.to_string(), "bash"]).arg(&path).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    (out.status.success(), text)
}

pub fn read_json(p: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&t).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Replays a command log, calling `at(step, engine)` after each step in `steps` (sorted,
/// deduplicated here), and returns the final state hash at the log's end step.
pub fn replay_at(
    log: &Path,
    mut steps: Vec<u64>,
    at: impl FnMut(u64, &mut Engine) + Send + 'static,
) -> (CommandLog, u64) {
    let log = CommandLog::read(log).unwrap();
    steps.sort_unstable();
    steps.dedup();
    let end = log.end.as_ref().expect("the bridge stopped cleanly: the log has an end record").end_step;
    assert!(steps.last().is_none_or(|&s| s <= end), "a message from after the end step");
    let l2 = log.clone();
    let hash = on_big_stack("replay", move || {
        let mut at = at;
        let mut r = Replay::new(&l2).unwrap();
        let mut k = 0;
        r.run_to(end, |e| {
            let s = e.world.step_count();
            while k < steps.len() && steps[k] == s {
                at(s, e);
                k += 1;
            }
        })
        .unwrap();
        assert_eq!(k, steps.len(), "replay did not reach every requested step");
        r.engine.world.state_hash()
    });
    (log, hash)
}

/// The step a simulated-time stamp (ns) belongs to: the step whose time rounds to it.
pub fn step_of_stamp(stamp_ns: u64, dt: f64) -> u64 {
    let s = (stamp_ns as f64 * 1e-9 / dt).round() as u64;
    assert_eq!(
        millstone_msgs::ros::sim_time(s as f64 * dt).to_nanos() as u64,
        stamp_ns,
        "stamp {stamp_ns} is not a step time"
    );
    s
}

/// The closed-loop script: the bridge on `bridge.toml` (out/, stderr to bridge.err) and beside
/// it the shell lines `controllers`, which start the controller(s) and leave the last one's pid
/// in `C`; that one is stopped when the bridge ends; exit codes in bridge.rc and controller.rc.
pub fn with_bridge(controllers: &str) -> String {
    format!(
        r#"
{bridge} bridge.toml --out out --status-every 0 2> bridge.err &
B=$!
{controllers}
wait $B; echo $? > bridge.rc
kill -TERM $C; wait $C; echo $? > controller.rc
"#,
        bridge = bridge_exe()
    )
}

/// [`with_bridge`] with one `millstone-controller --target-power W` (controller.jsonl, controller.err).
/// The bridge.toml of the closed-loop tests: the paper's reference charge (24 balls of 10 mm,
/// 10 % fill, calibrated) from `rpm` after `settle_s` of settling, for `duration_s`, the
/// dissipated power on ROS at 20 Hz over 0.25 s windows (5 samples each), no shared memory.
pub fn reference_charge_config(rpm: f64, settle_s: f64, duration_s: f64) -> String {
    format!(
        r#"{}[run]
duration_s = {duration_s}
[ros.rates_hz]
dissipation = 20
[dissipation]
window_s = 0.25
samples_per_window = 5
[shm]
enabled = false
"#,
        reference_charge_scenario(rpm, settle_s)
    )
}

/// The `[scenario]` table of the paper's reference charge (24 balls of 10 mm, 10 % fill,
/// calibrated) at `rpm` after `settle_s` of settling.
pub fn reference_charge_scenario(rpm: f64, settle_s: f64) -> String {
    format!(
        r#"
[scenario]
ball_diameter_m = 0.010
fill_ratio = 0.10
coefficients = "calibrated"
rpm = {rpm}
settle_s = {settle_s}
"#
    )
}

pub fn closed_loop_script(controller_exe: &str, target_w: f64) -> String {
    with_bridge(&format!("{controller_exe} --target-power {target_w} > controller.jsonl 2> controller.err &\nC=$!"))
}
