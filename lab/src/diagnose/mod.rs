//! `millstone diagnose EXPERIMENT MEASURED`: measured calibration-rig data against the model —
//! does the baseline explain it within its noise, and if not, what is missing, how much better
//! the model becomes with it, and the extended model to run the mill with.
//!
//! The contract for the data and the report is `docs/diagnose.md` (the measured-data format).
//! Steps, each documented where it is done:
//!
//! 1. read and check `experiment.toml` ([`experiment`]) and `measured.csv` ([`measured`]);
//! 2. estimate the tracking noise from the frames alone ([`stats::estimate_noise`]);
//! 3. choose the time step and measure the simulation's own error (baseline at dt and dt/2);
//! 4. simulate the baseline for every run in the kernel's rig ([`rig`]), align it with the
//!    frames, and test its residual against the noise ([`stats::variance_test`]);
//! 5. read the residual's physical signatures ([`signatures`]);
//! 6. fit every candidate of the cause vocabulary ([`model`]) on the fit runs by
//!    Levenberg–Marquardt ([`lm`]), in parallel, with parameter uncertainties;
//! 7. compare the candidates on the held-out runs and by AIC, name the cause, report the gain;
//! 8. write report.json ([`report`]), plots ([`plots`]) and the extended model.

pub mod error;
pub mod experiment;
pub mod lm;
pub mod measured;
pub mod model;
pub mod plots;
pub mod report;
pub mod rig;
pub mod signatures;
pub mod stats;
pub mod synth;

pub use error::DiagnoseError;
pub use experiment::{Experiment, Rig, RunSpec};
pub use measured::{Measured, RunFrames};
pub use model::{Cause, Extension, ModelSpec, Param};
pub use report::Report;

use crate::error::LabError;
use model::{extension_param, refitted_coefficients};
use report::*;
use rig::SimSettings;
use stats::{VarianceTest, ALPHA};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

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
}

/// What `diagnose` does besides the report.
#[derive(Clone, Debug, Default)]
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
}

pub fn main(args: &DiagnoseArgs) -> Result<(), LabError> {
    let opts = Options {
        json: args.json.clone(),
        plots: args.plots.clone(),
        model_out: args.model_out.clone(),
        threads: 0,
        verbose: true,
        time_step_s: None,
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
        "{}: verdict {} (p = {:.2e}); cause {} (confidence {:.2}); baseline held-out RMSE {:.3} mm, extended {:.3} mm, gain {:.3}",
        r.experiment,
        r.verdict,
        r.baseline.test.p_value,
        r.cause,
        r.confidence,
        1e3 * r.baseline.heldout_rmse_m,
        1e3 * r.extended.heldout_rmse_m,
        r.gain
    );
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

/// Everything the fits need, shared by the workers.
pub(crate) struct Context<'a> {
    exp: &'a Experiment,
    exp_file: &'a Path,
    meas: &'a Measured,
    settings: SimSettings,
    /// σ_tot [m] that residuals are divided by.
    sigma_total: f64,
    fit_runs: Vec<usize>,
    heldout_runs: Vec<usize>,
    /// Residuals of frames up to this time only [s] (the fits' continuation in the horizon).
    t_limit: f64,
}

impl Context<'_> {
    /// Simulated frames of run k under a model.
    fn frames(&self, model: &ModelSpec, k: usize) -> Result<Vec<[f64; 3]>, DiagnoseError> {
        Ok(rig::simulate(self.exp, model, k, &self.meas.runs[k].t, self.settings, None, self.exp_file)?.at_frames)
    }

    /// Sum of squared distances [m²] between measured and simulated centres of run k.
    fn sse(&self, sim: &[[f64; 3]], k: usize) -> f64 {
        self.meas.runs[k].pos.iter().zip(sim).map(|(m, s)| (0..3).map(|a| (m[a] - s[a]).powi(2)).sum::<f64>()).sum()
    }

    /// Normalised residuals of the fit runs (frames up to `t_limit`).
    fn residuals(&self, model: &ModelSpec) -> Result<Vec<f64>, DiagnoseError> {
        let mut r = Vec::new();
        for &k in &self.fit_runs {
            let run = &self.meas.runs[k];
            let n = run.t.partition_point(|&t| t <= self.t_limit);
            let sim = rig::simulate(self.exp, model, k, &run.t[..n], self.settings, None, self.exp_file)?.at_frames;
            for (m, s) in run.pos[..n].iter().zip(&sim) {
                for a in 0..3 {
                    r.push((m[a] - s[a]) / self.sigma_total);
                }
            }
        }
        Ok(r)
    }

    fn n_frames(&self, runs: &[usize]) -> usize {
        runs.iter().map(|&k| self.meas.runs[k].t.len()).sum()
    }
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

/// One candidate's fit.
#[derive(Clone, Debug)]
struct Fitted {
    cause: Cause,
    model: ModelSpec,
    params: Vec<Param>,
    /// Total standard errors √(σ_stat² + σ_num²).
    sigma: Vec<f64>,
    /// From the fit's covariance σ²(JᵀJ)⁻¹.
    sigma_stat: Vec<f64>,
    /// The simulation's own error (see `fit_candidate`).
    sigma_num: Vec<f64>,
    fixed: Vec<(Param, f64)>,
    fit_chi2: f64,
    fit_sse: f64,
    heldout_sse: f64,
    evaluations: usize,
    wall_time_s: f64,
    status: String,
}

/// A candidate that could not be fitted (its parameter has no effect in this rig, or the fit
/// failed).
#[derive(Clone, Debug)]
struct Skipped {
    cause: Cause,
    note: String,
    evaluations: usize,
    wall_time_s: f64,
}

/// Fits one candidate on the fit runs. `from` is the fitted `misfit`: every extension starts
/// from its coefficients, so a candidate that nests `misfit` starts no worse than it.
fn fit_candidate(ctx: &Context, cause: Cause, from: Option<&Fitted>) -> Result<Result<Fitted, Skipped>, DiagnoseError> {
    let t0 = Instant::now();
    // Coefficients the candidate does not refit stay at the lab's values (the viscoelastic law
    // replaces the restitution dashpot, but the tangential damping still uses the lab's e).
    let base = ctx.exp.baseline();
    let mut coeffs = from.map(|f| f.model.coefficients).unwrap_or(base);
    if !refitted_coefficients(cause).contains(&Param::Restitution) {
        coeffs.restitution = base.restitution;
    }
    let mut evaluations = 0usize;
    let chi2_of = |m: &ModelSpec, evals: &mut usize| -> Result<f64, DiagnoseError> {
        *evals += 1;
        Ok(ctx.residuals(m)?.iter().map(|v| v * v).sum())
    };
    // Start: the extension parameter from a coarse scan (and 0, for the nested ones).
    let ext = extension_param(cause);
    let mut start = ModelSpec::baseline(coeffs);
    if let Some(p) = ext {
        let zero: &[f64] = if cause == Cause::RestitutionVelocity { &[] } else { &[0.0] };
        let mut best = (f64::INFINITY, 0.0);
        for &v in zero.iter().chain(p.scan()) {
            let m = ModelSpec::with(coeffs, cause, v);
            let c = chi2_of(&m, &mut evaluations)?;
            if c < best.0 {
                best = (c, v);
            }
        }
        start = ModelSpec::with(coeffs, cause, best.1);
    }
    // Identifiability: the standalone standard error of each parameter at the start, from a
    // forward difference of one scale (5 % of the value if larger); a parameter the data cannot
    // determine to 0.3 of its scale is kept at its start value.
    let mut params: Vec<Param> = refitted_coefficients(cause);
    if let Some(p) = ext {
        params.push(p);
    }
    let r0 = ctx.residuals(&start)?;
    evaluations += 1;
    let mut kept = vec![];
    let mut fixed = vec![];
    for &p in &params {
        let v = start.get(p);
        let (lo, hi) = p.bounds();
        let mut h = (0.05 * v.abs()).max(p.scale());
        if v + h > hi {
            h = -h;
        }
        let mut m = start;
        m.set(p, (v + h).clamp(lo, hi));
        let r1 = ctx.residuals(&m)?;
        evaluations += 1;
        let norm = (r0.iter().zip(&r1).map(|(a, b)| (b - a).powi(2)).sum::<f64>()).sqrt() * p.scale() / h.abs();
        let sigma_u = if norm > 0.0 { 1.0 / norm } else { f64::INFINITY };
        if sigma_u < 0.3 {
            kept.push(p);
        } else {
            fixed.push((p, v));
        }
    }
    if let Some(p) = ext {
        if !kept.contains(&p) {
            return Ok(Err(Skipped {
                cause,
                note: format!("not identifiable in this rig: `{}` has no measurable effect on these runs", p.key()),
                evaluations,
                wall_time_s: t0.elapsed().as_secs_f64(),
            }));
        }
    }
    if kept.is_empty() {
        return Ok(Err(Skipped { cause, note: "no parameter is identifiable in this rig".into(), evaluations, wall_time_s: t0.elapsed().as_secs_f64() }));
    }
    let theta0: Vec<f64> = kept.iter().map(|&p| start.get(p)).collect();
    let scale: Vec<f64> = kept.iter().map(|p| p.scale()).collect();
    let lower: Vec<f64> = kept.iter().map(|p| p.bounds().0).collect();
    let upper: Vec<f64> = kept.iter().map(|p| p.bounds().1).collect();
    let model_of = |theta: &[f64]| {
        let mut m = start;
        for (p, v) in kept.iter().zip(theta) {
            m.set(*p, *v);
        }
        m
    };
    // Continuation in the horizon: fit the first 40 % of the runs' time first (oscillation
    // phases have not yet drifted apart, so the start is inside the basin of the minimum), then
    // all of it from there.
    let t_last = ctx.fit_runs.iter().map(|&k| ctx.meas.runs[k].t.last().copied().unwrap_or(0.0)).fold(0.0, f64::max);
    let early = Context { t_limit: 0.4 * t_last, fit_runs: ctx.fit_runs.clone(), heldout_runs: vec![], ..*ctx };
    let pre_opt = lm::LmOptions { max_iterations: 8, ..lm::LmOptions::default() };
    let pre = lm::fit(|theta: &[f64]| early.residuals(&model_of(theta)), &theta0, &scale, &lower, &upper, &pre_opt)?;
    evaluations += pre.evaluations;
    let fit = lm::fit(|theta: &[f64]| ctx.residuals(&model_of(theta)), &pre.theta, &scale, &lower, &upper, &lm::LmOptions::default())?;
    evaluations += fit.evaluations;
    let model = model_of(&fit.theta);
    // The simulation's own error in the parameters: refit at dt/2 from this solution; twice
    // the shift is the error (first-order Richardson: the distance to the dt → 0 limit is twice
    // the dt → dt/2 step). NOTE: the kernel starts and ends a contact on the step grid, so each
    // impact's restitution carries an error of O(dt) that depends on where the first touch falls
    // between steps; the χ² surface is rough on that scale, and a linearised (Gauss–Newton)
    // estimate of the shift misses it by an order of magnitude — the refit does not.
    let half = Context { settings: SimSettings { dt: 0.5 * ctx.settings.dt, ..ctx.settings }, fit_runs: ctx.fit_runs.clone(), heldout_runs: vec![], ..*ctx };
    let half_opt = lm::LmOptions { max_iterations: 6, ..lm::LmOptions::default() };
    let refit = lm::fit(|theta: &[f64]| half.residuals(&model_of(theta)), &fit.theta, &scale, &lower, &upper, &half_opt)?;
    evaluations += 2 * refit.evaluations;
    let sigma_num: Vec<f64> = fit.theta.iter().zip(&refit.theta).map(|(a, b)| 2.0 * (a - b).abs()).collect();
    let mut fit_sse = 0.0;
    for &k in &ctx.fit_runs {
        fit_sse += ctx.sse(&ctx.frames(&model, k)?, k);
    }
    let mut heldout_sse = 0.0;
    for &k in &ctx.heldout_runs {
        heldout_sse += ctx.sse(&ctx.frames(&model, k)?, k);
    }
    evaluations += 1;
    let sigma_stat = fit.sigma.clone();
    let sigma = sigma_stat.iter().zip(&sigma_num).map(|(a, b)| (a * a + b * b).sqrt()).collect();
    Ok(Ok(Fitted {
        cause,
        model,
        params: kept,
        sigma,
        sigma_stat,
        sigma_num,
        fixed,
        fit_chi2: fit.chi2,
        fit_sse,
        heldout_sse,
        evaluations,
        wall_time_s: t0.elapsed().as_secs_f64(),
        status: fit.status.to_string(),
    }))
}

fn rmse(sse: f64, frames: usize) -> f64 {
    (sse / frames.max(1) as f64).sqrt()
}

/// Diagnoses parsed data. `exp_file` names the experiment in errors.
pub fn diagnose(exp: &Experiment, exp_file: &Path, meas: &Measured, opts: &Options) -> Result<Report, DiagnoseError> {
    let t0 = Instant::now();
    let threads = threads(opts);
    let say = |s: String| {
        if opts.verbose {
            eprintln!("diagnose: {s}");
        }
    };
    let n_runs = exp.runs.len();
    let all: Vec<usize> = (0..n_runs).collect();

    // 2. Noise from the data.
    let noise = stats::estimate_noise(&meas.runs);
    if !(noise.sigma_m.is_finite() && noise.sigma_m > 0.0) {
        return Err(DiagnoseError::Other(format!(
            "{}: the tracking noise cannot be estimated (σ = {}): are the positions constant or quantised?",
            meas.file.display(),
            noise.sigma_m
        )));
    }
    say(format!("{} runs, {} frames, tracking noise σ = {:.3} mm", n_runs, meas.frames(), 1e3 * noise.sigma_m));

    // 3. Time step and the simulation's own error.
    let Some(mut dt) = opts.time_step_s.or(exp.largest_time_step()) else {
        return Err(DiagnoseError::Key {
            file: exp_file.to_path_buf(),
            key: "ball".into(),
            message: "no time step ≥ 1.2e-7 s resolves these contacts: the ball is too stiff or too small for the rig simulation".into(),
        });
    };
    let base_model = ModelSpec::baseline(exp.baseline());
    let base_ctx = |dt: f64| Context {
        exp,
        exp_file,
        meas,
        settings: SimSettings::for_experiment(exp, dt),
        sigma_total: noise.sigma_m,
        fit_runs: all.clone(),
        heldout_runs: vec![],
        t_limit: f64::INFINITY,
    };
    let simulate_all = |dt: f64| -> Result<Vec<Vec<[f64; 3]>>, DiagnoseError> {
        let ctx = base_ctx(dt);
        par_map(&all, threads, |&k| ctx.frames(&base_model, k)).into_iter().collect()
    };
    let mut coarse = simulate_all(dt)?;
    let numerical_error = loop {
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
    let settings = SimSettings::for_experiment(exp, dt);
    let sigma_total = (noise.sigma_m.powi(2) + numerical_error.powi(2)).sqrt();
    say(format!("dt = {dt:.3e} s, simulation error {:.1} µm", 1e6 * numerical_error));

    // 4. Baseline residuals and the test.
    let (fit_runs, heldout_runs) = split(n_runs);
    let ctx = Context {
        exp,
        exp_file,
        meas,
        settings,
        sigma_total,
        fit_runs: fit_runs.clone(),
        heldout_runs: heldout_runs.clone(),
        t_limit: f64::INFINITY,
    };
    let baseline = coarse;
    let sse: Vec<f64> = (0..n_runs).map(|k| ctx.sse(&baseline[k], k)).collect();
    let frames = |runs: &[usize]| ctx.n_frames(runs);
    let total_sse: f64 = sse.iter().sum();
    let test = stats::variance_test(total_sse, 3 * meas.frames(), &noise, numerical_error);
    let base_fit_sse: f64 = fit_runs.iter().map(|&k| sse[k]).sum();
    let base_hold_sse: f64 = heldout_runs.iter().map(|&k| sse[k]).sum();
    let base_heldout_rmse = rmse(base_hold_sse, frames(&heldout_runs));
    let verdict = if test.consistent { "consistent" } else { "discrepancy" };
    say(format!(
        "baseline RMSE {:.3} mm (noise alone: {:.3} mm); F = {:.3}, p = {:.2e}: {verdict}",
        1e3 * rmse(total_sse, meas.frames()),
        1e3 * 3f64.sqrt() * sigma_total,
        test.variance_ratio,
        test.p_value
    ));

    // 5. Signatures.
    let times: Vec<Vec<f64>> = meas.runs.iter().map(|r| r.t.clone()).collect();
    let mpos: Vec<Vec<[f64; 3]>> = meas.runs.iter().map(|r| r.pos.clone()).collect();
    let sigs = signatures::residual_signatures(exp, &times, &mpos, &baseline, noise.sigma_m);

    // 6. Candidates: misfit first, then the extensions in parallel, starting from its fit.
    let first = fit_candidate(&ctx, Cause::Misfit, None)?;
    let from = first.as_ref().ok().cloned();
    let rest: Vec<Cause> = Cause::CANDIDATES.iter().copied().filter(|&c| c != Cause::Misfit).collect();
    let mut results = vec![Ok(first)];
    results.extend(par_map(&rest, threads, |&c| fit_candidate(&ctx, c, from.as_ref())));
    let mut fitted = vec![];
    let mut skipped = vec![];
    for r in results {
        match r? {
            Ok(f) => {
                say(format!(
                    "{}: held-out RMSE {:.3} mm, fit χ² {:.1} ({} evaluations, {:.1} s, {})",
                    f.cause,
                    1e3 * rmse(f.heldout_sse, frames(&heldout_runs)),
                    f.fit_chi2,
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

    // 7. Compare and name.
    let n_fit = 3 * frames(&fit_runs);
    let misfit = fitted.iter().find(|f| f.cause == Cause::Misfit).cloned();
    let aic = |f: &Fitted| f.fit_chi2 + 2.0 * f.params.len() as f64;
    let bic = |f: &Fitted| f.fit_chi2 + f.params.len() as f64 * (n_fit as f64).ln();
    let mut eligible = BTreeMap::new();
    let mut nested_p = BTreeMap::new();
    for f in &fitted {
        let ok = match (f.cause, &misfit) {
            (Cause::Misfit, _) => true,
            (Cause::RestitutionVelocity, _) => {
                // Not nested with misfit (it replaces the dashpot): its parameter must be significant.
                let k = f.params.iter().position(|&p| p == Param::DissipativeConstant);
                k.map(|k| f.model.get(Param::DissipativeConstant) > 3.0 * f.sigma[k]).unwrap_or(false)
            }
            (_, Some(m)) => {
                // Nested in misfit (extension = 0): the likelihood-ratio test against it, and the
                // extension parameter itself > 3σ from zero (the two agree for a smooth χ²; the
                // second guards against χ² differences that only reflect the fits' convergence
                // on a simulation's slightly rough χ² surface).
                let d = (m.fit_chi2 - f.fit_chi2).max(0.0);
                let df = (f.params.len() as f64 - m.params.len() as f64).max(1.0);
                let p = stats::chi2_upper_tail(d, df);
                nested_p.insert(f.cause, p);
                let wald = extension_param(f.cause)
                    .and_then(|e| f.params.iter().position(|&q| q == e).map(|k| f.model.get(e) > 3.0 * f.sigma[k]))
                    .unwrap_or(false);
                p < ALPHA && wald
            }
            (_, None) => true,
        };
        eligible.insert(f.cause, ok);
    }
    let elig: Vec<&Fitted> = fitted.iter().filter(|f| eligible[&f.cause]).collect();
    let aic_min = elig.iter().map(|f| aic(f)).fold(f64::INFINITY, f64::min);
    let weights: BTreeMap<Cause, f64> = {
        let s: f64 = elig.iter().map(|f| (-(aic(f) - aic_min) / 2.0).exp()).sum();
        elig.iter().map(|f| (f.cause, (-(aic(f) - aic_min) / 2.0).exp() / s)).collect()
    };
    let winner = elig.iter().min_by(|a, b| aic(a).total_cmp(&aic(b))).map(|f| (*f).clone());
    let best_heldout = elig.iter().min_by(|a, b| a.heldout_sse.total_cmp(&b.heldout_sse)).map(|f| (*f).clone());
    let n_hold = frames(&heldout_runs);
    let hold_test = |f: &Fitted| stats::variance_test(f.heldout_sse, 3 * n_hold, &noise, numerical_error);
    let base_hold_test = stats::variance_test(base_hold_sse, 3 * n_hold, &noise, numerical_error);
    let excess = |t: &VarianceTest| t.variance_ratio - 1.0;

    let (cause, confidence, extended_fit, mut evidence) = if test.consistent {
        let p = test.p_value;
        let conf = if p >= 0.01 { 1.0 } else { ((p / ALPHA).ln() / (0.01 / ALPHA).ln()).clamp(0.0, 1.0) };
        (Cause::None, conf, None, format!(
            "The baseline explains the data within the noise: F = {:.3} (p = {:.2e} ≥ α = {ALPHA}).",
            test.variance_ratio, p
        ))
    } else {
        let Some(w) = winner.clone() else {
            return Err(DiagnoseError::Other("no candidate could be fitted".into()));
        };
        let wt = hold_test(&w);
        let removed = excess(&wt) <= 0.1 * excess(&base_hold_test).max(1e-12) || wt.consistent;
        let mut conf = weights.get(&w.cause).copied().unwrap_or(0.0);
        let mut text = format!(
            "The baseline misses the data: F = {:.2} (p = {:.1e} < α = {ALPHA}); baseline held-out RMSE {:.3} mm against {:.3} mm of noise. ",
            test.variance_ratio,
            test.p_value,
            1e3 * base_heldout_rmse,
            1e3 * 3f64.sqrt() * sigma_total
        );
        if let Some(b) = &best_heldout {
            // A held-out χ² lower by more than 10 (strong evidence on the AIC scale).
            if b.cause != w.cause && (w.heldout_sse - b.heldout_sse) / sigma_total.powi(2) > 10.0 {
                conf *= 0.5;
                text.push_str(&format!(
                    "The held-out runs prefer {} ({:.3} mm) to the AIC's choice {} ({:.3} mm): confidence halved. ",
                    b.cause,
                    1e3 * rmse(b.heldout_sse, n_hold),
                    w.cause,
                    1e3 * rmse(w.heldout_sse, n_hold)
                ));
            }
        }
        if removed {
            let left = (excess(&wt) / excess(&base_hold_test).max(1e-12)).clamp(0.0, 1.0);
            if !wt.consistent {
                // Named, but the residual that remains is still above the noise: the cause is
                // right as far as the vocabulary goes, its law does not capture all of it.
                conf *= 1.0 - left;
                text.push_str(&format!(
                    "The extended model still leaves a significant residual on the held-out runs (F = {:.2}, p = {:.1e}): \
                     {} removes {:.1} % of the baseline's excess variance, not all of it. ",
                    wt.variance_ratio,
                    wt.p_value,
                    w.cause,
                    100.0 * (1.0 - left)
                ));
            }
            (w.cause, conf, Some(w), text)
        } else {
            let frac = (excess(&wt) / excess(&base_hold_test).max(1e-12)).clamp(0.0, 1.0);
            text.push_str(&format!(
                "No candidate removes the discrepancy: the best, {}, leaves F = {:.2} (p = {:.1e}) on the held-out runs, {:.0} % of the baseline's excess variance. ",
                w.cause,
                wt.variance_ratio,
                wt.p_value,
                100.0 * frac
            ));
            (Cause::Unexplained, frac, Some(w), text)
        }
    };

    // Evidence: the test, the signatures that stand out (which cause each points to), the fits.
    let mut strong: Vec<&signatures::Signature> = sigs.iter().filter(|s| s.significance >= 3.0).collect();
    strong.sort_by(|a, b| b.significance.total_cmp(&a.significance));
    let describe = |s: &signatures::Signature| {
        let to: Vec<&str> = s.points_to.iter().map(|c| c.word()).collect();
        format!("{} ({:.1}σ, → {}): {}", s.name, s.significance, to.join("/"), s.text)
    };
    if strong.is_empty() {
        if !test.consistent {
            evidence.push_str("No residual signature stands out at 3σ. ");
        }
    } else if cause == Cause::None || cause == Cause::Unexplained {
        evidence.push_str("Residual signatures: ");
        evidence.push_str(&strong.iter().map(|s| describe(s)).collect::<Vec<_>>().join("; "));
        evidence.push_str(". ");
    } else {
        let (with, against): (Vec<&signatures::Signature>, Vec<&signatures::Signature>) = strong.iter().copied().partition(|s| s.points_to.contains(&cause));
        if !with.is_empty() {
            evidence.push_str(&format!("Residual signatures pointing at {cause}: "));
            evidence.push_str(&with.iter().map(|s| describe(s)).collect::<Vec<_>>().join("; "));
            evidence.push_str(". ");
        }
        if !against.is_empty() {
            evidence.push_str("Pointing elsewhere: ");
            evidence.push_str(&against.iter().map(|s| describe(s)).collect::<Vec<_>>().join("; "));
            evidence.push_str(". ");
        }
    }
    if let (Some(w), false) = (&extended_fit, test.consistent) {
        let mut ranked: Vec<&Fitted> = elig.clone();
        ranked.sort_by(|a, b| aic(a).total_cmp(&aic(b)));
        let runner = ranked.iter().find(|f| f.cause != w.cause);
        evidence.push_str(&format!(
            "Fits: {} lowers the held-out RMSE from {:.3} mm to {:.3} mm (Akaike weight {:.3}{}).",
            w.cause,
            1e3 * base_heldout_rmse,
            1e3 * rmse(w.heldout_sse, n_hold),
            weights.get(&w.cause).copied().unwrap_or(0.0),
            runner.map(|r| format!(", ΔAIC {:.1} to {}", aic(r) - aic(w), r.cause)).unwrap_or_default()
        ));
    }

    // The extended model: the named candidate (for `none`, the baseline itself).
    let derived = |m: &ModelSpec| -> BTreeMap<String, f64> {
        let mut d = BTreeMap::new();
        if let Extension::Lubrication { film_viscosity_pa_s, critical_stokes } = m.extension {
            let r = exp.radius();
            d.insert("critical_stokes".into(), critical_stokes);
            d.insert("critical_impact_speed_m_s".into(), critical_stokes * 6.0 * std::f64::consts::PI * film_viscosity_pa_s * r * r / exp.mass());
        }
        if let Extension::Adhesion { work_of_adhesion_j_m2 } = m.extension {
            let y = millstone_kernel::material::effective_youngs(
                &millstone_kernel::Material { youngs_modulus_pa: exp.ball.youngs_modulus_pa, poisson_ratio: exp.ball.poisson_ratio, density_kg_m3: 1.0 },
                &millstone_kernel::Material { youngs_modulus_pa: exp.wall.youngs_modulus_pa, poisson_ratio: exp.wall.poisson_ratio, density_kg_m3: 1.0 },
            );
            let de = millstone_kernel::law::adhesion::jkr_hysteresis_energy(work_of_adhesion_j_m2, exp.radius(), y);
            d.insert("jkr_hysteresis_energy_j".into(), de);
            d.insert("sticking_speed_m_s".into(), (2.0 * de / exp.mass()).sqrt());
        }
        if let Extension::AirDrag { air_density_kg_m3, air_viscosity_pa_s, .. } = m.extension {
            d.insert("air_density_kg_m3".into(), air_density_kg_m3);
            d.insert("air_viscosity_pa_s".into(), air_viscosity_pa_s);
        }
        d
    };
    type Maps = (BTreeMap<String, f64>, BTreeMap<String, f64>, BTreeMap<String, f64>, BTreeMap<String, f64>, BTreeMap<String, f64>);
    let params_of = |f: &Fitted| -> Maps {
        let keyed = |v: &[f64]| f.params.iter().zip(v).map(|(&p, s)| (p.key().to_string(), *s)).collect();
        let p = f.params.iter().map(|&p| (p.key().to_string(), f.model.get(p))).collect();
        let fx = f.fixed.iter().map(|(p, v)| (p.key().to_string(), *v)).collect();
        (p, keyed(&f.sigma), keyed(&f.sigma_stat), keyed(&f.sigma_num), fx)
    };
    let base_params: BTreeMap<String, f64> =
        [Param::Restitution, Param::SlidingFriction, Param::RollingFriction].iter().map(|&p| (p.key().to_string(), base_model.get(p))).collect();
    let extended = match &extended_fit {
        Some(f) => {
            let (p, u, us, un, fx) = params_of(f);
            ExtendedReport {
                cause: f.cause.word().into(),
                rmse_m: rmse(f.fit_sse + f.heldout_sse, meas.frames()),
                heldout_rmse_m: rmse(f.heldout_sse, n_hold),
                fit_rmse_m: rmse(f.fit_sse, frames(&fit_runs)),
                parameters: p,
                uncertainties: u,
                statistical_uncertainties: us,
                numerical_uncertainties: un,
                fixed: fx,
                derived: derived(&f.model),
                heldout_test: Some(hold_test(f)),
            }
        }
        None => ExtendedReport {
            cause: "none".into(),
            rmse_m: rmse(total_sse, meas.frames()),
            heldout_rmse_m: base_heldout_rmse,
            fit_rmse_m: rmse(base_fit_sse, frames(&fit_runs)),
            parameters: BTreeMap::new(),
            uncertainties: BTreeMap::new(),
            statistical_uncertainties: BTreeMap::new(),
            numerical_uncertainties: BTreeMap::new(),
            fixed: base_params.clone(),
            derived: BTreeMap::new(),
            heldout_test: Some(base_hold_test.clone()),
        },
    };
    let gain = if base_heldout_rmse > 0.0 { 1.0 - extended.heldout_rmse_m / base_heldout_rmse } else { 0.0 };

    let mut candidates = vec![];
    for c in Cause::CANDIDATES {
        if let Some(f) = fitted.iter().find(|f| f.cause == c) {
            let (p, u, us, un, fx) = params_of(f);
            let el = eligible[&c];
            candidates.push(CandidateReport {
                cause: c.word().into(),
                heldout_rmse_m: Some(rmse(f.heldout_sse, n_hold)),
                rmse_m: Some(rmse(f.fit_sse + f.heldout_sse, meas.frames())),
                fit_rmse_m: Some(rmse(f.fit_sse, frames(&fit_runs))),
                parameters: p,
                uncertainties: u,
                statistical_uncertainties: us,
                numerical_uncertainties: un,
                fixed: fx,
                score: if el { weights.get(&c).copied().unwrap_or(0.0) } else { 0.0 },
                fit_chi2: Some(f.fit_chi2),
                heldout_chi2: Some(f.heldout_sse / sigma_total.powi(2)),
                n_parameters: f.params.len(),
                aic: Some(aic(f)),
                bic: Some(bic(f)),
                nested_p_value: nested_p.get(&c).copied(),
                eligible: el,
                note: if el {
                    f.status.clone()
                } else if c == Cause::RestitutionVelocity {
                    format!("{}; its parameter is not significant (< 3σ)", f.status)
                } else {
                    format!("{}; not better than its nested reduction `misfit` (likelihood-ratio p ≥ {ALPHA} or extension parameter < 3σ)", f.status)
                },
                evaluations: f.evaluations,
                wall_time_s: f.wall_time_s,
            });
        } else if let Some(s) = skipped.iter().find(|s| s.cause == c) {
            candidates.push(CandidateReport {
                cause: c.word().into(),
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
                aic: None,
                bic: None,
                nested_p_value: None,
                eligible: false,
                note: s.note.clone(),
                evaluations: s.evaluations,
                wall_time_s: s.wall_time_s,
            });
        }
    }

    let report = Report {
        experiment: exp.name.clone(),
        rig: match exp.rig {
            Rig::Plate => "plate".into(),
            Rig::Jar => "jar".into(),
        },
        runs: n_runs,
        frames: meas.frames(),
        baseline: BaselineReport {
            rmse_m: rmse(total_sse, meas.frames()),
            heldout_rmse_m: base_heldout_rmse,
            fit_rmse_m: rmse(base_fit_sse, frames(&fit_runs)),
            parameters: base_params,
            test,
        },
        verdict: verdict.into(),
        cause: cause.word().into(),
        confidence,
        evidence,
        extended,
        gain,
        candidates,
        signatures: sigs,
        noise,
        split: Split {
            fit_runs: fit_runs.iter().map(|&k| exp.runs[k].id).collect(),
            heldout_runs: heldout_runs.iter().map(|&k| exp.runs[k].id).collect(),
            rule: SPLIT_RULE,
        },
        numerics: Numerics { dt_s: dt, numerical_error_m: numerical_error, threads },
        wall_time_s: t0.elapsed().as_secs_f64(),
    };

    // 8. Outputs.
    if let Some(path) = &opts.json {
        let text = serde_json::to_string_pretty(&report).map_err(|e| DiagnoseError::Other(e.to_string()))?;
        write(path, text.as_bytes())?;
    }
    let ext_model = extended_fit.as_ref().map(|f| f.model).unwrap_or(base_model);
    if let Some(path) = &opts.model_out {
        let header = format!(
            "millstone diagnose: extended model for \"{}\"\ncause = {} (confidence {:.2}), gain {:.3} on the held-out runs\n\
             [coefficients] is read by `millstone run` as it is; [model] is the extension (schema: lab/src/diagnose/model.rs, ModelSection).",
            exp.name, report.cause, report.confidence, report.gain
        );
        write(path, ext_model.fragment().to_toml(&header).as_bytes())?;
    }
    if let Some(dir) = &opts.plots {
        plots::write_all(dir, &ctx, &report, &base_model, &ext_model)?;
    }
    Ok(report)
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), DiagnoseError> {
    if let Some(d) = path.parent() {
        if !d.as_os_str().is_empty() {
            std::fs::create_dir_all(d).map_err(error::io(d))?;
        }
    }
    crate::fsutil::write_atomic(path, bytes).map_err(|e| DiagnoseError::Other(e.to_string()))
}
