//! Stage 6: which candidate explains the data (docs/diagnose.md, "Selection").
//!
//! 1. A candidate whose added parameters are all indistinguishable from zero (< [`ZERO_SIGMAS`]
//!    σ) reduces to a simpler one (`misfit`) and is not a cause of its own — unless what those
//!    parameters buy in prediction says otherwise: `misfit` leaves a residual significantly above
//!    the noise on the held-out runs (its held-out test's p < α: something is left to explain)
//!    the candidate predicts them better than `misfit` beyond the tie (by more than [`TIE_Z`]
//!    standard errors of the paired difference), and a residual signature of at least
//!    [`SIGNATURE_SIGMAS`] σ points at its cause (for adhesion against a refit: the first bounce's
//!    restitution lowest at the lowest impact speed, where a refit restitution is the same at
//!    every speed). Then it stays a cause of its own (`kept_by_prediction`): a weak effect whose
//!    parameter the runs determine poorly, but whose presence they do. (Without the signature, a
//!    candidate at zero that predicts better only tells that `misfit`'s own fit stopped short.)
//!    `restitution_velocity` with A ≈ 0 is an elastic contact and is treated the same way.
//! 2. The held-out error decides first: the mean squared distance of the held-out frames (each
//!    run on the pooled noise, [`super::fit::Context::weight`]), and for each candidate the
//!    standard error of its difference to the best one (paired over the frames: the tracking
//!    noise's share, and the scatter between held-out runs when there are three or more; see
//!    [`paired`]).
//! 3. Every candidate within [`TIE_Z`] standard errors of the best ties with it; among the tied
//!    the fewest added parameters win (`misfit` adds none, an extension the parameters it fits
//!    beyond the lab's coefficients), then the lower mean squared error over every run, fit and
//!    held-out ([`every_run`]). Within a tie the held-out difference is noise by definition; the
//!    fit runs hold most of the frames, and with the same number of parameters the lower error
//!    over all of them is the lower χ² (and AIC) over the data.
//!
//! The forms of one cause (air drag linear or quadratic, `lubrication` as a restitution law or a
//! liquid bridge, `restitution_velocity` viscoelastic or plastic) are chosen by rules 2 and 3
//! among themselves first ([`pick_form`]). (On drops made with the film's restitution law
//! (`diagnose_causes::hidden_lubrication`) it and the liquid bridge tie on the held-out run,
//! 0.3443 against 0.3441 mm RMS; over every run the film's is the lower, 0.3453 against 0.3456
//! mm, Δχ² ≈ 12.)
//!
//! The confidence is Φ(z) of the smallest margin z (in standard errors) by which one of the
//! comparisons that decided the winner holds (against a tied candidate of as many added
//! parameters: the paired difference over every run).

use super::fit::Fitted;
use super::signatures::Signature;
use super::model::{extension_params_of, Cause, Param};
use super::stats;
use serde::Serialize;

pub const ZERO_SIGMAS: f64 = 3.0;
pub const TIE_Z: f64 = 1.96;
/// Significance a residual signature needs to keep a candidate whose parameters are within
/// [`ZERO_SIGMAS`] of zero (rule 1's exception; the evidence lists the same ones).
pub const SIGNATURE_SIGMAS: f64 = 3.0;

pub const RULE: &str = "held-out mean squared error first (each run on the pooled noise); candidates within 1.96 standard errors of the best \
(paired over the held-out frames: the tracking noise's share and, with 3 or more held-out runs, the scatter between runs) tie, and among the \
tied the fewest added parameters win (misfit adds none), then the lower mean squared error over every run, fit and held-out; a candidate whose \
added parameters are all within 3 σ of zero reduces to misfit, unless misfit's held-out residual is significantly above the noise, the \
candidate predicts the held-out runs better than misfit beyond the tie and a residual signature of 3 σ or more points at its cause; the forms \
of one cause are chosen among themselves by the same rule first";

/// One candidate in the selection.
#[derive(Clone, Debug, Serialize)]
pub struct Standing {
    pub cause: Cause,
    pub heldout_mse_m2: f64,
    /// Standard error of its held-out MSE minus the best one's [m²] (0 for the best).
    pub se_vs_best_m2: f64,
    pub added_parameters: usize,
    pub tied_with_best: bool,
    /// Why it is not a cause of its own, if it is not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reduces_to: Option<Cause>,
    /// Its added parameters are within 3 σ of zero, but it predicts the held-out runs better
    /// than misfit beyond the tie while misfit leaves a significant residual there, and a
    /// signature points at its cause: kept as a cause.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub kept_by_prediction: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct Selection {
    pub rule: &'static str,
    pub standings: Vec<Standing>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub best_heldout: Option<Cause>,
    pub tied: Vec<Cause>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub winner: Option<Cause>,
    pub confidence: f64,
    pub text: String,
}

/// Whether every added parameter of `f` is indistinguishable from zero (within [`ZERO_SIGMAS`]).
pub(crate) fn within_zero(f: &Fitted) -> bool {
    // A plastic law's p_y → ∞ is an elastic contact, not an absence: it does not reduce.
    let ext: Vec<Param> = extension_params_of(&f.model.extension).into_iter().filter(|p| *p != Param::YieldPressure).collect();
    if ext.is_empty() {
        return false;
    }
    let fitted: Vec<(&Param, &f64)> = f.params.iter().zip(&f.sigma).filter(|(p, _)| ext.contains(p)).collect();
    !fitted.is_empty() && fitted.iter().all(|(p, s)| !(f.model.get(**p).abs() > ZERO_SIGMAS * **s))
}

/// Mean and standard error of the held-out MSE difference of candidates a and b (per frame
/// |m − s_a|² − |m − s_b|², over runs). Two parts: the tracking noise ε in the held-out frames
/// enters the difference as 2 (s_b − s_a)·ε, white, so its standard error is
/// 2 σ √Σ|s_a − s_b|² / n; and, with three or more held-out runs, the scatter of the per-run mean
/// differences between runs (which trajectory was held out), sd / √runs.
///
/// NOTE: an effective sample size from the autocorrelation of the per-frame difference was
/// tried first. A systematic difference along one trajectory (a phase that drifts) is one
/// effective sample, so with one held-out run it declared 0.34 mm and 5.1 mm of held-out RMSE a
/// tie: the correlated-residual treatment belongs to the fits' parameter intervals and the test
/// (where the frames are the sample), not to which of two predictions of the same frames is closer.
fn paired(a: &[Vec<[f64; 3]>], b: &[Vec<[f64; 3]>], sigma: f64) -> (f64, f64) {
    let (mut sum, mut sep2, mut n) = (0.0, 0.0, 0usize);
    let mut per_run = vec![];
    for (ra, rb) in a.iter().zip(b) {
        let mut s_run = 0.0;
        for (p, q) in ra.iter().zip(rb) {
            let d = (0..3).map(|c| p[c] * p[c] - q[c] * q[c]).sum::<f64>();
            // s_b − s_a = r_a − r_b (r = m − s).
            sep2 += (0..3).map(|c| (p[c] - q[c]).powi(2)).sum::<f64>();
            sum += d;
            s_run += d;
        }
        n += ra.len();
        per_run.push(s_run / ra.len().max(1) as f64);
    }
    if n == 0 {
        return (0.0, 0.0);
    }
    let mean = sum / n as f64;
    let se_noise2 = 4.0 * sigma * sigma * sep2 / (n as f64 * n as f64);
    let k = per_run.len();
    let se_runs2 = if k >= 3 {
        let m = per_run.iter().sum::<f64>() / k as f64;
        per_run.iter().map(|v| (v - m).powi(2)).sum::<f64>() / ((k - 1) * k) as f64
    } else {
        0.0
    };
    (mean, (se_noise2 + se_runs2).sqrt())
}

fn mse(r: &[Vec<[f64; 3]>]) -> f64 {
    let n: usize = r.iter().map(|v| v.len()).sum();
    r.iter().map(|v| super::fit::sse(v)).sum::<f64>() / n.max(1) as f64
}

/// Held-out residuals on the pooled noise: run k's times its weight σ_tot / σ_tot,k (1 unless
/// the runs are weighted by their own noise).
pub(crate) fn on_pooled_noise(r: &[Vec<[f64; 3]>], weights: &[f64]) -> Vec<Vec<[f64; 3]>> {
    r.iter().zip(weights).map(|(v, &w)| v.iter().map(|p| [p[0] * w, p[1] * w, p[2] * w]).collect()).collect()
}

/// The factors that put each run on the pooled noise ([`on_pooled_noise`]): the fit runs' and
/// the held-out runs', in the order of the residuals.
#[derive(Clone, Copy)]
pub(crate) struct Weights<'a> {
    pub fit: &'a [f64],
    pub heldout: &'a [f64],
}

/// Residuals of `f` over every run, fit runs then held-out runs, on the pooled noise: what rule
/// 3's last step compares.
fn every_run(f: &Fitted, w: Weights) -> Vec<Vec<[f64; 3]>> {
    let mut all = on_pooled_noise(&f.fit_res, w.fit);
    all.extend(on_pooled_noise(&f.heldout_res, w.heldout));
    all
}

/// Rule 3's winner among the `tied` (indices into `fitted`): the fewest added parameters, then
/// the lower mean squared error over every run ([`every_run`]).
fn winner_of_tie(tied: &[usize], fitted: &[Fitted], every: &[Vec<Vec<[f64; 3]>>]) -> Option<usize> {
    tied.iter().copied().min_by(|&a, &b| fitted[a].added_parameters().cmp(&fitted[b].added_parameters()).then(mse(&every[a]).total_cmp(&mse(&every[b]))))
}

/// The rule's standings of `cands` (held-out residuals already on the pooled noise, their added
/// parameters, whether each is eligible): the best eligible one, and per candidate its paired
/// (mean difference to the best, standard error) and whether it ties with the best.
fn standings_of(res: &[Vec<Vec<[f64; 3]>>], eligible: &[bool], sigma: f64) -> Option<(usize, Vec<(f64, f64, bool)>)> {
    let mses: Vec<f64> = res.iter().map(|r| mse(r)).collect();
    let best = (0..res.len()).filter(|&i| eligible[i]).min_by(|&a, &b| mses[a].total_cmp(&mses[b]))?;
    let out = (0..res.len())
        .map(|i| {
            let (d, se) = paired(&res[i], &res[best], sigma);
            (d, se, eligible[i] && (i == best || d <= TIE_Z * se))
        })
        .collect();
    Some((best, out))
}

/// The form that stands for a cause among its fitted forms (rules 2 and 3 among themselves:
/// lowest held-out error, ties within [`TIE_Z`] standard errors going to the fewest added
/// parameters, then the lower error over every run); `weights` put each run on the pooled noise.
/// Returns its index and a sentence naming every form's held-out RMSE (and, where a tie was
/// decided by it, its RMSE over every run).
pub(crate) fn pick_form(forms: &[Fitted], names: &[&str], sigma: f64, weights: Weights) -> (usize, String) {
    let res: Vec<Vec<Vec<[f64; 3]>>> = forms.iter().map(|f| on_pooled_noise(&f.heldout_res, weights.heldout)).collect();
    let every: Vec<Vec<Vec<[f64; 3]>>> = forms.iter().map(|f| every_run(f, weights)).collect();
    let Some((best, st)) = standings_of(&res, &vec![true; forms.len()], sigma) else { return (0, String::new()) };
    let tied: Vec<usize> = (0..forms.len()).filter(|&i| st[i].2).collect();
    let chosen = winner_of_tie(&tied, forms, &every).unwrap_or(best);
    let by_every_run = tied.iter().any(|&i| i != chosen && forms[i].added_parameters() == forms[chosen].added_parameters());
    let each: Vec<String> = (0..forms.len())
        .map(|i| {
            let all = if by_every_run && st[i].2 { format!(", {:.4} mm over every run", 1e3 * mse(&every[i]).sqrt()) } else { String::new() };
            format!("{} {:.4} mm (fit χ² {:.1}{all}{})", names[i], 1e3 * mse(&res[i]).sqrt(), forms[i].fit_chi2, if st[i].2 && i != best { ", ties" } else { "" })
        })
        .collect();
    let how = if by_every_run { "held-out error, the tie by the error over every run" } else { "held-out error" };
    (chosen, format!("form {} chosen by {how} among: {}", names[chosen], each.join("; ")))
}

/// `sigma` is the tracking noise per coordinate [m]; `weights` put each run on it
/// ([`on_pooled_noise`]); `misfit_leaves_excess`: `misfit`'s held-out residual is significantly
/// above the noise, and `sigs` the residual signatures (rule 1's exception).
pub(crate) fn select(fitted: &[Fitted], sigma: f64, weights: Weights, misfit_leaves_excess: bool, sigs: &[Signature]) -> Selection {
    let res: Vec<Vec<Vec<[f64; 3]>>> = fitted.iter().map(|f| on_pooled_noise(&f.heldout_res, weights.heldout)).collect();
    let every: Vec<Vec<Vec<[f64; 3]>>> = fitted.iter().map(|f| every_run(f, weights)).collect();
    let misfit = fitted.iter().position(|f| f.cause == Cause::Misfit);
    let mut standings: Vec<Standing> = fitted
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let zero = within_zero(f);
            // What the parameters buy: better held-out prediction than misfit beyond the tie,
            // where misfit leaves a significant residual, with a signature of the cause.
            let signed = sigs.iter().any(|s| s.significance >= SIGNATURE_SIGMAS && s.points_to.contains(&f.cause));
            let buys = match misfit {
                Some(m) if zero && misfit_leaves_excess && signed && m != i => {
                    let (d, se) = paired(&res[m], &res[i], sigma);
                    d > TIE_Z * se
                }
                _ => false,
            };
            Standing {
                cause: f.cause,
                heldout_mse_m2: mse(&res[i]),
                se_vs_best_m2: 0.0,
                added_parameters: f.added_parameters(),
                tied_with_best: false,
                reduces_to: if zero && !buys { Some(Cause::Misfit) } else { None },
                kept_by_prediction: zero && buys,
            }
        })
        .collect();
    let eligible: Vec<bool> = standings.iter().map(|s| s.reduces_to.is_none()).collect();
    let Some((best, st)) = standings_of(&res, &eligible, sigma) else {
        return Selection { rule: RULE, standings, best_heldout: None, tied: vec![], winner: None, confidence: 0.0, text: "no candidate could be fitted".into() };
    };
    for (i, s) in standings.iter_mut().enumerate() {
        if eligible[i] {
            s.se_vs_best_m2 = st[i].1;
            s.tied_with_best = st[i].2;
        }
    }
    let tied: Vec<usize> = (0..fitted.len()).filter(|&i| standings[i].tied_with_best).collect();
    let winner = winner_of_tie(&tied, fitted, &every).expect("the best ties with itself");
    // The margins of the decision, in standard errors of each paired difference with the winner.
    let w = &standings[winner];
    let mut z_min = f64::INFINITY;
    for i in (0..fitted.len()).filter(|&i| eligible[i] && i != winner) {
        // A tied candidate of as many added parameters lost on the error over every run.
        let decided_over_every_run = standings[i].tied_with_best && standings[i].added_parameters == standings[winner].added_parameters;
        let (d, se) = if decided_over_every_run { paired(&every[i], &every[winner], sigma) } else { paired(&res[i], &res[winner], sigma) };
        let z = if se > 0.0 { d / se } else { f64::INFINITY };
        let o = &standings[i];
        // A simpler (or as simple) candidate had to be beaten beyond the tie; a more complex
        // one only must not beat the winner beyond it.
        let margin = if o.added_parameters < w.added_parameters {
            z - TIE_Z
        } else if o.added_parameters == w.added_parameters {
            z
        } else {
            z + TIE_Z
        };
        z_min = z_min.min(margin);
    }
    let confidence = if z_min.is_finite() { 1.0 - stats::normal_upper_tail(z_min) } else { 1.0 };
    let name = |i: usize| fitted[i].cause.word();
    let mut text = format!("Selection: {} has the lowest held-out error ({:.3} mm RMS)", name(best), 1e3 * standings[best].heldout_mse_m2.sqrt());
    let others: Vec<String> = tied.iter().filter(|&&i| i != best).map(|&i| format!("{} ({:.3} mm)", name(i), 1e3 * standings[i].heldout_mse_m2.sqrt())).collect();
    if others.is_empty() {
        text.push_str("; no other candidate ties with it");
    } else {
        text.push_str(&format!("; within {TIE_Z} standard errors of it: {}", others.join(", ")));
    }
    if winner != best && standings[winner].added_parameters == standings[best].added_parameters {
        text.push_str(&format!(
            "; {} wins the tie of candidates with {} added parameter(s) by the lower error over every run ({:.4} mm RMS against {}'s {:.4} mm)",
            name(winner),
            standings[winner].added_parameters,
            1e3 * mse(&every[winner]).sqrt(),
            name(best),
            1e3 * mse(&every[best]).sqrt()
        ));
    } else if winner != best {
        text.push_str(&format!(
            "; {} wins the tie with {} added parameter(s) against {}'s {}",
            name(winner),
            standings[winner].added_parameters,
            name(best),
            standings[best].added_parameters
        ));
    }
    let kept: Vec<&str> = standings.iter().filter(|s| s.kept_by_prediction).map(|s| s.cause.word()).collect();
    if !kept.is_empty() {
        text.push_str(&format!(
            "; {} kept as a cause although its added parameters are within {ZERO_SIGMAS} σ of zero: it predicts the held-out runs better than misfit \
             beyond the tie, where misfit's residual is significantly above the noise, and a signature of {SIGNATURE_SIGMAS} σ or more points at it",
            kept.join(", ")
        ));
    }
    let reduced: Vec<&str> = standings.iter().filter(|s| s.reduces_to.is_some()).map(|s| s.cause.word()).collect();
    if !reduced.is_empty() {
        text.push_str(&format!("; {} reduce(s) to misfit (added parameters within {ZERO_SIGMAS} σ of zero and no better held-out prediction than misfit's with a signature of the cause)", reduced.join(", ")));
    }
    text.push_str(". ");
    Selection {
        rule: RULE,
        best_heldout: Some(fitted[best].cause),
        tied: tied.iter().map(|&i| fitted[i].cause).collect(),
        winner: Some(fitted[winner].cause),
        confidence,
        text,
        standings,
    }
}

/// The gain of an extended model on the excess over the noise, with its uncertainty.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Gain {
    /// g = (MSE_base − MSE_ext) / (MSE_base − 3σ²): 1 when the extended model leaves only noise,
    /// 0 when it is no better than the baseline.
    pub value: f64,
    /// Its standard error.
    pub sigma: f64,
    /// g ± 1.96 σ.
    pub interval: [f64; 2],
}

/// [`Gain`] of residuals `ext` against `base` (one vector per run, the same frames), each run on
/// the pooled noise σ by `weights` ([`on_pooled_noise`]); `noise_ln_var` = Var(ln σ̂²) of the
/// noise estimate. Standard error by the delta method on g = D/B, D = MSE_b − MSE_e (paired,
/// [`paired`]), B = MSE_b − 3σ² with Var(B) = (3σ²)² Var(ln σ̂²) + (6σ⁴ + 4σ² B)/n (the noise's
/// share of MSE_b over n frames), the two taken as independent. A baseline within the noise
/// (B ≤ 0) has nothing to explain: g = 0.
pub(crate) fn excess_gain(base: &[Vec<[f64; 3]>], ext: &[Vec<[f64; 3]>], sigma: f64, weights: &[f64], noise_ln_var: f64) -> Gain {
    let (b, e) = (on_pooled_noise(base, weights), on_pooled_noise(ext, weights));
    let n: usize = b.iter().map(|v| v.len()).sum();
    let s2 = sigma * sigma;
    let big_b = mse(&b) - 3.0 * s2;
    if !(big_b > 0.0) || n == 0 {
        return Gain { value: 0.0, sigma: 0.0, interval: [0.0, 0.0] };
    }
    let (d, se_d) = paired(&b, &e, sigma);
    let g = d / big_b;
    let var_b = (3.0 * s2).powi(2) * noise_ln_var + (6.0 * s2 * s2 + 4.0 * s2 * big_b) / n as f64;
    let sd = ((se_d / big_b).powi(2) + (g / big_b).powi(2) * var_b).sqrt();
    Gain { value: g, sigma: sd, interval: [g - TIE_Z * sd, g + TIE_Z * sd] }
}
