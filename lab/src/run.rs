//! `millstone run`: a scenario from start (or a checkpoint) to results.

use crate::checkpoint::{self, LabState};
use crate::error::LabError;
use crate::fsutil::write_atomic;
use crate::results::{self, Results};
use crate::scenario::Scenario;
use crate::series::Series;
use crate::sim::{Phase, Run};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Write a checkpoint every this much simulated time [s].
    pub checkpoint_every_s: Option<f64>,
    /// Continue from this checkpoint.
    pub resume: Option<PathBuf>,
    /// Output folder (default: the scenario's).
    pub out: Option<PathBuf>,
    /// Write ParaView files into this folder every `vtk_every` steps.
    pub vtk: Option<PathBuf>,
    pub vtk_every: u64,
    /// No progress bar, no summary on stdout.
    pub quiet: bool,
    /// Stop (as if killed) after this many steps of this invocation — for tests.
    pub stop_after_steps: Option<u64>,
    /// Updated with the step count as the run goes (for a sweep's progress display).
    pub progress: Option<std::sync::Arc<std::sync::atomic::AtomicU64>>,
    /// The settled state of this scenario's settling (see [`Scenario::settle_fingerprint`]):
    /// start from it if it is there, else write it when the settling ends. The series rows of
    /// the settling sit beside it (`.series.csv`).
    pub settle_cache: Option<PathBuf>,
}

/// What a run left behind.
pub struct Outcome {
    pub results: Option<Results>,
    pub out_dir: PathBuf,
    pub state_hash: u64,
    pub steps: u64,
}

/// Runs a scenario (or resumes a checkpoint) to the end and writes its outputs.
pub fn run(scenario_path: Option<&Path>, opts: &RunOptions) -> Result<Outcome, LabError> {
    let started = Instant::now();
    let given = match scenario_path {
        Some(p) => Some(Scenario::load(p)?),
        None => None,
    };
    let (mut run, lab, resumed) = match &opts.resume {
        Some(ck) => {
            let (run, lab) = checkpoint::load(ck, given.as_ref())?;
            (run, lab, true)
        }
        None => {
            let s = given.clone().ok_or_else(|| LabError::Other("a scenario file or --resume is needed".into()))?;
            let cache = opts.settle_cache.as_deref().filter(|p| p.exists());
            let out = opts.out.clone().unwrap_or_else(|| s.output_dir());
            let settled = cache.and_then(|c| {
                start_settled(c, &s, &out).map_err(|e| eprintln!("warning: {e}; `{}` settles by itself", s.name)).ok()
            });
            match settled {
                Some((run, lab)) => (run, lab, true),
                None => (Run::new(s, scenario_path.unwrap())?, LabState::default(), false),
            }
        }
    };
    let out_dir = opts.out.clone().unwrap_or_else(|| run.scenario.output_dir());
    std::fs::create_dir_all(&out_dir).map_err(crate::error::io(&out_dir))?;
    let mut settle_save = opts.settle_cache.clone().filter(|_| run.world.step_count() < run.settle_steps);
    let series_path = out_dir.join("series.csv");
    let mut series = Series::open(&series_path, if resumed { Some(lab.series_len) } else { None })?;
    if resumed {
        series.restore_last(lab.series_last_energy, lab.series_last_time);
    }
    let dt = run.scenario.run.dt_s;
    let series_every = ((run.scenario.output.series_every_s / dt).round() as u64).max(1);
    let mut next_series = if resumed { lab.next_series_step } else { series_every };
    let ckpt_every = opts.checkpoint_every_s.map(|t| ((t / dt).round() as u64).max(1));
    let ckpt_path = out_dir.join("checkpoint.bin");
    let mut next_ckpt = ckpt_every.map(|k| (run.world.step_count() / k + 1) * k);
    let vtk_every = opts.vtk_every.max(1);
    let mut next_vtk = opts.vtk.as_ref().map(|_| (run.world.step_count() / vtk_every + 1) * vtk_every);
    if let Some(dir) = &opts.vtk {
        crate::vtk::write_frame(dir, &run, run.world.step_count() / vtk_every)?;
    }

    let total = run.total_steps();
    let bar = progress_bar(opts.quiet, total, run.world.step_count());
    let budget_end = opts.stop_after_steps.map(|n| run.world.step_count() + n);
    let wall_start = Instant::now();
    let step_start = run.world.step_count();
    const CHUNK: u64 = 20_000;
    while !run.finished() {
        let now = run.world.step_count();
        let mut target = (now + CHUNK).min(total).min(next_series);
        if let Some(c) = next_ckpt {
            target = target.min(c);
        }
        if let Some(v) = next_vtk {
            target = target.min(v);
        }
        if settle_save.is_some() && now < run.settle_steps {
            target = target.min(run.settle_steps);
        }
        if let Some(b) = budget_end {
            if now >= b {
                break;
            }
            target = target.min(b);
        }
        run.advance(target - now)?;
        let now = run.world.step_count();
        if now >= next_series {
            let phase = run.phase();
            series.row(&mut run.world, phase)?;
            next_series += series_every;
        }
        if let (Some(v), Some(dir)) = (next_vtk, &opts.vtk) {
            if now >= v {
                crate::vtk::write_frame(dir, &run, now / vtk_every)?;
                next_vtk = Some(v + vtk_every);
            }
        }
        if let (Some(c), Some(k)) = (next_ckpt, ckpt_every) {
            if now >= c {
                series.flush()?;
                checkpoint::save(&ckpt_path, &mut run, lab_state(&series, next_series))?;
                next_ckpt = Some(c + k);
            }
        }
        if let Some(cache) = &settle_save {
            if now == run.settle_steps {
                series.flush()?;
                save_settled(cache, &mut run, lab_state(&series, next_series), &series_path)?;
                settle_save = None;
            }
        }
        if let Some(p) = &opts.progress {
            p.store(now, std::sync::atomic::Ordering::Relaxed);
        }
        if let Some(b) = &bar {
            let wall = wall_start.elapsed().as_secs_f64();
            let rtf = if wall > 0.0 { (now - step_start) as f64 * dt / wall } else { 0.0 };
            b.set_position(now);
            b.set_message(format!(
                "{} t = {:.3} s, {:.3}× real time",
                match run.phase() {
                    Phase::Settle => "settling",
                    Phase::Ramp => "ramping ",
                    Phase::Drive => "driving ",
                },
                run.world.time(),
                rtf
            ));
        }
    }
    series.flush()?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let state_hash = run.world.state_hash();
    let steps = run.world.step_count();
    if !run.finished() {
        // Stopped early on purpose (tests): like a kill, no results.
        return Ok(Outcome { results: None, out_dir, state_hash, steps });
    }
    // A final checkpoint lets a later run extend the drive.
    if ckpt_every.is_some() {
        checkpoint::save(&ckpt_path, &mut run, lab_state(&series, next_series))?;
    }
    let res = results::compute(&mut run, started.elapsed().as_secs_f64());
    let json = serde_json::to_string_pretty(&res).map_err(|e| LabError::Other(e.to_string()))?;
    write_atomic(&out_dir.join("results.json"), json.as_bytes())?;
    if run.scenario.output.plots {
        crate::plots::run_plots(&out_dir, &res)?;
    }
    if !opts.quiet {
        print!("{}", results::summary(&res));
        println!("  wrote {}", out_dir.join("results.json").display());
    }
    Ok(Outcome { results: Some(res), out_dir, state_hash, steps })
}

/// Where the series rows of a settled state are kept.
fn settled_series(cache: &Path) -> PathBuf {
    cache.with_extension("series.csv")
}

/// Starts `scenario` from the settled state another case of the same settling left in
/// `cache`, its series rows copied into `out_dir`.
fn start_settled(cache: &Path, scenario: &Scenario, out_dir: &Path) -> Result<(Run, LabState), LabError> {
    let (run, lab) = checkpoint::load_settled(cache, scenario)?;
    let rows_path = settled_series(cache);
    let rows = std::fs::read(&rows_path).map_err(crate::error::io(&rows_path))?;
    if rows.len() as u64 != lab.series_len {
        return Err(LabError::Checkpoint {
            file: rows_path,
            message: format!("series has {} bytes, the settled state expects {}", rows.len(), lab.series_len),
        });
    }
    std::fs::create_dir_all(out_dir).map_err(crate::error::io(out_dir))?;
    write_atomic(&out_dir.join("series.csv"), &rows)?;
    Ok((run, lab))
}

/// Writes the settled state and its series rows (the rows first: the state marks both done).
fn save_settled(cache: &Path, run: &mut Run, lab: LabState, series_path: &Path) -> Result<(), LabError> {
    if let Some(dir) = cache.parent() {
        std::fs::create_dir_all(dir).map_err(crate::error::io(dir))?;
    }
    let mut rows = std::fs::read(series_path).map_err(crate::error::io(series_path))?;
    rows.truncate(lab.series_len as usize);
    write_atomic(&settled_series(cache), &rows)?;
    checkpoint::save(cache, run, lab)
}

fn lab_state(series: &Series, next_series: u64) -> LabState {
    let (e, t) = series.last();
    LabState { series_len: series.len(), next_series_step: next_series, series_last_energy: e, series_last_time: t }
}

fn progress_bar(quiet: bool, total: u64, at: u64) -> Option<indicatif::ProgressBar> {
    if quiet {
        return None;
    }
    let b = indicatif::ProgressBar::new(total);
    b.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {percent:>3}% {msg} [{elapsed_precise}, eta {eta}]")
            .expect("valid template"),
    );
    b.set_position(at);
    Some(b)
}
