//! A finished result is never overwritten or modified by another command, and Ctrl-C or
//! SIGTERM leaves a checkpoint and the command that continues it (issue 27's acceptance, as a
//! user meets it: the `millstone` binary in a folder of its own).

use crate::common;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn millstone(cwd: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_millstone"));
    c.current_dir(cwd);
    c
}

/// Every file under `dir` with its bytes (what "unchanged" is checked against).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// results.json without what differs between two runs of the same physics (wall time).
fn physics(path: &Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    for k in ["wall_time_s", "real_time_factor"] {
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

/// Sends `signal` to the child once it has run `after`; returns its stderr and exit code.
fn interrupt(mut cmd: Command, signal: i32, after: Duration) -> (String, Option<i32>) {
    let child = cmd.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    std::thread::sleep(after);
    // SAFETY: kill(2) on the child's pid, which has not been waited for (it cannot be reused).
    unsafe { kill(child.id() as i32, signal) };
    let o = child.wait_with_output().unwrap();
    (String::from_utf8_lossy(&o.stderr).into_owned(), o.status.code())
}

unsafe extern "C" {
    fn kill(pid: i32, sig: i32) -> i32;
}
const SIGINT: i32 = 2;
const SIGTERM: i32 = 15;

/// A random duration in [lo, hi) ms from the clock (printed by the callers, to repeat a
/// failure).
fn random_ms(lo: u64, hi: u64) -> u64 {
    let t = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64;
    let mut r = common::Rng(t | 1);
    lo + (r.uniform() * (hi - lo) as f64) as u64
}

#[test]
fn a_second_run_into_a_folder_is_refused_and_leaves_it_unchanged() {
    let dir = common::tmp("outputs_second_run");
    let scen = common::short_scenario(&dir, "first", 0.005, 0.01);
    let o = millstone(&dir).arg("run").arg(&scen).args(["--out", "x", "--quiet", "--checkpoint-every", "0.005"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = snapshot(&dir.join("x"));
    assert!(before.contains_key(Path::new("results.json")) && before.contains_key(Path::new("series.csv")));
    // Another scenario, and the same one again: both refused in one line, X as it was.
    let other = common::short_scenario(&dir, "second", 0.005, 0.02);
    for s in [&other, &scen] {
        let o = millstone(&dir).arg("run").arg(s).args(["--out", "x", "--quiet"]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
        assert!(err.contains("x: holds a run (results.json, series.csv, checkpoint.bin)") && err.contains("--force"), "{err}");
        assert!(snapshot(&dir.join("x")) == before, "the refused run changed X");
    }
    // Its own finished checkpoint is not continued in place either (its results would change).
    let o = millstone(&dir).args(["run", "--resume", "x/checkpoint.bin", "--quiet"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("x/results.json: this run has finished there") && err.contains("--out"), "{err}");
    assert!(snapshot(&dir.join("x")) == before);
    // --force replaces it: the other scenario's results, no file of the first left.
    let o = millstone(&dir).arg("run").arg(&other).args(["--out", "x", "--quiet", "--force"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(physics(&dir.join("x/results.json"))["scenario"] == "second");
    assert!(!dir.join("x/checkpoint.bin").exists(), "the first run's checkpoint was left beside the second run");
}

/// SIGINT at a random moment: a checkpoint and a `resume with:` line on stderr; that command,
/// run as given (no --out), continues in the checkpoint's own folder, leaves the finished run
/// in the folder beside it unchanged, and ends bit-identical to an uninterrupted run, its wall
/// time the sum of both parts.
#[test]
fn sigint_checkpoints_and_the_printed_resume_leaves_other_runs_alone() {
    let dir = common::tmp("outputs_sigint");
    // B: another run, finished, in its default folder out/reference.
    let b = common::short_scenario(&dir, "reference", 0.005, 0.01);
    let o = millstone(&dir).arg("run").arg(&b).arg("--quiet").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let b_before = snapshot(&dir.join("out/reference"));
    // A: straight through, for the comparison.
    let a = common::short_scenario(&dir, "a", 0.02, 0.4);
    let o = millstone(&dir).arg("run").arg(&a).args(["--out", "straight", "--quiet"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A again into its default folder out/a, interrupted.
    let started = Instant::now();
    let mut tries = 0;
    let (err, code) = loop {
        let ms = random_ms(150, 700);
        eprintln!("SIGINT after {ms} ms");
        let mut cmd = millstone(&dir);
        cmd.arg("run").arg(&a).arg("--quiet");
        let (err, code) = interrupt(cmd, SIGINT, Duration::from_millis(ms));
        if code == Some(130) || tries == 3 {
            break (err, code);
        }
        // The machine was slow to start it, or fast to finish it: again, from scratch.
        tries += 1;
        let _ = std::fs::remove_dir_all(dir.join("out/a"));
    };
    assert_eq!(code, Some(130), "{err}");
    let line = err.lines().find_map(|l| l.strip_prefix("resume with: ")).unwrap_or_else(|| panic!("no resume line: {err}"));
    assert_eq!(line, "millstone run --resume out/a/checkpoint.bin --quiet", "{err}");
    assert!(err.contains("SIGINT (Ctrl-C) at t = ") && dir.join("out/a/checkpoint.bin").exists(), "{err}");
    let (_, lab) = common::big({
        let ck = dir.join("out/a/checkpoint.bin");
        move || millstone_lab::checkpoint::load(&ck, None).unwrap()
    });
    assert!(lab.wall_time_s > 0.05 && lab.wall_time_s < started.elapsed().as_secs_f64(), "{}", lab.wall_time_s);
    // The printed command, word for word.
    let words: Vec<&str> = line.split(' ').collect();
    let o = millstone(&dir).args(&words[1..]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(snapshot(&dir.join("out/reference")) == b_before, "the resume changed the other run's folder");
    assert!(std::fs::read(dir.join("out/a/series.csv")).unwrap() == std::fs::read(dir.join("straight/series.csv")).unwrap(), "series differ");
    assert!(physics(&dir.join("out/a/results.json")) == physics(&dir.join("straight/results.json")), "results differ");
    let r: millstone_lab::results::Results = serde_json::from_str(&std::fs::read_to_string(dir.join("out/a/results.json")).unwrap()).unwrap();
    assert!(r.wall_time_s > lab.wall_time_s, "wall time {} is not the sum of the parts (first part {})", r.wall_time_s, lab.wall_time_s);
    assert!((r.real_time_factor - r.simulated_s / r.wall_time_s).abs() < 1e-12);
}

/// SIGTERM during a sweep: the running cases checkpoint, stderr says what resumes it (the same
/// command), and that command finishes the sweep with the results of an uninterrupted one.
#[test]
fn sigterm_during_a_sweep_checkpoints_and_the_same_command_finishes_it() {
    let dir = common::tmp("outputs_sweep_sigterm");
    common::short_scenario(&dir, "base", 0.02, 0.15);
    std::fs::write(
        dir.join("s.toml"),
        "name = \"s\"\nbase = \"base.toml\"\n[grid]\nrpm = [600.0, 700.0]\n[output]\ncheckpoint_every_s = 0.05\nseries_every_s = 0.002\n",
    )
    .unwrap();
    let o = millstone(&dir).args(["sweep", "s.toml", "--out", "straight", "--quiet", "--jobs", "2"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ms = random_ms(200, 500);
    eprintln!("SIGTERM after {ms} ms");
    let mut cmd = millstone(&dir);
    cmd.args(["sweep", "s.toml", "--out", "cut", "--quiet", "--jobs", "2"]);
    let (err, code) = interrupt(cmd, SIGTERM, Duration::from_millis(ms));
    if code == Some(143) {
        assert!(err.contains("interrupted by SIGTERM; checkpointed: "), "{err}");
        let line = err.lines().find_map(|l| l.strip_prefix("resume with: ")).unwrap_or_else(|| panic!("no resume line: {err}"));
        assert!(line.ends_with("millstone sweep s.toml --out cut --quiet --jobs 2"), "{line}");
    } else {
        eprintln!("the sweep ended before the signal ({code:?}): the rerun below only collects it");
    }
    let o = millstone(&dir).args(["sweep", "s.toml", "--out", "cut", "--quiet", "--jobs", "2"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for case in ["calibrated_d10mm_600rpm_fr0.100", "calibrated_d10mm_700rpm_fr0.100"] {
        let (a, b) = (dir.join("straight/cases").join(case), dir.join("cut/cases").join(case));
        assert!(std::fs::read(a.join("series.csv")).unwrap() == std::fs::read(b.join("series.csv")).unwrap(), "{case}: series differ");
        assert!(physics(&a.join("results.json")) == physics(&b.join("results.json")), "{case}: results differ");
    }
    let csv = std::fs::read_to_string(dir.join("cut/collected.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",stationary"), "{csv}");
}
