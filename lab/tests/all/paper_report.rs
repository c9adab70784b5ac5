//! `millstone reproduce --from PAPER_JAR_SWEEP --analytic ANALYTIC_SWEEP --out DIR` end to end
//! on two tiny sweeps (10 mm balls, 8 % fill, both sets, 600 and 1200 rpm): one in the paper's
//! jar driven 0.3 s, one in the analytic jar driven 0.01 s (too few series rows for a steady
//! state: every case is not stationary). The report's structure, a verdict for every
//! statement, the marked non-stationary cases, the collected tables' `stationary` column, and
//! the refusal of a second run into the same folder.

use crate::common;
use millstone_lab::sweep::{self, Collected};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Writes and runs a 4-case sweep on `base` (a launch_configs scenario, its ramp to the rpm
/// ten times faster: the test's time goes to the drive) into DIR/sweep.
fn tiny_sweep(dir: &Path, base: &str, drive_s: f64) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch_configs").join(base);
    let text = std::fs::read_to_string(&src).unwrap();
    assert!(text.contains("ramp_rad_s2 = 500.0"), "{base}: the test sets its ramp");
    std::fs::write(dir.join(base), text.replace("ramp_rad_s2 = 500.0", "ramp_rad_s2 = 5000.0")).unwrap();
    let file = dir.join("tiny.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"tiny\"\nbase = \"{base}\"\n[grid]\ncoefficients = [\"standard\", \"calibrated\"]\ndiameter_m = [0.010]\nrpm = [600.0, 1200.0]\nfill_ratio = [0.08]\n\
             [run]\nsettle_s = 0.02\ndrive_s = {drive_s}\n[output]\ncheckpoint_every_s = 10.0\nseries_every_s = 0.001\n"
        ),
    )
    .unwrap();
    let out = dir.join("sweep");
    let (f, o) = (file.clone(), out.clone());
    common::big(move || {
        let m = sweep::prepare(&f, &o).unwrap();
        sweep::run_local(&o, &m, 2, true).unwrap();
    });
    out
}

fn millstone(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_millstone")).args(args).output().unwrap()
}

#[test]
fn report_of_two_tiny_sweeps() {
    let root = common::tmp("paper_report");
    let paper = tiny_sweep(&root.join("paper"), "reference_paper.toml", 0.3);
    let analytic = tiny_sweep(&root.join("analytic"), "reference.toml", 0.01);
    let out = root.join("report");
    let args = |out: &Path| -> Vec<std::ffi::OsString> {
        ["reproduce", "--from"].iter().map(Into::into).chain([paper.clone().into(), "--analytic".into(), analytic.clone().into(), "--out".into(), out.into()]).collect()
    };
    let run = |out: &Path| {
        let a = args(out);
        millstone(&a.iter().map(|s| s.as_os_str()).collect::<Vec<_>>())
    };
    let o = run(&out);
    assert!(o.status.success(), "{}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();

    // Structure: the rules first, the four sections, the summary last.
    let at = |s: &str| report.find(s).unwrap_or_else(|| panic!("no `{s}` in the report"));
    let order = ["## Verdict rules", "## 3.1 ", "## 3.2 ", "## 3.3 ", "## 3.4 ", "## Cases not stationary", "## Summary"];
    for w in order.windows(2) {
        assert!(at(w[0]) < at(w[1]), "{} before {}", w[0], w[1]);
    }
    assert!(report.contains("| | paper's jar | analytic jar |"));
    assert!(report.contains("Reading of Eq. (18) in `paper.mean_tangential_j`: `with_sliding`"));

    // Every statement has a verdict in both columns, in its block and in the summary.
    let verdict = |cell: &str| ["**agrees**", "**disagrees**", "**not resolved**"].contains(&cell.trim());
    let blocks: Vec<&str> = report.split("\n### ").skip(1).collect();
    assert!(blocks.len() >= 50, "{} statements", blocks.len());
    for b in &blocks {
        let row = b.lines().find(|l| l.starts_with("| verdict |")).unwrap_or_else(|| panic!("no verdict: {}", &b[..80]));
        let cells: Vec<&str> = row.trim_matches('|').split('|').skip(1).collect();
        assert!(cells.len() == 2 && cells.iter().all(|c| verdict(c)), "{row}");
    }
    let summary: Vec<&str> = report.split("## Summary").nth(1).unwrap().lines().filter(|l| l.starts_with("| 3.")).collect();
    assert_eq!(summary.len(), blocks.len());
    for row in &summary {
        let cells: Vec<&str> = row.trim_matches('|').split('|').skip(1).collect();
        assert!(cells.len() == 2 && cells.iter().all(|c| verdict(c)), "{row}");
    }

    // The collected tables: every case, its `stationary` column as its results say; every case
    // that is not stationary marked in the report. The analytic cases have 10 driven rows:
    // none is stationary.
    let mut unsettled = 0;
    for (suffix, label) in [("", "paper's jar"), ("_analytic", "analytic jar")] {
        let c: Collected = serde_json::from_str(&std::fs::read_to_string(out.join(format!("collected{suffix}.json"))).unwrap()).unwrap();
        assert_eq!(c.cases.len(), 4);
        let csv = std::fs::read_to_string(out.join(format!("collected{suffix}.csv"))).unwrap();
        assert!(csv.lines().next().unwrap().ends_with(",stationary"));
        let section = report.split("## Cases not stationary").nth(1).unwrap().split("## Summary").next().unwrap();
        let mine = section.split(&format!("{label}:")).nth(1).unwrap();
        for r in &c.cases {
            let row = csv.lines().find(|l| l.starts_with(&format!("{},", r.scenario))).unwrap();
            assert!(row.ends_with(&format!(",{}", r.steady_state.stationary)), "{row}");
            let listed = mine.split("\n\n").take(2).any(|p| p.contains(&format!("- {} (not stationary)", r.scenario)));
            assert_eq!(listed, !r.steady_state.stationary, "{label} {}", r.scenario);
            if !r.steady_state.stationary {
                unsettled += 1;
                assert!(report.contains(&format!("left out, not stationary: {}", r.scenario)) || report.contains(&format!(", {}", r.scenario)));
            }
        }
        if suffix == "_analytic" {
            assert!(c.cases.iter().all(|r| !r.steady_state.stationary));
        }
    }
    assert!(unsettled >= 4);
    // Table 5's rows: the paper jar's 1200 rpm cases have at least 3 revolutions in a window of
    // at least half of 0.3 s.
    let t5 = report.split("#### Table 5 beside ours, paper's jar").nth(1).unwrap();
    for set in ["standard", "calibrated"] {
        let row = t5.lines().find(|l| l.starts_with(&format!("| ours, {set}")) && l.contains("| 1200 | 10 mm |")).unwrap();
        let revs: usize = row.split('|').nth(4).unwrap().trim().parse().unwrap_or_else(|_| panic!("{row}"));
        assert!(revs >= 3, "{row}");
    }
    for d in ["master", "master_analytic"] {
        assert!(out.join(d).join("master.json").exists() && out.join(d).join("plots").is_dir(), "{d}");
    }
    // The sweeps are only read.
    assert!(!paper.join("collected.json").exists() && !analytic.join("collected.json").exists());

    // A second run into the same folder is refused in one line; the report stays.
    let o = run(&out);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(e.contains("REPORT.md exists") && e.contains("never overwritten"), "{e}");
    assert_eq!(std::fs::read_to_string(out.join("REPORT.md")).unwrap(), report);

    // A sweep with unfinished cases is refused unless --partial.
    let unrun = root.join("unrun");
    let file = root.join("paper/tiny.toml");
    sweep::prepare(&file, &unrun).unwrap();
    let o = millstone(&["reproduce".as_ref(), "--from".as_ref(), unrun.as_os_str(), "--out".as_ref(), root.join("partial").as_os_str()]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--partial"));
    let o = millstone(&["reproduce".as_ref(), "--from".as_ref(), unrun.as_os_str(), "--out".as_ref(), root.join("partial").as_os_str(), "--partial".as_ref()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(root.join("partial/REPORT.md")).unwrap().contains("**PARTIAL**"));
}
