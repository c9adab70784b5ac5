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
    /// Write every finished collision into this CSV (see [`crate::collisions_csv`]).
    pub collisions: Option<PathBuf>,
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
    if opts.collisions.is_some() && opts.resume.is_some() {
        return Err(no_collisions_on_resume());
    }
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
    if opts.vtk.is_some() && opts.vtk_every == 0 {
        return Err(LabError::Other("--vtk-every 0: expected at least 1 step between frames".into()));
    }
    let vtk_every = opts.vtk_every.max(1);
    let mut next_vtk = opts.vtk.as_ref().map(|_| (run.world.step_count() / vtk_every + 1) * vtk_every);
    let frame_s = vtk_every as f64 * dt;
    if let Some(dir) = &opts.vtk {
        let frames = (run.total_steps().saturating_sub(run.world.step_count())) / vtk_every + 1;
        let bytes = frames * crate::vtk::frame_bytes(run.world.balls().len);
        // Said even with --quiet: it is about the disk.
        eprintln!(
            "VTK: {frames} frames ({} files) of about {:.1} kB each, {:.1} MB in total, into {}",
            2 * frames,
            crate::vtk::frame_bytes(run.world.balls().len) as f64 / 1e3,
            bytes as f64 / 1e6,
            dir.display()
        );
        crate::vtk::write_frame(dir, &run, run.world.step_count() / vtk_every)?;
        crate::vtk::write_collections(dir, run.world.step_count() / vtk_every, frame_s)?;
    }

    let mut collisions = match &opts.collisions {
        Some(_) if resumed => return Err(no_collisions_on_resume()),
        Some(p) => Some(crate::collisions_csv::CollisionCsv::create(p, dt, run.settle_steps, run.drive_start(), run.world.mesh().is_some())?),
        None => None,
    };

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
        match &mut collisions {
            None => run.advance(target - now)?,
            Some(c) => {
                run.advance_logging(target - now, &mut c.pending)?;
                c.write_pending()?;
            }
        }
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
                if let Some(dir) = &opts.vtk {
                    crate::vtk::write_collections(dir, now / vtk_every, frame_s)?;
                }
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
    if let Some(c) = &mut collisions {
        c.finish()?;
    }
    if let Some(dir) = &opts.vtk {
        crate::vtk::write_collections(dir, run.world.step_count() / vtk_every, frame_s)?;
    }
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
    let mut res = results::compute(&mut run, started.elapsed().as_secs_f64());
    crate::window::apply(&mut res, &crate::window::Table::read(&series_path)?, &run.scenario)?;
    let json = serde_json::to_string_pretty(&res).map_err(|e| LabError::Other(e.to_string()))?;
    write_atomic(&out_dir.join("results.json"), json.as_bytes())?;
    if run.scenario.output.plots {
        crate::plots::run_plots(&out_dir, &res)?;
    }
    if !opts.quiet {
        print!("{}", results::summary(&res));
        println!("  wrote {}", out_dir.join("results.json").display());
        println!("        {} (one row per {} s: ledger, collisions, drive, cumulative since driving started)", series_path.display(), run.scenario.output.series_every_s);
        if run.scenario.output.plots {
            println!("        {}/*.png, *.svg", out_dir.join("plots").display());
        }
        if let Some(c) = &collisions {
            println!("        {} ({} finished collisions, one row each)", c.path().display(), c.rows());
        }
    }
    Ok(Outcome { results: Some(res), out_dir, state_hash, steps })
}

fn no_collisions_on_resume() -> LabError {
    LabError::Other("--collisions: not with --resume or a shared settling (the collisions before the checkpoint are not in it): run from the start".into())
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

/// `millstone run SCENARIO --seeds N`: the scenario with seeds seed, seed + 1, … (independent
/// packings), run in parallel on up to `jobs` threads, each in `OUT/seed-<seed>/`, then pooled
/// into `OUT/results.json`: every headline value the mean over the seeds, its uncertainty the
/// 95 % interval of that mean across seeds (t with N − 1 degrees of freedom).
pub fn run_seeds(scenario_path: &Path, seeds: usize, jobs: usize, opts: &RunOptions) -> Result<Results, LabError> {
    if seeds < 2 {
        return Err(LabError::Other(format!("--seeds {seeds}: expected at least 2 (one seed is a plain run)")));
    }
    let base = Scenario::load(scenario_path)?;
    let out_dir = opts.out.clone().unwrap_or_else(|| base.output_dir());
    let mut paths = Vec::new();
    for k in 0..seeds as u64 {
        let mut s = base.clone();
        s.run.seed = base.run.seed + k;
        let dir = out_dir.join(format!("seed-{}", s.run.seed));
        std::fs::create_dir_all(&dir).map_err(crate::error::io(&dir))?;
        let p = dir.join("scenario.toml");
        write_atomic(&p, s.to_toml().as_bytes())?;
        paths.push((p, dir));
    }
    let done = run_many(&paths, jobs, opts, |k, r| {
        if !opts.quiet {
            match r {
                Ok(r) => eprintln!("seed {}: done, Ē_n {:.4e} J ({})", base.run.seed + k as u64, r.collisions.all.mean_normal_j, paths[k].1.display()),
                Err(e) => eprintln!("seed {}: {e}", base.run.seed + k as u64),
            }
        }
    });
    let all = done.into_iter().collect::<Result<Vec<_>, _>>()?;
    let pooled = pool(&all)?;
    let json = serde_json::to_string_pretty(&pooled).map_err(|e| LabError::Other(e.to_string()))?;
    write_atomic(&out_dir.join("results.json"), json.as_bytes())?;
    if !opts.quiet {
        print!("{}", results::summary(&pooled));
        println!("  wrote {} (pooled over {seeds} seeds; each seed's own run in {}/seed-*/)", out_dir.join("results.json").display(), out_dir.display());
    }
    Ok(pooled)
}

/// Runs every (scenario file, output folder) of `list` to the end on up to `jobs` threads with
/// big stacks (quiet, options otherwise `opts`'), calling `on_done(k, result)` as each ends;
/// the results in the order of `list`.
pub fn run_many(
    list: &[(PathBuf, PathBuf)],
    jobs: usize,
    opts: &RunOptions,
    on_done: impl Fn(usize, &Result<Results, LabError>) + Sync,
) -> Vec<Result<Results, LabError>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done: std::sync::Mutex<Vec<Option<Result<Results, LabError>>>> = std::sync::Mutex::new((0..list.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, list.len().max(1)) {
            std::thread::Builder::new()
                .stack_size(512 << 20)
                .spawn_scoped(scope, || loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    if k >= list.len() {
                        break;
                    }
                    let (p, dir) = &list[k];
                    let o = RunOptions { out: Some(dir.clone()), quiet: true, progress: None, ..opts.clone() };
                    let r = run(Some(p), &o).map(|o| o.results.expect("a finished run has results"));
                    on_done(k, &r);
                    done.lock().unwrap()[k] = Some(r);
                })
                .expect("spawn a run's thread");
        }
    });
    done.into_inner().unwrap().into_iter().map(|r| r.expect("every run ran")).collect()
}

/// Pools the results of independent runs of one scenario (different seeds): headline values
/// are the means over the runs and their uncertainty the across-run 95 % interval; counts,
/// histograms and map samples are summed, maps averaged over the runs.
pub fn pool(runs: &[Results]) -> Result<Results, LabError> {
    use crate::window::{get, set, HEADLINE};
    let values: Vec<serde_json::Value> = runs.iter().map(|r| serde_json::to_value(r).map_err(|e| LabError::Other(e.to_string()))).collect::<Result<_, _>>()?;
    let mut v = values[0].clone();
    let mut unc = serde_json::Value::Object(Default::default());
    for path in HEADLINE {
        let xs: Vec<f64> = values.iter().filter_map(|r| get(r, path)).collect();
        if xs.len() == runs.len() {
            if let Some(i) = crate::stats::independent_interval(&xs) {
                set(&mut v, path, serde_json::Value::from(i.value));
                set(&mut unc, path, serde_json::Value::from(i.half_width));
            }
        }
    }
    let mut p: Results = serde_json::from_value(v).map_err(|e| LabError::Other(e.to_string()))?;
    let n = runs.len() as f64;
    for k in [&mut p.collisions.ball_ball, &mut p.collisions.ball_wall, &mut p.collisions.all] {
        k.count = 0;
    }
    p.steps = 0;
    p.wall_time_s = 0.0;
    p.simulated_s = 0.0;
    let d = &mut p.distributions;
    for h in [&mut d.ball_ball_normal, &mut d.ball_ball_tangential, &mut d.ball_wall_normal, &mut d.ball_wall_tangential] {
        h.iter_mut().for_each(|c| *c = 0);
    }
    p.maps.samples = 0;
    for row in p.maps.occupancy.iter_mut() {
        row.iter_mut().for_each(|c| *c = 0.0);
    }
    let mut theta_n = vec![vec![0usize; p.maps.nx]; p.maps.ny];
    let mut theta = vec![vec![0.0; p.maps.nx]; p.maps.ny];
    for r in runs {
        p.collisions.ball_ball.count += r.collisions.ball_ball.count;
        p.collisions.ball_wall.count += r.collisions.ball_wall.count;
        p.collisions.all.count += r.collisions.all.count;
        p.steps += r.steps;
        p.wall_time_s += r.wall_time_s;
        p.simulated_s += r.simulated_s;
        let (a, b) = (&mut p.distributions, &r.distributions);
        for (h, g) in [
            (&mut a.ball_ball_normal, &b.ball_ball_normal),
            (&mut a.ball_ball_tangential, &b.ball_ball_tangential),
            (&mut a.ball_wall_normal, &b.ball_wall_normal),
            (&mut a.ball_wall_tangential, &b.ball_wall_tangential),
        ] {
            h.iter_mut().zip(g).for_each(|(x, y)| *x += y);
        }
        p.maps.samples += r.maps.samples;
        for (row, (o, t)) in r.maps.occupancy.iter().zip(&r.maps.granular_temperature).enumerate() {
            for col in 0..o.len() {
                p.maps.occupancy[row][col] += o[col] / n;
                if let Some(x) = t[col] {
                    theta[row][col] += x;
                    theta_n[row][col] += 1;
                }
            }
        }
    }
    p.maps.granular_temperature = theta.iter().zip(&theta_n).map(|(t, c)| t.iter().zip(c).map(|(x, &k)| if k > 0 { Some(x / k as f64) } else { None }).collect()).collect();
    p.real_time_factor = if p.wall_time_s > 0.0 { p.simulated_s / p.wall_time_s } else { 0.0 };
    p.uncertainty = unc;
    p.seeds = runs.iter().map(|r| r.seed).collect();
    let ss = &mut p.steady_state;
    ss.stationary = runs.iter().all(|r| r.steady_state.stationary);
    ss.start_s = runs.iter().map(|r| r.steady_state.start_s).fold(f64::NAN, f64::max);
    ss.revolutions = runs.iter().map(|r| r.steady_state.revolutions).sum();
    ss.window_s = runs.iter().map(|r| r.steady_state.window_s).sum();
    ss.method = format!(
        "{} independent packings (seeds); each value the mean of the seeds' window values, its interval t_{{{}}} s/√{} across seeds; each seed's window as in its own results.json",
        runs.len(),
        runs.len() - 1,
        runs.len()
    );
    let bad: Vec<String> = runs.iter().filter(|r| !r.steady_state.stationary).map(|r| format!("seed {}: {}", r.seed, r.steady_state.note)).collect();
    ss.note = if bad.is_empty() { "start_s is the latest of the seeds' starts; window_s, revolutions, counts, steps and wall time are summed over the seeds, drive_s is one seed's".into() } else { bad.join("; ") };
    Ok(p)
}
