//! Stage 5: fitting one candidate of the cause vocabulary on the fit runs — starts from a
//! coarse scan (several, multi-start), Levenberg–Marquardt within physical bounds from each,
//! the best kept; parameters the data cannot determine, or that end at a bound, are held at the
//! lab's value and named; uncertainties from the covariance inflated by the residuals'
//! autocorrelation time (correlated frames along a trajectory are worth fewer independent ones)
//! and the simulation's own error.

use super::error::DiagnoseError;
use super::experiment::Experiment;
use super::lm;
use super::measured::Measured;
use super::model::{extension_params_of, refitted_coefficients, Cause, Extension, ModelSpec, Param};
use super::rig::{self, SimSettings};
use super::stats;
use std::path::Path;
use std::time::Instant;

/// Everything the fits need, shared by the workers.
#[derive(Clone)]
pub(crate) struct Context<'a> {
    pub exp: &'a Experiment,
    pub exp_file: &'a Path,
    pub meas: &'a Measured,
    pub settings: SimSettings,
    /// σ_tot = √(σ² + σ_num²) [m] of the pooled noise.
    pub sigma_total: f64,
    /// σ_tot [m] each run's residuals are divided by (the experiment's run order): its own
    /// noise when the runs are weighted ([`super::stats::NoiseEstimate::runs_weighted`]), else
    /// `sigma_total` for every run.
    pub sigma_run: Vec<f64>,
    pub fit_runs: Vec<usize>,
    pub heldout_runs: Vec<usize>,
    /// Residuals of frames up to this time only [s] (the fits' continuation in the horizon).
    pub t_limit: f64,
    /// Threads that simulate the fit runs of one residual evaluation side by side (all cores,
    /// also inside the candidates fitted in parallel: a form left alone keeps them busy).
    pub threads: usize,
}

impl Context<'_> {
    /// Simulated frames of run k under a model.
    pub fn frames(&self, model: &ModelSpec, k: usize) -> Result<Vec<[f64; 3]>, DiagnoseError> {
        Ok(rig::simulate(self.exp, model, k, &self.meas.runs[k].t, self.settings, None, self.exp_file)?.at_frames)
    }

    /// Measured minus simulated centre [m], per frame of run k.
    pub fn res(&self, sim: &[[f64; 3]], k: usize) -> Vec<[f64; 3]> {
        self.meas.runs[k].pos.iter().zip(sim).map(|(m, s)| std::array::from_fn(|a| m[a] - s[a])).collect()
    }

    /// Normalised residuals of the fit runs (frames up to `t_limit`), run by run, frame by
    /// frame, x y z.
    pub fn residuals(&self, model: &ModelSpec) -> Result<Vec<f64>, DiagnoseError> {
        // The runs are independent simulations: side by side, joined in run order (the same
        // residual vector for any thread count).
        let per_run = super::par_map(&self.fit_runs, self.threads, |&k| -> Result<Vec<f64>, DiagnoseError> {
            let run = &self.meas.runs[k];
            let n = run.t.partition_point(|&t| t <= self.t_limit);
            let sim = rig::simulate(self.exp, model, k, &run.t[..n], self.settings, None, self.exp_file)?.at_frames;
            let mut r = Vec::with_capacity(3 * n);
            for (m, s) in run.pos[..n].iter().zip(&sim) {
                for a in 0..3 {
                    r.push((m[a] - s[a]) / self.sigma_run[k]);
                }
            }
            Ok(r)
        });
        let mut r = Vec::new();
        for v in per_run {
            r.extend(v?);
        }
        Ok(r)
    }

    /// The residual vector of [`Self::residuals`] split into one series per run and axis.
    pub fn series(&self, r: &[f64]) -> Vec<Vec<f64>> {
        let mut out = vec![];
        let mut at = 0;
        for &k in &self.fit_runs {
            let n = self.meas.runs[k].t.partition_point(|&t| t <= self.t_limit);
            for a in 0..3 {
                out.push((0..n).filter_map(|i| r.get(at + 3 * i + a).copied()).collect());
            }
            at += 3 * n;
        }
        out
    }

    pub fn n_frames(&self, runs: &[usize]) -> usize {
        runs.iter().map(|&k| self.meas.runs[k].t.len()).sum()
    }

    /// The measured-minus-simulated centres [m] of the fit runs (frames up to `t_limit`), one
    /// vector per fit run, from the normalised residual vector of [`Self::residuals`].
    pub fn unnormalised(&self, r: &[f64]) -> Vec<Vec<[f64; 3]>> {
        let mut out = vec![];
        let mut at = 0;
        for &k in &self.fit_runs {
            let n = self.meas.runs[k].t.partition_point(|&t| t <= self.t_limit);
            let s = self.sigma_run[k];
            out.push((0..n).map(|i| std::array::from_fn(|a| r.get(at + 3 * i + a).copied().unwrap_or(0.0) * s)).collect());
            at += 3 * n;
        }
        out
    }

    /// The factor σ_tot / σ_tot,k that puts run k's residuals on the pooled noise (1 unless the
    /// runs are weighted): what the selection and the gain compare.
    pub fn weight(&self, k: usize) -> f64 {
        self.sigma_total / self.sigma_run[k]
    }

    /// [`Self::weight`] of each of `runs`.
    pub fn weights(&self, runs: &[usize]) -> Vec<f64> {
        runs.iter().map(|&k| self.weight(k)).collect()
    }

    /// Σ_k Σ |r|² / σ_k² of residuals of `runs` (one vector per run, in metres).
    pub fn chi2_of(&self, runs: &[usize], res: &[Vec<[f64; 3]>]) -> f64 {
        runs.iter().zip(res).map(|(&k, r)| sse(r) / self.sigma_run[k].powi(2)).sum()
    }
}

/// One candidate's fit.
#[derive(Clone, Debug)]
pub(crate) struct Fitted {
    pub cause: Cause,
    pub model: ModelSpec,
    pub params: Vec<Param>,
    /// Total standard errors √(σ_stat² + σ_num²).
    pub sigma: Vec<f64>,
    /// From the fit's covariance (JᵀJ)⁻¹ × max(1, χ²/ν) × τ.
    pub sigma_stat: Vec<f64>,
    /// The simulation's own error ([`numerical_error`]).
    pub sigma_num: Vec<f64>,
    /// Parameters held at the lab's value, and why.
    pub fixed: Vec<Held>,
    /// Autocorrelation time of the fit residuals at the solution.
    pub tau: f64,
    pub fit_chi2: f64,
    pub fit_sse: f64,
    /// Measured minus simulated centre of every fit-run frame at the parameters' step, one vector
    /// per fit run.
    pub fit_res: Vec<Vec<[f64; 3]>>,
    pub heldout_sse: f64,
    /// Measured minus simulated centre of every held-out frame, one vector per held-out run.
    pub heldout_res: Vec<Vec<[f64; 3]>>,
    /// The step the parameters were fitted at [s].
    pub dt_s: f64,
    /// The fit at its step (its Jacobian linearises the refinement) and the phase-averaged
    /// linearised minima at dt, dt/2, … ([`numerical_error`], [`refine`]).
    pub lm: lm::LmFit,
    pub levels: Vec<Level>,
    pub starts: usize,
    pub evaluations: usize,
    /// `evaluations` by stage of the fit.
    pub stages: Stages,
    pub wall_time_s: f64,
    pub status: String,
    /// The form of the cause this fit is (its name; "" for a cause of one form).
    pub form: &'static str,
    /// Every form fitted for the cause, when it has several.
    pub forms: Vec<super::report::FormReport>,
}

impl Fitted {
    /// New physics it adds: the extension parameters it fitted (misfit: none).
    pub fn added_parameters(&self) -> usize {
        self.params.iter().filter(|p| extension_params_of(&self.model.extension).contains(p)).count()
    }
}

/// A candidate that could not be fitted (its parameter has no effect in this rig, or the fit
/// failed).
#[derive(Clone, Debug)]
pub(crate) struct Skipped {
    pub cause: Cause,
    pub note: String,
    pub evaluations: usize,
    pub wall_time_s: f64,
}

/// Counts simulations of the fit runs (in units of one at the fit's step), by stage of the fit.
#[derive(Default)]
struct Counter {
    total: usize,
    by_stage: Stages,
}

impl Counter {
    fn add(&mut self, stage: &'static str, k: usize) {
        self.total += k;
        add_stage(&mut self.by_stage, stage, k);
    }
}

/// Simulations per stage of a fit (`scan`, `identifiability`, `lm_early`, `lm`, `bound_refit`,
/// `phase_grids_dt`, `phase_grids_dt2`, `refit_dt2`, `gauss_newton_dt2`, `fit_and_heldout`,
/// `refine_levels`, `refine_final`), in units of one simulation of the fit runs at the fit's step.
pub(crate) type Stages = std::collections::BTreeMap<&'static str, usize>;

pub(crate) fn add_stage(s: &mut Stages, stage: &'static str, k: usize) {
    *s.entry(stage).or_insert(0) += k;
}

/// The sum of two stage counts.
pub(crate) fn merge_stages(a: &Stages, b: &Stages) -> Stages {
    let mut out = a.clone();
    for (k, v) in b {
        add_stage(&mut out, k, *v);
    }
    out
}

/// Fits one form of a candidate on the fit runs: `form` is the extension's variant (its values
/// are ignored) and `excluded` the extension parameters the form holds at 0 (air drag's linear
/// form holds C_d, its quadratic form μ). `from` is the fitted `misfit`: every extension also
/// starts from its coefficients, so a candidate that nests `misfit` starts no worse than it.
pub(crate) fn fit_candidate(
    ctx: &Context,
    cause: Cause,
    form: Extension,
    excluded: &[Param],
    from: Option<&Fitted>,
) -> Result<Result<Fitted, Skipped>, DiagnoseError> {
    fit_form(ctx, cause, form, from, excluded)
}

/// One fit of [`fit_candidate`], with the extension parameters `excluded` held at 0: the coarse
/// scan's starts ([`scan_coefficients`] or [`scan_extension`], then [`best_starts`]), the
/// parameters the runs determine ([`identifiable`]), LM from each start ([`fit_from_starts`]),
/// the parameters at a bound held and the rest refitted ([`refit_off_bounds`]), the tail
/// ([`finish`]). A form left without a parameter to fit is [`Skipped`], with the reason.
fn fit_form(ctx: &Context, cause: Cause, form: Extension, from: Option<&Fitted>, excluded: &[Param]) -> Result<Result<Fitted, Skipped>, DiagnoseError> {
    let t0 = Instant::now();
    let lab = ModelSpec::baseline(ctx.exp.baseline());
    let mut n = Counter::default();
    let skip = |note: String, n: &Counter| Ok(Err(Skipped { cause, note, evaluations: n.total, wall_time_s: t0.elapsed().as_secs_f64() }));
    let exts: Vec<Param> = extension_params_of(&form).into_iter().filter(|p| !excluded.contains(p)).collect();
    let mut scan = Scan { ctx, done: vec![] };
    let scanned = if exts.is_empty() {
        scan_coefficients(&mut scan, cause, &lab, &mut n)?
    } else {
        scan_extension(&mut scan, cause, &extension_origin(cause, form, &lab, from, &exts), &exts, &mut n)?
    };
    let starts = best_starts(scanned);
    let start = starts[0];
    let mut params: Vec<Param> = refitted_coefficients(cause);
    params.extend(exts.iter().copied());
    let r0 = match scan.residuals_at(&start) {
        Some(r) => r,
        None => {
            n.add("identifiability", 1);
            ctx.residuals(&start)?
        }
    };
    let mut fixed: Vec<Held> = excluded.iter().map(|&p| (p, 0.0, "not part of this form")).collect();
    let (mut kept, undetermined) = identifiable(ctx, &start, &r0, &params, &exts, &lab, &mut n)?;
    fixed.extend(undetermined);
    match lost(&exts, &kept) {
        Some(Lost::Extension) => {
            let keys: Vec<&str> = exts.iter().map(|p| p.key()).collect();
            return skip(format!("not identifiable in this rig: `{}` has no measurable effect on these runs", keys.join("`, `")), &n);
        }
        Some(Lost::Every) => return skip("no parameter is identifiable in this rig".into(), &n),
        None => {}
    }
    let best = fit_from_starts(ctx, &starts, &kept, &fixed, &mut n)?;
    let (fit, base) = match refit_off_bounds(ctx, &lab, &exts, &mut kept, &mut fixed, best, &mut n)? {
        Ok(best) => best,
        Err(note) => return skip(note, &n),
    };
    let f = finish(ctx, cause, &base, kept, fit, fixed, &mut n)?;
    Ok(Ok(Fitted { starts: starts.len(), evaluations: n.total, wall_time_s: t0.elapsed().as_secs_f64(), ..f }))
}

/// A parameter held at a value, and why (`Fitted::fixed`).
pub(crate) type Held = (Param, f64, &'static str);

/// The coarse scan's χ² = Σ r² of normalised residuals r on the fit runs, each model's residuals
/// kept for the identifiability check at the best start.
struct Scan<'c, 'a> {
    ctx: &'c Context<'a>,
    done: Vec<(ModelSpec, Vec<f64>)>,
}

impl Scan<'_, '_> {
    /// χ² of `m`, one simulation of the fit runs (stage `scan`).
    fn chi2(&mut self, m: &ModelSpec, n: &mut Counter) -> Result<f64, DiagnoseError> {
        n.add("scan", 1);
        let r = self.ctx.residuals(m)?;
        let c = r.iter().map(|v| v * v).sum();
        self.done.push((*m, r));
        Ok(c)
    }

    /// The residuals of `m` if the scan simulated it.
    fn residuals_at(&self, m: &ModelSpec) -> Option<Vec<f64>> {
        self.done.iter().find(|(s, _)| s == m).map(|(_, r)| r.clone())
    }
}

/// Where an extension's scan starts: the coefficients of the fitted `misfit` (`from`; none: the
/// lab's), the restitution at the lab's value unless the cause refits it, and the extension
/// parameters `exts` of `form` at 0.
fn extension_origin(cause: Cause, form: Extension, lab: &ModelSpec, from: Option<&Fitted>, exts: &[Param]) -> ModelSpec {
    let mut coeffs = from.map(|f| f.model.coefficients).unwrap_or(lab.coefficients);
    if !refitted_coefficients(cause).contains(&Param::Restitution) {
        coeffs.restitution = lab.coefficients.restitution;
    }
    let mut at_zero = ModelSpec { coefficients: coeffs, extension: form };
    for p in exts {
        at_zero.set(*p, 0.0);
    }
    at_zero
}

/// Misfit's scan (χ², model): the lab's values, and the best of a coordinate scan of each
/// refitted coefficient (× 0.6, 0.8, 1.25, 1.6 of the lab's value, within its bounds).
fn scan_coefficients(scan: &mut Scan, cause: Cause, lab: &ModelSpec, n: &mut Counter) -> Result<Vec<(f64, ModelSpec)>, DiagnoseError> {
    let mut scanned = vec![];
    let mut m = *lab;
    let mut best = scan.chi2(&m, n)?;
    scanned.push((best, m));
    for &p in &refitted_coefficients(cause) {
        let (lo, hi) = p.bounds();
        for f in [0.6, 0.8, 1.25, 1.6] {
            let mut t = m;
            t.set(p, (lab.get(p) * f).clamp(lo, hi));
            let c = scan.chi2(&t, n)?;
            if c < best {
                best = c;
                m = t;
            }
        }
    }
    scanned.push((best, m));
    Ok(scanned)
}

/// An extension's scan (χ², model): for each parameter of `exts`, its scan values (and 0, the
/// nested extension's absence; not for a restitution law) from `at_zero` with the others at 0;
/// the two best of each parameter.
fn scan_extension(scan: &mut Scan, cause: Cause, at_zero: &ModelSpec, exts: &[Param], n: &mut Counter) -> Result<Vec<(f64, ModelSpec)>, DiagnoseError> {
    let mut scanned = vec![];
    for &p in exts {
        let mut local = vec![];
        let zero: &[f64] = if cause == Cause::RestitutionVelocity { &[] } else { &[0.0] };
        for &v in zero.iter().chain(p.scan()) {
            let mut m = *at_zero;
            m.set(p, v);
            local.push((scan.chi2(&m, n)?, m));
        }
        local.sort_by(|a, b| a.0.total_cmp(&b.0));
        scanned.extend(local.into_iter().take(2));
    }
    Ok(scanned)
}

/// The starts of the multi-start fit: the two distinct models of lowest χ² in the scan, best
/// first.
fn best_starts(mut scanned: Vec<(f64, ModelSpec)>) -> Vec<ModelSpec> {
    scanned.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut starts: Vec<ModelSpec> = vec![];
    for (_, m) in scanned {
        if !starts.contains(&m) && starts.len() < 2 {
            starts.push(m);
        }
    }
    starts
}

/// Identifiability of `params` at the best `start` (residuals `r0`): the standalone standard
/// error σ_u = 1/|∂r/∂u| of each parameter in units u of its scale, from a forward difference
/// h = max(5 % of the value, one scale) (backwards at the upper bound). A parameter the data
/// cannot determine to 0.3 of its scale (an extension's, of `exts`: of max(scale, value)) is
/// held at the lab's value: relative to the value, a drag coefficient of 35 in the slow jar rig
/// is determined to a few units, not to the 0.6 of a drop's scale. Returns the kept parameters
/// and the held ones.
fn identifiable(
    ctx: &Context,
    start: &ModelSpec,
    r0: &[f64],
    params: &[Param],
    exts: &[Param],
    lab: &ModelSpec,
    n: &mut Counter,
) -> Result<(Vec<Param>, Vec<Held>), DiagnoseError> {
    let (mut kept, mut held) = (vec![], vec![]);
    for &p in params {
        let v = start.get(p);
        let (lo, hi) = p.bounds();
        let mut h = (0.05 * v.abs()).max(p.scale());
        if v + h > hi {
            h = -h;
        }
        let mut m = *start;
        m.set(p, (v + h).clamp(lo, hi));
        let r1 = ctx.residuals(&m)?;
        n.add("identifiability", 1);
        let norm = (r0.iter().zip(&r1).map(|(a, b)| (b - a).powi(2)).sum::<f64>()).sqrt() * p.scale() / h.abs();
        let sigma_u = if norm > 0.0 { 1.0 / norm } else { f64::INFINITY };
        let reference = if exts.contains(&p) { p.scale().max(v.abs()) } else { p.scale() };
        if sigma_u * p.scale() < 0.3 * reference {
            kept.push(p);
        } else {
            held.push((p, lab_value(lab, p), "not determined by these runs"));
        }
    }
    Ok((kept, held))
}

/// What a form has lost once parameters are held.
enum Lost {
    /// Every parameter of its extension.
    Extension,
    /// Every parameter.
    Every,
}

/// Whether the kept parameters leave a fit to make: an extension (`exts` not empty) must keep
/// one of its own, and some parameter must be kept.
fn lost(exts: &[Param], kept: &[Param]) -> Option<Lost> {
    if !exts.is_empty() && !exts.iter().any(|p| kept.contains(p)) {
        Some(Lost::Extension)
    } else if kept.is_empty() {
        Some(Lost::Every)
    } else {
        None
    }
}

/// Sets the held parameters of `m` to their values.
fn hold(m: &mut ModelSpec, fixed: &[Held]) {
    for (p, v, _) in fixed {
        m.set(*p, *v);
    }
}

/// Multi-start: LM over `kept` from each start (the `fixed` parameters held), the lowest χ²
/// kept (the first of equal ones), with the start it came from.
fn fit_from_starts(ctx: &Context, starts: &[ModelSpec], kept: &[Param], fixed: &[Held], n: &mut Counter) -> Result<(lm::LmFit, ModelSpec), DiagnoseError> {
    let mut best: Option<(lm::LmFit, ModelSpec)> = None;
    for s in starts {
        let mut s = *s;
        hold(&mut s, fixed);
        let f = fit_from(ctx, &s, kept, n, "")?;
        if best.as_ref().map(|(b, _)| f.chi2 < b.chi2).unwrap_or(true) {
            best = Some((f, s));
        }
    }
    Ok(best.expect("at least one start"))
}

/// The parameters of `kept` whose fitted value `theta` lies within 10⁻³ of its scale of a bound
/// (an extension's lower bound 0 of `exts` excepted: it is its absence, judged by the selection,
/// not a bound problem).
fn at_bounds(kept: &[Param], theta: &[f64], exts: &[Param]) -> Vec<Param> {
    kept.iter()
        .zip(theta)
        .filter(|(p, v)| {
            let (lo, hi) = p.bounds();
            let ext_zero = exts.contains(p) && lo == 0.0 && (**v - lo).abs() < 1e-3 * p.scale();
            !ext_zero && ((**v - lo).abs() < 1e-3 * p.scale() || (hi - **v).abs() < 1e-3 * p.scale())
        })
        .map(|(p, _)| *p)
        .collect()
}

/// A parameter that ends at a bound ([`at_bounds`]) is held at the lab's value and the rest
/// refitted from the fit's values (stage `bound_refit`), until none does. Returns the last fit
/// and its model, or (inner `Err`) why no fit is left: the extension or every parameter ran to
/// a bound.
fn refit_off_bounds(
    ctx: &Context,
    lab: &ModelSpec,
    exts: &[Param],
    kept: &mut Vec<Param>,
    fixed: &mut Vec<Held>,
    best: (lm::LmFit, ModelSpec),
    n: &mut Counter,
) -> Result<Result<(lm::LmFit, ModelSpec), String>, DiagnoseError> {
    let (mut fit, mut base) = best;
    loop {
        let at = at_bounds(kept, &fit.theta, exts);
        if at.is_empty() {
            return Ok(Ok((fit, base)));
        }
        for p in &at {
            fixed.push((*p, lab_value(lab, *p), "ran to its bound"));
        }
        let theta: Vec<(Param, f64)> = kept.iter().copied().zip(fit.theta.iter().copied()).filter(|(p, _)| !at.contains(p)).collect();
        kept.retain(|p| !at.contains(p));
        match lost(exts, kept) {
            Some(Lost::Extension) => return Ok(Err("its extension parameter ran to its bound: no physical value explains the runs".into())),
            Some(Lost::Every) => return Ok(Err("every parameter ran to a bound".into())),
            None => {}
        }
        for (p, v) in theta {
            base.set(p, v);
        }
        hold(&mut base, fixed);
        fit = fit_from(ctx, &base, kept, n, "bound_refit")?;
    }
}

/// The tail of a fit at `ctx`'s step, from the LM solution `fit` over `kept` on `base`: the
/// residuals' autocorrelation time, the statistical and numerical uncertainties, the fit and
/// held-out residuals.
fn finish(
    ctx: &Context,
    cause: Cause,
    base: &ModelSpec,
    kept: Vec<Param>,
    fit: lm::LmFit,
    fixed: Vec<Held>,
    n: &mut Counter,
) -> Result<Fitted, DiagnoseError> {
    // The residuals' autocorrelation time at the solution inflates the covariance.
    let tau = stats::pooled_autocorrelation_time(&ctx.series(&fit.residuals));
    let model = set_all(base, &kept, &fit.theta);
    let (half_level, r_half) = phase_level_with(ctx, &model, &fit, 0.5 * ctx.settings.dt, n)?;
    let levels = vec![phase_level(ctx, &model, &fit, ctx.settings.dt, n)?, half_level];
    // At the fit's own step the grid-phase estimate is joined by the earlier one: twice the
    // shift of a 6-iteration LM refit at dt/2 and twice the Gauss–Newton shift between the two
    // steps' residuals on the fit's own grid. The refit moves along weakly determined directions
    // (a linear against a quadratic drag) that a linearised estimate of a single step barely
    // sees; the grid phases are what the refit alone misses (coverage). The larger is used.
    let half = Context { settings: SimSettings { dt: 0.5 * ctx.settings.dt, ..ctx.settings }, fit_runs: ctx.fit_runs.clone(), heldout_runs: vec![], ..ctx.clone() };
    let (scale, lower, upper) = box_of(&kept);
    let half_opt = lm::LmOptions { max_iterations: 6, ..lm::LmOptions::default() };
    // Its first evaluation, at the fit's θ, is the unshifted grid of the dt/2 level.
    let mut first = Some(r_half.clone());
    let refit = lm::fit(
        |theta: &[f64]| match first.take().filter(|_| theta == fit.theta.as_slice()) {
            Some(r) => Ok(r),
            None => half.residuals(&set_all(base, &kept, theta)),
        },
        &fit.theta,
        &scale,
        &lower,
        &upper,
        &half_opt,
    )?;
    n.add("refit_dt2", 2 * (refit.evaluations - 1));
    let shift: Vec<f64> = gauss_newton_step(&fit, &r_half).iter().zip(gauss_newton_step(&fit, &fit.residuals)).map(|(a, b)| a - b).collect();
    let sigma_num: Vec<f64> = numerical_error(&fit.theta, &levels, 0)
        .iter()
        .zip(fit.theta.iter().zip(&refit.theta))
        .zip(&shift)
        .map(|((g, (a, b)), l)| g.max(2.0 * (a - b).abs()).max(2.0 * l.abs()))
        .collect();
    // The fit runs at the solution are the fit's last residuals; only the held-out runs are simulated.
    let fit_res = ctx.unnormalised(&fit.residuals);
    let fit_sse = fit_res.iter().map(|r| sse(r)).sum();
    let held = Context { fit_runs: vec![], heldout_runs: ctx.heldout_runs.clone(), ..ctx.clone() };
    let (_, heldout_res) = fit_and_heldout(&held, &model)?;
    let heldout_sse = heldout_res.iter().map(|r| sse(r)).sum();
    n.add("heldout", 1);
    let sigma_stat: Vec<f64> = fit.sigma.iter().map(|s| s * tau.max(1.0).sqrt()).collect();
    let sigma = sigma_stat.iter().zip(&sigma_num).map(|(a, b)| (a * a + b * b).sqrt()).collect();
    Ok(Fitted {
        cause,
        model,
        params: kept,
        sigma,
        sigma_stat,
        sigma_num,
        fixed,
        tau,
        fit_chi2: fit.chi2,
        fit_sse,
        fit_res,
        heldout_sse,
        heldout_res,
        dt_s: ctx.settings.dt,
        lm: fit.clone(),
        levels,
        starts: 0,
        evaluations: n.total,
        stages: std::mem::take(&mut n.by_stage),
        wall_time_s: 0.0,
        status: fit.status.to_string(),
        form: "",
        forms: vec![],
    })
}

/// Relative changes of the step that move the step grid under the trajectory (the grid's
/// phases, [`numerical_error`]): 1.3 % of a 1.9e-6 s step shifts the grid at a touch 0.14 s
/// after release by ~1000 steps, so each one samples where the touches fall between steps
/// afresh, while the first-order error changes by ≤ 3 % of itself.
pub(crate) const GRID_PHASES: [f64; 3] = [0.0, 0.013, 0.029];

/// The phase-averaged linearised minimum at one step: mean and sample variance over
/// [`GRID_PHASES`] of θ + s(r) ([`numerical_error`]).
#[derive(Clone, Debug)]
pub(crate) struct Level {
    pub dt: f64,
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
}

/// The residuals of `model` at `ctx`'s step on the fit runs and on the held-out runs, one
/// vector per run.
pub(crate) fn fit_and_heldout(ctx: &Context, model: &ModelSpec) -> Result<(Vec<Vec<[f64; 3]>>, Vec<Vec<[f64; 3]>>), DiagnoseError> {
    let all: Vec<usize> = ctx.fit_runs.iter().chain(&ctx.heldout_runs).copied().collect();
    let res = super::par_map(&all, ctx.threads, |&k| ctx.frames(model, k).map(|s| ctx.res(&s, k)));
    let mut fit = vec![];
    let mut held = vec![];
    for (i, r) in res.into_iter().enumerate() {
        if i < ctx.fit_runs.len() {
            fit.push(r?);
        } else {
            held.push(r?);
        }
    }
    Ok((fit, held))
}

/// The Gauss–Newton minima of `fit` (at `model`) for the fit runs simulated on the
/// [`GRID_PHASES`] grids at step `dt`, averaged; the fit's own grid reuses its residuals.
fn phase_level(ctx: &Context, model: &ModelSpec, fit: &lm::LmFit, dt: f64, n: &mut Counter) -> Result<Level, DiagnoseError> {
    Ok(phase_level_with(ctx, model, fit, dt, n)?.0)
}

/// [`phase_level`], and the residuals on the unshifted grid at `dt`.
fn phase_level_with(ctx: &Context, model: &ModelSpec, fit: &lm::LmFit, dt: f64, n: &mut Counter) -> Result<(Level, Vec<f64>), DiagnoseError> {
    let mut minima: Vec<Vec<f64>> = vec![];
    let mut unshifted = vec![];
    for f in GRID_PHASES {
        let own = f == 0.0 && dt == ctx.settings.dt;
        let r = if own {
            fit.residuals.clone()
        } else {
            let c = Context { settings: SimSettings { dt: dt * (1.0 - f), ..ctx.settings }, fit_runs: ctx.fit_runs.clone(), heldout_runs: vec![], ..ctx.clone() };
            // Simulations counted in units of one at the fit's step.
            let stage = if dt == ctx.settings.dt { "phase_grids_dt" } else if dt == 0.5 * ctx.settings.dt { "phase_grids_dt2" } else { "refine_levels" };
            n.add(stage, (ctx.settings.dt / dt).round() as usize);
            c.residuals(model)?
        };
        minima.push(fit.theta.iter().zip(gauss_newton_step(fit, &r)).map(|(t, s)| t + s).collect());
        if f == 0.0 {
            unshifted = r;
        }
    }
    let k = minima.len() as f64;
    let mean: Vec<f64> = (0..fit.theta.len()).map(|a| minima.iter().map(|m| m[a]).sum::<f64>() / k).collect();
    let var = (0..fit.theta.len()).map(|a| minima.iter().map(|m| (m[a] - mean[a]).powi(2)).sum::<f64>() / (k - 1.0)).collect();
    Ok((Level { dt, mean, var }, unshifted))
}

/// The simulation's own error in the parameters reported at level `at` of `levels` (0: the
/// fit's own θ at its step; L ≥ 1: the phase mean M_L at dt/2^L), from that level and the next.
///
/// The kernel starts and ends contacts on the step grid, so each impact's restitution carries
/// an error of two parts (`--example restitution_bias`): a mean that is first order in dt (the
/// kernel loses slightly more energy per contact than its law), and a part that depends on where
/// the first touch falls between two steps, as large as the mean at these steps and different
/// for every trajectory. A fit on a few bounces sees both; a refit at dt/2 alone measures the
/// difference of two such draws and has come out near 0 by chance (`coverage_small`, set 5:
/// 0.00006 at 1.9e-6 s where the fit at 9.5e-7 s moved by 0.0008).
///
/// So: with the fit's wide-step Jacobian J (its 2 % steps average over the phase) the
/// Gauss–Newton minimum θ + s(r) = θ − (JᵀJ)⁻¹Jᵀr is evaluated for the residuals r of the fit
/// runs simulated on the [`GRID_PHASES`] step grids at each level's step — one simulation of
/// the fit runs each ([`phase_level`]). M_L, V_L are their mean and sample variance over the K
/// grids. The dt → 0 limit from levels L and L+1 is 2 M_{L+1} − M_L (first-order Richardson on
/// the phase means). Reported at level 0 (θ, one grid's draw, and where LM stopped on the rough
/// χ²): σ_num = √((θ − 2 M₁ + M₀)² + (V₀ + 4 V₁)/K); at level L ≥ 1 (M_L):
/// σ_num = √(4 (M_L − M_{L+1})² + 4 (V_L + V_{L+1})/K) — the distance to the limit and the
/// standard error of that distance.
fn numerical_error(theta: &[f64], levels: &[Level], at: usize) -> Vec<f64> {
    let k = GRID_PHASES.len() as f64;
    let (l, f) = (&levels[at], &levels[at + 1]);
    (0..theta.len())
        .map(|a| {
            if at == 0 {
                ((theta[a] - 2.0 * f.mean[a] + l.mean[a]).powi(2) + (l.var[a] + 4.0 * f.var[a]) / k).sqrt()
            } else {
                (4.0 * (l.mean[a] - f.mean[a]).powi(2) + 4.0 * (l.var[a] + f.var[a]) / k).sqrt()
            }
        })
        .collect()
}

/// The Gauss–Newton step −(JᵀJ)⁻¹Jᵀr from `fit`'s solution towards the minimum of residuals
/// `r` (the same parameters simulated otherwise, or `fit`'s own), with the fit's Jacobian, per
/// parameter; 0 where the covariance is undetermined.
fn gauss_newton_step(fit: &lm::LmFit, r: &[f64]) -> Vec<f64> {
    let p = fit.theta.len();
    let j = &fit.jacobian;
    let nu = (fit.residuals.len() as f64 - p as f64).max(1.0);
    let inflate = (fit.chi2 / nu).max(1.0);
    // Jᵀ r in the Jacobian's scaled units.
    let jtr: Vec<f64> = (0..p).map(|b| (0..j.nrows()).map(|i| j[(i, b)] * r[i]).sum()).collect();
    (0..p)
        .map(|a| {
            let v: f64 = (0..p).map(|b| -fit.covariance[a][b] / (inflate * fit.scale[b]) * jtr[b]).sum();
            if v.is_finite() { v } else { 0.0 }
        })
        .collect()
}

/// The smallest step [`refine`] goes to [s].
pub(crate) const REFINE_MIN_DT_S: f64 = 2.375e-7;

/// The named candidate's parameters at a step where the simulation's own error in them is no
/// larger than their statistical error: while some σ_num exceeds its σ_stat, the step is halved
/// (down to [`REFINE_MIN_DT_S`]): the parameters there are the phase mean of the Gauss–Newton
/// minima at that step, linearised from the fit (its Jacobian: the shifts are ~0.1 % of a
/// parameter, its steps 2 %), and σ_num is made from that level and the next
/// ([`numerical_error`]); each level costs [`GRID_PHASES`] simulations of the fit runs at its
/// step, a fraction of an LM fit there. The kernel's restitution error is systematic and first order in
/// dt (−0.2 … −0.4 % of e per impact at 1.9e-6 s for these rigs, `--example restitution_bias`), so
/// at the step the trajectory criterion accepts (0.3 σ per frame) it shifts a parameter that
/// thousands of frames determine by several of its statistical σ; σ_num ([`numerical_error`])
/// measures it with the part that depends on where the touches fall between steps.
///
/// The refined model is accepted only if it makes no run worse ([`worse_runs`]: every fit and
/// held-out run simulated at the finer step against the fit's own residuals at its step); else
/// the fit stays as it was, at its step, and its status says which runs the refinement broke (a
/// weakly determined parameter the linearisation moved to a bound: a sliding friction of 0 that
/// lets an oblique ball slide for ever).
pub(crate) fn refine(ctx: &Context, f: Fitted) -> Result<Fitted, DiagnoseError> {
    let t0 = Instant::now();
    let original = f.clone();
    let mut f = f;
    let mut n = Counter::default();
    let (coarse_dt, coarse_model) = (f.dt_s, f.model);
    let mut at = 0;
    while f.sigma_num.iter().zip(&f.sigma_stat).any(|(num, stat)| num > stat) && f.levels[at + 1].dt >= REFINE_MIN_DT_S * 0.999 {
        at += 1;
        if f.levels.len() < at + 2 {
            let dt = 0.5 * f.levels[at].dt;
            let level = phase_level(ctx, &coarse_model, &f.lm, dt, &mut n)?;
            f.levels.push(level);
        }
        f.sigma_num = numerical_error(&f.lm.theta, &f.levels, at);
        f.sigma = f.sigma_stat.iter().zip(&f.sigma_num).map(|(a, b)| (a * a + b * b).sqrt()).collect();
    }
    if at == 0 {
        return Ok(f);
    }
    // The parameters at the finer step: the phase mean there, linearised from the fit.
    let dt = f.levels[at].dt;
    let theta: Vec<f64> = f.levels[at].mean.iter().zip(&f.params).map(|(v, p)| v.clamp(p.bounds().0, p.bounds().1)).collect();
    let fine = Context { settings: SimSettings { dt, ..ctx.settings }, fit_runs: ctx.fit_runs.clone(), heldout_runs: ctx.heldout_runs.clone(), ..ctx.clone() };
    f.model = set_all(&coarse_model, &f.params, &theta);
    let (fit_res, heldout_res) = fit_and_heldout(&fine, &f.model)?;
    n.add("refine_final", (coarse_dt / dt).round() as usize);
    let runs: Vec<usize> = ctx.fit_runs.iter().chain(&ctx.heldout_runs).copied().collect();
    let before: Vec<&Vec<[f64; 3]>> = original.fit_res.iter().chain(&original.heldout_res).collect();
    let after: Vec<&Vec<[f64; 3]>> = fit_res.iter().chain(&heldout_res).collect();
    let worse = worse_runs(ctx, &runs, &before, &after);
    if !worse.is_empty() {
        let mut kept = original;
        let which: Vec<String> = worse
            .iter()
            .map(|&(k, a, b)| format!("run {} (RMSE {:.3} mm → {:.3} mm)", ctx.exp.runs[k].id, 1e3 * a, 1e3 * b))
            .collect();
        kept.status = format!(
            "{}; the refinement at dt = {dt:.3e} s was not accepted: it makes {} worse, so the parameters stay at {coarse_dt:.3e} s",
            kept.status,
            which.join(", ")
        );
        kept.evaluations += n.total;
        kept.stages = merge_stages(&kept.stages, &n.by_stage);
        kept.wall_time_s += t0.elapsed().as_secs_f64();
        return Ok(kept);
    }
    f.fit_sse = fit_res.iter().map(|r| sse(r)).sum();
    f.fit_chi2 = ctx.chi2_of(&ctx.fit_runs, &fit_res);
    f.fit_res = fit_res;
    f.heldout_sse = heldout_res.iter().map(|r| sse(r)).sum();
    f.heldout_res = heldout_res;
    f.dt_s = dt;
    f.evaluations += n.total;
    f.stages = merge_stages(&f.stages, &n.by_stage);
    f.wall_time_s += t0.elapsed().as_secs_f64();
    f.status = format!(
        "{}; refined at dt = {dt:.3e} s (numerical error above the statistical one at {coarse_dt:.3e} s): the phase-mean Gauss–Newton minimum there, linearised from the fit",
        f.status
    );
    Ok(f)
}

/// How much worse a run may become and still not count as worse: its mean squared residual may
/// grow by 1.96 standard errors of the paired difference (the tracking noise ε enters the
/// difference of two predictions s_a, s_b as 2 (s_b − s_a)·ε) or by 1 % of its noise floor 3σ²,
/// whichever is larger.
pub(crate) const WORSE_FLOOR_FRACTION: f64 = 0.01;

/// The runs of `runs` whose residuals `after` are worse than `before` ([`WORSE_FLOOR_FRACTION`]):
/// (run, RMSE before, RMSE after) [m].
pub(crate) fn worse_runs(ctx: &Context, runs: &[usize], before: &[&Vec<[f64; 3]>], after: &[&Vec<[f64; 3]>]) -> Vec<(usize, f64, f64)> {
    let mut out = vec![];
    for ((&k, a), b) in runs.iter().zip(before).zip(after) {
        let n = a.len().min(b.len()).max(1) as f64;
        let (sa, sb) = (sse(a), sse(b));
        let sep2: f64 = a.iter().zip(b.iter()).map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).powi(2)).sum::<f64>()).sum();
        let sigma = ctx.sigma_run[k];
        let se = 2.0 * sigma * sep2.sqrt() / n;
        let grew = (sb - sa) / n;
        if grew > (super::select::TIE_Z * se).max(WORSE_FLOOR_FRACTION * 3.0 * sigma * sigma) {
            out.push((k, (sa / n).sqrt(), (sb / n).sqrt()));
        }
    }
    out
}

/// Σ |r|² [m²].
pub(crate) fn sse(r: &[[f64; 3]]) -> f64 {
    r.iter().map(|p| p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sum()
}

/// One series per run and axis, in units of `sigma`.
pub(crate) fn axis_series(r: &[Vec<[f64; 3]>], sigma: f64) -> Vec<Vec<f64>> {
    r.iter().flat_map(|v| (0..3).map(move |a| v.iter().map(|p| p[a] / sigma).collect::<Vec<f64>>())).collect()
}

/// The lab's value of a parameter (0 for an extension: its absence).
fn lab_value(lab: &ModelSpec, p: Param) -> f64 {
    let v = lab.get(p);
    if v.is_nan() { 0.0 } else { v }
}

fn set_all(base: &ModelSpec, params: &[Param], theta: &[f64]) -> ModelSpec {
    let mut m = *base;
    for (p, v) in params.iter().zip(theta) {
        m.set(*p, *v);
    }
    m
}

fn box_of(params: &[Param]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    (params.iter().map(|p| p.scale()).collect(), params.iter().map(|p| p.bounds().0).collect(), params.iter().map(|p| p.bounds().1).collect())
}

/// LM from `start` over `params`, with a continuation in the horizon: the first 40 % of the
/// runs' time first (oscillation phases have not yet drifted apart, so the start is inside the
/// basin of the minimum), then all of it from there.
fn fit_from(ctx: &Context, start: &ModelSpec, params: &[Param], n: &mut Counter, stage: &'static str) -> Result<lm::LmFit, DiagnoseError> {
    let theta0: Vec<f64> = params.iter().map(|&p| start.get(p)).collect();
    let (scale, lower, upper) = box_of(params);
    let t_last = ctx.fit_runs.iter().map(|&k| ctx.meas.runs[k].t.last().copied().unwrap_or(0.0)).fold(0.0, f64::max);
    let early = Context { t_limit: 0.4 * t_last, fit_runs: ctx.fit_runs.clone(), heldout_runs: vec![], ..ctx.clone() };
    let pre_opt = lm::LmOptions { max_iterations: 8, ..lm::LmOptions::default() };
    let pre = lm::fit(|theta: &[f64]| early.residuals(&set_all(start, params, theta)), &theta0, &scale, &lower, &upper, &pre_opt)?;
    n.add(if stage.is_empty() { "lm_early" } else { stage }, pre.evaluations);
    let fit = lm::fit(|theta: &[f64]| ctx.residuals(&set_all(start, params, theta)), &pre.theta, &scale, &lower, &upper, &lm::LmOptions::default())?;
    n.add(if stage.is_empty() { "lm" } else { stage }, fit.evaluations);
    Ok(fit)
}
