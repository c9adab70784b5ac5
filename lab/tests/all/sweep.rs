//! Sweeps: parallel, resumable (finished cases skipped, an interrupted case continued from its
//! checkpoint, same results as uninterrupted), and bad input refused without losing anything.

use crate::common;
use millstone_lab::sweep::{self, SweepFile};
use std::path::Path;

fn sweep_file(dir: &Path, extra: &str) -> std::path::PathBuf {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch_configs/reference.toml");
    let p = dir.join("s.toml");
    std::fs::write(
        &p,
        format!("name = \"t\"\nbase = \"{}\"\n[grid]\nrpm = [600.0, 900.0]\nfill_ratio = [0.04]\n[run]\nsettle_s = 0.01\ndrive_s = 0.02\n[output]\ncheckpoint_every_s = 0.005\n{extra}", base.display()),
    )
    .unwrap();
    p
}

#[test]
fn rerun_skips_finished_and_interrupted_case_resumes() {
    common::big(|| {
        let dir = common::tmp("sweep_resume");
        let file = sweep_file(&dir, "");
        // Reference: straight through.
        let straight = dir.join("straight");
        let m = sweep::prepare(&file, &straight).unwrap();
        assert_eq!(m.cases.len(), 2);
        assert_eq!(sweep::run_local(&straight, &m, 2, true).unwrap(), 2);
        assert_eq!(sweep::run_local(&straight, &m, 2, true).unwrap(), 0, "finished cases must be skipped");
        // Interrupted: case 1 killed part-way (a checkpoint left behind), then the sweep rerun.
        let cut = dir.join("cut");
        let m2 = sweep::prepare(&file, &cut).unwrap();
        let case = &m2.cases[1];
        let opts = millstone_lab::run::RunOptions {
            quiet: true,
            out: Some(cut.join("cases").join(&case.id)),
            checkpoint_every_s: Some(0.005),
            stop_after_steps: Some(20_000),
            ..Default::default()
        };
        millstone_lab::run::run(Some(&cut.join(&case.scenario)), &opts).unwrap();
        assert!(cut.join("cases").join(&case.id).join("checkpoint.bin").exists());
        assert_eq!(sweep::run_local(&cut, &m2, 2, true).unwrap(), 2);
        let (a, b) = (sweep::collect(&straight).unwrap(), sweep::collect(&cut).unwrap());
        for (x, y) in a.cases.iter().zip(&b.cases) {
            assert_eq!(x.collisions, y.collisions, "{}", x.scenario);
            assert_eq!(x.ledger, y.ledger);
        }
    });
}

#[test]
fn bad_sweep_input_is_refused_without_loss() {
    common::big(|| {
        let dir = common::tmp("sweep_bad");
        // Unknown key.
        let file = sweep_file(&dir, "colour = \"red\"\n");
        let e = SweepFile::load(&file).unwrap_err().to_string();
        assert!(e.contains("s.toml") && e.contains("colour"), "{e}");
        // A bad value in the grid names the key.
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, std::fs::read_to_string(sweep_file(&dir, "")).unwrap().replace("[600.0, 900.0]", "[600.0, 9000.0]")).unwrap();
        let e = SweepFile::load(&bad).unwrap().expand(&bad).unwrap_err().to_string();
        assert!(e.contains("run.rpm") && e.contains("9000"), "{e}");
        // Not a sweep folder.
        let e = sweep::collect(&dir.join("nowhere")).unwrap_err().to_string();
        assert!(e.contains("nowhere") && e.contains("not a sweep folder"), "{e}");
        // Another sweep into a folder that holds different cases: refused, nothing overwritten.
        let file = sweep_file(&dir, "");
        let out = dir.join("out");
        let m = sweep::prepare(&file, &out).unwrap();
        let scen = out.join(&m.cases[0].scenario);
        let before = std::fs::read_to_string(&scen).unwrap();
        let other = dir.join("o.toml");
        std::fs::write(&other, std::fs::read_to_string(&file).unwrap().replace("drive_s = 0.02", "drive_s = 0.02\ndt_s = 5e-7")).unwrap();
        let e = sweep::prepare(&other, &out).unwrap_err().to_string();
        assert!(e.contains("scenario_fingerprint") && e.contains("another output folder"), "{e}");
        assert_eq!(std::fs::read_to_string(&scen).unwrap(), before);
    });
}

/// Results as JSON without the wall-clock fields.
fn physics(r: &millstone_lab::results::Results) -> serde_json::Value {
    let mut v = serde_json::to_value(r).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("wall_time_s");
    o.remove("real_time_factor");
    v
}

#[test]
fn cases_that_settle_alike_settle_once_with_unchanged_results() {
    common::big(|| {
        let dir = common::tmp("sweep_settle_once");
        let file = sweep_file(&dir, "series_every_s = 0.002\n");
        let shared = dir.join("shared");
        let m = sweep::prepare(&file, &shared).unwrap();
        assert_eq!(sweep::run_local(&shared, &m, 2, true).unwrap(), 2);
        // One settled state for the two rpm, with its series rows.
        let settled: Vec<_> = std::fs::read_dir(shared.join("settled")).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(settled.len(), 2, "{settled:?}");
        let s0 = millstone_lab::scenario::Scenario::load(&shared.join(&m.cases[0].scenario)).unwrap();
        let s1 = millstone_lab::scenario::Scenario::load(&shared.join(&m.cases[1].scenario)).unwrap();
        assert_ne!(s0.fingerprint(), s1.fingerprint());
        assert_eq!(s0.settle_fingerprint(), s1.settle_fingerprint());
        let cache = sweep::settle_cache(&shared, &s0);
        assert!(cache.exists() && cache.with_extension("series.csv").exists());

        // Each case run by itself, settling included, gives the same results and series.
        for c in &m.cases {
            let alone = dir.join("alone").join(&c.id);
            let opts = millstone_lab::run::RunOptions { quiet: true, out: Some(alone.clone()), ..Default::default() };
            let out = millstone_lab::run::run(Some(&shared.join(&c.scenario)), &opts).unwrap();
            let r = sweep::finished(&shared, c).unwrap().expect("case finished");
            assert!(physics(&r) == physics(out.results.as_ref().unwrap()), "{}: results differ", c.id);
            let a = std::fs::read(alone.join("series.csv")).unwrap();
            let b = std::fs::read(shared.join("cases").join(&c.id).join("series.csv")).unwrap();
            assert!(a == b, "{}: series differ", c.id);
        }

        // A case given the settled state starts from it (one step taken after the settling) ...
        let settle_steps = (s1.run.settle_s / s1.run.dt_s).round() as u64;
        let probe = |cache: &std::path::Path, name: &str| {
            let opts = millstone_lab::run::RunOptions {
                quiet: true,
                out: Some(dir.join(name)),
                settle_cache: Some(cache.to_path_buf()),
                stop_after_steps: Some(1),
                ..Default::default()
            };
            millstone_lab::run::run(Some(&shared.join(&m.cases[1].scenario)), &opts).unwrap().steps
        };
        assert_eq!(probe(&cache, "probe"), settle_steps + 1);
        // ... but not from a corrupt one, nor from another settling: it settles by itself.
        let bad = dir.join("bad.bin");
        let bytes = std::fs::read(&cache).unwrap();
        std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
        std::fs::copy(cache.with_extension("series.csv"), bad.with_extension("series.csv")).unwrap();
        assert_eq!(probe(&bad, "probe_bad"), 1);
        let mut other = s1.clone();
        other.balls.fill_ratio = Some(0.06);
        let e = millstone_lab::checkpoint::load_settled(&cache, &other).err().expect("another settling is refused").to_string();
        assert!(e.contains("settle_fingerprint") && e.contains(&cache.display().to_string()), "{e}");
    });
}

/// The seconds in brackets after `key` in a line ("… serial (123.4 s) …").
fn bracketed(line: &str, key: &str) -> f64 {
    let at = line.find(key).unwrap_or_else(|| panic!("`{key}` in `{line}`")) + key.len();
    let rest = line[at..].trim_start().strip_prefix('(').unwrap_or_else(|| panic!("bracket after `{key}` in `{line}`"));
    rest.split(" s)").next().unwrap().parse().unwrap_or_else(|_| panic!("seconds in `{line}`"))
}

#[test]
fn estimate_times_settling_and_driving_and_counts_a_shared_settling_once() {
    common::big(|| {
        let dir = common::tmp("sweep_estimate");
        let file = sweep_file(&dir, "");
        let text = sweep::estimate(&file, 2).unwrap();
        assert!(text.contains("2 cases in 1 settling groups"), "{text}");
        let rows: Vec<Vec<&str>> = text.lines().filter(|l| l.starts_with("calibrated_")).map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), 2, "{text}");
        let (settle_steps, drive_steps) = ((0.01f64 / 9.5e-7).round(), (0.02f64 / 9.5e-7).round());
        let mut unshared = 0.0;
        for r in &rows {
            let v: Vec<f64> = r[2..].iter().map(|x| x.parse().unwrap()).collect();
            assert!(v[0] > 0.0 && v[1] > 0.0, "{r:?}");
            // Wall times are µs per step × steps (drive: the ramp too, so at least the drive).
            assert!((v[2] - v[0] * 1e-6 * settle_steps).abs() <= 1e-3 + 1e-3 * v[2], "{r:?}");
            assert!(v[3] + 1e-3 >= v[1] * 1e-6 * drive_steps, "{r:?}");
            unshared += v[2] + v[3];
        }
        // The group settles once: one settling timing for both.
        assert_eq!(rows[0][2], rows[1][2], "{text}");
        let line = |prefix: &str| text.lines().find(|l| l.starts_with(prefix)).unwrap_or_else(|| panic!("{prefix} in {text}")).to_string();
        let alone = line("each case settling by itself: ");
        let shared = line("total (settling shared): ");
        // Each case by itself: the sum of its rows; shared: one settling fewer.
        let first_settle: f64 = rows[0][4].parse().unwrap();
        assert!((bracketed(&alone, "serial") - unshared).abs() <= 3e-3, "{alone} vs {unshared}");
        let want = unshared - first_settle;
        assert!((bracketed(&shared, "serial") - want).abs() <= 3e-3, "{shared} vs {want}");
        assert!(bracketed(&shared, "serial") < bracketed(&alone, "serial"), "{shared} / {alone}");
    });
}
