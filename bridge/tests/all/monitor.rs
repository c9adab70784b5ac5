//! millstone-monitor against a running bridge (shared memory only, no DDS).

use crate::common;

use common::*;

#[test]
fn monitor_shows_the_running_bridge_as_json_and_as_a_table() {
    let dir = scratch("monitor");
    let pfx = prefix("monitor");
    std::fs::write(
        dir.join("bridge.toml"),
        format!(
            "[scenario]\nball_diameter_m = 0.01\nball_count = 8\ncoefficients = \"calibrated\"\nrpm = 800\n\
             [run]\nrealtime = true\n[ros]\nenabled = false\n[dissipation]\nwindow_s = 0.02\nsamples_per_window = 4\n\
             [shm]\nservice_prefix = \"{pfx}\"\nball_frame_every_steps = 1000\n"
        ),
    )
    .unwrap();
    // A second bridge with the default prefix, moved by --ros-args: millstone/<ns>/mill.
    let ns = format!("monitor_test_{}", std::process::id());
    std::fs::write(dir.join("moved.toml"), file_without_prefix(&std::fs::read_to_string(dir.join("bridge.toml")).unwrap()))
        .unwrap();
    let mon = env!("CARGO_BIN_EXE_millstone-monitor");
    let script = format!(
        r#"
{bridge} bridge.toml --out out --status-every 0 2> bridge.err &
B=$!
{bridge} moved.toml --out out-moved --status-every 0 --ros-args -r __ns:=/{ns} 2> moved.err &
M=$!
timeout 30 {mon} --prefix {pfx} --json --count 4 --interval 0.3 > mon.jsonl 2> mon.err; echo $? > mon.rc
timeout 30 {mon} --prefix {pfx} --count 2 --interval 0.3 > table.txt 2>> mon.err
# On a terminal (script gives it a pty) the table is redrawn in place.
timeout 30 script -qec "{mon} --prefix {pfx} --count 1 --interval 0.3" /dev/null > tty.txt 2>> mon.err
# Placed beside the moved bridge by --ros-args, as the controller is.
timeout 30 {mon} --json --count 1 --interval 0.3 --ros-args -r __ns:=/{ns} > moved.jsonl 2>> mon.err
kill -TERM $B $M; wait $B; echo $? > bridge.rc; wait $M
"#,
        bridge = bridge_exe()
    );
    let (ok, out) = on_host(&dir, &script, 90);
    let file = |n: &str| std::fs::read_to_string(dir.join(n)).unwrap_or_default();
    assert!(
        ok && file("mon.rc").trim() == "0" && file("bridge.rc").trim() == "0",
        "{out}\n{}\n{}",
        file("mon.err"),
        file("bridge.err")
    );
    let lines: Vec<serde_json::Value> = file("mon.jsonl").lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 4);
    for w in lines.windows(2) {
        assert!(w[1]["sim_time_s"].as_f64() > w[0]["sim_time_s"].as_f64(), "{:?}", w);
    }
    let last = lines.last().unwrap();
    assert_eq!(last["ball_count"], 8);
    assert!((last["rpm_setpoint"].as_f64().unwrap() - 800.0).abs() < 1e-9);
    assert!(last["real_time_factor"].as_f64().unwrap() > 0.0);
    let p = &last["window"]["power_w"];
    assert!(p["total"].as_f64().unwrap() > 0.0, "{last}");
    let sum: f64 = ["normal_damping", "tangential_damping", "sliding", "rolling", "cohesion", "drag"]
        .iter()
        .map(|k| p[k].as_f64().unwrap())
        .sum();
    assert!((sum - p["total"].as_f64().unwrap()).abs() <= 1e-12 * sum.abs().max(1.0), "{p}");
    assert!(last["window"]["collision_rate_hz"].as_f64().unwrap() >= 0.0);
    let table = file("table.txt");
    assert!(!table.contains('\x1b'), "escape codes written into a file: {table:?}");
    assert_eq!(table.matches("millstone-monitor  ").count(), 2, "two tables, one after the other: {table}");
    assert!(file("tty.txt").contains("\x1b[2J\x1b[H"), "a terminal gets the redraw: {:?}", file("tty.txt"));
    let moved: serde_json::Value = serde_json::from_str(file("moved.jsonl").trim()).expect("the moved bridge seen");
    assert_eq!(moved["ball_count"], 8, "{moved}");
    assert!(
        table.contains("balls")
            && table.contains(" 8\n")
            && table.contains("collision rate")
            && table.contains("total dissipated"),
        "{table}"
    );
}

/// The configuration without its `service_prefix` (so the bridge takes `millstone` + its node).
fn file_without_prefix(text: &str) -> String {
    text.lines().filter(|l| !l.starts_with("service_prefix")).map(|l| format!("{l}\n")).collect()
}
