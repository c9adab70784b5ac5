//! Bad data never becomes a silent fit on partial data: an unparsable row, an undeclared run
//! id, a non-finite number, an unknown key or unit, frames outside a run or twice at one time,
//! a declared run without frames, a run with too few frames — each is an error naming the file
//! and the line and column, or the key (or the run).

use crate::diagnose_support;
use diagnose_support::tmp;
use millstone_lab::diagnose::{diagnose_files, DiagnoseError, Options};
use std::path::{Path, PathBuf};

const EXPERIMENT: &str = r#"name = "drop tests on the jar bottom"
rig = "plate"
gravity_m_s2 = [0.0, 0.0, -9.81]

[ball]
diameter_m = 0.010
density_kg_m3 = 7700.0
youngs_modulus_pa = 2.05e9
poisson_ratio = 0.235

[wall]
youngs_modulus_pa = 2.05e9
poisson_ratio = 0.235

[model]
restitution = 0.3
sliding_friction = 0.3
rolling_friction = 0.045

[[run]]
id = 1
position_m = [0.0, 0.0, 0.055]
velocity_m_s = [0.0, 0.0, 0.0]
angular_velocity_rad_s = [0.0, 0.0, 0.0]
duration_s = 0.2

[[run]]
id = 2
position_m = [0.0, 0.0, 0.035]
duration_s = 0.2
"#;

/// A valid CSV: both runs, 201 frames each, free fall then rest (values need not be physical
/// for the parser).
fn good_csv() -> String {
    let mut s = String::from("run,t_s,x_m,y_m,z_m\n");
    for id in [1, 2] {
        for k in 0..=200 {
            let t = k as f64 * 1e-3;
            s.push_str(&format!("{id},{t:.4},0.000000,0.000000,{:.6}\n", (0.055 - 4.905 * t * t).max(0.005)));
        }
    }
    s
}

fn files(name: &str, exp: &str, csv: &str) -> (PathBuf, PathBuf) {
    let d = tmp(name);
    let (e, m) = (d.join("experiment.toml"), d.join("measured.csv"));
    std::fs::write(&e, exp).unwrap();
    std::fs::write(&m, csv).unwrap();
    (e, m)
}

fn run(name: &str, exp: &str, csv: &str) -> DiagnoseError {
    let (e, m) = files(name, exp, csv);
    match diagnose_files(&e, &m, &Options::default()) {
        Ok(_) => panic!("{name}: bad data was diagnosed"),
        Err(err) => {
            println!("{name}: {err}");
            err
        }
    }
}

fn csv_error(err: &DiagnoseError) -> (&Path, usize, usize, &str) {
    match err {
        DiagnoseError::Csv { file, line, column, message } => (file, *line, *column, message),
        other => panic!("expected a CSV error, got {other:?}"),
    }
}

/// Replaces line `n` (1-based) of the good CSV.
fn with_line(n: usize, text: &str) -> String {
    let mut lines: Vec<String> = good_csv().lines().map(String::from).collect();
    lines[n - 1] = text.to_string();
    lines.join("\n") + "\n"
}

#[test]
fn unparsable_row_names_file_line_and_column() {
    let err = run("unparsable", EXPERIMENT, &with_line(7, "1,0.0050,0.000000,abc,0.054877"));
    let (file, line, column, msg) = csv_error(&err);
    assert!(file.ends_with("measured.csv"));
    assert_eq!((line, column), (7, 19), "{msg}");
    assert!(msg.contains("`abc`") && msg.contains("y_m"));
    assert!(err.to_string().contains("measured.csv:7:19:"));
    let err = run("short_row", EXPERIMENT, &with_line(9, "1,0.0070,0.0,0.0"));
    let (_, line, column, msg) = csv_error(&err);
    assert_eq!((line, column), (9, 17), "{msg}");
    assert!(msg.contains("expected 5 fields"));
}

#[test]
fn undeclared_run_id() {
    let err = run("undeclared", EXPERIMENT, &with_line(30, "3,0.0280,0.000000,0.000000,0.051154"));
    let (_, line, column, msg) = csv_error(&err);
    assert_eq!((line, column), (30, 1));
    assert!(msg.contains("run id 3 is not declared") && msg.contains("experiment.toml"), "{msg}");
}

#[test]
fn non_finite_numbers() {
    for (k, bad) in ["NaN", "inf", "-inf"].iter().enumerate() {
        let err = run(&format!("nonfinite{k}"), EXPERIMENT, &with_line(12, &format!("1,0.0100,0.000000,0.000000,{bad}")));
        let (_, line, column, msg) = csv_error(&err);
        assert_eq!((line, column), (12, 28), "{msg}");
        assert!(msg.contains("non-finite") && msg.contains("z_m"), "{msg}");
    }
}

#[test]
fn unknown_key_in_experiment() {
    let exp = EXPERIMENT.replace("poisson_ratio = 0.235\n\n[wall]", "poisson_ratio = 0.235\ncolour = \"steel\"\n\n[wall]");
    let err = run("unknown_key", &exp, &good_csv());
    match &err {
        DiagnoseError::Toml { file, line, column, message } => {
            assert!(file.ends_with("experiment.toml"));
            assert_eq!((*line, *column), (10, 1), "{message}");
            assert!(message.contains("unknown key `colour`"), "{message}");
        }
        other => panic!("expected a TOML error, got {other:?}"),
    }
}

#[test]
fn unknown_unit_in_experiment_and_in_the_header() {
    let exp = EXPERIMENT.replace("diameter_m = 0.010", "diameter_mm = 10.0");
    let err = run("unknown_unit_toml", &exp, &good_csv());
    match &err {
        DiagnoseError::Toml { line, column, message, .. } => {
            assert_eq!((*line, *column), (6, 1), "{message}");
            assert!(message.contains("unknown unit `mm`") && message.contains("`diameter_m`"), "{message}");
        }
        other => panic!("expected a TOML error, got {other:?}"),
    }
    let csv = good_csv().replacen("run,t_s,", "run,t_ms,", 1);
    let err = run("unknown_unit_csv", EXPERIMENT, &csv);
    let (_, line, column, msg) = csv_error(&err);
    assert_eq!((line, column), (1, 5));
    assert!(msg.contains("unknown unit `ms`") && msg.contains("`t_s`"), "{msg}");
}

#[test]
fn bad_values_name_the_key() {
    let exp = EXPERIMENT.replace("restitution = 0.3", "restitution = 1.3");
    match run("bad_value", &exp, &good_csv()) {
        DiagnoseError::Key { key, .. } => assert_eq!(key, "model.restitution"),
        other => panic!("expected a key error, got {other:?}"),
    }
    let exp = EXPERIMENT.replace("position_m = [0.0, 0.0, 0.035]", "position_m = [0.0, 0.0, 0.003]");
    match run("inside_plate", &exp, &good_csv()) {
        DiagnoseError::Key { key, message, .. } => {
            assert_eq!(key, "run[1].position_m (id = 2)", "{message}");
        }
        other => panic!("expected a key error, got {other:?}"),
    }
    let exp = EXPERIMENT.replace("id = 2", "id = 1");
    match run("duplicate_id", &exp, &good_csv()) {
        DiagnoseError::Key { key, .. } => assert_eq!(key, "run[1].id"),
        other => panic!("expected a key error, got {other:?}"),
    }
}

#[test]
fn frames_outside_the_run_or_twice_at_one_time() {
    let err = run("late_frame", EXPERIMENT, &with_line(50, "1,0.2500,0.000000,0.000000,0.005000"));
    let (_, line, column, msg) = csv_error(&err);
    assert_eq!((line, column), (50, 3));
    assert!(msg.contains("outside run 1"), "{msg}");
    let err = run("twice", EXPERIMENT, &with_line(50, "1,0.0470,0.000000,0.000000,0.005000"));
    let (_, line, _, msg) = csv_error(&err);
    assert_eq!(line, 50);
    assert!(msg.contains("two frames at t_s = 0.047") && msg.contains("lines 49 and 50"), "{msg}");
}

#[test]
fn too_few_frames_or_none() {
    // Run 2 keeps 10 frames.
    let csv: String = good_csv().lines().filter(|l| !l.starts_with("2,") || l[2..].starts_with("0.00")).map(|l| format!("{l}\n")).collect();
    match run("too_few", EXPERIMENT, &csv) {
        DiagnoseError::Run { file, run, message, .. } => {
            assert!(file.ends_with("measured.csv"));
            assert_eq!(run, 2);
            assert!(message.contains("10 frames, too few"), "{message}");
        }
        other => panic!("expected a run error, got {other:?}"),
    }
    let csv: String = good_csv().lines().filter(|l| !l.starts_with("2,")).map(|l| format!("{l}\n")).collect();
    match run("no_frames", EXPERIMENT, &csv) {
        DiagnoseError::Run { run, message, .. } => {
            assert_eq!(run, 2);
            assert!(message.contains("no frames"), "{message}");
        }
        other => panic!("expected a run error, got {other:?}"),
    }
}

/// The command line reports the same, with a failing exit status and no report written.
#[test]
fn command_line_fails_without_writing_a_report() {
    let (e, m) = files("cli_bad", EXPERIMENT, &with_line(7, "1,0.0050,0.000000,abc,0.054877"));
    let json = e.parent().unwrap().join("report.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_millstone"))
        .args(["diagnose", e.to_str().unwrap(), m.to_str().unwrap(), "--json", json.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stderr}");
    assert!(!out.status.success());
    assert!(stderr.contains("measured.csv:7:19:"), "{stderr}");
    assert!(!json.exists());
}
