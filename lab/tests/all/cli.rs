//! The README's main command, end to end: `millstone run launch_configs/reference.toml`.

use crate::common;
use std::process::Command;

#[test]
fn readme_reference_run() {
    let out = common::tmp("readme_reference");
    let scen = concat!(env!("CARGO_MANIFEST_DIR"), "/../launch_configs/reference.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_millstone")).args(["run", scen, "--out"]).arg(&out).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}\n{}", stdout, String::from_utf8_lossy(&o.stderr));
    for key in ["balls", "ball–ball", "Ē_n", "Ē_t", "f_coll/n_ball", "P_t/P_n", "drive power", "residual"] {
        assert!(stdout.contains(key), "summary lacks {key}:\n{stdout}");
    }
    let r: millstone_lab::results::Results =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(r.balls, 24);
    assert!(r.collisions.ball_ball.count > 0 && r.collisions.ball_wall.count > 0);
    assert!(r.ledger.jar_work_j > 0.0 && r.ledger.residual_relative.abs() < 0.01);
    assert!((r.drive.omega_torque_w / r.drive.mean_power_w - 1.0).abs() < 1e-9);
    for p in ["series.csv", "plots/energy_distributions.png", "plots/energy_distributions.svg", "plots/occupancy.png", "plots/granular_temperature.svg"] {
        assert!(out.join(p).exists(), "missing {p}");
    }
    // The same results, bit for bit, as the committed run of the same command: every number
    // and string of results.json but the wall time and real-time factor. Guards refactors of
    // `run` and `window::apply` (issue 30). When a change of the results is intended, replace
    // `lab/tests/data/reference_results.json` with the new run's results.json and say why in
    // the commit.
    let golden: serde_json::Value = serde_json::from_str(include_str!("../data/reference_results.json")).unwrap();
    let now: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let mut differences = Vec::new();
    same_bits("", &golden, &now, &mut differences);
    assert!(differences.is_empty(), "results.json differs from the committed reference run:\n{}", differences.join("\n"));
}

/// Fields that depend on the machine, not on the simulation.
const WALL_CLOCK_FIELDS: [&str; 2] = ["wall_time_s", "real_time_factor"];

/// Collects every path where `b` differs from `a`: numbers compared by their bits, the same
/// keys in objects, the same length of arrays.
fn same_bits(path: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for k in x.keys().chain(y.keys().filter(|k| !x.contains_key(*k))) {
                if WALL_CLOCK_FIELDS.contains(&k.as_str()) {
                    continue;
                }
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => same_bits(&p, u, v, out),
                    (u, v) => out.push(format!("{p}: {u:?} against {v:?}")),
                }
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                same_bits(&format!("{path}[{i}]"), u, v, out);
            }
        }
        // serde_json writes the shortest text that reads back to the same f64 (ryu), so equal
        // text is equal bits (−0.0 included).
        (Value::Number(x), Value::Number(y)) => {
            if x.to_string() != y.to_string() {
                out.push(format!("{path}: {x} against {y}"));
            }
        }
        _ if a == b => {}
        _ => out.push(format!("{path}: {a} against {b}")),
    }
}

#[test]
fn bad_scenario_is_an_error_naming_file_and_key() {
    let dir = common::tmp("cli_bad");
    let p = dir.join("bad.toml");
    std::fs::write(&p, "name = \"x\"\n[balls]\ndiameter_m = 0.01\nfill_ratio = 0.1\nradius_m = 1\n[coefficients]\nset = \"calibrated\"\n[run]\nrpm = 600\nsettle_s = 0\ndrive_s = 0.01\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_millstone")).arg("run").arg(&p).output().unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("bad.toml") && e.contains("radius_m"), "{e}");
}

/// `millstone launch` starts every process of a launch file and stops them all on Ctrl-C
/// (SIGINT), exiting 0. (Plain processes here: the bridge's own tests launch the DDS set inside
/// a private network namespace.) Only with `--features launch`.
#[cfg(feature = "launch")]
#[test]
fn launch_starts_and_stops_a_process_set() {
    let dir = common::tmp("cli_launch");
    let f = dir.join("set.toml");
    let marker = dir.join("started");
    std::fs::write(
        &f,
        format!(
            "[launch]\nstop_timeout_s = 5\n[[process]]\nname = \"a\"\ncommand = [\"sh\", \"-c\", \"touch {m}.a; exec sleep 60\"]\n[[process]]\nname = \"b\"\ncommand = [\"sh\", \"-c\", \"touch {m}.b; exec sleep 60\"]\nrequired = false\n",
            m = marker.display()
        ),
    )
    .unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_millstone")).arg("launch").arg(&f).spawn().unwrap();
    let t0 = std::time::Instant::now();
    while !(dir.join("started.a").exists() && dir.join("started.b").exists()) {
        assert!(t0.elapsed().as_secs() < 20, "processes did not start");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let st = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(st.success());
    let status = child.wait().unwrap();
    assert!(status.success(), "launch exited with {status}");
    assert!(t0.elapsed().as_secs() < 20);
    // A bad launch file is an error naming the file.
    std::fs::write(&f, "[[process]]\nname = \"x\"\ncommand = []\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_millstone")).arg("launch").arg(&f).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("set.toml"));
}

/// The default build has no ROS 2 / iceoryx2 stack: `millstone launch` says which launcher to
/// use instead of failing obscurely.
#[cfg(not(feature = "launch"))]
#[test]
fn launch_without_the_feature_names_the_bridge_launcher() {
    let o = Command::new(env!("CARGO_BIN_EXE_millstone")).args(["launch", "launch_configs/closed_loop.toml"]).output().unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("millstone-launch") && e.contains("--features launch") && e.contains("closed_loop.toml"), "{e}");
}

/// `--vtk DIR` writes ParaView (legacy VTK) frames of the balls and the jar every k steps.
#[test]
fn vtk_frames() {
    let dir = common::tmp("cli_vtk");
    let scen = common::short_scenario(&dir, "vtk", 0.002, 0.004);
    let vtk = dir.join("vtk");
    let o = Command::new(env!("CARGO_BIN_EXE_millstone"))
        .arg("run")
        .arg(&scen)
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--vtk")
        .arg(&vtk)
        .args(["--vtk-every", "2000", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut balls: Vec<_> = std::fs::read_dir(&vtk).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).filter(|n| n.starts_with("balls_")).collect();
    balls.sort();
    assert!(balls.len() >= 3, "{balls:?}");
    let text = std::fs::read_to_string(vtk.join(&balls[1])).unwrap();
    assert!(text.starts_with("# vtk DataFile Version 3.0"));
    assert!(text.contains("POINTS 24 double") && text.contains("VECTORS velocity double"));
    let jar = std::fs::read_to_string(vtk.join(balls[1].replace("balls_", "jar_"))).unwrap();
    assert!(jar.contains("POLYGONS"));
    // The run said how much it would write, before writing it.
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains(&format!("VTK: {} frames", balls.len())) && e.contains("MB in total"), "{e}");
    // ParaView collections: one entry per frame, in order, with its simulated time.
    for kind in ["balls", "jar"] {
        let pvd = std::fs::read_to_string(vtk.join(format!("{kind}.pvd"))).unwrap();
        assert!(pvd.contains("type=\"Collection\""));
        assert_eq!(pvd.matches("<DataSet ").count(), balls.len(), "{pvd}");
        assert!(pvd.contains(&format!("timestep=\"{:.9}\" part=\"0\" file=\"{kind}_000001.vtk\"", 2000.0 * 9.5e-7)), "{pvd}");
    }
    // The estimate is the size written, within 25 %.
    let written: u64 = std::fs::read_dir(&vtk).unwrap().map(|e| e.unwrap()).filter(|e| e.file_name().to_string_lossy().ends_with(".vtk")).map(|e| e.metadata().unwrap().len()).sum();
    let estimate = balls.len() as u64 * millstone_lab::vtk::frame_bytes(24);
    assert!((written as f64 / estimate as f64 - 1.0).abs() < 0.25, "{written} written, {estimate} estimated");
    // `--vtk-every 0` wrote a file per step: refused.
    let o = Command::new(env!("CARGO_BIN_EXE_millstone")).arg("run").arg(&scen).arg("--vtk").arg(dir.join("vtk0")).args(["--vtk-every", "0", "--quiet"]).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--vtk-every 0"));
    assert!(!dir.join("vtk0").exists());
}

/// `--seeds N`: N packings in parallel, each in its own folder, pooled: values the means of the
/// seeds, intervals t_{N-1} s/√N across them; the summary says what it covers.
#[test]
fn seeds_are_pooled_with_intervals_across_them() {
    let dir = common::tmp("cli_seeds");
    let scen = common::short_scenario(&dir, "seeds", 0.005, 0.05);
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_millstone")).arg("run").arg(&scen).arg("--out").arg(&out).args(["--seeds", "3", "--jobs", "2"]).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let read = |p: std::path::PathBuf| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };
    let pooled = read(out.join("results.json"));
    assert_eq!(pooled["seeds"], serde_json::json!([3, 4, 5]));
    let xs: Vec<f64> = (3..6).map(|k| read(out.join(format!("seed-{k}/results.json")))["collisions"]["all"]["mean_normal_j"].as_f64().unwrap()).collect();
    assert!(xs[0] != xs[1], "seeds must give different packings");
    let m = xs.iter().sum::<f64>() / 3.0;
    let sd = (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 2.0).sqrt();
    let got = pooled["collisions"]["all"]["mean_normal_j"].as_f64().unwrap();
    assert!((got - m).abs() < 1e-12 * m);
    let h = pooled["uncertainty"]["collisions"]["all"]["mean_normal_j"].as_f64().unwrap();
    assert!((h - 4.303 * sd / 3f64.sqrt()).abs() < 1e-3 * h, "{h}");
    assert!(stdout.contains("Ē_n per collision") && stdout.contains(" ± "), "{stdout}");
}

/// The summary names the whole run's steps and time as such, the window separately, and
/// every file it wrote.
#[test]
fn summary_says_what_it_covers() {
    let dir = common::tmp("cli_summary");
    let scen = common::short_scenario(&dir, "summary", 0.005, 0.05);
    let o = Command::new(env!("CARGO_BIN_EXE_millstone")).arg("run").arg(&scen).arg("--out").arg(dir.join("out")).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    for key in ["settle 0.005 s + ramp + drive", "window ", "series.csv", "results.json", "open contacts", "kinetic energy"] {
        assert!(stdout.contains(key), "summary lacks {key}:\n{stdout}");
    }
    // Contacts and kinetic energy over the window: the kernel's ledger holds the total kinetic
    // energy of every row, which the lab-frame and rotational parts add up to; the jar frame
    // differs from the lab frame; there are wall contacts, and at most as many balls on the wall
    // as ball–wall contacts.
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("out/results.json")).unwrap()).unwrap();
    let f = |a: &str, b: &str| r[a][b].as_f64().unwrap_or_else(|| panic!("no {a}.{b}"));
    let table = millstone_lab::window::Table::read(&dir.join("out/series.csv")).unwrap();
    let (a, b) = (r["steady_state"]["start_s"].as_f64().unwrap(), r["steady_state"]["end_s"].as_f64().unwrap());
    let t = table.col("t_s").unwrap();
    let rows: Vec<usize> = table.drive_rows().into_iter().filter(|&i| t[i] > a + 1e-12 && t[i] <= b + 1e-12).collect();
    let mean = |c: &str| rows.iter().map(|&i| table.col(c).unwrap()[i]).sum::<f64>() / rows.len() as f64;
    let total = mean("kinetic_j");
    assert!((f("kinetic", "mean_lab_j") + f("kinetic", "mean_rotational_j") - total).abs() < 1e-6 * total, "{total}");
    assert!(f("kinetic", "mean_jar_frame_j") != f("kinetic", "mean_lab_j"));
    assert!(f("contacts", "mean_ball_wall") > 0.0 && f("contacts", "mean_balls_on_wall") <= f("contacts", "mean_ball_wall"));
    // (Half a revolution has no interval: `window::transient_is_cut_and_window_values_have_intervals`.)
}

/// `--collisions FILE`: one row per finished collision; the rows that ended in the measured
/// window are the collisions results.json counts: the same count (= f_coll × window) and the
/// same per-collision means, by kind.
#[test]
fn collisions_csv_matches_the_windowed_results() {
    let dir = common::tmp("cli_collisions");
    let scen = common::short_scenario(&dir, "collisions", 0.05, 0.3);
    let csv = dir.join("coll/collisions.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_millstone")).arg("run").arg(&scen).arg("--out").arg(dir.join("out")).arg("--collisions").arg(&csv).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("collisions.csv") && stdout.contains("finished collisions"), "{stdout}");
    let r: millstone_lab::results::Results = serde_json::from_str(&std::fs::read_to_string(dir.join("out/results.json")).unwrap()).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(head.join(",") + "\n", millstone_lab::collisions_csv::HEADER);
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let dt = 9.5e-7;
    let (t0, t1) = (r.steady_state.start_s, r.steady_state.end_s);
    assert!(t1 - t0 > 0.1, "{:?}", r.steady_state);
    let num = |row: &Vec<&str>, name: &str| -> f64 { row[col(name)].parse().unwrap() };
    let window: Vec<&Vec<&str>> = rows
        .iter()
        .filter(|row| row[col("phase")] == "drive" && num(row, "end_s") > t0 + 0.5 * dt && num(row, "end_s") <= t1 + 0.5 * dt)
        .collect();
    assert!(rows.iter().any(|row| row[col("phase")] == "settle"));
    for (kind, stats) in [("ball_ball", &r.collisions.ball_ball), ("ball_wall", &r.collisions.ball_wall), ("all", &r.collisions.all)] {
        let w: Vec<&&Vec<&str>> = window.iter().filter(|row| kind == "all" || row[0] == kind).collect();
        assert_eq!(w.len() as u64, stats.count, "{kind}");
        assert!(w.len() > 20, "{kind}: {}", w.len());
        let mean = |name: &str| w.iter().map(|row| num(row, name)).sum::<f64>() / w.len() as f64;
        for (name, want) in [
            ("normal_j", stats.mean_normal_j),
            ("tangential_j", stats.mean_tangential_j),
            ("sliding_j", stats.mean_sliding_j),
            ("rolling_j", stats.mean_rolling_j),
            ("duration_s", stats.mean_duration_s),
        ] {
            let got = mean(name);
            assert!((got - want).abs() <= 1e-8 * want.abs(), "{kind} {name}: CSV {got:e}, results {want:e}");
        }
        for row in &w {
            assert!(num(row, "impact_normal_m_s") > 0.0 && num(row, "impact_tangential_m_s") >= 0.0, "{row:?}");
            assert!(num(row, "duration_s") > 0.0 && (num(row, "end_s") - num(row, "start_s") - num(row, "duration_s")).abs() < 1e-8);
        }
    }
    let f_times_w = r.collisions.frequency_hz * r.steady_state.window_s;
    assert!((f_times_w - window.len() as f64).abs() < 1e-6 * f_times_w, "{f_times_w} vs {}", window.len());
    // Walls by name, balls by index.
    assert!(window.iter().filter(|row| row[0] == "ball_wall").all(|row| ["back", "front", "side"].contains(&row[col("other")])));
    assert!(window.iter().filter(|row| row[0] == "ball_ball").all(|row| num(row, "other") > num(row, "ball") && num(row, "other") < 24.0));

    // Not with --resume: the collisions before the checkpoint are not in it.
    let o = Command::new(env!("CARGO_BIN_EXE_millstone"))
        .arg("run")
        .arg(&scen)
        .arg("--out")
        .arg(dir.join("out2"))
        .arg("--checkpoint-every")
        .arg("0.05")
        .output()
        .unwrap();
    assert!(o.status.success());
    let o = Command::new(env!("CARGO_BIN_EXE_millstone"))
        .args(["run", "--resume"])
        .arg(dir.join("out2/checkpoint.bin"))
        .arg("--collisions")
        .arg(dir.join("c2.csv"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--collisions"), "{}", String::from_utf8_lossy(&o.stderr));
}
