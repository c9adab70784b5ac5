//! The README's main command, end to end: `millstone run launch_configs/reference.toml`.

mod common;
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
/// a private network namespace.)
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
}
