//! Sweeps: parallel, resumable (finished cases skipped, an interrupted case continued from its
//! checkpoint, same results as uninterrupted), and bad input refused without losing anything.

mod common;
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
