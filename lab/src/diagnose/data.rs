//! Stage 1: problems of the data itself, found and handled before any physics verdict (the
//! contract's `data_issues`):
//!
//! - `outliers`: a frame that neither a line through its two predecessors nor one through its
//!   two successors passes near (both miss by more than [`OUTLIER_SIGMAS`] σ, on the same side).
//!   An impact is a kink: one of the two lines passes through the frame, or both miss by less
//!   than v Δt (a few mm at most, below the threshold at 0.2 mm of noise). Outlier frames are
//!   dropped from every later stage (a hard-rejection robust loss); the frames and the CSV lines
//!   are named.
//! - `time_offset`: the data's clock starts before or after the release. The first flight,
//!   before the ball touches anything, is the same under every model of the vocabulary but air
//!   drag (gravity and the declared initial state); the offset τ of each run is fitted on it as
//!   a nuisance (t_true = t_data − τ) and applied when it is significant (> [`OFFSET_SIGMAS`]
//!   σ_τ and at least [`OFFSET_MIN_S`]), the shifted first flight is consistent with the noise
//!   and its acceleration is gravity's (an effect that shapes the flight is not an offset).
//! - `gaps`: stretches with no frame longer than [`GAP_FRAMES`] frame intervals; reported as
//!   limiting (the model is not constrained inside them).
//! - `noise_varies`: the local noise (as [`stats::estimate_noise`]) of the quarters of a run
//!   differs by more than a factor [`NOISE_RATIO`] and beyond its sampling error; reported as
//!   limiting (the test uses the run's σ).
//! - `noise_change`: one run's noise differs from the other runs' (pooled) by more than a factor
//!   [`NOISE_RATIO`] and by more than [`NOISE_SIGMAS`] standard errors of ln σ²; named per run,
//!   and every run is then weighted by its own noise (fits, tests, selection, gain).

use super::error::DiagnoseError;
use super::experiment::Experiment;
use super::measured::{Measured, RunFrames};
use super::model::ModelSpec;
use super::rig::{simulate, SimSettings};
use super::stats;
use serde::Serialize;
use std::path::Path;

pub const OUTLIER_SIGMAS: f64 = 25.0;
pub const OFFSET_SIGMAS: f64 = 5.0;
pub const OFFSET_MIN_S: f64 = 2e-4;
/// Offsets searched [s].
pub const OFFSET_RANGE_S: f64 = 0.02;
pub const GAP_FRAMES: f64 = 10.0;
pub const NOISE_RATIO: f64 = 1.5;
/// Standard errors of ln σ² by which a change of the noise must stand out.
pub const NOISE_SIGMAS: f64 = 5.0;

/// One problem of the data (report.json `data_issues`).
#[derive(Clone, Debug, Default, Serialize)]
pub struct DataIssue {
    /// "outliers" | "time_offset" | "gaps" | "noise_varies" | "noise_change".
    pub kind: &'static str,
    pub run: u64,
    /// Frames by their index within the run (0-based, in time order).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub frames: Vec<usize>,
    /// The same frames by their line in measured.csv.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub lines: Vec<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uncertainty_s: Option<f64>,
    /// Gaps: [start, end] of each [s].
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub spans_s: Vec<[f64; 2]>,
    /// Noise change across runs: this run's σ [m] and the other runs' pooled σ [m].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub others_sigma_m: Option<f64>,
    pub detail: String,
    /// What was done about it.
    pub handling: String,
    /// Outliers: (t, position) of each dropped frame, for the plots.
    #[serde(skip)]
    pub points: Vec<(f64, [f64; 3])>,
}

/// The data after the checks, and what they found.
pub struct Checked {
    pub meas: Measured,
    pub issues: Vec<DataIssue>,
}

/// Runs every check on `meas` and returns the data to diagnose (outliers removed, offsets
/// applied). `dt` is the time step of the first-flight simulations.
pub fn check(exp: &Experiment, exp_file: &Path, meas: &Measured, dt: f64) -> Result<Checked, DiagnoseError> {
    let mut issues = vec![];
    let sigma0 = stats::estimate_noise(&meas.runs).sigma_m;
    let mut runs = vec![];
    for run in &meas.runs {
        let bad = outlier_frames(run, sigma0);
        if !bad.is_empty() {
            issues.push(DataIssue {
                kind: "outliers",
                run: run.id,
                lines: bad.iter().map(|&i| run.lines[i]).filter(|&l| l > 0).collect(),
                detail: format!(
                    "{} frame(s) that no smooth trajectory passes near: the lines through the two frames before and the two after \
                     both miss by more than {OUTLIER_SIGMAS} σ = {:.2} mm (largest miss {:.1} mm)",
                    bad.len(),
                    1e3 * OUTLIER_SIGMAS * sigma0,
                    1e3 * bad.iter().map(|&i| miss(run, i, &[]).map(|m| m.abs()).unwrap_or(0.0)).fold(0.0, f64::max)
                ),
                points: bad.iter().map(|&i| (run.t[i], run.pos[i])).collect(),
                frames: bad.clone(),
                handling: "dropped from the noise estimate, the fits and the tests (hard-rejection robust loss)".into(),
                ..DataIssue::default()
            });
        }
        let keep: Vec<usize> = (0..run.t.len()).filter(|i| !bad.contains(i)).collect();
        runs.push(RunFrames {
            id: run.id,
            t: keep.iter().map(|&i| run.t[i]).collect(),
            pos: keep.iter().map(|&i| run.pos[i]).collect(),
            lines: keep.iter().map(|&i| run.lines[i]).collect(),
        });
    }
    let sigma = stats::estimate_noise(&runs).sigma_m;
    // Offsets, per run, on the first flight.
    let settings = SimSettings::for_experiment(exp, dt);
    let base = ModelSpec::baseline(exp.baseline());
    for (k, run) in runs.iter_mut().enumerate() {
        if let Some(o) = time_offset(exp, exp_file, &base, k, run, sigma, settings)? {
            if o.applied {
                for t in &mut run.t {
                    *t -= o.tau;
                }
            }
            issues.push(DataIssue {
                kind: "time_offset",
                run: run.id,
                value_s: Some(o.tau),
                uncertainty_s: Some(o.sigma),
                detail: format!(
                    "the data's clock is {:+.3} ± {:.3} ms off the release (fitted on the first {} frames of flight: χ²/ν {:.2} at the fitted offset, {:.1} without)",
                    1e3 * o.tau,
                    1e3 * o.sigma,
                    o.frames,
                    o.chi2_at,
                    o.chi2_zero
                ),
                handling: if o.applied {
                    "fitted as a nuisance: every frame of the run is shifted by −τ before the physics".into()
                } else {
                    "not applied: the shifted first flight still misses the noise, so the flight's shape, not the clock, differs".into()
                },
                ..DataIssue::default()
            });
        }
    }
    for run in &runs {
        if let Some(g) = gaps(run) {
            issues.push(g);
        }
        if let Some(n) = noise_varies(run) {
            issues.push(n);
        }
    }
    issues.extend(noise_change(&runs));
    Ok(Checked { meas: Measured { file: meas.file.clone(), runs }, issues })
}

/// Signed miss of frame i by the lines through its neighbours (skipping `skip`): both sides,
/// the smaller in magnitude if they agree in sign, else None.
fn miss(run: &RunFrames, i: usize, skip: &[usize]) -> Option<f64> {
    let ok = |j: &usize| !skip.contains(j);
    let before: Vec<usize> = (0..i).rev().filter(ok).take(2).collect();
    let after: Vec<usize> = (i + 1..run.t.len()).filter(ok).take(2).collect();
    let line = |a: usize, b: usize| -> [f64; 3] {
        let (ta, tb) = (run.t[a], run.t[b]);
        let f = (run.t[i] - ta) / (tb - ta);
        std::array::from_fn(|c| run.pos[a][c] + f * (run.pos[b][c] - run.pos[a][c]))
    };
    let dist = |p: [f64; 3]| -> [f64; 3] { std::array::from_fn(|c| run.pos[i][c] - p[c]) };
    let (l, r) = match (before.len(), after.len()) {
        (2, 2) => (dist(line(before[1], before[0])), dist(line(after[0], after[1]))),
        (2, _) => {
            let d = dist(line(before[1], before[0]));
            (d, d)
        }
        (_, 2) => {
            let d = dist(line(after[0], after[1]));
            (d, d)
        }
        _ => return None,
    };
    // The axis with the larger agreeing miss.
    let mut best: Option<f64> = None;
    for c in 0..3 {
        if l[c] * r[c] > 0.0 {
            let m = if l[c].abs() < r[c].abs() { l[c] } else { r[c] };
            if best.map(|b: f64| m.abs() > b.abs()).unwrap_or(true) {
                best = Some(m);
            }
        }
    }
    best
}

/// Frames of one run that no smooth trajectory passes near (iterated: a flagged frame is not
/// used to judge its neighbours).
fn outlier_frames(run: &RunFrames, sigma: f64) -> Vec<usize> {
    let thr = OUTLIER_SIGMAS * sigma;
    let mut bad: Vec<usize> = vec![];
    for _ in 0..4 {
        let mut found: Vec<(usize, f64)> =
            (0..run.t.len()).filter(|i| !bad.contains(i)).filter_map(|i| miss(run, i, &bad).filter(|m| m.abs() > thr).map(|m| (i, m.abs()))).collect();
        if found.is_empty() {
            break;
        }
        // The worst of each cluster first (a neighbour of an outlier also looks off).
        found.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut added: Vec<usize> = vec![];
        for (i, _) in found {
            if !added.iter().any(|&b| b.abs_diff(i) <= 2) {
                added.push(i);
            }
        }
        bad.extend(added);
    }
    // Re-judge every flagged frame against clean neighbours.
    let all = bad.clone();
    bad.retain(|&i| {
        let others: Vec<usize> = all.iter().copied().filter(|&j| j != i).collect();
        miss(run, i, &others).map(|m| m.abs() > thr).unwrap_or(false)
    });
    bad.sort();
    bad
}

struct Offset {
    tau: f64,
    sigma: f64,
    frames: usize,
    chi2_at: f64,
    chi2_zero: f64,
    applied: bool,
}

/// The clock offset of one run from its first flight (None when the flight is too short or
/// the offset is not significant).
fn time_offset(
    exp: &Experiment,
    exp_file: &Path,
    base: &ModelSpec,
    k: usize,
    run: &RunFrames,
    sigma: f64,
    settings: SimSettings,
) -> Result<Option<Offset>, DiagnoseError> {
    // The model's first flight: dense samples until the first contact (where the trajectory
    // leaves the ballistic one by more than 1 µm).
    let spec = &exp.runs[k];
    let horizon = (run.t.last().copied().unwrap_or(0.0) + OFFSET_RANGE_S).min(spec.duration_s + OFFSET_RANGE_S);
    let every = 1e-4;
    let dense_t: Vec<f64> = (0..).map(|i| i as f64 * every).take_while(|&t| t <= horizon).collect();
    let sim = simulate(exp, base, k, &dense_t, settings, None, exp_file)?.at_frames;
    let g = exp.gravity_m_s2;
    let ballistic = |t: f64| -> [f64; 3] { std::array::from_fn(|c| spec.position_m[c] + spec.velocity_m_s[c] * t + 0.5 * g[c] * t * t) };
    let contact_t = dense_t
        .iter()
        .zip(&sim)
        .find(|(t, p)| {
            let b = ballistic(**t);
            (0..3).map(|c| (p[c] - b[c]).powi(2)).sum::<f64>() > 1e-12
        })
        .map(|(t, _)| *t)
        .unwrap_or(horizon);
    // Frames surely in the first flight for any offset in range.
    let t_max = contact_t - OFFSET_RANGE_S - 2e-3;
    let n = run.t.partition_point(|&t| t < t_max);
    if n < 10 {
        return Ok(None);
    }
    let model = |t: f64| if t <= 0.0 { spec.position_m } else { ballistic(t) };
    // The leading terms of a drag on the flight, fitted with the offset (profiled out): a fall's
    // (t − τ)³ along gravity and, from a thrown start, (t − τ)² along the initial velocity. A
    // shift of the clock by τ ≈ 0.2 ms mimics a weak drag's t³ within the noise of a short first
    // flight (the 2 × 2 correlation of t and t³ on [0, T] is 0.92); with them in the model a
    // drag is not taken for an offset, and an offset on top of a drag is still found.
    let gn = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt().max(1e-300);
    let v0 = spec.velocity_m_s;
    let v0n = (v0[0] * v0[0] + v0[1] * v0[1] + v0[2] * v0[2]).sqrt();
    let chi2 = |tau: f64| -> f64 {
        // Residuals and the drag terms' basis at each frame; k by 2 × 2 least squares.
        let mut r = Vec::with_capacity(n);
        let mut e3 = Vec::with_capacity(n);
        let mut e2 = Vec::with_capacity(n);
        for i in 0..n {
            let u = run.t[i] - tau;
            let p = model(u);
            r.push(std::array::from_fn::<f64, 3, _>(|c| run.pos[i][c] - p[c]));
            let u = u.max(0.0);
            e3.push(std::array::from_fn::<f64, 3, _>(|c| u * u * u * g[c] / gn));
            e2.push(std::array::from_fn::<f64, 3, _>(|c| if v0n > 0.0 { u * u * v0[c] / v0n } else { 0.0 }));
        }
        let dot = |a: &[[f64; 3]], b: &[[f64; 3]]| a.iter().zip(b).map(|(x, y)| x[0] * y[0] + x[1] * y[1] + x[2] * y[2]).sum::<f64>();
        let (a33, a22, a23) = (dot(&e3, &e3), dot(&e2, &e2), dot(&e3, &e2));
        let (b3, b2) = (dot(&e3, &r), dot(&e2, &r));
        let det = a33 * a22 - a23 * a23;
        let (k3, k2) = if a22 > 0.0 && det > 1e-12 * a33 * a22 {
            ((b3 * a22 - b2 * a23) / det, (b2 * a33 - b3 * a23) / det)
        } else if a33 > 0.0 {
            (b3 / a33, 0.0)
        } else {
            (0.0, 0.0)
        };
        (0..n).map(|i| (0..3).map(|c| (r[i][c] - k3 * e3[i][c] - k2 * e2[i][c]).powi(2)).sum::<f64>()).sum::<f64>() / (sigma * sigma)
    };
    // Scan, then golden section around the best.
    let steps = 200;
    let mut best = (f64::INFINITY, 0.0);
    for s in 0..=steps {
        let tau = -OFFSET_RANGE_S + 2.0 * OFFSET_RANGE_S * s as f64 / steps as f64;
        let c = chi2(tau);
        if c < best.0 {
            best = (c, tau);
        }
    }
    let h = 2.0 * OFFSET_RANGE_S / steps as f64;
    let (mut a, mut b) = (best.1 - h, best.1 + h);
    let gr = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (x1, x2) = (b - gr * (b - a), a + gr * (b - a));
        if chi2(x1) < chi2(x2) { b = x2 } else { a = x1 }
    }
    let tau = 0.5 * (a + b);
    // σ_τ from the curvature of the profiled χ² (in units of σ²): σ_τ² = 2 / χ²''.
    let dh = 2e-5;
    let curvature = (chi2(tau + dh) - 2.0 * chi2(tau) + chi2(tau - dh)) / (dh * dh);
    let sig_tau = if curvature > 0.0 { (2.0 / curvature).sqrt() } else { f64::INFINITY };
    let nu = (3 * n) as f64;
    let (chi2_at, chi2_zero) = (chi2(tau) / nu, chi2(0.0) / nu);
    if !(tau.abs() > OFFSET_SIGMAS * sig_tau && tau.abs() >= OFFSET_MIN_S) {
        return Ok(None);
    }
    // Consistent with the noise once shifted (within 4 standard deviations of χ²/ν = 1; the drag
    // terms fitted): else the flight's shape differs (a wrong gravity), which is physics, not the
    // clock.
    if chi2_at > 1.0 + 4.0 * (2.0 / nu).sqrt() + 0.1 {
        return Ok(None);
    }
    Ok(Some(Offset { tau, sigma: sig_tau, frames: n, chi2_at, chi2_zero, applied: true }))
}

/// Stretches without frames longer than [`GAP_FRAMES`] typical intervals.
fn gaps(run: &RunFrames) -> Option<DataIssue> {
    let mut d: Vec<f64> = run.t.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    let typical = d[d.len() / 2];
    let spans: Vec<[f64; 2]> = run.t.windows(2).filter(|w| w[1] - w[0] > GAP_FRAMES * typical).map(|w| [w[0], w[1]]).collect();
    if spans.is_empty() {
        return None;
    }
    let missing: f64 = spans.iter().map(|s| s[1] - s[0]).sum();
    Some(DataIssue {
        kind: "gaps",
        run: run.id,
        value_s: Some(missing),
        detail: format!(
            "{} stretch(es) without frames longer than {GAP_FRAMES} frame intervals ({:.1} ms), {:.3} s in all",
            spans.len(),
            1e3 * GAP_FRAMES * typical,
            missing
        ),
        spans_s: spans,
        handling: "reported as limiting: the model is not constrained inside the gaps (a difference there cannot be seen)".into(),
        ..DataIssue::default()
    })
}

/// The local noise of the quarters of a run, when it differs beyond its sampling error.
fn noise_varies(run: &RunFrames) -> Option<DataIssue> {
    let n = run.t.len();
    if n < 200 {
        return None;
    }
    let q = n / 4;
    let mut s = vec![];
    for b in 0..4 {
        let (lo, hi) = (b * q, if b == 3 { n } else { (b + 1) * q });
        let part = RunFrames { id: run.id, t: run.t[lo..hi].to_vec(), pos: run.pos[lo..hi].to_vec(), lines: vec![0; hi - lo] };
        let e = stats::estimate_noise(&[part]);
        s.push((e.sigma_m, e.dof, run.t[lo], run.t[hi - 1]));
    }
    let (imin, imax) = {
        let by = |f: fn(f64, f64) -> bool| (0..4).fold(0, |a, i| if f(s[i].0, s[a].0) { i } else { a });
        (by(|x, y| x < y), by(|x, y| x > y))
    };
    let ratio = s[imax].0 / s[imin].0;
    // ln(σ²_max/σ²_min) has variance 2/ν₁ + 2/ν₂.
    let z = (ratio * ratio).ln() / (2.0 / s[imax].1 + 2.0 / s[imin].1).sqrt();
    if !(ratio > NOISE_RATIO && z > 5.0) {
        return None;
    }
    Some(DataIssue {
        kind: "noise_varies",
        run: run.id,
        detail: format!(
            "the tracking noise changes along the run: σ = {:.3} mm in {:.2}–{:.2} s against {:.3} mm in {:.2}–{:.2} s (ratio {ratio:.2}, {z:.1} σ)",
            1e3 * s[imax].0,
            s[imax].2,
            s[imax].3,
            1e3 * s[imin].0,
            s[imin].2,
            s[imin].3
        ),
        handling: "reported as limiting: the tests judge the run by one σ (pooled, or the run's own when the runs are weighted)".into(),
        ..DataIssue::default()
    })
}

/// The runs whose noise differs from the other runs': run k's σ_k against the σ of the others
/// pooled, by more than a factor [`NOISE_RATIO`] either way and by more than [`NOISE_SIGMAS`]
/// standard errors (ln(σ_k²/σ_o²) has variance 2/ν_k + 2/ν_o).
fn noise_change(runs: &[RunFrames]) -> Vec<DataIssue> {
    if runs.len() < 2 {
        return vec![];
    }
    let mut out = vec![];
    for (k, run) in runs.iter().enumerate() {
        let own = stats::estimate_noise(std::slice::from_ref(run));
        let others: Vec<RunFrames> = runs.iter().enumerate().filter(|(j, _)| *j != k).map(|(_, r)| r.clone()).collect();
        let rest = stats::estimate_noise(&others);
        let ratio = own.sigma_m / rest.sigma_m;
        let z = (ratio * ratio).ln() / (2.0 / own.dof.max(1.0) + 2.0 / rest.dof.max(1.0)).sqrt();
        if !(ratio.is_finite() && (ratio > NOISE_RATIO || ratio < 1.0 / NOISE_RATIO) && z.abs() > NOISE_SIGMAS) {
            continue;
        }
        out.push(DataIssue {
            kind: "noise_change",
            run: run.id,
            sigma_m: Some(own.sigma_m),
            others_sigma_m: Some(rest.sigma_m),
            detail: format!(
                "the tracking noise of run {} differs from the other runs': σ = {:.3} mm against {:.3} mm pooled over the others (ratio {ratio:.2}, {:.1} σ)",
                run.id,
                1e3 * own.sigma_m,
                1e3 * rest.sigma_m,
                z.abs()
            ),
            handling: "every run is weighted by its own noise (its σ) in the fits, the tests, the selection and the gain".into(),
            ..DataIssue::default()
        });
    }
    out
}
