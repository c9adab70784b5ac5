//! The measured window from a run's own series: synthetic series CSVs with a known transient,
//! known per-collision means and a known trend, through `window::apply`.

use crate::common;
use common::Rng;
use millstone_lab::results::Results;
use millstone_lab::series::header;
use millstone_lab::window::{apply, half_width, Table};
use millstone_lab::Scenario;
use std::collections::HashMap;
use std::path::Path;


const E_N: f64 = 1.3e-4;
const DRIVE_START: f64 = 0.6;

/// A series CSV: 100 settling rows, then `n` driven rows every 1 ms (600 rpm: 100 rows per
/// revolution) with drive power `power(i)`, kinetic energy `kinetic(i)`, ~8 collisions per row of
/// mean normal energy E_N.
fn series(n: usize, power: impl Fn(usize, &mut Rng) -> f64, kinetic: impl Fn(usize, &mut Rng) -> f64) -> (String, Vec<f64>, Vec<f64>) {
    let names: Vec<String> = header().trim_end().split(',').map(str::to_string).collect();
    let mut rng = Rng(99);
    let mut text = header();
    let mut cum: HashMap<&str, f64> = HashMap::new();
    let row = |phase: &str, t: f64, vals: &HashMap<&str, f64>| {
        names.iter().map(|n| if n == "phase" { phase.to_string() } else if n == "t_s" { format!("{t}") } else { format!("{:e}", vals.get(n.as_str()).copied().unwrap_or(0.0)) }).collect::<Vec<_>>().join(",") + "\n"
    };
    for i in 0..100 {
        text += &row("settle", 0.006 * i as f64, &HashMap::new());
    }
    // Each driven row's normal energy and collisions.
    let (mut rows_n, mut rows_c) = (Vec::new(), Vec::new());
    for i in 0..n {
        let dt = 1e-3;
        let p = power(i, &mut rng);
        let k = kinetic(i, &mut rng);
        let bb = (6.0 + 2.0 * rng.normal()).round().max(0.0);
        let bw = (2.0 + rng.normal()).round().max(0.0);
        let en_bb: f64 = (0..bb as usize).map(|_| E_N * (1.0 + 0.5 * rng.normal())).sum();
        let en_bw: f64 = (0..bw as usize).map(|_| E_N * (1.0 + 0.5 * rng.normal())).sum();
        rows_n.push(en_bb + en_bw);
        rows_c.push(bb + bw);
        for (key, inc) in [
            ("drive_time_s", dt),
            ("drive_energy_j", p * dt),
            ("drive_omega_torque_dt_j", p * dt),
            ("jar_work_j", p * dt),
            ("collisions_ball_ball", bb),
            ("collisions_ball_wall", bw),
            ("ball_ball_sum_normal_j", en_bb),
            ("ball_wall_sum_normal_j", en_bw),
            ("ball_ball_sum_duration_steps", 100.0 * bb),
            ("ball_wall_sum_duration_steps", 100.0 * bw),
            ("ball_ball_sliding_j", 0.6 * p * dt),
            ("ball_wall_normal_damping_j", 0.4 * p * dt),
        ] {
            *cum.entry(key).or_insert(0.0) += inc;
        }
        cum.insert("kinetic_j", k);
        // Instantaneous contacts and energies: a transient, then 4 ± 1 ball–ball contacts etc.
        let tr = (-(i as f64) / 150.0).exp();
        cum.insert("open_ball_ball", (4.0 + 10.0 * tr + rng.normal()).round());
        cum.insert("open_ball_wall", (9.0 + 2.0 * rng.normal()).round());
        cum.insert("balls_on_wall", (7.0 + rng.normal()).round());
        cum.insert("kinetic_lab_j", 0.02 + 0.001 * rng.normal());
        cum.insert("kinetic_jar_frame_j", 0.01 + 0.05 * tr + 0.001 * rng.normal());
        cum.insert("kinetic_rotational_j", 0.002 + 0.0001 * rng.normal());
        cum.insert("granular_temperature_m2_s2", 0.2 + 0.01 * rng.normal());
        text += &row("drive", DRIVE_START + dt * (i + 1) as f64, &cum);
    }
    (text, rows_n, rows_c)
}

fn reference() -> Scenario {
    Scenario::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../launch_configs/reference.toml"))).unwrap()
}

fn results() -> Results {
    Results { balls: 24, ..Results::default() }
}

/// A transient in drive power and kinetic energy is cut off; the window's values are the
/// ratios of its own sums, with intervals that hold the true per-collision mean.
#[test]
fn transient_is_cut_and_window_values_have_intervals() {
    let (text, _, _) = series(
        3000,
        |i, r| 6.0 + 20.0 * (-(i as f64) / 150.0).exp() + 0.5 * r.normal(),
        |i, r| 0.01 + 0.05 * (-(i as f64) / 150.0).exp() + 0.001 * r.normal(),
    );
    let table = Table::parse(&text, Path::new("series.csv")).unwrap();
    let mut r = results();
    apply(&mut r, &table, &reference()).unwrap();
    let ss = &r.steady_state;
    assert!(ss.stationary, "{ss:?}");
    assert!((ss.drive_start_s - DRIVE_START).abs() < 1e-9);
    // The transient is 20 e^{-i/150}: at 0.3 s (i = 300) 2.7, four times the 0.5 noise; at
    // 1.2 s 7e-3. The cut lies between.
    let cut = ss.start_s - DRIVE_START;
    assert!((0.3..=1.2).contains(&cut), "cut at {cut} s");
    assert!((ss.end_s - (DRIVE_START + 3.0)).abs() < 1e-9);
    assert!((ss.window_s - (ss.end_s - ss.start_s)).abs() < 1e-9);
    // Drive power over the window: the transient is gone, 6 W within the interval.
    let hp = half_width(&r, "drive.mean_power_w").unwrap();
    assert!((r.drive.mean_power_w - 6.0).abs() < hp.max(0.05), "{} ± {hp}", r.drive.mean_power_w);
    assert!(hp < 0.1, "{hp}");
    // Ē_n holds E_N within its interval, and the interval is a few per cent.
    let h = half_width(&r, "collisions.all.mean_normal_j").unwrap();
    assert!((r.collisions.all.mean_normal_j - E_N).abs() <= h, "{} ± {h}", r.collisions.all.mean_normal_j);
    assert!(h / E_N < 0.05 && h > 0.0, "{h}");
    // Mean duration: 100 steps of the reference's dt.
    assert!((r.collisions.all.mean_duration_s - 100.0 * 9.5e-7).abs() < 1e-12);
    // Frequency: ~8 per 1 ms row.
    assert!((r.collisions.frequency_hz - 8000.0).abs() < 3.0 * half_width(&r, "collisions.frequency_hz").unwrap());
    assert!((r.collisions.frequency_per_ball_hz * 24.0 - r.collisions.frequency_hz).abs() < 1e-9);
    // The ledger over the window, with intervals; the mirror of every headline path.
    assert!((r.ledger.dissipated_j - r.ledger.jar_work_j).abs() < 1e-9 * r.ledger.jar_work_j);
    for p in ["ledger.jar_work_j", "ledger.ball_ball.sliding_j", "power.total_dissipated_w", "granular_temperature_m2_s2", "master.p_spec_normal"] {
        assert!(half_width(&r, p).is_some(), "no interval at {p}");
    }
    // Contacts and kinetic energies: time means over the window (the transient cut), each
    // holding its value within its interval, the interval a few per cent.
    for (path, value, truth) in [
        ("contacts.mean_ball_ball", r.contacts.mean_ball_ball, 4.0),
        ("contacts.mean_ball_wall", r.contacts.mean_ball_wall, 9.0),
        ("contacts.mean_balls_on_wall", r.contacts.mean_balls_on_wall, 7.0),
        ("kinetic.mean_lab_j", r.kinetic.mean_lab_j, 0.02),
        ("kinetic.mean_jar_frame_j", r.kinetic.mean_jar_frame_j, 0.01),
        ("kinetic.mean_rotational_j", r.kinetic.mean_rotational_j, 0.002),
    ] {
        let h = half_width(&r, path).unwrap_or_else(|| panic!("no interval at {path}"));
        assert!((value - truth).abs() <= h.max(1e-3 * truth) && h > 0.0 && h < 0.05 * truth, "{path}: {value} ± {h}, truth {truth}");
    }
}

/// The window's values are the window's: after a step in power and kinetic energy at 1 s,
/// the cut is at or after the step, and the values are the sums of the rows after the cut.
#[test]
fn window_values_are_differences_of_rows() {
    let (text, en, c) = series(4000, |i, r| if i < 1000 { 30.0 } else { 6.0 } + 0.3 * r.normal(), |i, r| if i < 1000 { 0.05 } else { 0.01 } + 0.0005 * r.normal());
    let table = Table::parse(&text, Path::new("series.csv")).unwrap();
    let mut r = results();
    apply(&mut r, &table, &reference()).unwrap();
    let cut = r.steady_state.start_s - DRIVE_START;
    assert!((1.0 - 1e-9..=2.0).contains(&cut), "{:?}", r.steady_state);
    let k0 = (cut / 1e-3).round() as usize;
    let (tail_n, tail_c): (f64, f64) = (en[k0..].iter().sum(), c[k0..].iter().sum());
    assert_eq!(r.collisions.all.count as f64, tail_c);
    assert!((r.collisions.all.mean_normal_j - tail_n / tail_c).abs() < 1e-9 * E_N);
}

/// A charge whose power keeps rising is not a steady state, and the run says so.
#[test]
fn a_trend_is_not_stationary() {
    let (text, _, _) = series(3000, |i, r| 6.0 + 4.0 * i as f64 / 3000.0 + 0.3 * r.normal(), |_, r| 0.01 + 0.001 * r.normal());
    let table = Table::parse(&text, Path::new("series.csv")).unwrap();
    let mut r = results();
    apply(&mut r, &table, &reference()).unwrap();
    assert!(!r.steady_state.stationary, "{:?}", r.steady_state);
    assert!(r.steady_state.note.contains("drive power") || r.steady_state.note.contains("MSER"), "{}", r.steady_state.note);
    let text = millstone_lab::results::summary(&r);
    assert!(text.contains("not a steady state"), "{text}");
}

/// Too few driven rows: the whole drive is the window, no intervals, said so.
#[test]
fn short_runs_have_no_intervals() {
    let (text, _, _) = series(10, |_, _| 6.0, |_, _| 0.01);
    let table = Table::parse(&text, Path::new("series.csv")).unwrap();
    let mut r = results();
    apply(&mut r, &table, &reference()).unwrap();
    assert!(!r.steady_state.stationary);
    assert!(r.steady_state.note.contains("too few"));
    assert!(half_width(&r, "collisions.all.mean_normal_j").is_none());
}
