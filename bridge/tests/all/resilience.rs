//! Resilience (issue 4, requirement 10): peers may come, go or crash without stopping the
//! kernel, and SIGTERM / SIGINT end the bridge with its results and a checkpoint, exit 0.
//!
//! One private network namespace, two bridge runs of the reference charge one after the other
//! (free-running, so the kernel never waits on wall time). In each run a first
//! `millstone-controller` (scheduled profile) gets at least one command applied and is then
//! `kill -9`ed; a DDS subscriber of several topics (rclpy / Fast DDS in the first run, Cyclone
//! DDS in the second) is `kill -9`ed while messages are flowing; a second controller then
//! sends a different rpm, which must be applied; finally the bridge gets SIGTERM (first run)
//! or SIGINT (second run).
//!
//! Everything is judged from what the bridge writes: its exit code, its status lines (whose
//! byte offsets in stderr are compared with the stderr size the script recorded right after
//! each kill, so "after the kill" needs no clock), `commands.log`, `results.json` and
//! `checkpoint.bin` (restored into a fresh world, and the log replayed, both must give the
//! logged final state hash). No wall-clock speed is asserted.

use crate::common;

use std::path::{Path, PathBuf};

use common::*;
use millstone_bridge::cmdlog::{CommandLog, Source};
use millstone_bridge::engine::{Engine, on_big_stack};

const DT: f64 = 9.5e-7;
const DURATION_S: f64 = 60.0;
/// The first controller's profile: 700, 705, … rpm every 0.05 s of simulated time up to 3 s,
/// so that it is still sending when it is killed.
fn profile1() -> Vec<(f64, f64)> {
    (0..60).map(|i| (i as f64 * 0.05, 700.0 + 5.0 * i as f64)).collect()
}
/// The second controller's one command.
const RPM2: f64 = 1100.0;

/// A ROS 2 node (rclpy, Fast DDS) that subscribes to five topics and prints a line per message.
const RCLPY_SUB: &str = r#"
import sys, rclpy
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from geometry_msgs.msg import PoseStamped
from visualization_msgs.msg import MarkerArray
from millstone_msgs.msg import BallStates, Dissipation
from rclpy.qos import qos_profile_sensor_data
rclpy.init()
n = Node("resilience_listener")
def cb(name):
    return lambda m: print(name, flush=True)
for ty, t in [(Clock, "/clock"), (PoseStamped, "/mill/jar_pose"), (MarkerArray, "/mill/balls"),
              (BallStates, "/mill/ball_states"), (Dissipation, "/mill/dissipation")]:
    n.create_subscription(ty, t, cb(t), qos_profile_sensor_data if ty is BallStates else 10)
rclpy.spin(n)
"#;

/// A plain DDS reader set (Cyclone DDS, the types of tests/interop/cyclone_peer.py).
const CYCLONE_SUB: &str = r#"
import sys, time
sys.path.insert(0, sys.argv[1])
from cyclone_peer import PoseStamped, MarkerArray, Dissipation
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
dp = DomainParticipant(0)
q = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)), Policy.History.KeepLast(10),
        Policy.DataRepresentation(use_cdrv0_representation=True))
rs = [(t, DataReader(dp, Topic(dp, "rt" + t, ty), qos=q))
      for ty, t in [(PoseStamped, "/mill/jar_pose"), (MarkerArray, "/mill/balls"), (Dissipation, "/mill/dissipation")]]
while True:
    for t, r in rs:
        for _ in r.take(N=100):
            print(t, flush=True)
    time.sleep(0.01)
"#;

fn config(prefix: &str) -> String {
    format!(
        r#"{}[run]
duration_s = {DURATION_S}
[shm]
service_prefix = "{prefix}"
"#,
        reference_charge_scenario(600.0, 0.05)
    )
}

fn profile(steps: &[(f64, f64)]) -> String {
    steps.iter().map(|(t, rpm)| format!("[[step]]\nat_s = {t:?}\nrpm = {rpm:?}\n")).collect()
}

/// The shell of one run in directory `run`: bridge, crashes, second controller, `signal`.
fn run_script(run: &str, config: &str, subscriber: &str, signal: &str) -> String {
    format!(
        r#"
mkdir -p {run}; cd {run}
size() {{ stat -c %s bridge.err; }}
wait_for() {{  # FILE PATTERN N SECONDS: until FILE has N lines with PATTERN
    for _ in $(seq 1 $(( $4 * 10 ))); do [ "$(grep -c -- "$2" "$1" 2>/dev/null)" -ge "$3" ] && return 0; sleep 0.1; done
    echo "timeout waiting for $3 lines with $2 in $1" >> events; return 1
}}
wait_lines() {{  # FILE N SECONDS
    for _ in $(seq 1 $(( $3 * 10 ))); do [ "$(wc -l < "$1" 2>/dev/null || echo 0)" -ge "$2" ] && return 0; sleep 0.1; done
    echo "timeout waiting for $2 lines in $1" >> events; return 1
}}
: > events
{bridge} ../{config} --out out --status-every 0.2 2> bridge.err &
B=$!
{subscriber} > sub.out 2> sub.err &
S=$!
{ctl} --profile ../profile1.toml > ctl1.out 2> ctl1.err &
C=$!
# Killed mid-profile, once it got 3 commands applied and the kernel has reported a step.
wait_for out/commands.log ros_topic 3 40 && wait_for bridge.err 'bridge: step' 1 20
kill -9 $C; wait $C 2>/dev/null
echo "ctl1_killed $(size)" >> events
sleep 1
wait_lines sub.out 30 40
kill -9 $S; wait $S 2>/dev/null
echo "sub_killed $(size)" >> events
sleep 1
{ctl} --profile ../profile2.toml > ctl2.out 2> ctl2.err &
C=$!
wait_for out/commands.log '"rpm":{RPM2:?}' 1 40
echo "ctl2_applied $(size)" >> events
kill -TERM $C; wait $C; echo $? > ctl2.rc
sleep 1
kill -{signal} $B; wait $B; echo $? > bridge.rc
cd ..
"#,
        bridge = bridge_exe(),
        ctl = env!("CARGO_BIN_EXE_millstone-controller"),
    )
}

/// Status lines of the bridge's stderr: (byte offset of the line, step).
fn status_lines(err: &str) -> Vec<(usize, u64)> {
    let mut at = 0;
    let mut v = Vec::new();
    for line in err.split_inclusive('\n') {
        if let Some(rest) = line.strip_prefix("millstone-bridge: step ")
            && let Some(step) = rest.split(' ').next().and_then(|s| s.parse().ok())
        {
            v.push((at, step));
        }
        at += line.len();
    }
    v
}

/// Checks one run's files; `what` names the run in messages.
fn check_run(dir: &Path, what: &str, out: &str) -> PathBuf {
    let file = |n: &str| std::fs::read_to_string(dir.join(n)).unwrap_or_default();
    let show = || {
        format!(
            "{what}\n{out}\n--- events:\n{}--- bridge:\n{}--- ctl1:\n{}--- ctl2:\n{}--- sub:\n{}",
            file("events"),
            file("bridge.err"),
            file("ctl1.err"),
            file("ctl2.err"),
            file("sub.err")
        )
    };
    assert_eq!(file("bridge.rc").trim(), "0", "the bridge exits 0 on the signal\n{}", show());
    assert_eq!(file("ctl2.rc").trim(), "0", "the second controller exits 0 on SIGTERM\n{}", show());

    // The script's record of each kill: the size of the bridge's stderr right after it.
    let events = file("events");
    let offset = |name: &str| -> usize {
        events
            .lines()
            .find_map(|l| l.strip_prefix(name).and_then(|r| r.trim().parse().ok()))
            .unwrap_or_else(|| panic!("no event {name}\n{}", show()))
    };
    assert!(!events.contains("timeout"), "{}", show());
    let (k1, k2, applied2) = (offset("ctl1_killed"), offset("sub_killed"), offset("ctl2_applied"));

    // The subscriber was killed mid-stream: it had received messages of several topics.
    let sub = file("sub.out");
    let topics: std::collections::BTreeSet<&str> = sub.lines().collect();
    assert!(sub.lines().count() >= 30 && topics.len() >= 3, "subscriber got {topics:?}\n{}", show());

    // The kernel kept stepping after each kill: status lines written after it, with steps
    // increasing past the last one written before it.
    let status = status_lines(&file("bridge.err"));
    let step_before = |k: usize| status.iter().filter(|(o, _)| *o < k).map(|s| s.1).max().unwrap_or(0);
    for (name, from, to) in [("controller", k1, k2), ("subscriber", k2, applied2)] {
        let after: Vec<u64> = status.iter().filter(|(o, _)| *o >= from && *o < to).map(|s| s.1).collect();
        assert!(after.len() >= 2, "{what}: fewer than 2 status lines after the {name} was killed\n{}", show());
        assert!(
            after[0] > step_before(from) && after.windows(2).all(|w| w[1] > w[0]),
            "{what}: the kernel did not keep stepping after the {name} was killed: {} then {after:?}\n{}",
            step_before(from),
            show()
        );
    }

    // commands.log: the first controller's commands, all before its kill; then the second
    // controller's, after both kills.
    let log_path = dir.join("out/commands.log");
    let log = CommandLog::read(&log_path).unwrap();
    let (last, first) = log.commands.split_last().unwrap_or_else(|| panic!("no commands\n{}", show()));
    assert_eq!((last.rpm, last.source), (RPM2, Source::RosTopic), "{:?}\n{}", log.commands, show());
    assert!(!first.is_empty(), "the first controller's command was applied: {:?}\n{}", log.commands, show());
    // (A command in flight at the kill may land at the next tick: allow one status period.)
    let after_k1 = status.iter().filter(|(o, _)| *o >= k1).nth(1).unwrap().1;
    let p1 = profile1();
    assert!(first.len() >= 3 && first.len() < p1.len(), "{what}: killed mid-profile: {first:?}\n{}", show());
    for (c, p) in first.iter().zip(&p1) {
        assert_eq!((c.rpm, c.source), (p.1, Source::RosTopic), "{c:?} is not the first controller's");
        assert!(c.step <= after_k1, "{what}: {c:?} applied after the first controller was killed");
    }
    assert!(
        last.step > step_before(k2) && last.step > first.last().unwrap().step,
        "{what}: the second controller's command (step {}) is not later than the kills (step {})\n{}",
        last.step,
        step_before(k2),
        show()
    );

    // results.json, the log's end record and the checkpoint were written at the stop.
    let r = read_json(&dir.join("out/results.json"));
    let end = log.end.clone().unwrap_or_else(|| panic!("no end record\n{}", show()));
    let end_step = r["steps"].as_u64().unwrap();
    assert_eq!(end_step, end.end_step);
    assert_eq!(r["state_hash"], end.state_hash.as_str());
    assert!(end_step > status.last().unwrap().1, "the end step is after the last status line");
    assert!(end_step < (DURATION_S / DT).round() as u64, "{what}: the signal, not the duration, stopped the run");
    assert_eq!(r["rpm_setpoint"], RPM2);
    assert_eq!(r["commands"]["applied"], log.commands.len() as u64);
    assert_eq!(r["commands"]["refused"], 0);
    assert!(r["failure"].is_null() && r["checkpoint_error"].is_null(), "{r:#}");
    let ckpt = dir.join("out/checkpoint.bin");
    assert_eq!(r["checkpoint"], "out/checkpoint.bin", "{r:#}");
    let stopped = format!("millstone-bridge: stopped at step {end_step} ");
    assert!(file("bridge.err").contains(&stopped), "{}", show());

    // The checkpoint restores into a fresh world with the logged final state.
    let (cfg, hash) = (log.config.clone(), log.scenario_hash);
    let c2 = ckpt.clone();
    let (steps, restored) = on_big_stack("restore", move || {
        let mut e = Engine::new(&cfg).unwrap();
        millstone_bridge::checkpoint::load(&c2, &mut e.world, hash).unwrap();
        (e.world.step_count(), e.world.state_hash())
    });
    assert_eq!(steps, end_step);
    assert_eq!(format!("{restored:#018x}"), end.state_hash, "{what}: checkpoint state");
    log_path
}

#[test]
fn crashed_peers_do_not_stop_the_kernel_and_sigterm_or_sigint_write_results_and_checkpoint() {
    let dir = scratch("resilience");
    std::fs::write(dir.join("term.toml"), config(&prefix("resilience_term"))).unwrap();
    std::fs::write(dir.join("int.toml"), config(&prefix("resilience_int"))).unwrap();
    std::fs::write(dir.join("profile1.toml"), profile(&profile1())).unwrap();
    std::fs::write(dir.join("profile2.toml"), profile(&[(0.0, RPM2)])).unwrap();
    std::fs::write(dir.join("rclpy_sub.py"), RCLPY_SUB).unwrap();
    std::fs::write(dir.join("cyclone_sub.py"), CYCLONE_SUB).unwrap();
    let py = python();
    let rclpy = format!("{} {}/rclpy_sub.py", py.display(), dir.display());
    let cyclone = format!("{} {}/cyclone_sub.py {}", py.display(), dir.display(), interop_dir().display());
    let script = format!(
        "source {}\n{}\n{}",
        peers().join("env.sh").display(),
        run_script("term", "term.toml", &rclpy, "TERM"),
        run_script("int", "int.toml", &cyclone, "INT"),
    );
    let (ok, out) = in_netns(&dir, &script, 150);
    assert!(ok, "{out}");
    let logs = [
        check_run(&dir.join("term"), "SIGTERM run (rclpy subscriber)", &out),
        check_run(&dir.join("int"), "SIGINT run (Cyclone DDS subscriber)", &out),
    ];
    // The command logs replay bit for bit to the final state (both at once: two cores).
    let replays: Vec<_> =
        logs.into_iter().map(|l| std::thread::spawn(move || (replay_at(&l, vec![], |_, _| {}), l))).collect();
    for h in replays {
        let ((log, hash), l) = h.join().unwrap();
        assert_eq!(format!("{hash:#018x}"), log.end.unwrap().state_hash, "{}: replay", l.display());
    }
}
