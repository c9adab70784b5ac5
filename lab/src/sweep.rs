//! Sweeps: a grid of cases around a base scenario, run in parallel on all cores (resumable:
//! finished cases are skipped, an interrupted case continues from its checkpoint), or emitted
//! as a Slurm job array whose tasks run one case each with the same binary; `collect` gathers
//! the results either way.
//!
//! Layout of a sweep folder:
//!
//! ```text
//! DIR/sweep.toml              the sweep file as given
//! DIR/manifest.json           the cases, in array order
//! DIR/cases/<id>/scenario.toml, results.json, series.csv, checkpoint.bin
//! DIR/collected.json, DIR/collected.csv   (millstone collect)
//! DIR/job.sbatch, DIR/logs/   (--emit slurm)
//! ```

use crate::error::{io, LabError};
use crate::fsutil::write_atomic;
use crate::results::Results;
use crate::run::RunOptions;
use crate::scenario::{sanitize, Scenario};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Most cases of one sweep.
pub const MAX_CASES: usize = 4096;

/// A sweep file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    pub name: String,
    /// Base scenario, relative to the sweep file.
    pub base: PathBuf,
    pub grid: Grid,
    #[serde(default)]
    pub run: RunOverrides,
    #[serde(default)]
    pub output: SweepOutput,
}

/// The axes of the grid; every combination is a case. Missing axes keep the base's value.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    pub coefficients: Option<Vec<String>>,
    pub diameter_m: Option<Vec<f64>>,
    pub rpm: Option<Vec<f64>>,
    pub fill_ratio: Option<Vec<f64>>,
    pub count: Option<Vec<usize>>,
    pub seed: Option<Vec<u64>>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunOverrides {
    pub settle_s: Option<f64>,
    pub drive_s: Option<f64>,
    pub dt_s: Option<f64>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepOutput {
    /// Sweep folder (default out/<name>).
    pub dir: Option<PathBuf>,
    /// Checkpoint interval of each case [s of simulated time] (default 1).
    pub checkpoint_every_s: Option<f64>,
    /// Plots per case (default false).
    pub plots: Option<bool>,
    /// Series interval per case [s] (default 0.01).
    pub series_every_s: Option<f64>,
}

/// One case of a sweep.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Case {
    pub id: String,
    /// Relative to the sweep folder.
    pub scenario: PathBuf,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    pub name: String,
    pub cases: Vec<Case>,
    pub checkpoint_every_s: f64,
}

impl SweepFile {
    pub fn load(path: &Path) -> Result<SweepFile, LabError> {
        let text = crate::error::read_text(path)?;
        SweepFile::parse(&text, path)
    }

    /// Parses sweep text; `file` names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<SweepFile, LabError> {
        toml::from_str(text).map_err(|e| crate::error::toml_error(file, text, &e))
    }

    /// The cases' scenarios, in a fixed order (coefficients, diameter, rpm, fill, count, seed).
    pub fn expand(&self, file: &Path) -> Result<Vec<Scenario>, LabError> {
        let base_path = file.parent().unwrap_or(Path::new(".")).join(&self.base);
        let base = Scenario::load(&base_path).map_err(|e| match e {
            LabError::Io { source, .. } => LabError::Invalid {
                file: file.to_path_buf(),
                key: "base".into(),
                value: format!("\"{}\"", crate::error::visible(&self.base.display().to_string())),
                expected: format!("a readable scenario file ({}: {source})", base_path.display()),
            },
            other => other,
        })?;
        let g = &self.grid;
        let one = |v: &Option<Vec<f64>>| v.clone().map(|v| v.into_iter().map(Some).collect()).unwrap_or(vec![None]);
        let sets: Vec<Option<String>> = g.coefficients.clone().map(|v| v.into_iter().map(Some).collect()).unwrap_or(vec![None]);
        let counts: Vec<Option<usize>> = g.count.clone().map(|v| v.into_iter().map(Some).collect()).unwrap_or(vec![None]);
        let seeds: Vec<Option<u64>> = g.seed.clone().map(|v| v.into_iter().map(Some).collect()).unwrap_or(vec![None]);
        let axes = [
            ("grid.coefficients", g.coefficients.as_ref().map(Vec::len)),
            ("grid.diameter_m", g.diameter_m.as_ref().map(Vec::len)),
            ("grid.rpm", g.rpm.as_ref().map(Vec::len)),
            ("grid.fill_ratio", g.fill_ratio.as_ref().map(Vec::len)),
            ("grid.count", g.count.as_ref().map(Vec::len)),
            ("grid.seed", g.seed.as_ref().map(Vec::len)),
        ];
        if let Some((key, _)) = axes.iter().find(|(_, n)| *n == Some(0)) {
            return Err(LabError::Invalid {
                file: file.to_path_buf(),
                key: key.to_string(),
                value: "[]".into(),
                expected: "at least one value (or leave the axis out: the base's value)".into(),
            });
        }
        let size = [sets.len(), one(&g.diameter_m).len(), one(&g.rpm).len(), one(&g.fill_ratio).len(), counts.len(), seeds.len()]
            .iter()
            .fold(1usize, |a, &n| a.saturating_mul(n));
        if size > MAX_CASES {
            return Err(LabError::Invalid {
                file: file.to_path_buf(),
                key: "grid".into(),
                value: format!("{size} cases"),
                expected: format!("at most {MAX_CASES} cases (split the sweep)"),
            });
        }
        if g.fill_ratio.is_some() && g.count.is_some() {
            return Err(LabError::Invalid {
                file: file.to_path_buf(),
                key: "grid.count".into(),
                value: "given with grid.fill_ratio".into(),
                expected: "either fill_ratio or count".into(),
            });
        }
        let mut out = Vec::new();
        for set in &sets {
            for d in one(&g.diameter_m) {
                for rpm in one(&g.rpm) {
                    for fr in one(&g.fill_ratio) {
                        for n in &counts {
                            for seed in &seeds {
                                let mut s = base.clone();
                                if let Some(set) = set {
                                    s.coefficients = crate::scenario::CoefficientsSection {
                                        set: Some(set.clone()),
                                        restitution: None,
                                        sliding_friction: None,
                                        rolling_friction: None,
                                        // The base's wall overrides stay (explicit per kind).
                                        ball_wall: s.coefficients.ball_wall.clone(),
                                    };
                                }
                                if let Some(d) = d {
                                    s.balls.diameter_m = d;
                                }
                                if let Some(rpm) = rpm {
                                    s.run.rpm = rpm;
                                }
                                if let Some(fr) = fr {
                                    s.balls.fill_ratio = Some(fr);
                                    s.balls.count = None;
                                }
                                if let Some(n) = n {
                                    s.balls.count = Some(*n);
                                    s.balls.fill_ratio = None;
                                }
                                if let Some(seed) = seed {
                                    s.run.seed = *seed;
                                }
                                let r = &self.run;
                                if let Some(v) = r.settle_s {
                                    s.run.settle_s = v;
                                }
                                if let Some(v) = r.drive_s {
                                    s.run.drive_s = v;
                                }
                                if let Some(v) = r.dt_s {
                                    s.run.dt_s = v;
                                }
                                s.output.plots = self.output.plots.unwrap_or(false);
                                s.output.series_every_s = self.output.series_every_s.unwrap_or(0.01);
                                s.name = case_id(&s, seed.is_some());
                                s.validate(file)?;
                                out.push(s);
                            }
                        }
                    }
                }
            }
        }
        let mut ids: Vec<&str> = out.iter().map(|s| s.name.as_str()).collect();
        ids.sort();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(LabError::Invalid {
                file: file.to_path_buf(),
                key: "grid".into(),
                value: format!("case `{}` twice", w[0]),
                expected: "every case once (a value repeated in an axis?)".into(),
            });
        }
        Ok(out)
    }

    pub fn dir(&self) -> PathBuf {
        self.output.dir.clone().unwrap_or_else(|| PathBuf::from("out").join(sanitize(&self.name)))
    }
}

/// `calibrated_d10mm_600rpm_fr0.100` (and `_n24`, `_s3` when given as count or seed).
pub fn case_id(s: &Scenario, with_seed: bool) -> String {
    let mut id = format!("{}_d{}mm_{}rpm", s.coefficient_label(), trim(s.balls.diameter_m * 1e3), trim(s.run.rpm));
    match (s.balls.fill_ratio, s.balls.count) {
        (Some(f), _) => id += &format!("_fr{f:.3}"),
        (None, Some(n)) => id += &format!("_n{n}"),
        _ => {}
    }
    if with_seed {
        id += &format!("_s{}", s.run.seed);
    }
    sanitize(&id)
}

fn trim(v: f64) -> String {
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Writes the sweep folder (scenarios and manifest) for a sweep file; returns the manifest.
pub fn prepare(file: &Path, dir: &Path) -> Result<Manifest, LabError> {
    let sweep = SweepFile::load(file)?;
    let scenarios = sweep.expand(file)?;
    std::fs::create_dir_all(dir.join("cases")).map_err(io(dir))?;
    let text = std::fs::read_to_string(file).map_err(io(file))?;
    write_atomic(&dir.join("sweep.toml"), text.as_bytes())?;
    let mut cases = Vec::new();
    for s in scenarios {
        let case_dir = dir.join("cases").join(&s.name);
        let mut s = s;
        s.output.dir = Some(case_dir.clone());
        let rel = PathBuf::from("cases").join(&s.name).join("scenario.toml");
        let path = dir.join(&rel);
        // Keep an existing scenario file if it is the same case (a rerun); refuse to overwrite a
        // different one: it belongs to results already there.
        if let Ok(old) = Scenario::load(&path) {
            if old.fingerprint() != s.fingerprint() {
                return Err(LabError::Invalid {
                    file: path.clone(),
                    key: "scenario_fingerprint".into(),
                    value: format!("{:#x}", old.fingerprint()),
                    expected: format!("{:#x} for case `{}` of {} (choose another output folder)", s.fingerprint(), s.name, file.display()),
                });
            }
        }
        write_atomic(&path, s.to_toml().as_bytes())?;
        cases.push(Case { id: s.name.clone(), scenario: rel });
    }
    let manifest = Manifest { name: sweep.name.clone(), cases, checkpoint_every_s: sweep.output.checkpoint_every_s.unwrap_or(1.0) };
    let json = serde_json::to_string_pretty(&manifest).map_err(|e| LabError::Other(e.to_string()))?;
    write_atomic(&dir.join("manifest.json"), json.as_bytes())?;
    Ok(manifest)
}

pub fn load_manifest(dir: &Path) -> Result<Manifest, LabError> {
    let p = dir.join("manifest.json");
    let text = std::fs::read_to_string(&p).map_err(|e| LabError::Other(format!("{}: not a sweep folder ({e})", dir.display())))?;
    serde_json::from_str(&text).map_err(|e| LabError::Invalid {
        file: p.clone(),
        key: "manifest".into(),
        value: e.to_string(),
        expected: "a manifest written by `millstone sweep`".into(),
    })
}

/// Whether a case has results for exactly its scenario.
pub fn finished(dir: &Path, case: &Case) -> Result<Option<Results>, LabError> {
    let scen = Scenario::load(&dir.join(&case.scenario))?;
    crate::run::finished_results(&dir.join("cases").join(&case.id), &scen)
}

/// Runs one case: resumes its checkpoint if there is one, skips it if it is finished. The
/// case folder is the sweep's: what is there for another drive of the case is replaced.
pub fn run_case(dir: &Path, manifest: &Manifest, index: usize, progress: Option<Arc<AtomicU64>>) -> Result<Results, LabError> {
    let case = manifest.cases.get(index).ok_or_else(|| {
        LabError::Other(format!("{}: case index {index} out of range (0..{})", dir.display(), manifest.cases.len()))
    })?;
    let scen = dir.join(&case.scenario);
    let opts = RunOptions {
        quiet: true,
        force: true,
        checkpoint_every_s: Some(manifest.checkpoint_every_s),
        progress,
        settle_cache: Some(settle_cache(dir, &Scenario::load(&scen)?)),
        ..RunOptions::default()
    };
    crate::run::run_or_resume(&scen, &dir.join("cases").join(&case.id), &opts)
}

/// `" (N not stationary: a, b)"` for the cases `ids`, or nothing.
pub fn unsettled_note(ids: &[String]) -> String {
    if ids.is_empty() { String::new() } else { format!(" ({} not stationary: {})", ids.len(), ids.join(", ")) }
}

/// Indices of `keys` grouped by equal key, the groups in order of first appearance.
fn groups_by<K: PartialEq>(keys: &[K]) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (k, key) in keys.iter().enumerate() {
        match groups.iter_mut().find(|g| keys[g[0]] == *key) {
            Some(g) => g.push(k),
            None => groups.push(vec![k]),
        }
    }
    groups
}

/// Where a sweep keeps the settled state shared by the cases that settle alike (the same
/// scenario but for the rpm): they settle once, and each drives from there.
pub fn settle_cache(dir: &Path, s: &Scenario) -> PathBuf {
    dir.join("settled").join(format!("{:016x}.bin", s.settle_fingerprint()))
}

/// Runs every unfinished case on `jobs` workers, showing progress; returns the number run.
/// Cases that settle alike go to one worker, one after the other, so that the settling is
/// done once (bit-identical to each settling by itself).
pub fn run_local(dir: &Path, manifest: &Manifest, jobs: usize, quiet: bool) -> Result<usize, LabError> {
    let n = manifest.cases.len();
    let mut steps_total = Vec::new();
    let mut settle_steps = Vec::new();
    let mut cost = Vec::new();
    let mut unfinished = Vec::new();
    let mut keys = Vec::new();
    let mut unsettled_before = Vec::new();
    for (k, c) in manifest.cases.iter().enumerate() {
        let s = Scenario::load(&dir.join(&c.scenario))?;
        let (settle, ramp, drive) = crate::sim::phase_steps(&s);
        steps_total.push(settle + ramp + drive);
        settle_steps.push(settle);
        cost.push((s.run.settle_s + s.run.drive_s) / s.run.dt_s * (s.ball_count() as f64 + 10.0));
        match finished(dir, c)? {
            None => {
                unfinished.push((k, settle_cache(dir, &s)));
                keys.push(s.settle_fingerprint());
            }
            Some(r) if !r.steady_state.stationary => unsettled_before.push(c.id.clone()),
            Some(_) => {}
        }
    }
    // Unfinished cases grouped by their settling (manifest order within a group). The step
    // each case starts at: after the settling when it starts from a shared one (written by an
    // earlier case of its group, or already there), not from its own checkpoint.
    let mut first_step = vec![0u64; n];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for g in groups_by(&keys) {
        let cache_there = unfinished[g[0]].1.exists();
        let cases: Vec<usize> = g.iter().map(|&u| unfinished[u].0).collect();
        for (p, &k) in cases.iter().enumerate() {
            let fresh = !dir.join("cases").join(&manifest.cases[k].id).join("checkpoint.bin").exists();
            if fresh && (p > 0 || cache_there) {
                first_step[k] = settle_steps[k];
            }
        }
        groups.push(cases);
    }
    // Longest group first: the sweep ends sooner.
    let group_cost = |g: &Vec<usize>| g.iter().map(|&k| cost[k]).sum::<f64>();
    groups.sort_by(|a, b| group_cost(b).total_cmp(&group_cost(a)));
    let pending: Vec<usize> = groups.iter().flatten().copied().collect();
    let done_before = n - pending.len();
    // Work left per case, in ball-steps.
    let work: Vec<f64> =
        (0..n).map(|k| steps_total[k].saturating_sub(first_step[k]) as f64 * ball_weight(dir, &manifest.cases[k])).collect();
    let total_cost: f64 = pending.iter().map(|&k| work[k]).sum();
    let next = AtomicUsize::new(0);
    let progress: Vec<Arc<AtomicU64>> = (0..n).map(|_| Arc::new(AtomicU64::new(0))).collect();
    let running = Mutex::new(Vec::<usize>::new());
    let ended: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
    let finished_count = AtomicUsize::new(0);
    let workers = jobs.max(1);
    let workers_done = AtomicUsize::new(0);
    let errors = Mutex::new(Vec::<String>::new());
    let checkpoints = Mutex::new(Vec::<PathBuf>::new());
    let unsettled = Mutex::new(unsettled_before);
    let start = Instant::now();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                'groups: loop {
                    let slot = next.fetch_add(1, Ordering::SeqCst);
                    let Some(group) = groups.get(slot) else { break };
                    for &k in group {
                        if crate::interrupt::requested() {
                            break 'groups;
                        }
                        running.lock().unwrap().push(k);
                        let dir = dir.to_path_buf();
                        let m = manifest.clone();
                        let p = progress[k].clone();
                        let r = crate::sim::with_big_stack(move || run_case(&dir, &m, k, Some(p)));
                        running.lock().unwrap().retain(|&x| x != k);
                        match r {
                            Ok(r) if !r.steady_state.stationary => unsettled.lock().unwrap().push(manifest.cases[k].id.clone()),
                            Ok(_) => {}
                            Err(LabError::Interrupted { checkpoints: c }) => checkpoints.lock().unwrap().extend(c),
                            Err(e) => errors.lock().unwrap().push(format!("case {}: {e}", manifest.cases[k].id)),
                        }
                        ended[k].store(true, Ordering::SeqCst);
                        finished_count.fetch_add(1, Ordering::SeqCst);
                    }
                }
                workers_done.fetch_add(1, Ordering::SeqCst);
            });
        }
        // Progress, on this thread.
        let mut last = String::new();
        while workers_done.load(Ordering::SeqCst) < workers {
            std::thread::sleep(Duration::from_millis(200));
            if quiet {
                continue;
            }
            let done = finished_count.load(Ordering::SeqCst);
            let run_now = running.lock().unwrap().clone();
            let mut spent = 0.0;
            for &k in &pending {
                let frac = if ended[k].load(Ordering::SeqCst) {
                    1.0
                } else if run_now.contains(&k) {
                    let at = progress[k].load(Ordering::Relaxed).saturating_sub(first_step[k]) as f64;
                    (at / steps_total[k].saturating_sub(first_step[k]).max(1) as f64).min(1.0)
                } else {
                    0.0
                };
                spent += frac * work[k];
            }
            let wall = start.elapsed().as_secs_f64();
            let eta = if spent > 0.0 { wall * (total_cost - spent).max(0.0) / spent } else { f64::NAN };
            let names: Vec<String> = run_now
                .iter()
                .map(|&k| {
                    let f = progress[k].load(Ordering::Relaxed) as f64 / steps_total[k].max(1) as f64;
                    format!("{} {:.0}%", manifest.cases[k].id, 100.0 * f)
                })
                .collect();
            let line = format!(
                "sweep {}: {}/{} cases done{}, running [{}], about {} left",
                manifest.name,
                done_before + done,
                n,
                unsettled_note(&unsettled.lock().unwrap()),
                names.join(", "),
                fmt_duration(eta)
            );
            if line != last {
                eprintln!("{line}");
                last = line;
            }
        }
    });
    let errors = errors.into_inner().unwrap();
    if !errors.is_empty() {
        return Err(LabError::Other(format!("{} case(s) failed: {}", errors.len(), errors.join("; "))));
    }
    if crate::interrupt::requested() {
        return Err(LabError::Interrupted { checkpoints: checkpoints.into_inner().unwrap() });
    }
    Ok(pending.len())
}

fn ball_weight(dir: &Path, c: &Case) -> f64 {
    Scenario::load(&dir.join(&c.scenario)).map(|s| s.ball_count() as f64 + 10.0).unwrap_or(1.0)
}

pub fn fmt_duration(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    let s = s.round() as u64;
    if s >= 3600 {
        format!("{}h{:02}m", s / 3600, (s % 3600) / 60)
    } else if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{s}s")
    }
}

/// Writes a Slurm job-array script: each array task runs one case with this same binary.
pub fn emit_slurm(dir: &Path, manifest: &Manifest) -> Result<PathBuf, LabError> {
    let exe = std::env::current_exe().map_err(|e| LabError::Other(format!("cannot find the millstone binary: {e}")))?;
    let dir_abs = std::fs::canonicalize(dir).map_err(io(dir))?;
    std::fs::create_dir_all(dir_abs.join("logs")).map_err(io(&dir_abs))?;
    let n = manifest.cases.len();
    let script = format!(
        "#!/bin/bash
# millstone sweep `{name}`: {n} cases, one per array task. Submit with: sbatch {job}
#SBATCH --job-name=millstone-{name}
#SBATCH --array=0-{last}
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --output={dir}/logs/%a.out
#SBATCH --error={dir}/logs/%a.err
set -euo pipefail
exec {exe} run-case {dir} \"$SLURM_ARRAY_TASK_ID\"
",
        name = sanitize(&manifest.name),
        job = dir_abs.join("job.sbatch").display(),
        last = n.saturating_sub(1),
        dir = dir_abs.display(),
        exe = exe.display(),
    );
    let p = dir_abs.join("job.sbatch");
    write_atomic(&p, script.as_bytes())?;
    Ok(p)
}

/// A row of the collected table.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Collected {
    pub name: String,
    pub cases: Vec<Results>,
    pub missing: Vec<String>,
    /// The cases whose window is not stationary (`steady_state.stationary` false): `master`
    /// leaves them out of its means and fits unless told otherwise.
    #[serde(default)]
    pub unsettled: Vec<String>,
}

/// Gathers every case's results into DIR/collected.json and DIR/collected.csv.
pub fn collect(dir: &Path) -> Result<Collected, LabError> {
    let out = gather(dir)?;
    write_collected(&out, &dir.join("collected.json"), &dir.join("collected.csv"))?;
    Ok(out)
}

/// Every case's results of the sweep folder DIR (finished ones; the others listed as missing),
/// without writing anything.
pub fn gather(dir: &Path) -> Result<Collected, LabError> {
    let manifest = load_manifest(dir)?;
    let mut cases = Vec::new();
    let mut missing = Vec::new();
    for c in &manifest.cases {
        match finished(dir, c)? {
            Some(r) => cases.push(r),
            None => missing.push(c.id.clone()),
        }
    }
    let unsettled = cases.iter().filter(|r| !r.steady_state.stationary).map(|r| r.scenario.clone()).collect();
    Ok(Collected { name: manifest.name.clone(), cases, missing, unsettled })
}

/// Writes `c` as JSON and as a CSV table, one row per case (`stationary`: whether the case's
/// measured window is a steady state, `steady_state.stationary`).
pub fn write_collected(c: &Collected, json_path: &Path, csv_path: &Path) -> Result<(), LabError> {
    let json = serde_json::to_string_pretty(c).map_err(|e| LabError::Other(e.to_string()))?;
    write_atomic(json_path, json.as_bytes())?;
    let mut csv = String::from(
        "case,coefficients,diameter_m,fill_ratio,balls,rpm,collisions,f_coll_hz,f_per_ball_hz,mean_en_j,mean_et_j,mean_et_with_sliding_j,p_n_w,p_t_w,p_spec_n,p_spec_t,f_spec,drive_power_w,residual_rel,stationary\n",
    );
    for r in &c.cases {
        csv += &format!(
            "{},{},{},{},{},{},{},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.3e},{}\n",
            r.scenario,
            r.coefficient_set,
            r.diameter_m,
            r.fill_ratio,
            r.balls,
            r.rpm,
            r.collisions.all.count,
            r.collisions.frequency_hz,
            r.collisions.frequency_per_ball_hz,
            r.collisions.all.mean_normal_j,
            r.collisions.all.mean_tangential_j,
            r.mean_tangential_with_sliding_j,
            r.power.normal_w,
            r.power.tangential_w,
            r.master.p_spec_normal,
            r.master.p_spec_tangential,
            r.master.f_spec,
            r.drive.mean_power_w,
            r.ledger.residual_relative,
            r.steady_state.stationary
        );
    }
    write_atomic(csv_path, csv.as_bytes())
}

/// Settling simulated for an estimate, from the fill (its second half timed) [s].
const ESTIMATE_SETTLE_S: f64 = 0.05;
/// The estimate's ramp to the rpm [rad/s²]: faster than a run's (the ramp's own steps cost what
/// driving costs; they are not what is timed).
const ESTIMATE_RAMP_RAD_S2: f64 = 5000.0;
/// Driving at the rpm before the timed part, and the timed part [s].
const ESTIMATE_WARM_S: f64 = 0.02;
const ESTIMATE_DRIVE_S: f64 = 0.02;

/// Times one settling group: µs per step of settling (shared) and of driving, per case of `group`.
fn estimate_group(file: &Path, scenarios: &[Scenario], group: &[usize]) -> Result<Vec<(f64, f64)>, LabError> {
    let timed = |run: &mut crate::sim::Run, n: u64| -> Result<f64, LabError> {
        let t = Instant::now();
        run.world.run(n)?;
        Ok(t.elapsed().as_secs_f64() * 1e6 / n.max(1) as f64)
    };
    let fast = |k: usize| {
        let mut s = scenarios[k].clone();
        s.jar.ramp_rad_s2 = s.jar.ramp_rad_s2.max(ESTIMATE_RAMP_RAD_S2);
        s
    };
    let s0 = fast(group[0]);
    let dt = s0.run.dt_s;
    let mut run = crate::sim::Run::new(s0.clone(), file)?;
    let settle = (s0.run.settle_s.min(ESTIMATE_SETTLE_S) / dt) as u64;
    run.world.run(settle / 2)?;
    let settle_us = if settle > 1 { timed(&mut run, settle - settle / 2)? } else { 0.0 };
    let settled = crate::checkpoint::state_values(&mut run)?;
    let mut out = Vec::new();
    for &k in group {
        let s = fast(k);
        let mut run = crate::sim::Run::empty(s.clone(), file)?;
        crate::checkpoint::restore_state(&mut run, &settled)?;
        let ramp = millstone_kernel::rpm_to_rad_s(s.run.rpm) / s.jar.ramp_rad_s2;
        run.world.set_rpm(s.run.rpm).map_err(|e| LabError::Other(e.to_string()))?;
        run.world.run(((ramp + ESTIMATE_WARM_S) / dt) as u64)?;
        let drive_us = timed(&mut run, (ESTIMATE_DRIVE_S / dt) as u64)?;
        out.push((settle_us, drive_us));
    }
    Ok(out)
}


/// Estimated wall time of a sweep at its full durations: every case is simulated briefly and
/// its µs per step measured while settling (the jar at rest: a dense pile, more contacts) and
/// while driven at its rpm; the settling is counted once per group of cases that settle alike
/// (as [`run_local`] runs them), and the groups are scheduled longest first on `jobs` workers.
pub fn estimate(file: &Path, jobs: usize) -> Result<String, LabError> {
    let sweep = SweepFile::load(file)?;
    let scenarios = sweep.expand(file)?;
    struct Row {
        name: String,
        balls: usize,
        group: u64,
        settle_us: f64,
        drive_us: f64,
        settle_wall: f64,
        drive_wall: f64,
    }
    let keys: Vec<u64> = scenarios.iter().map(|s| s.settle_fingerprint()).collect();
    // Each settling group on one worker, the largest first: settled (and timed) once, then
    // every case of the group driven from a copy of that state.
    let mut order = groups_by(&keys);
    order.sort_by_key(|g| std::cmp::Reverse(scenarios[g[0]].ball_count()));
    let next = AtomicUsize::new(0);
    let timed_rows: Mutex<Vec<Option<(f64, f64)>>> = Mutex::new(vec![None; scenarios.len()]);
    let failed: Mutex<Option<LabError>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, order.len().max(1)) {
            std::thread::Builder::new()
                .stack_size(512 << 20)
                .spawn_scoped(scope, || loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    if k >= order.len() || failed.lock().unwrap().is_some() {
                        break;
                    }
                    match estimate_group(file, &scenarios, &order[k]) {
                        Ok(times) => {
                            let mut rows = timed_rows.lock().unwrap();
                            for (&i, t) in order[k].iter().zip(times) {
                                rows[i] = Some(t);
                            }
                        }
                        Err(e) => *failed.lock().unwrap() = Some(e),
                    }
                })
                .expect("spawn an estimate worker");
        }
    });
    if let Some(e) = failed.into_inner().unwrap() {
        return Err(e);
    }
    let mut rows: Vec<Row> = Vec::new();
    for (s, t) in scenarios.iter().zip(timed_rows.into_inner().unwrap()) {
        let (settle_us, drive_us) = t.expect("every group was timed");
        let (settle_steps, ramp_steps, drive_steps) = crate::sim::phase_steps(s);
        rows.push(Row {
            name: s.name.clone(),
            balls: s.ball_count(),
            group: s.settle_fingerprint(),
            settle_us,
            drive_us,
            settle_wall: settle_us * 1e-6 * settle_steps as f64,
            drive_wall: drive_us * 1e-6 * (ramp_steps + drive_steps) as f64,
        });
    }
    // Groups of cases that settle alike: settled once, then each case driven.
    let groups = groups_by(&rows.iter().map(|r| r.group).collect::<Vec<_>>());
    let makespan = |mut costs: Vec<f64>| {
        costs.sort_by(|a, b| b.total_cmp(a));
        let mut workers = vec![0.0f64; jobs.max(1)];
        for c in costs {
            let w = workers.iter_mut().min_by(|a, b| a.total_cmp(b)).unwrap();
            *w += c;
        }
        workers.iter().cloned().fold(0.0, f64::max)
    };
    let shared: Vec<f64> =
        groups.iter().map(|g| rows[g[0]].settle_wall + g.iter().map(|&k| rows[k].drive_wall).sum::<f64>()).collect();
    let unshared: Vec<f64> = rows.iter().map(|r| r.settle_wall + r.drive_wall).collect();
    let serial: f64 = shared.iter().sum();
    let serial_unshared: f64 = unshared.iter().sum();
    let mut out = format!(
        "estimate for sweep `{}` ({} cases in {} settling groups, settle {} s + drive {} s each) on {} worker(s):\n",
        sweep.name,
        rows.len(),
        groups.len(),
        scenarios.first().map(|s| s.run.settle_s).unwrap_or(0.0),
        scenarios.first().map(|s| s.run.drive_s).unwrap_or(0.0),
        jobs
    );
    out += &format!(
        "(timed per settling group: {ESTIMATE_SETTLE_S} s of settling from the fill, its second half timed; then per case a ramp at {ESTIMATE_RAMP_RAD_S2} rad/s², {ESTIMATE_WARM_S} s of driving, {ESTIMATE_DRIVE_S} s of driving timed; {jobs} group(s) at a time)\n"
    );
    out += "case,balls,settle_us_per_step,drive_us_per_step,settle_wall_s,drive_wall_s\n";
    for r in &rows {
        out += &format!("{},{},{:.3},{:.3},{:.3},{:.3}\n", r.name, r.balls, r.settle_us, r.drive_us, r.settle_wall, r.drive_wall);
    }
    out += &format!(
        "each case settling by itself: {} serial ({:.3} s), {} on {} workers\n",
        fmt_duration(serial_unshared),
        serial_unshared,
        fmt_duration(makespan(unshared)),
        jobs
    );
    let makespan = makespan(shared);
    out += &format!(
        "total (settling shared): {} serial ({:.3} s), {} on {} workers ({:.3} s)\n",
        fmt_duration(serial),
        serial,
        fmt_duration(makespan),
        jobs,
        makespan
    );
    Ok(out)
}
