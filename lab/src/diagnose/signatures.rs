//! Physical signatures of the residual: what the measured trajectories show that the baseline's
//! do not, extracted by the same analysis from both (so the analysis' own bias cancels):
//!
//! - drops (plate): the bounces — impact speed, restitution per bounce, flight acceleration, the
//!   bounce at which the ball comes to rest;
//! - wall release (jar): the swings — turning-point heights, the shape of their decay, the half
//!   period, the time to rest.

use super::experiment::{Experiment, Rig};
use super::model::Cause;
use serde::Serialize;

/// One flight between two contacts, fitted by a parabola z = a + b τ + c τ² (τ = t − t_mid).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Flight {
    pub t_start: f64,
    pub t_end: f64,
    pub t_mid: f64,
    pub coef: [f64; 3],
    /// Acceleration 2c and its standard error [m/s²].
    pub acceleration: f64,
    pub acceleration_sigma: f64,
    pub frames: usize,
}

impl Flight {
    fn z(&self, t: f64) -> f64 {
        let u = t - self.t_mid;
        self.coef[0] + self.coef[1] * u + self.coef[2] * u * u
    }
    fn v(&self, t: f64) -> f64 {
        self.coef[1] + 2.0 * self.coef[2] * (t - self.t_mid)
    }
    /// Times where the parabola crosses height h (sorted).
    fn crossings(&self, h: f64) -> Option<(f64, f64)> {
        let (a, b, c) = (self.coef[0] - h, self.coef[1], self.coef[2]);
        if c.abs() < 1e-12 {
            return None;
        }
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            return None;
        }
        let q = disc.sqrt();
        let (u1, u2) = ((-b - q) / (2.0 * c), (-b + q) / (2.0 * c));
        let (lo, hi) = if u1 < u2 { (u1, u2) } else { (u2, u1) };
        Some((lo + self.t_mid, hi + self.t_mid))
    }
}

/// One bounce: the landing of one flight and the launch of the next.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Bounce {
    pub t: f64,
    pub impact_speed_m_s: f64,
    pub restitution: f64,
    pub restitution_sigma: f64,
}

/// What the bounce analysis found in one trajectory.
#[derive(Clone, Debug, Default, Serialize)]
pub struct BounceAnalysis {
    pub flights: Vec<Flight>,
    pub bounces: Vec<Bounce>,
}

/// Least-squares parabola through (t, z) with standard errors for noise σ.
fn parabola(t: &[f64], z: &[f64], sigma: f64) -> Option<([f64; 3], f64, f64)> {
    let n = t.len();
    if n < 6 {
        return None;
    }
    let tm = 0.5 * (t[0] + t[n - 1]);
    let mut m = [[0.0f64; 3]; 3];
    let mut rhs = [0.0f64; 3];
    for k in 0..n {
        let u = t[k] - tm;
        let phi = [1.0, u, u * u];
        for a in 0..3 {
            rhs[a] += phi[a] * z[k];
            for b in 0..3 {
                m[a][b] += phi[a] * phi[b];
            }
        }
    }
    let inv = super::stats::inverse3(m)?;
    let coef: [f64; 3] = std::array::from_fn(|a| (0..3).map(|b| inv[a][b] * rhs[b]).sum());
    let acc_sigma = 2.0 * sigma * inv[2][2].max(0.0).sqrt();
    Some((coef, tm, acc_sigma))
}

/// Finds the flights (frames clear of the plate by 3σ) and bounces of a drop.
pub fn bounces(t: &[f64], z: &[f64], radius: f64, sigma: f64) -> BounceAnalysis {
    let clear = radius + 3.0 * sigma.max(1e-6);
    let mut segments: Vec<(usize, usize)> = vec![];
    let mut start = None;
    for k in 0..t.len() {
        let up = z[k] > clear;
        match (up, start) {
            (true, None) => start = Some(k),
            (false, Some(s)) => {
                segments.push((s, k));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        segments.push((s, t.len()));
    }
    let mut out = BounceAnalysis::default();
    for (s, e) in segments {
        // Leave out the first and last frame of a flight (they may be in or near contact).
        if e - s < 8 {
            continue;
        }
        let (s, e) = (s + 1, e - 1);
        if let Some((coef, tm, acc_sigma)) = parabola(&t[s..e], &z[s..e], sigma) {
            // A flight must be a downward parabola.
            if coef[2] < 0.0 {
                out.flights.push(Flight {
                    t_start: t[s],
                    t_end: t[e - 1],
                    t_mid: tm,
                    coef,
                    acceleration: 2.0 * coef[2],
                    acceleration_sigma: acc_sigma,
                    frames: e - s,
                });
            }
        }
    }
    for w in out.flights.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let (Some((_, land)), Some((launch, _))) = (a.crossings(radius), b.crossings(radius)) else { continue };
        if !(land > a.t_mid && launch < b.t_mid && launch >= land - 2e-3) {
            continue;
        }
        let (v_in, v_out) = (-a.v(land), b.v(launch));
        if !(v_in > 0.0 && v_out > 0.0) {
            continue;
        }
        // σ of a fitted speed ≈ σ_z √(12/n) / T (the slope of a line through n frames over T).
        let sv = |f: &Flight| sigma * (12.0 / f.frames as f64).sqrt() / (f.t_end - f.t_start).max(1e-6) * 2.0;
        let e = v_out / v_in;
        let se = e * ((sv(a) / v_in).powi(2) + (sv(b) / v_out).powi(2)).sqrt();
        out.bounces.push(Bounce { t: 0.5 * (land + launch), impact_speed_m_s: v_in, restitution: e, restitution_sigma: se });
        let _ = a.z(land);
    }
    out
}

/// Turning points of a swing in the jar.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SwingAnalysis {
    /// Heights of the turning points above the lowest point of the run [m], and their times.
    pub amplitudes: Vec<f64>,
    pub times: Vec<f64>,
    /// Time after which the ball stays within 3σ of its final position [s].
    pub rest_time: f64,
}

/// Finds the turning points (local maxima of the height, one per half swing between passes of
/// the lowest point) of a wall-release run.
pub fn swings(t: &[f64], pos: &[[f64; 3]], up: [f64; 3], sigma: f64) -> SwingAnalysis {
    let n = t.len();
    let h: Vec<f64> = pos.iter().map(|p| p[0] * up[0] + p[1] * up[1] + p[2] * up[2]).collect();
    let h_min = h.iter().copied().fold(f64::INFINITY, f64::min);
    // Rest: the 5-frame mean stays within 3σ of the mean of the last tenth of the run.
    let tail = (n / 10).max(1);
    let fin: [f64; 3] = std::array::from_fn(|a| pos[n - tail..].iter().map(|p| p[a]).sum::<f64>() / tail as f64);
    let mean5 = |k: usize| -> [f64; 3] {
        let (a, b) = (k.saturating_sub(2), (k + 3).min(n));
        std::array::from_fn(|c| pos[a..b].iter().map(|p| p[c]).sum::<f64>() / (b - a) as f64)
    };
    let moved = |k: usize| {
        let p = mean5(k);
        ((p[0] - fin[0]).powi(2) + (p[1] - fin[1]).powi(2) + (p[2] - fin[2]).powi(2)).sqrt() > 3.0 * sigma
    };
    let rest_idx = (0..n).rev().find(|&k| moved(k)).map(|k| k + 1).unwrap_or(0).min(n - 1);
    let mut out = SwingAnalysis { rest_time: t[rest_idx], ..SwingAnalysis::default() };
    // Smooth heights over 5 frames, then take maxima that stand 6σ above both neighbouring minima.
    let sm: Vec<f64> = (0..n).map(|k| {
        let (a, b) = (k.saturating_sub(2), (k + 3).min(n));
        h[a..b].iter().sum::<f64>() / (b - a) as f64
    }).collect();
    let thr = 6.0 * sigma;
    let mut k = 0;
    let mut last_min = f64::INFINITY;
    let mut cand: Option<(usize, f64)> = None;
    while k < rest_idx.min(n) {
        let v = sm[k];
        last_min = last_min.min(v);
        match cand {
            None => {
                if v > last_min + thr {
                    cand = Some((k, v));
                }
            }
            Some((_, cv)) => {
                if v > cv {
                    cand = Some((k, v));
                } else if v < cv - thr {
                    let (ck, cv) = cand.unwrap();
                    out.amplitudes.push(cv - h_min);
                    out.times.push(t[ck]);
                    cand = None;
                    last_min = v;
                }
            }
        }
        k += 1;
    }
    out
}

/// A residual signature and the causes it points to.
#[derive(Clone, Debug, Serialize)]
pub struct Signature {
    pub name: &'static str,
    /// Measured minus baseline, in the unit the text names.
    pub value: f64,
    pub sigma: f64,
    /// |value| / sigma.
    pub significance: f64,
    pub points_to: Vec<Cause>,
    pub text: String,
}

fn weighted_line(x: &[f64], y: &[f64], s: &[f64]) -> Option<(f64, f64, f64, f64)> {
    // y = a + b (x − x̄_w); returns (a, σ_a, b, σ_b) with σ from the scatter when it exceeds the weights'.
    let n = x.len();
    if n < 3 {
        return None;
    }
    let w: Vec<f64> = s.iter().map(|v| 1.0 / (v * v).max(1e-12)).collect();
    let sw: f64 = w.iter().sum();
    let xm = x.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / sw;
    let sxx: f64 = x.iter().zip(&w).map(|(a, b)| b * (a - xm).powi(2)).sum();
    if !(sxx > 0.0) {
        return None;
    }
    let a = y.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / sw;
    let b = x.iter().zip(y).zip(&w).map(|((xi, yi), wi)| wi * (xi - xm) * yi).sum::<f64>() / sxx;
    let chi2: f64 = x.iter().zip(y).zip(&w).map(|((xi, yi), wi)| wi * (yi - a - b * (xi - xm)).powi(2)).sum();
    let inflate = (chi2 / (n as f64 - 2.0)).max(1.0);
    Some((a, (inflate / sw).sqrt(), b, (inflate / sxx).sqrt()))
}

/// Restitution-model fit quality of e(v) forms to bounces: Σ((e − model)/σ)² of
/// adhesion-like e² = e₀² − (v_a/v)² and lubrication-like e = e₀ (1 − v_c/v), each fitted by a
/// grid over its critical speed and the best e₀.
fn low_speed_shapes(b: &[Bounce]) -> Option<(f64, f64)> {
    if b.len() < 4 {
        return None;
    }
    let v_min = b.iter().map(|x| x.impact_speed_m_s).fold(f64::INFINITY, f64::min);
    let best = |model: &dyn Fn(f64, f64) -> f64| -> f64 {
        let mut best = f64::INFINITY;
        for i in 0..200 {
            let vc = v_min * i as f64 / 200.0;
            // Model e = e0 g(v) with g known: e0 by weighted least squares.
            let g: Vec<f64> = b.iter().map(|x| model(x.impact_speed_m_s, vc)).collect();
            let (mut num, mut den) = (0.0, 0.0);
            for (x, gi) in b.iter().zip(&g) {
                let w = 1.0 / x.restitution_sigma.powi(2).max(1e-12);
                num += w * x.restitution * gi;
                den += w * gi * gi;
            }
            if den <= 0.0 {
                continue;
            }
            let e0 = num / den;
            let chi2: f64 = b.iter().zip(&g).map(|(x, gi)| ((x.restitution - e0 * gi) / x.restitution_sigma.max(1e-6)).powi(2)).sum();
            best = best.min(chi2);
        }
        best
    };
    let adhesion = best(&|v, vc| (1.0 - (vc / v).powi(2)).max(0.0).sqrt());
    let lubrication = best(&|v, vc| (1.0 - vc / v).max(0.0));
    Some((adhesion, lubrication))
}

/// Compares the measured and baseline trajectories of all runs; returns the signatures.
pub fn residual_signatures(
    exp: &Experiment,
    times: &[Vec<f64>],
    measured: &[Vec<[f64; 3]>],
    baseline: &[Vec<[f64; 3]>],
    sigma: f64,
) -> Vec<Signature> {
    match exp.rig {
        Rig::Plate => plate_signatures(exp, times, measured, baseline, sigma),
        Rig::Jar => jar_signatures(exp, times, measured, baseline, sigma),
    }
}

fn sig(name: &'static str, value: f64, sigma: f64, points_to: Vec<Cause>, text: String) -> Signature {
    let significance = if sigma > 0.0 { (value / sigma).abs() } else { 0.0 };
    Signature { name, value, sigma, significance, points_to, text }
}

fn plate_signatures(exp: &Experiment, times: &[Vec<f64>], measured: &[Vec<[f64; 3]>], baseline: &[Vec<[f64; 3]>], sigma: f64) -> Vec<Signature> {
    let r = exp.radius();
    let mut meas_b = vec![];
    let mut base_b = vec![];
    let mut de = vec![];
    // Each run's first bounce: (impact speed, measured e, measured − baseline e, σ).
    let mut first = vec![];
    let mut acc = vec![];
    let (mut n_meas, mut n_base) = (0usize, 0usize);
    let mut last_meas = vec![];
    let mut last_base = vec![];
    for k in 0..times.len() {
        let zm: Vec<f64> = measured[k].iter().map(|p| p[2]).collect();
        let zb: Vec<f64> = baseline[k].iter().map(|p| p[2]).collect();
        let am = bounces(&times[k], &zm, r, sigma);
        let ab = bounces(&times[k], &zb, r, sigma);
        for (bm, bb) in am.bounces.iter().zip(&ab.bounces) {
            de.push((bm.impact_speed_m_s, bm.restitution - bb.restitution, bm.restitution_sigma));
        }
        if let (Some(bm), Some(bb)) = (am.bounces.first(), ab.bounces.first()) {
            first.push((bm.impact_speed_m_s, bm.restitution, bm.restitution - bb.restitution, bm.restitution_sigma));
        }
        // The first flight is the drop itself (no launch): its acceleration shows drag best.
        if let (Some(fm), Some(fb)) = (am.flights.first(), ab.flights.first()) {
            acc.push((fm.acceleration - fb.acceleration, fm.acceleration_sigma));
        }
        n_meas += am.bounces.len();
        n_base += ab.bounces.len();
        if let Some(b) = am.bounces.last() {
            last_meas.push(b.impact_speed_m_s);
        }
        if let Some(b) = ab.bounces.last() {
            last_base.push(b.impact_speed_m_s);
        }
        meas_b.extend(am.bounces);
        base_b.extend(ab.bounces);
    }
    let mut out = vec![];
    if de.len() >= 2 {
        let w: Vec<f64> = de.iter().map(|d| 1.0 / d.2.powi(2).max(1e-12)).collect();
        let sw: f64 = w.iter().sum();
        let mean = de.iter().zip(&w).map(|(d, w)| d.1 * w).sum::<f64>() / sw;
        let chi2: f64 = de.iter().zip(&w).map(|(d, w)| w * (d.1 - mean).powi(2)).sum();
        let sm = ((chi2 / (de.len() as f64 - 1.0)).max(1.0) / sw).sqrt();
        out.push(sig(
            "restitution level",
            mean,
            sm,
            vec![Cause::Misfit],
            format!("bounce restitution differs from the baseline's by {mean:+.4} ± {sm:.4} on average over {} bounces", de.len()),
        ));
    }
    if de.len() >= 3 {
        let x: Vec<f64> = de.iter().map(|d| d.0).collect();
        let y: Vec<f64> = de.iter().map(|d| d.1).collect();
        let s: Vec<f64> = de.iter().map(|d| d.2).collect();
        if let Some((_, _, b, sb)) = weighted_line(&x, &y, &s) {
            let (to, what) = if b < 0.0 {
                (vec![Cause::RestitutionVelocity], "falls with impact speed (a viscoelastic or plastic loss)")
            } else {
                (vec![Cause::Adhesion, Cause::Lubrication], "rises with impact speed (slow impacts lose more: adhesion or a viscous film)")
            };
            out.push(sig(
                "restitution vs impact speed",
                b,
                sb,
                to,
                format!("relative to the baseline, restitution {what}: slope {b:+.4} ± {sb:.4} per m/s over impact speeds {:.2}–{:.2} m/s",
                    x.iter().copied().fold(f64::INFINITY, f64::min), x.iter().copied().fold(0.0, f64::max)),
            ));
        }
    }
    // The first bounce of each run: the runs' impact speeds differ (drop heights), the bounce is
    // the best measured one. Adhesion (and a film) make it lowest at the lowest speed; a refit
    // restitution is the same at every speed; a viscoelastic or plastic loss makes it highest there.
    if first.len() >= 3 {
        let x: Vec<f64> = first.iter().map(|d| d.0).collect();
        let y: Vec<f64> = first.iter().map(|d| d.2).collect();
        let s: Vec<f64> = first.iter().map(|d| d.3).collect();
        if let Some((_, _, b, sb)) = weighted_line(&x, &y, &s) {
            let lo = first.iter().min_by(|a, b| a.0.total_cmp(&b.0)).expect("three bounces");
            let hi = first.iter().max_by(|a, b| a.0.total_cmp(&b.0)).expect("three bounces");
            let (to, what) = if b > 0.0 {
                (vec![Cause::Adhesion, Cause::Lubrication], "lowest at the lowest impact speed (adhesion or a film: a fixed loss per impact)")
            } else {
                (vec![Cause::RestitutionVelocity], "highest at the lowest impact speed (a loss that grows with speed)")
            };
            out.push(sig(
                "first-bounce restitution vs impact speed",
                b,
                sb,
                to,
                format!(
                    "each run's first bounce, relative to the baseline's, is {what}: slope {b:+.4} ± {sb:.4} per m/s over {} runs; measured e = {:.4} at {:.2} m/s, {:.4} at {:.2} m/s (a refit restitution is the same at every speed)",
                    first.len(),
                    lo.1,
                    lo.0,
                    hi.1,
                    hi.0
                ),
            ));
        }
    }
    // Which low-speed form, only when the restitution rises with speed (both forms then lose
    // more at low speed; with a falling restitution neither applies).
    let rising = out.iter().any(|s| s.name == "restitution vs impact speed" && s.value > 0.0 && s.significance >= 3.0);
    if let (true, Some((ad, lu))) = (rising, low_speed_shapes(&meas_b)) {
        let d = lu - ad;
        let (to, which) = if d > 0.0 { (vec![Cause::Adhesion], "e² = e₀² − (v_a/v)² (a fixed energy loss per impact: adhesion)") } else { (vec![Cause::Lubrication], "e = e₀ (1 − v_c/v) (a fixed momentum loss: a viscous film)") };
        out.push(sig(
            "low-speed shape of e(v)",
            d,
            2.0,
            to,
            format!("of the two low-speed forms, the measured bounces follow {which} better: Δχ² = {:.1}", d.abs()),
        ));
    }
    if !acc.is_empty() {
        let w: Vec<f64> = acc.iter().map(|a| 1.0 / a.1.powi(2).max(1e-12)).collect();
        let sw: f64 = w.iter().sum();
        let mean = acc.iter().zip(&w).map(|(a, w)| a.0 * w).sum::<f64>() / sw;
        let sm = (1.0 / sw).sqrt();
        out.push(sig(
            "flight acceleration",
            mean,
            sm,
            vec![Cause::AirDrag],
            format!("the first fall accelerates {} than the baseline's by {:.4} ± {sm:.4} m/s² (drag slows a falling ball)",
                if mean > 0.0 { "less" } else { "more" }, mean.abs()),
        ));
    }
    if n_meas + n_base > 0 {
        let lm = last_meas.iter().sum::<f64>() / last_meas.len().max(1) as f64;
        let lb = last_base.iter().sum::<f64>() / last_base.len().max(1) as f64;
        let d = n_meas as f64 - n_base as f64;
        out.push(sig(
            "sticking",
            d,
            (n_meas as f64 + n_base as f64).sqrt().max(1.0),
            if d < 0.0 { vec![Cause::Adhesion, Cause::Lubrication] } else { vec![Cause::RestitutionVelocity, Cause::Misfit] },
            format!(
                "{n_meas} visible bounces measured vs {n_base} in the baseline; the last visible bounce at {lm:.3} m/s vs {lb:.3} m/s"
            ),
        ));
    }
    out
}

fn jar_signatures(exp: &Experiment, times: &[Vec<f64>], measured: &[Vec<[f64; 3]>], baseline: &[Vec<[f64; 3]>], sigma: f64) -> Vec<Signature> {
    let up = exp.up().to_array();
    let mut curv = vec![];
    let mut rate = vec![];
    let mut half = vec![];
    let mut rest = vec![];
    for k in 0..times.len() {
        let sm = swings(&times[k], &measured[k], up, sigma);
        let sb = swings(&times[k], &baseline[k], up, sigma);
        let n = sm.amplitudes.len().min(sb.amplitudes.len());
        if n >= 4 {
            let idx: Vec<f64> = (0..n).map(|i| i as f64).collect();
            let s = vec![sigma; n];
            // Quadratic term of the decay via the slope of the first differences.
            let dm: Vec<f64> = sm.amplitudes.windows(2).take(n - 1).map(|w| w[1] - w[0]).collect();
            let db: Vec<f64> = sb.amplitudes.windows(2).take(n - 1).map(|w| w[1] - w[0]).collect();
            let i1: Vec<f64> = idx[..n - 1].to_vec();
            let s1 = vec![sigma * 2f64.sqrt(); n - 1];
            if let (Some((am, sam, bm, sbm)), Some((ab, _, bb, _))) = (weighted_line(&i1, &dm, &s1), weighted_line(&i1, &db, &s1)) {
                curv.push((bm - bb, sbm));
                rate.push((am - ab, sam));
            }
            let _ = s;
        }
        let hm: Vec<f64> = sm.times.windows(2).map(|w| w[1] - w[0]).collect();
        let hb: Vec<f64> = sb.times.windows(2).map(|w| w[1] - w[0]).collect();
        let n2 = hm.len().min(hb.len());
        if n2 >= 2 {
            let d: f64 = (0..n2).map(|i| hm[i] - hb[i]).sum::<f64>() / n2 as f64;
            half.push(d);
        }
        rest.push(sm.rest_time - sb.rest_time);
    }
    let mut out = vec![];
    let mean_sig = |v: &[(f64, f64)]| -> (f64, f64) {
        let w: Vec<f64> = v.iter().map(|a| 1.0 / a.1.powi(2).max(1e-18)).collect();
        let sw: f64 = w.iter().sum();
        (v.iter().zip(&w).map(|(a, w)| a.0 * w).sum::<f64>() / sw, (1.0 / sw).sqrt())
    };
    if !curv.is_empty() {
        let (c, s) = mean_sig(&curv);
        out.push(sig(
            "decay shape",
            c,
            s,
            if c > 0.0 { vec![Cause::RollingViscous, Cause::AirDrag] } else { vec![Cause::Misfit] },
            format!(
                "the loss of turning-point height per swing {} with amplitude than the baseline's (constant torque: linear decay) by {:+.2e} ± {s:.1e} m per swing²: {}",
                if c > 0.0 { "shrinks faster" } else { "shrinks slower" },
                c,
                if c > 0.0 { "a convex, exponential-like decay, as a rolling torque growing with speed gives" } else { "closer to a linear decay" }
            ),
        ));
    }
    if !rate.is_empty() {
        let (c, s) = mean_sig(&rate);
        out.push(sig(
            "decay rate",
            c,
            s,
            vec![Cause::Misfit, Cause::RollingViscous],
            format!("the average change of turning-point height per swing differs from the baseline's by {c:+.2e} ± {s:.1e} m"),
        ));
    }
    if !half.is_empty() {
        let m = half.iter().sum::<f64>() / half.len() as f64;
        out.push(sig(
            "half period",
            m,
            2e-3,
            vec![Cause::Misfit],
            format!("swings last {:+.1} ms longer than the baseline's (sliding friction sets the time to the turning points)", 1e3 * m),
        ));
    }
    if !rest.is_empty() {
        let m = rest.iter().sum::<f64>() / rest.len() as f64;
        let frame = times.iter().filter(|t| t.len() > 1).map(|t| (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64).fold(0.0, f64::max);
        out.push(sig(
            "sticking",
            m,
            5.0 * frame.max(1e-4) / (rest.len() as f64).sqrt(),
            if m < 0.0 { vec![Cause::Adhesion, Cause::RollingViscous] } else { vec![Cause::Misfit] },
            format!("the ball comes to rest {:.3} s {} than in the baseline", m.abs(), if m < 0.0 { "earlier" } else { "later" }),
        ));
    }
    out
}
