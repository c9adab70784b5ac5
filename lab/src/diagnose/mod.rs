//! `millstone diagnose EXPERIMENT MEASURED`: measured calibration-rig data against the model —
//! does the baseline explain it within its noise, and if not, what is missing, how much better
//! the model becomes with it, and the extended model to run the mill with.
//!
//! The contract for the data and the report is `docs/diagnose.md` (the measured-data format).
//! [`diagnose`] runs these stages, one function each:
//!
//! 1. data checks ([`data`]): outlier frames, clock offsets, gaps, changing noise — handled
//!    before any physics;
//! 2. noise from the frames alone ([`stats::estimate_noise`]);
//! 3. numerics: the time step and the simulation's own error (baseline at dt and dt/2);
//! 4. baseline verdict: the baseline's residual against the noise, its significance (with the
//!    residuals' autocorrelation) and its size against the model-form tolerance
//!    ([`stats::variance_test`]);
//! 5. residual signatures ([`signatures`]);
//! 6. candidate fits ([`fit`]): every cause of the vocabulary ([`model`]) on the fit runs,
//!    multi-start Levenberg–Marquardt ([`lm`]) within bounds, in parallel;
//! 7. selection ([`select`]): held-out error with its uncertainty, then the fewest added
//!    parameters; the verdict and its evidence;
//! 8. report.json ([`report`]), plots ([`plots`]) and the extended model.

pub mod data;
pub mod error;
pub mod experiment;
pub(crate) mod fit;
pub mod independent;
pub mod lm;
pub mod measured;
pub mod model;
pub mod plots;
pub mod report;
pub mod rig;
pub mod select;
pub mod signatures;
pub mod stats;
pub mod synth;

pub use error::DiagnoseError;
pub use experiment::{Experiment, Rig, RunSpec};
pub use measured::{Measured, RunFrames};
pub use model::{Cause, Extension, ModelSpec, Param};
pub use report::Report;

use crate::error::LabError;
use fit::{axis_series, fit_candidate, sse, Context, Fitted, Skipped};
use model::extension_params_of;
use report::*;
use rig::SimSettings;
use stats::{format_p, NoiseEstimate, VarianceTest, ALPHA};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The default model-form tolerance [m]: an excess residual up to this RMS per coordinate
/// beyond the noise is not a discrepancy (docs/diagnose.md, "Size and significance").
pub const DEFAULT_TOLERANCE_M: f64 = 2.5e-4;

/// Arguments of `millstone diagnose`.
#[derive(Clone, Debug, clap::Args)]
pub struct DiagnoseArgs {
    /// experiment.toml (the rig, the ball, the baseline model, the runs).
    pub experiment: PathBuf,
    /// measured.csv (run, t_s, x_m, y_m, z_m).
    pub measured: PathBuf,
    /// Write the report (JSON) here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write plots into this folder.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Write the extended model as a scenario fragment.
    #[arg(long)]
    pub model_out: Option<PathBuf>,
    /// Model-form tolerance [mm]: a residual whose RMS per coordinate exceeds the noise by no more
    /// than this is `consistent` even when significant (default 0.25, docs/diagnose.md).
    #[arg(long, default_value_t = 1e3 * DEFAULT_TOLERANCE_M)]
    pub tolerance_mm: f64,
}

/// What `diagnose` does besides the report.
#[derive(Clone, Debug)]
pub struct Options {
    pub json: Option<PathBuf>,
    pub plots: Option<PathBuf>,
    pub model_out: Option<PathBuf>,
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Print progress and the summary to stderr.
    pub verbose: bool,
    /// Start the time-step choice at this step instead of the largest the kernel accepts.
    pub time_step_s: Option<f64>,
    /// The model-form tolerance [m] ([`DEFAULT_TOLERANCE_M`]).
    pub tolerance_m: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options { json: None, plots: None, model_out: None, threads: 0, verbose: false, time_step_s: None, tolerance_m: DEFAULT_TOLERANCE_M }
    }
}

pub fn main(args: &DiagnoseArgs) -> Result<(), LabError> {
    if !(args.tolerance_mm.is_finite() && args.tolerance_mm >= 0.0) {
        return Err(DiagnoseError::Other(format!("--tolerance-mm {}: expected a finite length >= 0 in mm", args.tolerance_mm)).into());
    }
    let opts = Options {
        json: args.json.clone(),
        plots: args.plots.clone(),
        model_out: args.model_out.clone(),
        threads: 0,
        verbose: true,
        time_step_s: None,
        tolerance_m: 1e-3 * args.tolerance_mm,
    };
    let report = diagnose_files(&args.experiment, &args.measured, &opts)?;
    println!("{}", summary(&report));
    Ok(())
}

/// Reads both files and diagnoses them.
pub fn diagnose_files(experiment: &Path, measured: &Path, opts: &Options) -> Result<Report, DiagnoseError> {
    let exp = Experiment::load(experiment)?;
    let meas = Measured::load(measured, &exp, experiment)?;
    diagnose(&exp, experiment, &meas, opts)
}

/// A one-paragraph summary of a report.
pub fn summary(r: &Report) -> String {
    let mut s = format!(
        "{}: verdict {} ({}, excess {:.3} mm over the noise, tolerance {:.3} mm); cause {} (confidence {:.2}); baseline held-out RMSE {:.3} mm, extended {:.3} mm, gain {:.3} [{:.3}, {:.3}] on the excess over the noise (RMSE ratio {:.3})",
        r.experiment,
        r.verdict,
        format_p(r.baseline.test.p_value),
        1e3 * r.baseline.test.excess_rms_m,
        1e3 * r.baseline.test.tolerance_m,
        r.cause,
        r.confidence,
        1e3 * r.baseline.heldout_rmse_m,
        1e3 * r.extended.heldout_rmse_m,
        r.gain,
        r.gain_interval[0],
        r.gain_interval[1],
        r.rmse_gain
    );
    for d in &r.data_issues {
        s.push_str(&format!("\n  data issue, run {}: {}: {}", d.run, d.kind, d.detail));
    }
    if !r.extended.parameters.is_empty() {
        let p: Vec<String> = r
            .extended
            .parameters
            .iter()
            .map(|(k, v)| format!("{k} = {v:.4e} ± {:.1e}", r.extended.uncertainties.get(k).copied().unwrap_or(f64::NAN)))
            .collect();
        s.push_str(&format!("\n  parameters: {}", p.join(", ")));
    }
    s.push_str(&format!("\n  evidence: {}", r.evidence));
    s
}

/// Runs `f` on each item with `threads` workers (scoped threads, a shared index).
pub(crate) fn par_map<T: Sync, R: Send>(items: &[T], threads: usize, f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let n = items.len();
    let threads = threads.max(1).min(n.max(1));
    if threads <= 1 {
        return items.iter().map(f).collect();
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<std::sync::Mutex<Option<R>>> = (0..n).map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if k >= n {
                    break;
                }
                let r = f(&items[k]);
                *results[k].lock().unwrap() = Some(r);
            });
        }
    });
    results.into_iter().map(|m| m.into_inner().unwrap().expect("every item is mapped")).collect()
}

fn threads(opts: &Options) -> usize {
    if opts.threads > 0 { opts.threads } else { std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) }
}

/// The fit runs and the held-out runs: every third run (at least one) is held out. With a
/// single run there is nothing to hold out: the run is both (and the report says so).
fn split(n: usize) -> (Vec<usize>, Vec<usize>) {
    if n == 1 {
        return (vec![0], vec![0]);
    }
    let n_hold = ((n as f64 / 3.0).round() as usize).max(1);
    let mut hold: Vec<usize> = (0..n_hold).map(|i| ((i as f64 + 0.5) * n as f64 / n_hold as f64) as usize).collect();
    hold.dedup();
    let fit = (0..n).filter(|k| !hold.contains(k)).collect();
    (fit, hold)
}

const SPLIT_RULE: &str = "every third run of the experiment's order is held out (runs at positions ⌊(i + ½) n / m⌋, \
m = max(1, round(n/3))); candidates are fitted on the others and compared on the held-out runs; a single run is both \
(no independent check)";

fn rmse(sse: f64, frames: usize) -> f64 {
    (sse / frames.max(1) as f64).sqrt()
}

/// Diagnoses parsed data. `exp_file` names the experiment in errors.
pub fn diagnose(exp: &Experiment, exp_file: &Path, raw: &Measured, opts: &Options) -> Result<Report, DiagnoseError> {
    let t0 = Instant::now();
    let threads = threads(opts);
    let say = |s: String| {
        if opts.verbose {
            eprintln!("diagnose: {s}");
        }
    };
    let dt0 = first_time_step(exp, exp_file, opts)?;
    let checked = data::check(exp, exp_file, raw, dt0)?;
    for d in &checked.issues {
        say(format!("data issue, run {}: {}: {}", d.run, d.kind, d.detail));
    }
    let meas = &checked.meas;
    let noise = noise_stage(meas, &checked.issues)?;
    say(format!("{} runs, {} frames, tracking noise σ = {:.3} mm", exp.runs.len(), meas.frames(), 1e3 * noise.sigma_m));
    if noise.runs_weighted {
        let each: Vec<String> = exp.runs.iter().zip(&noise.per_run_m).map(|(r, s)| format!("run {} {:.3} mm", r.id, 1e3 * s)).collect();
        say(format!("the runs are weighted by their own noise: {}", each.join(", ")));
    }
    let num = numerics_stage(exp, exp_file, meas, &noise, dt0, threads, &say)?;
    let (fit_runs, heldout_runs) = split(exp.runs.len());
    let total = |s: f64| (s * s + num.error_m.powi(2)).sqrt();
    let ctx = Context {
        exp,
        exp_file,
        meas,
        settings: SimSettings::for_experiment(exp, num.dt),
        sigma_total: total(noise.sigma_m),
        sigma_run: (0..exp.runs.len()).map(|k| total(noise.run_sigma(k))).collect(),
        fit_runs,
        heldout_runs,
        t_limit: f64::INFINITY,
        threads,
    };
    let base = baseline_stage(&ctx, &num, &noise, opts.tolerance_m);
    say(format!(
        "baseline RMSE {:.3} mm (noise alone: {:.3} mm); F = {:.3}, {}, excess {:.3} mm (tolerance {:.3} mm): {}",
        1e3 * base.rmse_m,
        1e3 * 3f64.sqrt() * ctx.sigma_total,
        base.test.variance_ratio,
        format_p(base.test.p_value),
        1e3 * base.test.excess_rms_m,
        1e3 * opts.tolerance_m,
        if base.test.consistent { "consistent" } else { "discrepancy" }
    ));
    let sigs = signatures_stage(exp, meas, &num.baseline, noise.sigma_m);
    let (fitted, skipped) = candidates_stage(&ctx, &noise, threads, &say)?;
    let (fit_w, held_w) = (ctx.weights(&ctx.fit_runs), ctx.weights(&ctx.heldout_runs));
    let weights = select::Weights { fit: &fit_w, heldout: &held_w };
    // Rule 1's exception needs to know whether misfit leaves something to explain on the held-out runs.
    let misfit_leaves_excess = fitted
        .iter()
        .find(|f| f.cause == Cause::Misfit)
        .map(|f| heldout_test(&ctx, &noise, opts.tolerance_m, f).significant)
        .unwrap_or(false);
    let sel = select::select(&fitted, noise.sigma_m, weights, misfit_leaves_excess, &sigs);
    let fitted = refine_stage(&ctx, fitted, &sel, base.test.consistent, &say)?;
    let decision = decide(&ctx, &base, &fitted, &sel, &sigs, &noise, opts.tolerance_m, &checked.issues)?;
    let ext_model = decision.extended.as_ref().map(|f| f.model).unwrap_or(ModelSpec::baseline(exp.baseline()));
    let report = build_report(&ctx, &base, &num, &noise, &fitted, &skipped, sel, decision, sigs, checked.issues.clone(), threads, opts.tolerance_m, t0);
    write_outputs(&ctx, &report, &ext_model, opts)?;
    Ok(report)
}

/// The time step the numerics stage starts from.
fn first_time_step(exp: &Experiment, exp_file: &Path, opts: &Options) -> Result<f64, DiagnoseError> {
    opts.time_step_s.or(exp.largest_time_step()).ok_or_else(|| DiagnoseError::Key {
        file: exp_file.to_path_buf(),
        key: "ball".into(),
        message: "no time step ≥ 1.2e-7 s resolves these contacts: the ball is too stiff or too small for the rig simulation".into(),
    })
}

/// Stage 2: the tracking noise from the frames alone, pooled and per run; the runs are weighted
/// by their own noise when the data checks found a `noise_change` across runs.
fn noise_stage(meas: &Measured, issues: &[data::DataIssue]) -> Result<NoiseEstimate, DiagnoseError> {
    let noise = stats::estimate_noise_per_run(&meas.runs, issues.iter().any(|d| d.kind == "noise_change"));
    if !(noise.sigma_m.is_finite() && noise.sigma_m > 0.0) {
        return Err(DiagnoseError::Other(format!(
            "{}: the tracking noise cannot be estimated (σ = {}): are the positions constant or quantised?",
            meas.file.display(),
            noise.sigma_m
        )));
    }
    Ok(noise)
}

/// What the numerics stage chose.
pub(crate) struct NumericsStage {
    dt: f64,
    error_m: f64,
    /// The baseline at `dt`, every run, at the frames.
    baseline: Vec<Vec<[f64; 3]>>,
}

/// Stage 3: the time step (halved until the simulation's own error, the baseline at dt against
/// dt/2, is below 0.3 σ) and that error.
fn numerics_stage(
    exp: &Experiment,
    exp_file: &Path,
    meas: &Measured,
    noise: &NoiseEstimate,
    dt0: f64,
    threads: usize,
    say: &dyn Fn(String),
) -> Result<NumericsStage, DiagnoseError> {
    let all: Vec<usize> = (0..exp.runs.len()).collect();
    let base_model = ModelSpec::baseline(exp.baseline());
    let simulate_all = |dt: f64| -> Result<Vec<Vec<[f64; 3]>>, DiagnoseError> {
        let ctx = Context {
            exp,
            exp_file,
            meas,
            settings: SimSettings::for_experiment(exp, dt),
            sigma_total: noise.sigma_m,
            sigma_run: vec![noise.sigma_m; all.len()],
            fit_runs: all.clone(),
            heldout_runs: vec![],
            t_limit: f64::INFINITY,
            threads: 1,
        };
        par_map(&all, threads, |&k| ctx.frames(&base_model, k)).into_iter().collect()
    };
    let mut dt = dt0;
    let mut coarse = simulate_all(dt)?;
    let error_m = loop {
        let fine = simulate_all(0.5 * dt)?;
        let mut s = 0.0;
        let mut n = 0usize;
        for (a, b) in coarse.iter().zip(&fine) {
            for (p, q) in a.iter().zip(b) {
                for c in 0..3 {
                    s += (p[c] - q[c]).powi(2);
                }
                n += 3;
            }
        }
        let err = 2.0 * (s / n.max(1) as f64).sqrt();
        if err <= 0.3 * noise.sigma_m || dt < 2.4e-7 {
            break err;
        }
        say(format!("dt = {dt:.3e} s: simulation error {:.1} µm > 0.3 σ, halving", 1e6 * err));
        dt *= 0.5;
        coarse = fine;
    };
    say(format!("dt = {dt:.3e} s, simulation error {:.1} µm", 1e6 * error_m));
    Ok(NumericsStage { dt, error_m, baseline: coarse })
}

/// The baseline's residuals and its test.
pub(crate) struct BaselineStage {
    /// Measured minus simulated centre, every run (the experiment's order) [m].
    res: Vec<Vec<[f64; 3]>>,
    test: VarianceTest,
    hold_test: VarianceTest,
    rmse_m: f64,
    fit_rmse_m: f64,
    heldout_rmse_m: f64,
}

/// The variance test of residuals `res` of `runs` (one vector per run), each run judged by its
/// σ_tot (`ctx.sigma_run`).
fn test_of(runs: &[usize], res: &[&Vec<[f64; 3]>], ctx: &Context, noise: &NoiseEstimate, tolerance_m: f64) -> VarianceTest {
    let owned: Vec<Vec<[f64; 3]>> = res.iter().map(|r| (*r).clone()).collect();
    let tau = stats::pooled_autocorrelation_time(&axis_series(&owned, ctx.sigma_total));
    let per_run: Vec<(f64, usize, f64)> = runs.iter().zip(&owned).map(|(&k, r)| (sse(r), 3 * r.len(), ctx.sigma_run[k])).collect();
    let frames: Vec<usize> = owned.iter().map(|r| r.len()).collect();
    stats::variance_test_runs(&per_run, tau, noise.ln_variance(runs, &frames), tolerance_m)
}

/// Stage 4: the baseline verdict — significant (p < α with the residuals' autocorrelation) and
/// larger than the model-form tolerance, or consistent.
fn baseline_stage(ctx: &Context, num: &NumericsStage, noise: &NoiseEstimate, tolerance_m: f64) -> BaselineStage {
    let res: Vec<Vec<[f64; 3]>> = (0..ctx.exp.runs.len()).map(|k| ctx.res(&num.baseline[k], k)).collect();
    let all: Vec<&Vec<[f64; 3]>> = res.iter().collect();
    let all_runs: Vec<usize> = (0..res.len()).collect();
    let held: Vec<&Vec<[f64; 3]>> = ctx.heldout_runs.iter().map(|&k| &res[k]).collect();
    let sse_of = |runs: &[usize]| runs.iter().map(|&k| sse(&res[k])).sum::<f64>();
    BaselineStage {
        res: res.clone(),
        test: test_of(&all_runs, &all, ctx, noise, tolerance_m),
        hold_test: test_of(&ctx.heldout_runs, &held, ctx, noise, tolerance_m),
        rmse_m: rmse(sse_of(&all_runs), ctx.meas.frames()),
        fit_rmse_m: rmse(sse_of(&ctx.fit_runs), ctx.n_frames(&ctx.fit_runs)),
        heldout_rmse_m: rmse(sse_of(&ctx.heldout_runs), ctx.n_frames(&ctx.heldout_runs)),
    }
}

/// Stage 5: the residual's physical signatures.
fn signatures_stage(exp: &Experiment, meas: &Measured, baseline: &[Vec<[f64; 3]>], sigma: f64) -> Vec<signatures::Signature> {
    let times: Vec<Vec<f64>> = meas.runs.iter().map(|r| r.t.clone()).collect();
    let mpos: Vec<Vec<[f64; 3]>> = meas.runs.iter().map(|r| r.pos.clone()).collect();
    signatures::residual_signatures(exp, &times, &mpos, baseline, sigma)
}

/// The forms fitted for the causes beyond `misfit`: the cause, the form's name, the extension's
/// variant (its values are start values) and the extension parameters the form holds at 0.
/// `restitution_velocity` is a viscoelastic or a plastic loss, `lubrication` a restitution set
/// by the impact Stokes number or a liquid bridge's force law, air drag linear (Stokes) or
/// quadratic (form drag); one form of each stands for the cause ([`select::pick_form`]).
fn forms(exp: &Experiment) -> Vec<(Cause, &'static str, Extension, Vec<Param>)> {
    let with = |c: Cause| ModelSpec::with(exp.baseline(), c, 0.0).extension;
    vec![
        (Cause::RestitutionVelocity, "viscoelastic", with(Cause::RestitutionVelocity), vec![]),
        (Cause::RestitutionVelocity, "plastic (Thornton)", Extension::RestitutionPlastic { yield_pressure_pa: 1e7 }, vec![]),
        (Cause::RollingViscous, "viscous rolling", with(Cause::RollingViscous), vec![]),
        (Cause::Adhesion, "JKR hysteresis", with(Cause::Adhesion), vec![]),
        (Cause::Lubrication, "Stokes-number restitution", with(Cause::Lubrication), vec![]),
        (Cause::Lubrication, "liquid bridge", Extension::LiquidBridge(model::rig_bridge(0.0, exp.radius())), vec![]),
        (Cause::AirDrag, "quadratic", with(Cause::AirDrag), vec![Param::AirViscosity]),
        (Cause::AirDrag, "linear", with(Cause::AirDrag), vec![Param::DragCoefficient]),
    ]
}

/// Stage 6: every candidate, misfit first, then every form of the extensions in parallel,
/// starting from its fit; the form that stands for each cause.
fn candidates_stage(ctx: &Context, noise: &NoiseEstimate, threads: usize, say: &dyn Fn(String)) -> Result<(Vec<Fitted>, Vec<Skipped>), DiagnoseError> {
    let first = fit_candidate(ctx, Cause::Misfit, Extension::None, &[], None)?;
    let from = first.as_ref().ok().cloned();
    let forms = forms(ctx.exp);
    // The forms side by side, each simulating its runs side by side too (up to threads² threads
    // on the cores): the forms' costs differ by up to 10× (a candidate not identifiable in the
    // rig stops after its scan), and a form left alone at the end keeps every core busy.
    let each = Context { threads, ..ctx.clone() };
    let mut by_form: Vec<Option<_>> = par_map(&forms, threads, |(c, _, f, excluded)| fit_candidate(&each, *c, *f, excluded, from.as_ref())).into_iter().map(Some).collect();
    let (fit_w, held_w) = (ctx.weights(&ctx.fit_runs), ctx.weights(&ctx.heldout_runs));
    let weights = select::Weights { fit: &fit_w, heldout: &held_w };
    let mut results = vec![Ok(first)];
    for cause in Cause::CANDIDATES.iter().filter(|&&c| c != Cause::Misfit) {
        let mut fitted: Vec<(&'static str, Fitted)> = vec![];
        let mut skipped: Vec<Skipped> = vec![];
        for ((c, name, _, _), r) in forms.iter().zip(by_form.iter_mut()) {
            if c != cause {
                continue;
            }
            match r.take().expect("each form is taken once") {
                Ok(Ok(f)) => fitted.push((name, f)),
                Ok(Err(s)) => skipped.push(s),
                Err(e) => return Err(e),
            }
        }
        let evaluations: usize = fitted.iter().map(|(_, f)| f.evaluations).chain(skipped.iter().map(|s| s.evaluations)).sum();
        let wall: f64 = fitted.iter().map(|(_, f)| f.wall_time_s).chain(skipped.iter().map(|s| s.wall_time_s)).sum();
        if fitted.is_empty() {
            let notes: Vec<String> = skipped.iter().map(|s| s.note.clone()).collect();
            let mut notes = notes;
            notes.dedup();
            results.push(Ok(Err(Skipped { cause: *cause, note: notes.join("; "), evaluations, wall_time_s: wall })));
            continue;
        }
        let names: Vec<&str> = fitted.iter().map(|(n, _)| *n).collect();
        let all: Vec<Fitted> = fitted.iter().map(|(_, f)| f.clone()).collect();
        let (chosen, text) = if all.len() > 1 { select::pick_form(&all, &names, noise.sigma_m, weights) } else { (0, String::new()) };
        let mut w = all[chosen].clone();
        let n_hold = ctx.n_frames(&ctx.heldout_runs);
        if all.len() > 1 || !skipped.is_empty() {
            w.forms = fitted
                .iter()
                .enumerate()
                .map(|(i, (n, f))| FormReport {
                    form: n.to_string(),
                    heldout_rmse_m: rmse(f.heldout_sse, n_hold),
                    fit_chi2: f.fit_chi2,
                    parameters: f.params.iter().map(|&p| (p.key().to_string(), f.model.get(p))).collect(),
                    chosen: i == chosen,
                })
                .collect();
        }
        if !text.is_empty() {
            w.status = format!("{}; {text}", w.status);
        }
        for s in &skipped {
            w.status = format!("{}; another form: {}", w.status, s.note);
        }
        w.form = names[chosen];
        w.evaluations = evaluations;
        w.stages = all.iter().skip(1).fold(all[0].stages.clone(), |a, f| fit::merge_stages(&a, &f.stages));
        w.wall_time_s = wall;
        results.push(Ok(Ok(w)));
    }
    let n_hold = ctx.n_frames(&ctx.heldout_runs);
    let mut fitted = vec![];
    let mut skipped = vec![];
    for r in results {
        match r? {
            Ok(f) => {
                say(format!(
                    "{}: held-out RMSE {:.3} mm, fit χ² {:.1}, τ {:.1} ({} starts, {} evaluations, {:.1} s, {})",
                    f.cause,
                    1e3 * rmse(f.heldout_sse, n_hold),
                    f.fit_chi2,
                    f.tau,
                    f.starts,
                    f.evaluations,
                    f.wall_time_s,
                    f.status
                ));
                fitted.push(f)
            }
            Err(s) => {
                say(format!("{}: {}", s.cause, s.note));
                skipped.push(s)
            }
        }
    }
    Ok((fitted, skipped))
}

/// Stage 6b: the winner's parameters at a step where the simulation's own error in them is at
/// most their statistical error ([`fit::refine`]); the other candidates stay as fitted (the
/// selection is made on them).
fn refine_stage(ctx: &Context, mut fitted: Vec<Fitted>, sel: &select::Selection, consistent: bool, say: &dyn Fn(String)) -> Result<Vec<Fitted>, DiagnoseError> {
    if consistent {
        return Ok(fitted);
    }
    if let Some(i) = sel.winner.and_then(|c| fitted.iter().position(|f| f.cause == c)) {
        let (before, status) = (fitted[i].dt_s, fitted[i].status.clone());
        fitted[i] = fit::refine(ctx, fitted[i].clone())?;
        if fitted[i].dt_s != before {
            say(format!("{}: parameters refined at dt = {:.3e} s ({})", fitted[i].cause, fitted[i].dt_s, fitted[i].status));
        } else if fitted[i].status != status {
            say(format!("{}: {}", fitted[i].cause, fitted[i].status));
        }
    }
    Ok(fitted)
}

/// The verdict: the named cause, its confidence, the extended model, the evidence.
pub(crate) struct Decision {
    cause: Cause,
    confidence: f64,
    extended: Option<Fitted>,
    evidence: String,
}

/// Stage 7: the verdict from the baseline test, the selection and the held-out test of the winner.
#[allow(clippy::too_many_arguments)]
fn decide(
    ctx: &Context,
    base: &BaselineStage,
    fitted: &[Fitted],
    sel: &select::Selection,
    sigs: &[signatures::Signature],
    noise: &NoiseEstimate,
    tolerance_m: f64,
    issues: &[data::DataIssue],
) -> Result<Decision, DiagnoseError> {
    let test = &base.test;
    let excess = |t: &VarianceTest| t.variance_ratio - 1.0;
    let n_hold = ctx.n_frames(&ctx.heldout_runs);
    let mut evidence = String::new();
    if !issues.is_empty() {
        let kinds: Vec<String> = issues.iter().map(|d| format!("{} (run {})", d.kind, d.run)).collect();
        evidence.push_str(&format!(
            "Data issues, handled before the physics: {}; the verdict below is on the data after that handling. ",
            kinds.join(", ")
        ));
    }
    let (cause, confidence, extended) = if test.consistent {
        let p = test.p_value;
        if test.significant {
            evidence.push_str(&format!(
                "The baseline's residual is significantly above the noise (F = {:.3}, {} < α = {ALPHA}), but by only {:.3} mm RMS per \
                 coordinate, within the model-form tolerance of {:.3} mm: consistent. ",
                test.variance_ratio,
                format_p(p),
                1e3 * test.excess_rms_m,
                1e3 * tolerance_m
            ));
            (Cause::None, (1.0 - test.excess_rms_m / tolerance_m.max(1e-300)).clamp(0.0, 1.0), None)
        } else {
            let conf = if p >= 0.01 { 1.0 } else { ((p / ALPHA).ln() / (0.01 / ALPHA).ln()).clamp(0.0, 1.0) };
            evidence.push_str(&format!(
                "The baseline explains the data within the noise: F = {:.3} ({} ≥ α = {ALPHA}; excess {:.3} mm). ",
                test.variance_ratio,
                format_p(p),
                1e3 * test.excess_rms_m
            ));
            (Cause::None, conf, None)
        }
    } else {
        let Some(w) = sel.winner.and_then(|c| fitted.iter().find(|f| f.cause == c)).cloned() else {
            return Err(DiagnoseError::Other("no candidate could be fitted".into()));
        };
        let wt = heldout_test(ctx, noise, tolerance_m, &w);
        let removed = excess(&wt) <= 0.1 * excess(&base.hold_test).max(1e-12) || wt.consistent;
        let mut conf = sel.confidence;
        evidence.push_str(&format!(
            "The baseline misses the data: F = {:.2} ({}, α = {ALPHA}, autocorrelation time {:.1}), an excess of {:.3} mm RMS per \
             coordinate over {:.3} mm of noise (tolerance {:.3} mm); baseline held-out RMSE {:.3} mm. ",
            test.variance_ratio,
            format_p(test.p_value),
            test.autocorrelation_time,
            1e3 * test.excess_rms_m,
            1e3 * noise.sigma_m,
            1e3 * tolerance_m,
            1e3 * base.heldout_rmse_m
        ));
        evidence.push_str(&sel.text);
        let left = (excess(&wt) / excess(&base.hold_test).max(1e-12)).clamp(0.0, 1.0);
        if removed {
            if !wt.consistent {
                // Named, but the residual that remains is still above the noise: the cause is
                // right as far as the vocabulary goes, its law does not capture all of it.
                conf *= 1.0 - left;
                evidence.push_str(&format!(
                    "The extended model still leaves a significant residual on the held-out runs (F = {:.2}, {}, excess {:.3} mm): \
                     {} removes {:.1} % of the baseline's excess variance, not all of it. ",
                    wt.variance_ratio,
                    format_p(wt.p_value),
                    1e3 * wt.excess_rms_m,
                    w.cause,
                    100.0 * (1.0 - left)
                ));
            }
            (w.cause, conf, Some(w))
        } else {
            evidence.push_str(&format!(
                "No candidate removes the discrepancy: the best, {}, leaves F = {:.2} ({}, excess {:.3} mm) on the held-out runs, {:.0} % of \
                 the baseline's excess variance. ",
                w.cause,
                wt.variance_ratio,
                format_p(wt.p_value),
                1e3 * wt.excess_rms_m,
                100.0 * left
            ));
            (Cause::Unexplained, left, Some(w))
        }
    };
    evidence.push_str(&signature_evidence(sigs, cause, test.consistent));
    if let (Some(w), false) = (&extended, test.consistent) {
        evidence.push_str(&format!(
            "Fits: {} lowers the held-out RMSE from {:.3} mm to {:.3} mm.",
            w.cause,
            1e3 * base.heldout_rmse_m,
            1e3 * rmse(w.heldout_sse, n_hold)
        ));
        let held: Vec<String> = w.fixed.iter().map(|(p, v, why)| format!("{} ({why}; held at {v:.4})", p.key())).collect();
        if !held.is_empty() {
            evidence.push_str(&format!(" Held at the lab's values: {}.", held.join(", ")));
        }
    }
    Ok(Decision { cause, confidence, extended, evidence })
}

/// The signatures that stand out at 3σ, and which cause each points to.
fn signature_evidence(sigs: &[signatures::Signature], cause: Cause, consistent: bool) -> String {
    let mut out = String::new();
    let mut strong: Vec<&signatures::Signature> = sigs.iter().filter(|s| s.significance >= 3.0).collect();
    strong.sort_by(|a, b| b.significance.total_cmp(&a.significance));
    let describe = |s: &&signatures::Signature| {
        let to: Vec<&str> = s.points_to.iter().map(|c| c.word()).collect();
        format!("{} ({:.1}σ, → {}): {}", s.name, s.significance, to.join("/"), s.text)
    };
    let list = |v: &[&signatures::Signature]| v.iter().map(describe).collect::<Vec<_>>().join("; ");
    if strong.is_empty() {
        if !consistent {
            out.push_str("No residual signature stands out at 3σ. ");
        }
    } else if cause == Cause::None || cause == Cause::Unexplained {
        out.push_str(&format!("Residual signatures: {}. ", list(&strong)));
    } else {
        let (with, against): (Vec<&signatures::Signature>, Vec<&signatures::Signature>) = strong.iter().copied().partition(|s| s.points_to.contains(&cause));
        if !with.is_empty() {
            out.push_str(&format!("Residual signatures pointing at {cause}: {}. ", list(&with)));
        }
        if !against.is_empty() {
            out.push_str(&format!("Pointing elsewhere: {}. ", list(&against)));
        }
    }
    out
}

/// Derived quantities of a model (e.g. the critical impact speed of a film).
fn derived(exp: &Experiment, m: &ModelSpec) -> BTreeMap<String, f64> {
    let mut d = BTreeMap::new();
    if let Extension::Lubrication { film_viscosity_pa_s, critical_stokes } = m.extension {
        let r = exp.radius();
        d.insert("critical_stokes".into(), critical_stokes);
        d.insert("critical_impact_speed_m_s".into(), critical_stokes * 6.0 * std::f64::consts::PI * film_viscosity_pa_s * r * r / exp.mass());
    }
    let y = millstone_kernel::material::effective_youngs(
        &millstone_kernel::Material { youngs_modulus_pa: exp.ball.youngs_modulus_pa, poisson_ratio: exp.ball.poisson_ratio, density_kg_m3: 1.0 },
        &millstone_kernel::Material { youngs_modulus_pa: exp.wall.youngs_modulus_pa, poisson_ratio: exp.wall.poisson_ratio, density_kg_m3: 1.0 },
    );
    if let Extension::Adhesion { work_of_adhesion_j_m2 } = m.extension {
        let de = millstone_kernel::law::adhesion::jkr_hysteresis_energy(work_of_adhesion_j_m2, exp.radius(), y);
        d.insert("jkr_hysteresis_energy_j".into(), de);
        d.insert("sticking_speed_m_s".into(), (2.0 * de / exp.mass()).sqrt());
    }
    if let Extension::RestitutionPlastic { yield_pressure_pa } = m.extension {
        let law = millstone_kernel::law::PlasticHertz::new(y, yield_pressure_pa);
        d.insert("yield_speed_m_s".into(), law.yield_speed(exp.mass(), exp.radius()));
        for v in [0.3, 1.0, 2.0] {
            d.insert(format!("restitution_at_{v}_m_s"), millstone_kernel::law::plastic::thornton_restitution(&law, exp.mass(), exp.radius(), v));
        }
    }
    if let Extension::AirDrag { air_density_kg_m3, air_viscosity_pa_s, drag_coefficient } = m.extension {
        let r = exp.radius();
        d.insert("air_density_kg_m3".into(), air_density_kg_m3);
        d.insert("linear_drag_kg_s".into(), 6.0 * std::f64::consts::PI * air_viscosity_pa_s * r);
        d.insert("quadratic_drag_kg_m".into(), 0.5 * air_density_kg_m3 * drag_coefficient * std::f64::consts::PI * r * r);
        d.insert("still_air_viscosity_pa_s".into(), model::AIR_VISCOSITY_PA_S);
    }
    if let Extension::LiquidBridge(b) = m.extension {
        // The film geometry assumed (only μ is fitted), and the normal speed a bridge takes from
        // a ball leaving contact, from d_min to d_r.
        d.insert("bridge_film_thickness_m".into(), b.film_thickness_m);
        d.insert("bridge_min_gap_m".into(), b.min_gap_m);
        d.insert("bridge_rupture_distance_m".into(), b.rupture_distance_m);
        d.insert("bridge_separation_speed_loss_m_s".into(), b.viscous_speed_change(b.rupture_distance_m, b.min_gap_m, exp.radius(), exp.mass()));
    }
    d
}

type Maps = (BTreeMap<String, f64>, BTreeMap<String, f64>, BTreeMap<String, f64>, BTreeMap<String, f64>, BTreeMap<String, f64>);

fn params_of(f: &Fitted) -> Maps {
    let keyed = |v: &[f64]| f.params.iter().zip(v).map(|(&p, s)| (p.key().to_string(), *s)).collect();
    let p = f.params.iter().map(|&p| (p.key().to_string(), f.model.get(p))).collect();
    let fx = f.fixed.iter().map(|(p, v, _)| (p.key().to_string(), *v)).collect();
    (p, keyed(&f.sigma), keyed(&f.sigma_stat), keyed(&f.sigma_num), fx)
}

/// Stage 8: report.json, from the stages' results (each part by one function below).
#[allow(clippy::too_many_arguments)]
fn build_report(
    ctx: &Context,
    base: &BaselineStage,
    num: &NumericsStage,
    noise: &NoiseEstimate,
    fitted: &[Fitted],
    skipped: &[Skipped],
    selection: select::Selection,
    decision: Decision,
    sigs: Vec<signatures::Signature>,
    data_issues: Vec<data::DataIssue>,
    threads: usize,
    tolerance_m: f64,
    t0: Instant,
) -> Report {
    let (exp, meas) = (ctx.exp, ctx.meas);
    let (gain, gain_all) = gains(ctx, base, noise, decision.extended.as_ref());
    let extended = extended_report(ctx, base, num, noise, tolerance_m, decision.extended.as_ref());
    let rmse_gain = if base.heldout_rmse_m > 0.0 { 1.0 - extended.heldout_rmse_m / base.heldout_rmse_m } else { 0.0 };
    let candidates = candidate_reports(ctx, fitted, skipped, &selection);
    Report {
        experiment: exp.name.clone(),
        rig: match exp.rig {
            Rig::Plate => "plate".into(),
            Rig::Jar => "jar".into(),
        },
        runs: exp.runs.len(),
        frames: meas.frames(),
        baseline: BaselineReport {
            rmse_m: base.rmse_m,
            heldout_rmse_m: base.heldout_rmse_m,
            fit_rmse_m: base.fit_rmse_m,
            parameters: baseline_parameters(exp),
            test: base.test.clone(),
        },
        verdict: if base.test.consistent { "consistent" } else { "discrepancy" }.into(),
        cause: decision.cause.word().into(),
        confidence: decision.confidence,
        evidence: decision.evidence,
        extended,
        gain: gain.value,
        gain_sigma: gain.sigma,
        gain_interval: gain.interval,
        gain_definition: GAIN_DEFINITION,
        gain_all_runs: gain_all,
        rmse_gain,
        candidates,
        selection,
        data_issues,
        signatures: sigs,
        noise: noise.clone(),
        split: Split {
            fit_runs: ctx.fit_runs.iter().map(|&k| exp.runs[k].id).collect(),
            heldout_runs: ctx.heldout_runs.iter().map(|&k| exp.runs[k].id).collect(),
            rule: SPLIT_RULE,
        },
        numerics: Numerics { dt_s: num.dt, numerical_error_m: num.error_m, threads },
        wall_time_s: t0.elapsed().as_secs_f64(),
    }
}

/// The fit runs, then the held-out runs (indices into the experiment's runs).
fn all_runs(ctx: &Context) -> Vec<usize> {
    ctx.fit_runs.iter().chain(&ctx.heldout_runs).copied().collect()
}

/// The baseline's residuals of `runs`, one vector per run.
fn baseline_res(base: &BaselineStage, runs: &[usize]) -> Vec<Vec<[f64; 3]>> {
    runs.iter().map(|&k| base.res[k].clone()).collect()
}

/// The fit's residuals, then the held-out ones, one vector per run (the order of [`all_runs`]).
fn every_res(f: &Fitted) -> Vec<Vec<[f64; 3]>> {
    f.fit_res.iter().chain(&f.heldout_res).cloned().collect()
}

/// The variance test of a fit's held-out residuals.
fn heldout_test(ctx: &Context, noise: &NoiseEstimate, tolerance_m: f64, f: &Fitted) -> VarianceTest {
    let held: Vec<&Vec<[f64; 3]>> = f.heldout_res.iter().collect();
    test_of(&ctx.heldout_runs, &held, ctx, noise, tolerance_m)
}

/// The gains of the written model `extended` (the winner as refined; none: the baseline, gain
/// 0) on the excess over the noise ([`select::excess_gain`]): on the held-out runs (with its
/// uncertainty), and over every run.
fn gains(ctx: &Context, base: &BaselineStage, noise: &NoiseEstimate, extended: Option<&Fitted>) -> (select::Gain, f64) {
    let gain_of = |runs: &[usize], ext: &[Vec<[f64; 3]>]| {
        let frames: Vec<usize> = ext.iter().map(|r| r.len()).collect();
        select::excess_gain(&baseline_res(base, runs), ext, ctx.sigma_total, &ctx.weights(runs), noise.ln_variance(runs, &frames))
    };
    match extended {
        Some(f) => (gain_of(&ctx.heldout_runs, &f.heldout_res), gain_of(&all_runs(ctx), &every_res(f)).value),
        None => (select::Gain { value: 0.0, sigma: 0.0, interval: [0.0, 0.0] }, 0.0),
    }
}

/// RMSE [m] per run of the model `f` (none: the baseline) beside the baseline's, in the
/// experiment's run order, each run once.
fn run_rmses(ctx: &Context, base: &BaselineStage, f: Option<&Fitted>) -> Vec<RunRmse> {
    let (exp, all_runs) = (ctx.exp, all_runs(ctx));
    let ext = match f {
        Some(f) => every_res(f),
        None => baseline_res(base, &all_runs),
    };
    let mut v: Vec<RunRmse> = all_runs
        .iter()
        .zip(&ext)
        .map(|(&k, r)| RunRmse {
            run: exp.runs[k].id,
            heldout: ctx.heldout_runs.contains(&k),
            rmse_m: rmse(sse(r), r.len()),
            baseline_rmse_m: rmse(sse(&base.res[k]), base.res[k].len()),
        })
        .collect();
    v.sort_by_key(|r| exp.runs.iter().position(|s| s.id == r.run));
    v.dedup_by_key(|r| r.run);
    v
}

/// The baseline's coefficients by key (restitution, sliding and rolling friction).
fn baseline_parameters(exp: &Experiment) -> BTreeMap<String, f64> {
    let base_model = ModelSpec::baseline(exp.baseline());
    [Param::Restitution, Param::SlidingFriction, Param::RollingFriction].iter().map(|&p| (p.key().to_string(), base_model.get(p))).collect()
}

/// The report's written model: the extension `extended` with its parameters, uncertainties,
/// errors and held-out test, or (none) the baseline with its coefficients held.
fn extended_report(ctx: &Context, base: &BaselineStage, num: &NumericsStage, noise: &NoiseEstimate, tolerance_m: f64, extended: Option<&Fitted>) -> ExtendedReport {
    match extended {
        Some(f) => {
            let (p, u, us, un, fx) = params_of(f);
            ExtendedReport {
                cause: f.cause.word().into(),
                rmse_m: rmse(f.fit_sse + f.heldout_sse, ctx.meas.frames()),
                heldout_rmse_m: rmse(f.heldout_sse, ctx.n_frames(&ctx.heldout_runs)),
                fit_rmse_m: rmse(f.fit_sse, ctx.n_frames(&ctx.fit_runs)),
                parameters: p,
                uncertainties: u,
                statistical_uncertainties: us,
                numerical_uncertainties: un,
                fixed: fx,
                derived: derived(ctx.exp, &f.model),
                heldout_test: Some(heldout_test(ctx, noise, tolerance_m, f)),
                time_step_s: f.dt_s,
                runs: run_rmses(ctx, base, Some(f)),
            }
        }
        None => ExtendedReport {
            cause: "none".into(),
            rmse_m: base.rmse_m,
            heldout_rmse_m: base.heldout_rmse_m,
            fit_rmse_m: base.fit_rmse_m,
            parameters: BTreeMap::new(),
            uncertainties: BTreeMap::new(),
            statistical_uncertainties: BTreeMap::new(),
            numerical_uncertainties: BTreeMap::new(),
            fixed: baseline_parameters(ctx.exp),
            derived: BTreeMap::new(),
            heldout_test: Some(base.hold_test.clone()),
            time_step_s: num.dt,
            runs: run_rmses(ctx, base, None),
        },
    }
}

/// One report per cause of [`Cause::CANDIDATES`], in that order: fitted ([`fitted_report`]) or
/// skipped ([`skipped_report`]).
fn candidate_reports(ctx: &Context, fitted: &[Fitted], skipped: &[Skipped], selection: &select::Selection) -> Vec<CandidateReport> {
    let mut candidates = vec![];
    for c in Cause::CANDIDATES {
        if let Some(f) = fitted.iter().find(|f| f.cause == c) {
            candidates.push(fitted_report(ctx, f, selection));
        } else if let Some(s) = skipped.iter().find(|s| s.cause == c) {
            candidates.push(skipped_report(s));
        }
    }
    candidates
}

/// A fitted candidate: errors, parameters, χ², AIC = χ² + 2k and BIC = χ² + k ln(3 n_fit) (k
/// fitted parameters, n_fit fit frames), its standing in the selection, and the fit's cost.
fn fitted_report(ctx: &Context, f: &Fitted, selection: &select::Selection) -> CandidateReport {
    let c = f.cause;
    let (n_hold, n_fit) = (ctx.n_frames(&ctx.heldout_runs), ctx.n_frames(&ctx.fit_runs));
    let n_res = 3 * n_fit;
    let (p, u, us, un, fx) = params_of(f);
    let st = selection.standings.iter().find(|s| s.cause == c);
    let k = f.params.len() as f64;
    CandidateReport {
        cause: c.word().into(),
        heldout_rmse_m: Some(rmse(f.heldout_sse, n_hold)),
        rmse_m: Some(rmse(f.fit_sse + f.heldout_sse, ctx.meas.frames())),
        fit_rmse_m: Some(rmse(f.fit_sse, n_fit)),
        parameters: p,
        uncertainties: u,
        statistical_uncertainties: us,
        numerical_uncertainties: un,
        fixed: fx,
        score: if selection.winner == Some(c) { selection.confidence } else { 0.0 },
        fit_chi2: Some(f.fit_chi2),
        heldout_chi2: Some(ctx.chi2_of(&ctx.heldout_runs, &f.heldout_res)),
        n_parameters: f.params.len(),
        added_parameters: f.added_parameters(),
        autocorrelation_time: Some(f.tau),
        aic: Some(f.fit_chi2 + 2.0 * k),
        bic: Some(f.fit_chi2 + k * (n_res as f64).ln()),
        eligible: st.map(|s| s.reduces_to.is_none()).unwrap_or(false),
        tied_with_best: st.map(|s| s.tied_with_best).unwrap_or(false),
        note: candidate_note(f, st),
        starts: f.starts,
        evaluations: f.evaluations,
        evaluations_by_stage: f.stages.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        wall_time_s: f.wall_time_s,
        forms: f.forms.clone(),
    }
}

/// A fitted candidate's note: the fit's status, then why its extension reduces to misfit or is
/// kept all the same (`st`, its standing), and each parameter held at the lab's value.
fn candidate_note(f: &Fitted, st: Option<&select::Standing>) -> String {
    let mut note = f.status.clone();
    let keys: Vec<&str> = extension_params_of(&f.model.extension).iter().filter(|p| f.params.contains(p)).map(|p| p.key()).collect();
    if st.and_then(|s| s.reduces_to).is_some() {
        note.push_str(&format!("; reduces to misfit: `{}` within {} σ of zero", keys.join("`, `"), select::ZERO_SIGMAS));
    }
    if st.map(|s| s.kept_by_prediction).unwrap_or(false) {
        note.push_str(&format!(
            "; `{}` within {} σ of zero, but kept: it predicts the held-out runs better than misfit beyond the tie, where misfit's residual is significantly above the noise, and a signature points at it",
            keys.join("`, `"),
            select::ZERO_SIGMAS
        ));
    }
    for (q, _, why) in &f.fixed {
        note.push_str(&format!("; `{}` {why}, held at the lab's value", q.key()));
    }
    note
}

/// A candidate that was not fitted: its note and what trying cost, nothing else.
fn skipped_report(s: &Skipped) -> CandidateReport {
    CandidateReport {
        cause: s.cause.word().into(),
        heldout_rmse_m: None,
        rmse_m: None,
        fit_rmse_m: None,
        parameters: BTreeMap::new(),
        uncertainties: BTreeMap::new(),
        statistical_uncertainties: BTreeMap::new(),
        numerical_uncertainties: BTreeMap::new(),
        fixed: BTreeMap::new(),
        score: 0.0,
        fit_chi2: None,
        heldout_chi2: None,
        n_parameters: 0,
        added_parameters: 0,
        autocorrelation_time: None,
        aic: None,
        bic: None,
        eligible: false,
        tied_with_best: false,
        note: s.note.clone(),
        starts: 0,
        evaluations: s.evaluations,
        evaluations_by_stage: BTreeMap::new(),
        wall_time_s: s.wall_time_s,
        forms: vec![],
    }
}

/// Stage 8: the files — report.json, the extended model `ext_model` (the model whose gain the
/// report states), the plots.
fn write_outputs(ctx: &Context, report: &Report, ext_model: &ModelSpec, opts: &Options) -> Result<(), DiagnoseError> {
    let exp = ctx.exp;
    if let Some(path) = &opts.json {
        let text = serde_json::to_string_pretty(report).map_err(|e| DiagnoseError::Other(e.to_string()))?;
        write(path, text.as_bytes())?;
    }
    let base_model = ModelSpec::baseline(exp.baseline());
    if let Some(path) = &opts.model_out {
        let header = format!(
            "millstone diagnose: extended model for \"{}\"\ncause = {} (confidence {:.2}), gain {:.3} on the held-out runs\n\
             Merge into a scenario: replace its [coefficients] table with this one, and add [model] (schema: lab/src/diagnose/model.rs, ModelSection).",
            exp.name, report.cause, report.confidence, report.gain
        );
        write(path, ext_model.fragment().to_toml(&header).as_bytes())?;
    }
    if let Some(dir) = &opts.plots {
        plots::write_all(dir, ctx, report, &base_model, ext_model)?;
    }
    Ok(())
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), DiagnoseError> {
    if let Some(d) = path.parent() {
        if !d.as_os_str().is_empty() {
            std::fs::create_dir_all(d).map_err(error::io(d))?;
        }
    }
    crate::fsutil::write_atomic(path, bytes).map_err(|e| DiagnoseError::Other(e.to_string()))
}
