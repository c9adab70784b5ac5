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
