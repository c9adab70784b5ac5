//! The launch files in launch_configs/, and `millstone-launch` starting bridge and controller
//! (in a private network namespace) and stopping both on Ctrl-C.

use crate::common;

use common::*;
use millstone_bridge::cmdlog::{CommandLog, Source};

#[test]
fn launch_configs_are_valid() {
    let lc = repo().join("launch_configs");
    let (cfg, _) = millstone_bridge::config::BridgeConfig::load(&lc.join("bridge.toml")).unwrap();
    assert_eq!(cfg.ros.namespace, "/mill");
    let l = millstone_bridge::launch::LaunchFile::load(&lc.join("closed_loop.toml")).unwrap();
    let names: Vec<&str> = l.process.iter().map(|p| p.command[0].as_str()).collect();
    assert_eq!(names, ["millstone-bridge", "millstone-controller"]);
    assert_eq!(l.process[0].command[1], "launch_configs/bridge.toml");
    millstone_bridge::controller::Profile::load(&lc.join("rpm_profile.toml")).unwrap();
    // The ROS 2 launch file is well-formed XML and starts the same two programs.
    let xml = lc.join("closed_loop.launch.xml");
    let out = std::process::Command::new("python3")
        .args(["-c", "import sys, xml.dom.minidom as m; d = m.parse(sys.argv[1]); print(' '.join(e.getAttribute('cmd').split()[0] for e in d.getElementsByTagName('executable')))"])
        .arg(&xml)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), "millstone-bridge millstone-controller");
}

#[test]
fn launch_runs_bridge_and_profile_controller_and_ctrl_c_stops_both() {
    let dir = scratch("launch");
    std::fs::write(
        dir.join("bridge.toml"),
        format!(
            "[scenario]\nball_diameter_m = 0.01\nball_count = 8\ncoefficients = \"standard\"\nrpm = 600\n\
             [run]\nrealtime = true\n[dissipation]\nwindow_s = 0.02\nsamples_per_window = 4\n\
             [shm]\nservice_prefix = \"{}\"\n",
            prefix("launch")
        ),
    )
    .unwrap();
    std::fs::write(dir.join("profile.toml"), "[[step]]\nat_s = 0.0\nrpm = 700\n[[step]]\nat_s = 0.3\nrpm = 800\n")
        .unwrap();
    std::fs::write(
        dir.join("launch.toml"),
        format!(
            "[launch]\nstop_timeout_s = 20\n\
             [[process]]\nname = \"bridge\"\ncommand = [\"{bridge}\", \"bridge.toml\", \"--out\", \"out\", \"--status-every\", \"0\"]\n\
             [[process]]\nname = \"controller\"\ncommand = [\"millstone-controller\", \"--profile\", \"profile.toml\"]\nrequired = false\ndelay_s = 0.5\n",
            bridge = bridge_exe()
        ),
    )
    .unwrap();
    let launch = env!("CARGO_BIN_EXE_millstone-launch");
    // Stop once the profile's second step was applied (bounded), like a user pressing Ctrl-C.
    let script = format!(
        r#"
{launch} launch.toml > launch.out 2> launch.err &
L=$!
for i in $(seq 1 300); do
    grep -q '"rpm":800.0' out/commands.log 2>/dev/null && break
    sleep 0.1
done
kill -INT $L; wait $L; echo $? > launch.rc
"#
    );
    let (ok, out) = in_netns(&dir, &script, 90);
    let file = |n: &str| std::fs::read_to_string(dir.join(n)).unwrap_or_default();
    let show = || format!("{out}\n--- launch out:\n{}\n--- launch err:\n{}", file("launch.out"), file("launch.err"));
    assert!(ok, "{}", show());
    assert_eq!(file("launch.rc").trim(), "0", "{}", show());
    let err = file("launch.err");
    assert!(
        err.contains("bridge: exit 0") && err.contains("controller: exit 0") && err.contains("SIGINT received"),
        "{err}"
    );
    assert!(file("launch.out").contains("[controller] {\"profile_step\":1"), "{}", show());
    // The bridge got the Ctrl-C, wrote its results and the profile's commands at their times.
    assert!(dir.join("out/results.json").exists() && dir.join("out/checkpoint.bin").exists());
    let log = CommandLog::read(&dir.join("out/commands.log")).unwrap();
    let got: Vec<(f64, Source)> = log.commands.iter().map(|c| (c.rpm, c.source)).collect();
    assert_eq!(got, vec![(700.0, Source::RosTopic), (800.0, Source::RosTopic)]);
    assert!(log.commands[1].step as f64 * 9.5e-7 >= 0.3, "sent when simulated time reached 0.3 s");
    assert!(log.end.is_some(), "the bridge stopped cleanly");
}
