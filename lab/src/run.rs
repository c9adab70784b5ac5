//! `millstone run`: a scenario from start (or a checkpoint) to results.

use crate::checkpoint::{self, LabState};
use crate::error::LabError;
use crate::fsutil::write_atomic;
use crate::map_window::MapCopies;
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
    /// Output folder (default: the checkpoint's folder with `resume`, else the scenario's).
    pub out: Option<PathBuf>,
    /// Replace the run the output folder holds (else it is refused: [`guard_folder`]).
    pub force: bool,
    /// Write ParaView files into this folder every `vtk_every` steps.
    pub vtk: Option<PathBuf>,
    pub vtk_every: u64,
    /// No progress bar, no summary on stdout.
    pub quiet: bool,
    /// Stop (as if killed) after this many steps of this invocation — for tests.
    pub stop_after_steps: Option<u64>,
    /// Stop as at Ctrl-C (checkpoint, no results) after this many steps of this invocation —
    /// for tests.
    pub interrupt_after_steps: Option<u64>,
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
    /// Steps of the whole run and its simulated time so far [s].
    pub total_steps: u64,
    pub time_s: f64,
    /// Stopped by Ctrl-C or SIGTERM: the checkpoint it wrote.
    pub interrupted: Option<PathBuf>,
}

/// The files that make a folder a run's: a folder holding one of them is not written into
/// by another run.
pub const RUN_FILES: [&str; 3] = ["results.json", "series.csv", "checkpoint.bin"];
/// The grid's copies for the maps over the window, beside a run's checkpoint
/// (`crate::map_window`).
pub const MAPS_FILE: &str = "maps.bin";

/// Which of [`RUN_FILES`] `dir` holds.
pub fn run_files(dir: &Path) -> Vec<&'static str> {
    RUN_FILES.iter().copied().filter(|f| dir.join(f).exists()).collect()
}

fn same_folder(a: &Path, b: &Path) -> bool {
    let canon = |p: &Path| std::fs::canonicalize(if p.as_os_str().is_empty() { Path::new(".") } else { p }).ok();
    match (canon(a), canon(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// A finished result is never overwritten: a new run refuses `out` when it holds a run, a
/// resumed one refuses any folder but its checkpoint's (and that one too when the run has
/// finished there), unless `force`. `resume` is the checkpoint being continued.
pub fn guard_folder(out: &Path, resume: Option<&Path>, force: bool) -> Result<(), LabError> {
    if force {
        return Ok(());
    }
    let held = run_files(out);
    let own = resume.map(|ck| same_folder(ck.parent().unwrap_or(Path::new(".")), out)).unwrap_or(false);
    if own {
        if held.contains(&"results.json") {
            return Err(LabError::Other(format!(
                "{}: this run has finished there; its results are not changed: continue it into another folder with --out DIR (or pass --force to replace them)",
                out.join("results.json").display()
            )));
        }
        return Ok(());
    }
    if held.is_empty() {
        return Ok(());
    }
    let what = if resume.is_some() { "another run" } else { "a run" };
    let resume_hint = if held.contains(&"checkpoint.bin") && !held.contains(&"results.json") && resume.is_none() {
        format!(", continue it with --resume {}", crate::interrupt::shell_quote(out.join("checkpoint.bin")))
    } else {
        String::new()
    };
    Err(LabError::Other(format!(
        "{}: holds {what} ({}), not overwritten: choose another --out DIR{resume_hint} or pass --force to replace it",
        out.display(),
        held.join(", ")
    )))
}

/// How often the series is published between checkpoints (wall time).
const PUBLISH_EVERY: std::time::Duration = std::time::Duration::from_secs(10);
/// Steps between two looks at the interrupt flag, the progress bar and the clock.
const CHUNK: u64 = 4_000;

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
    let out_dir = prepare_folder(opts, given.as_ref())?;
    let series_path = out_dir.join("series.csv");
    let ckpt_path = out_dir.join("checkpoint.bin");
    let (run, lab, mut series, resumed) = start(scenario_path, given, opts, &series_path)?;
    if resumed {
        series.restore_last(lab.series_last_energy, lab.series_last_time);
    }
    let clock = Clock { started, wall_before: lab.wall_time_s };
    let schedule = Schedule::new(&run, &lab, resumed, opts)?;
    let maps = maps_copies(&run, opts, &out_dir);
    let mut d = Driving { run, series, maps, collisions: None, schedule, ckpt_path, clock };
    d.start_outputs(opts, resumed)?;
    let interrupted = d.step_to_end(opts)?;
    d.finish(opts, interrupted, out_dir, &series_path)
}

/// The output folder of a run, checked ([`guard_folder`]), made, cleared of stale temporaries
/// and, with `--force`, of the replaced run's results.
fn prepare_folder(opts: &RunOptions, given: Option<&Scenario>) -> Result<PathBuf, LabError> {
    let out_dir = match (&opts.out, &opts.resume, given) {
        (Some(o), _, _) => o.clone(),
        (None, Some(ck), _) => ck.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf(),
        (None, None, Some(s)) => s.output_dir(),
        (None, None, None) => return Err(LabError::Other("a scenario file or --resume is needed".into())),
    };
    guard_folder(&out_dir, opts.resume.as_deref(), opts.force)?;
    std::fs::create_dir_all(&out_dir).map_err(crate::error::io(&out_dir))?;
    crate::fsutil::remove_stale_temporaries(&out_dir);
    let own_checkpoint = opts.resume.as_deref().is_some_and(|ck| same_folder(ck.parent().unwrap_or(Path::new(".")), &out_dir));
    if opts.force {
        // The run replaced: none of its files may pass for the new one's (a checkpoint being
        // continued in its own folder stays until the next one replaces it).
        let replaced: &[&str] = if own_checkpoint { &["results.json"] } else { &["results.json", "checkpoint.bin"] };
        for f in replaced {
            let p = out_dir.join(f);
            if p.exists() {
                std::fs::remove_file(&p).map_err(crate::error::io(&p))?;
            }
        }
    }
    Ok(out_dir)
}

/// The run to continue: from the checkpoint being resumed, from the settled state of a shared
/// settling, or new. The last value says whether it continues an earlier state.
fn start(scenario_path: Option<&Path>, given: Option<Scenario>, opts: &RunOptions, series_path: &Path) -> Result<(Run, LabState, Series, bool), LabError> {
    if let Some(ck) = &opts.resume {
        let (run, lab) = checkpoint::load(ck, given.as_ref())?;
        let from = ck.parent().unwrap_or(Path::new(".")).join("series.csv");
        let series = Series::resume(&from, series_path, lab.series_len, lab.series_hash)?;
        return Ok((run, lab, series, true));
    }
    let s = given.expect("a scenario without --resume (checked by run)");
    let cache = opts.settle_cache.as_deref().filter(|p| p.exists());
    let settled = cache.and_then(|c| start_settled(c, &s, series_path).map_err(|e| eprintln!("warning: {e}; `{}` settles by itself", s.name)).ok());
    Ok(match settled {
        Some((run, lab, series)) => (run, lab, series, true),
        None => (Run::new(s, scenario_path.unwrap())?, LabState::default(), Series::create(series_path)?, false),
    })
}

/// The wall time of the run, the invocations before this one included.
struct Clock {
    started: Instant,
    wall_before: f64,
}

impl Clock {
    fn wall(&self) -> f64 {
        self.wall_before + self.started.elapsed().as_secs_f64()
    }
}

/// The steps at which the run stops to write something, and where it stops.
struct Schedule {
    /// Steps between series rows, and the next row's step.
    series_every: u64,
    next_series: u64,
    /// Steps between checkpoints, and the next one's step.
    ckpt_every: Option<u64>,
    next_ckpt: Option<u64>,
    /// Steps between ParaView frames, the next frame's step (with `--vtk`), a frame's time [s].
    vtk_every: u64,
    next_vtk: Option<u64>,
    frame_s: f64,
    /// Where to save the settled state when the settling ends (a shared settling).
    settle_save: Option<PathBuf>,
    /// Stop as if killed, or as at Ctrl-C, at these steps (tests).
    budget_end: Option<u64>,
    interrupt_at: Option<u64>,
}

impl Schedule {
    fn new(run: &Run, lab: &LabState, resumed: bool, opts: &RunOptions) -> Result<Schedule, LabError> {
        let now = run.world.step_count();
        let settle_save = opts.settle_cache.clone().filter(|_| now < run.settle_steps);
        let dt = run.scenario.run.dt_s;
        let series_every = ((run.scenario.output.series_every_s / dt).round() as u64).max(1);
        let next_series = if resumed { lab.next_series_step } else { series_every };
        let ckpt_every = opts.checkpoint_every_s.map(|t| ((t / dt).round() as u64).max(1));
        let next_ckpt = ckpt_every.map(|k| (now / k + 1) * k);
        if opts.vtk.is_some() && opts.vtk_every == 0 {
            return Err(LabError::Other("--vtk-every 0: expected at least 1 step between frames".into()));
        }
        let vtk_every = opts.vtk_every.max(1);
        let next_vtk = opts.vtk.as_ref().map(|_| (now / vtk_every + 1) * vtk_every);
        let frame_s = vtk_every as f64 * dt;
        let budget_end = opts.stop_after_steps.map(|n| now + n);
        let interrupt_at = opts.interrupt_after_steps.map(|n| now + n);
        Ok(Schedule { series_every, next_series, ckpt_every, next_ckpt, vtk_every, next_vtk, frame_s, settle_save, budget_end, interrupt_at })
    }

    /// The step to advance to from `now` (at most [`CHUNK`] on), or `None` when the step
    /// budget is spent.
    fn target(&self, run: &Run, now: u64) -> Option<u64> {
        let mut target = (now + CHUNK).min(run.total_steps()).min(self.next_series);
        for t in [self.next_ckpt, self.next_vtk, self.interrupt_at].into_iter().flatten() {
            target = target.min(t);
        }
        if self.settle_save.is_some() && now < run.settle_steps {
            target = target.min(run.settle_steps);
        }
        if let Some(b) = self.budget_end {
            if now >= b {
                return None;
            }
            target = target.min(b);
        }
        Some(target)
    }
}

/// A run being driven to its end with what it writes on the way.
struct Driving {
    run: Run,
    series: Series,
    /// The grid's sums at the end of each revolution, for the maps over the window.
    maps: MapCopies,
    collisions: Option<crate::collisions_csv::CollisionCsv>,
    schedule: Schedule,
    ckpt_path: PathBuf,
    clock: Clock,
}

impl Driving {
    /// The first ParaView frame (its size announced) and the collisions CSV, if asked for.
    fn start_outputs(&mut self, opts: &RunOptions, resumed: bool) -> Result<(), LabError> {
        let (run, vtk_every) = (&self.run, self.schedule.vtk_every);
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
            crate::vtk::write_frame(dir, run, run.world.step_count() / vtk_every)?;
            crate::vtk::write_collections(dir, run.world.step_count() / vtk_every, self.schedule.frame_s)?;
        }
        let dt = run.scenario.run.dt_s;
        self.collisions = match &opts.collisions {
            Some(_) if resumed => return Err(no_collisions_on_resume()),
            Some(p) => Some(crate::collisions_csv::CollisionCsv::create(p, dt, run.settle_steps, run.drive_start(), run.world.mesh().is_some())?),
            None => None,
        };
        Ok(())
    }

    fn lab_state(&self) -> LabState {
        lab_state(&self.series, self.schedule.next_series, self.clock.wall())
    }

    /// Steps until the run is finished, interrupted (Ctrl-C, SIGTERM or the test's step) or out
    /// of its step budget; returns whether it was interrupted.
    fn step_to_end(&mut self, opts: &RunOptions) -> Result<bool, LabError> {
        let total = self.run.total_steps();
        let bar = progress_bar(opts.quiet, total, self.run.world.step_count());
        let wall_start = Instant::now();
        let mut published = Instant::now();
        let step_start = self.run.world.step_count();
        let mut interrupted = false;
        while !self.run.finished() {
            let now = self.run.world.step_count();
            if crate::interrupt::requested() || self.schedule.interrupt_at.is_some_and(|s| now >= s) {
                interrupted = true;
                break;
            }
            let Some(target) = self.schedule.target(&self.run, now) else { break };
            match &mut self.collisions {
                None => self.run.advance(target - now)?,
                Some(c) => {
                    self.run.advance_logging(target - now, &mut c.pending)?;
                    c.write_pending()?;
                }
            }
            self.write_due(opts, &mut published)?;
            let now = self.run.world.step_count();
            if let Some(p) = &opts.progress {
                p.store(now, std::sync::atomic::Ordering::Relaxed);
            }
            if let Some(b) = &bar {
                let wall = wall_start.elapsed().as_secs_f64();
                let rtf = if wall > 0.0 { (now - step_start) as f64 * self.run.scenario.run.dt_s / wall } else { 0.0 };
                b.set_position(now);
                b.set_message(format!(
                    "{} t = {:.3} s, {:.3}× real time",
                    match self.run.phase() {
                        Phase::Settle => "settling",
                        Phase::Ramp => "ramping ",
                        Phase::Drive => "driving ",
                    },
                    self.run.world.time(),
                    rtf
                ));
            }
        }
        self.series.publish()?;
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        if let Some(dir) = &opts.vtk {
            crate::vtk::write_collections(dir, self.run.world.step_count() / self.schedule.vtk_every, self.schedule.frame_s)?;
        }
        Ok(interrupted)
    }

    /// What is due at the step reached: a series row, a ParaView frame, a checkpoint, the
    /// settled state, the series published (every [`PUBLISH_EVERY`]).
    fn write_due(&mut self, opts: &RunOptions, published: &mut Instant) -> Result<(), LabError> {
        let now = self.run.world.step_count();
        let sc = &mut self.schedule;
        if now >= sc.next_series {
            let phase = self.run.phase();
            self.series.row(&mut self.run.world, phase)?;
            self.maps.after_row(now, self.run.world.time(), self.run.world.grid());
            sc.next_series += sc.series_every;
        }
        if let (Some(v), Some(dir)) = (sc.next_vtk, &opts.vtk) {
            if now >= v {
                crate::vtk::write_frame(dir, &self.run, now / sc.vtk_every)?;
                sc.next_vtk = Some(v + sc.vtk_every);
            }
        }
        if let (Some(c), Some(k)) = (self.schedule.next_ckpt, self.schedule.ckpt_every) {
            if now >= c {
                // The series and the grid's copies first: a checkpoint never refers to rows
                // or copies their files lack.
                self.series.publish()?;
                self.maps.publish()?;
                *published = Instant::now();
                let lab = self.lab_state();
                checkpoint::save(&self.ckpt_path, &mut self.run, lab)?;
                if let Some(dir) = &opts.vtk {
                    crate::vtk::write_collections(dir, now / self.schedule.vtk_every, self.schedule.frame_s)?;
                }
                self.schedule.next_ckpt = Some(c + k);
            }
        }
        if now == self.run.settle_steps {
            if let Some(cache) = self.schedule.settle_save.take() {
                let lab = self.lab_state();
                save_settled(&cache, &mut self.run, lab, &self.series)?;
            }
        }
        if published.elapsed() >= PUBLISH_EVERY {
            self.series.publish()?;
            *published = Instant::now();
        }
        Ok(())
    }

    /// After the last step: a checkpoint (interrupted), or results.json from the series'
    /// window, the plots and the summary (finished); nothing more when stopped early (tests).
    fn finish(mut self, opts: &RunOptions, interrupted: bool, out_dir: PathBuf, series_path: &Path) -> Result<Outcome, LabError> {
        let (steps, time_s, total_steps) = (self.run.world.step_count(), self.run.world.time(), self.run.total_steps());
        if interrupted {
            let lab = self.lab_state();
            self.maps.publish()?;
            checkpoint::save(&self.ckpt_path, &mut self.run, lab)?;
            if let Some(c) = &mut self.collisions {
                c.abandon();
            }
            let state_hash = self.run.world.state_hash();
            return Ok(Outcome { results: None, out_dir, state_hash, steps, total_steps, time_s, interrupted: Some(self.ckpt_path) });
        }
        if let Some(c) = &mut self.collisions {
            if self.run.finished() {
                c.finish()?;
            } else {
                c.abandon();
            }
        }
        let state_hash = self.run.world.state_hash();
        if !self.run.finished() {
            // Stopped early on purpose (tests): like a kill, no results.
            return Ok(Outcome { results: None, out_dir, state_hash, steps, total_steps, time_s, interrupted: None });
        }
        // A final checkpoint lets a later run extend the drive.
        if self.schedule.ckpt_every.is_some() {
            let lab = self.lab_state();
            self.maps.publish()?;
            checkpoint::save(&self.ckpt_path, &mut self.run, lab)?;
        }
        let (run, series) = (&mut self.run, &self.series);
        let mut res = results::compute(run, self.clock.wall());
        crate::window::apply(&mut res, &crate::window::Table::parse(&String::from_utf8_lossy(series.bytes()), series_path)?, &run.scenario)?;
        window_maps(&mut res, &self.maps, run);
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
            if let Some(c) = &self.collisions {
                println!("        {} ({} finished collisions, one row each)", c.path().display(), c.rows());
            }
        }
        Ok(Outcome { results: Some(res), out_dir, state_hash, steps, total_steps, time_s, interrupted: None })
    }
}

/// Runs `scenario_path` into `out` to its results, as a command that may be run again does
/// (`sweep`, `--seeds`, `predict --verify`): results already there for exactly this scenario
/// and drive are taken as they are, a checkpoint there is resumed, else the run starts anew;
/// a folder holding another run is refused unless `opts.force`.
pub fn run_or_resume(scenario_path: &Path, out: &Path, opts: &RunOptions) -> Result<Results, LabError> {
    let s = Scenario::load(scenario_path)?;
    if let Some(r) = finished_results(out, &s)? {
        return Ok(r);
    }
    let ckpt = out.join("checkpoint.bin");
    let resume = ckpt.exists().then_some(ckpt);
    let o = RunOptions { out: Some(out.to_path_buf()), resume, ..opts.clone() };
    // Its own checkpoint (or, forced, anything) is continued; any other run is refused.
    let o = RunOptions { force: opts.force || o.resume.is_some(), ..o };
    if !o.force {
        guard_folder(out, None, false)?;
    }
    let done = run(Some(scenario_path), &o)?;
    match (done.results, done.interrupted) {
        (Some(r), _) => Ok(r),
        (None, Some(ck)) => Err(LabError::Interrupted { checkpoints: vec![ck] }),
        (None, None) => Err(LabError::Other(format!("{}: the run stopped early", out.display()))),
    }
}

/// The results in `dir` if they are of exactly `s` (its fingerprint and drive).
pub fn finished_results(dir: &Path, s: &Scenario) -> Result<Option<Results>, LabError> {
    let p = dir.join("results.json");
    let Ok(text) = std::fs::read_to_string(&p) else { return Ok(None) };
    let r: Results = serde_json::from_str(&text).map_err(|e| LabError::Invalid {
        file: p.clone(),
        key: "results".into(),
        value: e.to_string(),
        expected: "results.json written by `millstone run`".into(),
    })?;
    let same = r.fingerprint == s.fingerprint() && (r.drive_s - s.run.drive_s).abs() <= 2.0 * s.run.dt_s;
    Ok(if same { Some(r) } else { None })
}

fn no_collisions_on_resume() -> LabError {
    LabError::Other("--collisions: not with --resume or a shared settling (the collisions before the checkpoint are not in it): run from the start".into())
}

/// Where the series rows of a settled state are kept.
fn settled_series(cache: &Path) -> PathBuf {
    cache.with_extension("series.csv")
}

/// Starts `scenario` from the settled state another case of the same settling left in
/// `cache`, its series rows published as `series_path`.
fn start_settled(cache: &Path, scenario: &Scenario, series_path: &Path) -> Result<(Run, LabState, Series), LabError> {
    let (run, lab) = checkpoint::load_settled(cache, scenario)?;
    let rows_path = settled_series(cache);
    let rows = std::fs::metadata(&rows_path).map_err(crate::error::io(&rows_path))?.len();
    if rows != lab.series_len {
        return Err(LabError::Checkpoint {
            file: rows_path,
            message: format!("series has {rows} bytes, the settled state expects {}", lab.series_len),
        });
    }
    let series = Series::resume(&rows_path, series_path, lab.series_len, lab.series_hash)?;
    Ok((run, lab, series))
}

/// Writes the settled state and its series rows (the rows first: the state marks both done).
/// The copies of the grid a run keeps for its maps (`maps.bin` in its folder): those of the
/// checkpoint it resumes (beside it), or none yet.
fn maps_copies(run: &Run, opts: &RunOptions, out_dir: &Path) -> MapCopies {
    let copies = MapCopies::new(&out_dir.join(MAPS_FILE), &run.scenario, run.drive_start());
    match &opts.resume {
        Some(ck) => copies.resume(&ck.parent().unwrap_or(Path::new(".")).join(MAPS_FILE), run.world.step_count()),
        None => copies.resume(Path::new(""), run.world.step_count()),
    }
}

/// The maps of `res` narrowed to its measured window (they cover the whole drive when the
/// run lacks the grid's copies for it: a run resumed from a checkpoint written without them).
fn window_maps(res: &mut Results, maps: &MapCopies, run: &Run) {
    let ss = &res.steady_state;
    let every = run.scenario.output.series_every_s;
    if let Some((g, from)) = maps.window(ss.start_s, ss.drive_start_s, every, run.world.grid()) {
        // To the run's end (the grid samples past the last series row).
        res.maps = results::Maps::of(&g, from - ss.drive_start_s, res.maps.to_s);
    }
}

fn save_settled(cache: &Path, run: &mut Run, lab: LabState, series: &Series) -> Result<(), LabError> {
    if let Some(dir) = cache.parent() {
        std::fs::create_dir_all(dir).map_err(crate::error::io(dir))?;
    }
    write_atomic(&settled_series(cache), &series.bytes()[..lab.series_len as usize])?;
    checkpoint::save(cache, run, lab)
}

fn lab_state(series: &Series, next_series: u64, wall_time_s: f64) -> LabState {
    let (e, t) = series.last();
    LabState {
        series_len: series.len(),
        next_series_step: next_series,
        series_last_energy: e,
        series_last_time: t,
        wall_time_s,
        series_hash: Some(series.hash()),
    }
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
    let started = Instant::now();
    let base = Scenario::load(scenario_path)?;
    let out_dir = opts.out.clone().unwrap_or_else(|| base.output_dir());
    guard_folder(&out_dir, None, opts.force)?;
    let mut paths = Vec::new();
    for k in 0..seeds as u64 {
        let mut s = base.clone();
        s.run.seed = base.run.seed + k;
        let dir = out_dir.join(format!("seed-{}", s.run.seed));
        let p = dir.join("scenario.toml");
        // A seed's folder is continued only with its own scenario.
        if let Ok(old) = Scenario::load(&p) {
            if old.fingerprint() != s.fingerprint() && !opts.force && !run_files(&dir).is_empty() {
                return Err(LabError::Other(format!(
                    "{}: holds a run of another scenario, not overwritten: choose another --out DIR or pass --force to replace it",
                    dir.display()
                )));
            }
        }
        std::fs::create_dir_all(&dir).map_err(crate::error::io(&dir))?;
        write_atomic(&p, s.to_toml().as_bytes())?;
        paths.push((p, dir));
    }
    let done = run_many(&paths, jobs, opts, |k, r| {
        if !opts.quiet {
            match r {
                Ok(_) => eprintln!("seed {}: done ({})", base.run.seed + k as u64, paths[k].1.display()),
                Err(LabError::Interrupted { .. }) => {}
                Err(e) => eprintln!("seed {}: {e}", base.run.seed + k as u64),
            }
        }
    });
    let all = collect_runs(done)?;
    let mut pooled = pool(&all)?;
    // The seeds ran side by side: the wall time is this command's, not their sum (at least
    // the longest seed's own, when a seed was finished by an earlier command).
    pooled.wall_time_s = pooled.wall_time_s.max(started.elapsed().as_secs_f64());
    pooled.real_time_factor = if pooled.wall_time_s > 0.0 { all.len() as f64 * pooled.simulated_s / pooled.wall_time_s } else { 0.0 };
    let json = serde_json::to_string_pretty(&pooled).map_err(|e| LabError::Other(e.to_string()))?;
    write_atomic(&out_dir.join("results.json"), json.as_bytes())?;
    if base.output.plots {
        // The pooled distributions and maps, and the drive power per revolution across the
        // seeds (each seed's own time series are in its folder).
        crate::plots::run_plots(&out_dir, &pooled)?;
        let series: Vec<PathBuf> = paths.iter().map(|(_, dir)| dir.join("series.csv")).collect();
        crate::plots::pooled_drive_power(&out_dir, &pooled, &series)?;
    }
    if !opts.quiet {
        print!("{}", seeds_table(&all));
        print!("{}", results::summary(&pooled));
        println!("  wrote {} (pooled over {seeds} seeds; each seed's own run in {}/seed-*/)", out_dir.join("results.json").display(), out_dir.display());
    }
    Ok(pooled)
}

/// One line per seed: its headline values over its own window, whether it is stationary, and
/// its own wall time.
pub fn seeds_table(runs: &[Results]) -> String {
    let mut s = String::from("per seed (each over its own window):\n  seed  Ē_n [J]      Ē_t + sliding [J]  f_coll/n_ball [1/s]  window [s]  stationary  wall [s]\n");
    for r in runs {
        s += &format!(
            "  {:<5} {:<12.4e} {:<18.4e} {:<20.1} {:<11.3} {:<11} {:.1}\n",
            r.seed,
            r.collisions.all.mean_normal_j,
            r.mean_tangential_with_sliding_j,
            r.collisions.frequency_per_ball_hz,
            r.steady_state.window_s,
            if r.steady_state.stationary { "yes" } else { "NO" },
            r.wall_time_s
        );
    }
    s += "pooled:\n";
    s
}

/// The results of runs in their order, or the first error; interrupted runs' checkpoints
/// gathered into one [`LabError::Interrupted`].
pub fn collect_runs(done: Vec<Result<Results, LabError>>) -> Result<Vec<Results>, LabError> {
    let mut checkpoints = Vec::new();
    let mut out = Vec::new();
    for r in done {
        match r {
            Ok(r) => out.push(r),
            Err(LabError::Interrupted { checkpoints: c }) => checkpoints.extend(c),
            Err(e) => return Err(e),
        }
    }
    if crate::interrupt::requested() || !checkpoints.is_empty() {
        return Err(LabError::Interrupted { checkpoints });
    }
    Ok(out)
}

/// Runs every (scenario file, output folder) of `list` to its results on up to `jobs`
/// threads with big stacks (quiet, options otherwise `opts`'), each as [`run_or_resume`]
/// does (finished ones taken, checkpoints continued), calling `on_done(k, result)` as each
/// ends; the results in the order of `list`. After Ctrl-C no new run starts: those not started
/// are [`LabError::Interrupted`] with no checkpoint.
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
                    let r = if crate::interrupt::requested() {
                        Err(LabError::Interrupted { checkpoints: Vec::new() })
                    } else {
                        let (p, dir) = &list[k];
                        run_or_resume(p, dir, &RunOptions { quiet: true, progress: None, ..opts.clone() })
                    };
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
        // Side by side, not one after the other: the longest seed's wall time (run_seeds takes
        // its own elapsed time when longer), one seed's simulated time (the mean).
        p.wall_time_s = p.wall_time_s.max(r.wall_time_s);
        p.simulated_s += r.simulated_s / n;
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
    p.maps.from_s = runs.iter().map(|r| r.maps.from_s).fold(f64::INFINITY, f64::min);
    p.maps.to_s = runs.iter().map(|r| r.maps.to_s).fold(0.0, f64::max);
    p.maps.granular_temperature = theta.iter().zip(&theta_n).map(|(t, c)| t.iter().zip(c).map(|(x, &k)| if k > 0 { Some(x / k as f64) } else { None }).collect()).collect();
    // Simulated time of all seeds per second of wall time.
    p.real_time_factor = if p.wall_time_s > 0.0 { n * p.simulated_s / p.wall_time_s } else { 0.0 };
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
    ss.note = if bad.is_empty() { "start_s is the latest of the seeds' starts; window_s, revolutions, counts and steps are summed over the seeds; drive_s and simulated_s are one seed's; wall_time_s is the whole command's (the seeds ran side by side), real_time_factor all seeds' simulated time per second of it".into() } else { bad.join("; ") };
    Ok(p)
}
