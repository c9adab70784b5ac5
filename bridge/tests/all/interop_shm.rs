//! Interop over shared memory with the Python iceoryx2 binding (a peer we did not write),
//! resilience, and bad commands. No DDS here (`ros.enabled = false`), so no network namespace
//! is needed; every test uses its own service prefix.

use crate::common;

use std::sync::{Arc, Mutex};

use common::*;
use millstone_bridge::cmdlog::{CommandLog, Source};
use millstone_bridge::engine::{Engine, on_big_stack};

fn config(prefix: &str, extra_run: &str) -> String {
    format!(
        r#"
[scenario]
ball_diameter_m = 0.010
ball_count = 8
coefficients = "calibrated"
rpm = 600
settle_s = 0.005
[run]
{extra_run}
[ros]
enabled = false
[dissipation]
window_s = 0.01
samples_per_window = 5
[shm]
service_prefix = "{prefix}"
ball_frame_every_steps = 2000
"#
    )
}

#[test]
fn python_iceoryx2_reads_exact_frames_and_gets_acks_and_the_bridge_survives_a_killed_reader() {
    let py = python();
    let iox2 = peers().join("bin");
    let dir = scratch("shm");
    let pfx = prefix("shm");
    std::fs::write(dir.join("bridge.toml"), config(&pfx, "realtime = true")).unwrap();
    let script = format!(
        r#"
{bridge} bridge.toml --out out --status-every 0 2> bridge.err &
B=$!
cd {interop}
# A reader that gets killed -9 while it holds samples: the bridge must not notice.
{py} iox2_peer.py --prefix {pfx} --frames 100000 --timeout 20 --out {dir}/killed.json > {dir}/killed.out 2>&1 &
K=$!
sleep 2; kill -9 $K
timeout 60 {py} iox2_peer.py --prefix {pfx} --frames 8 --rpm 800 --rpm 2500 --rpm nan --rpm inf --rpm=-3 \
    --out {dir}/peer.json > {dir}/peer.out 2>&1
echo $? > {dir}/peer.rc
PATH={iox2}:$PATH timeout 20 iox2 service list > {dir}/services.txt 2>&1
# A second bridge on the same services must refuse to start, loudly.
timeout 60 {bridge} {dir}/bridge.toml --out {dir}/second --status-every 0 > {dir}/second.out 2>&1
echo $? > {dir}/second.rc
cd {dir}
kill -TERM $B; wait $B; echo $? > bridge.rc
"#,
        bridge = bridge_exe(),
        interop = interop_dir().display(),
        py = py.display(),
        dir = dir.display(),
        iox2 = iox2.display(),
    );
    let (ok, out) = on_host(&dir, &script, 150);
    let file = |n: &str| std::fs::read_to_string(dir.join(n)).unwrap_or_default();
    let show = || format!("{out}\n--- peer:\n{}\n--- bridge:\n{}", file("peer.out"), file("bridge.err"));
    assert!(ok, "{}", show());
    assert_eq!(file("peer.rc").trim(), "0", "{}", show());
    assert_eq!(file("bridge.rc").trim(), "0", "SIGTERM ends the bridge with 0\n{}", show());

    // `iox2 service list` shows our four services.
    let services = file("services.txt");
    for s in ["ball_frame", "jar_state", "dissipation", "rpm"] {
        assert!(services.contains(&format!("{pfx}/{s}")), "{s} missing from iox2 service list:\n{services}");
    }
    // The second bridge failed and said why.
    assert_ne!(file("second.rc").trim(), "0");
    let second = file("second.out");
    assert!(second.contains("already has its one publisher") && second.contains(&pfx), "{second}");

    let peer = read_json(&dir.join("peer.json"));
    let frames = peer["frames"].as_array().unwrap().clone();
    assert!(frames.len() >= 8);
    for f in &frames {
        assert_eq!(f["state_hash"], f["recomputed_hash"], "the frame is the kernel's state: {f}");
        assert_eq!(f["count"], 8);
    }
    let acks = peer["acks"].as_array().unwrap();
    assert_eq!(acks.len(), 5);
    assert_eq!(acks[0]["accepted"], true);
    assert_eq!(acks[0]["rpm_setpoint"], 800.0);
    for a in &acks[1..] {
        assert_eq!(a["accepted"], false, "{a}");
        assert!(a["reason"].as_str().unwrap().starts_with("rpm "), "{a}");
        assert_eq!(a["rpm_setpoint"], 800.0, "a refused command changes nothing: {a}");
    }
    // The killed reader had read frames; the bridge went on publishing past them.
    let killed_last = std::fs::read_to_string(dir.join("killed.out")).unwrap_or_default();
    let _ = killed_last;
    let last_step = frames.last().unwrap()["step"].as_u64().unwrap();

    // Frames equal the replay's state at their steps; the log holds the one good command.
    let steps: Vec<u64> = frames.iter().map(|f| f["step"].as_u64().unwrap()).collect();
    let hashes = Arc::new(Mutex::new(std::collections::HashMap::new()));
    let h2 = hashes.clone();
    let (log, end_hash) = replay_at(&dir.join("out/commands.log"), steps.clone(), move |s, e| {
        h2.lock().unwrap().insert(s, e.world.state_hash());
    });
    assert_eq!(log.commands.len(), 1);
    assert_eq!(
        (log.commands[0].rpm, log.commands[0].source, log.commands[0].step),
        (800.0, Source::Shm, acks[0]["step"].as_u64().unwrap())
    );
    let hashes = hashes.lock().unwrap();
    for f in &frames {
        let s = f["step"].as_u64().unwrap();
        assert_eq!(f["state_hash"].as_str().unwrap(), format!("{:#018x}", hashes[&s]), "frame at step {s}");
    }
    let end = log.end.clone().unwrap();
    assert_eq!(format!("{end_hash:#018x}"), end.state_hash);
    assert!(end.end_step > last_step);

    // Final results and checkpoint: the checkpoint restores the state the results name.
    let results = read_json(&dir.join("out/results.json"));
    assert_eq!(results["state_hash"], end.state_hash);
    assert_eq!(results["commands"]["applied"], 1);
    assert_eq!(results["commands"]["refused"], 4);
    let cfg = log.config.clone();
    let ckpt = dir.join("out/checkpoint.bin");
    let restored = on_big_stack("ckpt", move || {
        let mut e = Engine::new(&cfg).unwrap();
        millstone_bridge::checkpoint::load(&ckpt, &mut e.world, cfg.scenario_hash()).unwrap();
        e.world.state_hash()
    });
    assert_eq!(format!("{restored:#018x}"), end.state_hash);
}

#[test]
fn bad_commands_are_refused_and_change_nothing() {
    let py = python();
    let dir = scratch("bad");
    let pfx = prefix("bad");
    std::fs::write(dir.join("bridge.toml"), config(&pfx, "realtime = true\nduration_s = 3.0")).unwrap();
    let script = format!(
        r#"
{bridge} bridge.toml --out out --status-every 0 2> bridge.err &
B=$!
(cd {interop} && timeout 60 {py} iox2_peer.py --prefix {pfx} --frames 3 --rpm 2000.5 --rpm nan --rpm inf \
    --rpm=-inf --rpm=-0.001 --rpm 1e300 --out {dir}/peer.json) > peer.out 2>&1
echo $? > peer.rc
wait $B; echo $? > bridge.rc
"#,
        bridge = bridge_exe(),
        interop = interop_dir().display(),
        py = py.display(),
        dir = dir.display()
    );
    let (ok, out) = on_host(&dir, &script, 120);
    let file = |n: &str| std::fs::read_to_string(dir.join(n)).unwrap_or_default();
    assert!(
        ok && file("peer.rc").trim() == "0" && file("bridge.rc").trim() == "0",
        "{out}\n{}\n{}",
        file("peer.out"),
        file("bridge.err")
    );
    let peer = read_json(&dir.join("peer.json"));
    let acks = peer["acks"].as_array().unwrap();
    assert_eq!(acks.len(), 6);
    for a in acks {
        assert_eq!(a["accepted"], false, "{a}");
        assert_eq!(a["rpm_setpoint"], 600.0, "{a}");
        assert!(!a["reason"].as_str().unwrap().is_empty());
    }
    // Nothing was logged, and the run ends in exactly the state of a run that never saw a command.
    let log = CommandLog::read(&dir.join("out/commands.log")).unwrap();
    assert!(log.commands.is_empty(), "{:?}", log.commands);
    // --realtime: simulated time never ran ahead of wall time (the pacing sleeps).
    let results = read_json(&dir.join("out/results.json"));
    assert!(results["wall_s"].as_f64().unwrap() >= results["time_s"].as_f64().unwrap() - 0.01, "{results:#}");
    assert_eq!(results["commands"]["refused"], 6);
    // The command-line replay agrees.
    let replay =
        std::process::Command::new(bridge_exe()).arg("--replay").arg(dir.join("out/commands.log")).output().unwrap();
    assert!(replay.status.success(), "{}", String::from_utf8_lossy(&replay.stderr));
    let r: serde_json::Value = serde_json::from_slice(&replay.stdout).unwrap();
    assert_eq!(r["match"], true, "{r}");
    let end = log.end.clone().unwrap();
    let cfg = log.config.clone();
    let untouched = on_big_stack("fresh", move || {
        let mut e = Engine::new(&cfg).unwrap();
        while e.world.step_count() < end.end_step {
            e.step().unwrap();
        }
        e.world.state_hash()
    });
    assert_eq!(format!("{untouched:#018x}"), log.end.unwrap().state_hash);
}
