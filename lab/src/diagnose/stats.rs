//! The statistics `diagnose` states: the measurement noise estimated from the data, the
//! variance-ratio test of residuals against it, χ² tail probabilities for nested-model tests.

use super::measured::RunFrames;
use serde::Serialize;

/// Standard normal upper tail Q(z) = 1 − Φ(z) (erfc, |error| < 1.2e-7; Numerical Recipes §6.2).
pub fn normal_upper_tail(z: f64) -> f64 {
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806 + t * (0.27886807 + t * (-1.13520398 + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// ln Γ(x), Lanczos (g = 7, n = 9), x > 0.
pub(crate) fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Upper regularised incomplete gamma Q(a, x) (series / continued fraction, Numerical Recipes §6.2).
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let gln = ln_gamma(a);
    if x < a + 1.0 {
        let (mut ap, mut sum, mut del) = (a, 1.0 / a, 1.0 / a);
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - gln).exp()
    } else {
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / 1e-300;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < 1e-300 {
                d = 1e-300;
            }
            c = b + an / c;
            if c.abs() < 1e-300 {
                c = 1e-300;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - gln).exp() * h
    }
}

/// P(χ²_ν > x).
pub fn chi2_upper_tail(x: f64, nu: f64) -> f64 {
    gamma_q(0.5 * nu, 0.5 * x)
}

/// The noise of the tracked positions, estimated from the data alone.
#[derive(Clone, Debug, Serialize)]
pub struct NoiseEstimate {
    /// σ of one coordinate of one frame [m].
    pub sigma_m: f64,
    /// The same per axis x, y, z [m].
    pub per_axis_m: [f64; 3],
    /// How many local residuals it is made of.
    pub samples: usize,
    /// Degrees of freedom of σ² as an estimate (for the variance-ratio test).
    pub dof: f64,
    pub method: &'static str,
    /// Each run's own σ [m] and its degrees of freedom (the same method on that run alone), in
    /// the experiment's run order.
    pub per_run_m: Vec<f64>,
    pub per_run_dof: Vec<f64>,
    /// Whether the runs are weighted by their own noise (a `noise_change` across runs was found)
    /// or all by the pooled σ.
    pub runs_weighted: bool,
}

impl NoiseEstimate {
    /// The σ [m] run `k` is judged by: its own when the runs are weighted, else the pooled one.
    pub fn run_sigma(&self, k: usize) -> f64 {
        if self.runs_weighted { self.per_run_m[k] } else { self.sigma_m }
    }

    /// Var(ln σ̂²) of the noise a residual of `frames_per_run` frames is judged by: 2/ν of the
    /// pooled estimate, or with weighted runs Σ_k (n_k/n)² 2/ν_k (independent per-run
    /// estimates).
    pub fn ln_variance(&self, runs: &[usize], frames_per_run: &[usize]) -> f64 {
        if !self.runs_weighted {
            return 2.0 / self.dof.max(1.0);
        }
        let n: usize = frames_per_run.iter().sum();
        runs.iter().zip(frames_per_run).map(|(&k, &m)| (m as f64 / n.max(1) as f64).powi(2) * 2.0 / self.per_run_dof[k].max(1.0)).sum()
    }
}

pub const NOISE_METHOD: &str = "residual of a local quadratic through 5 consecutive frames (exact for free flight, \
whose jerk is zero; the tracked curves are smooth on this scale elsewhere), normalised by √(1 − h_ii) of the \
local fit, pooled over axes and runs; σ = 1.4826 × median |r| (median absolute deviation: impacts and other \
kinks are outliers it ignores); dof of σ² = 0.367 N / (1 + 2 Σ ρ_k²) for the MAD of N overlapping residuals";

/// Local-quadratic residuals of one coordinate series, normalised to unit variance per σ².
pub(crate) fn local_residuals(t: &[f64], x: &[f64], out: &mut Vec<f64>) {
    let n = t.len();
    if n < 5 {
        return;
    }
    for i in 2..n - 2 {
        let tc = t[i];
        let ts: [f64; 5] = std::array::from_fn(|j| t[i - 2 + j] - tc);
        let xs: [f64; 5] = std::array::from_fn(|j| x[i - 2 + j]);
        // Normal equations of x ≈ a + b τ + c τ², in scaled τ for conditioning.
        let s = ts.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-12);
        let u: [f64; 5] = std::array::from_fn(|j| ts[j] / s);
        let mut m = [[0.0f64; 3]; 3];
        let mut rhs = [0.0f64; 3];
        for j in 0..5 {
            let phi = [1.0, u[j], u[j] * u[j]];
            for a in 0..3 {
                rhs[a] += phi[a] * xs[j];
                for b in 0..3 {
                    m[a][b] += phi[a] * phi[b];
                }
            }
        }
        let Some(inv) = inverse3(m) else { continue };
        // Fitted value at τ = 0 is coefficient a; h_ii = φ(0)ᵀ M⁻¹ φ(0) = inv[0][0].
        let a0 = (0..3).map(|b| inv[0][b] * rhs[b]).sum::<f64>();
        let h = inv[0][0];
        if h < 1.0 - 1e-9 {
            out.push((xs[2] - a0) / (1.0 - h).sqrt());
        }
    }
}

pub(crate) fn inverse3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    if !(det.abs() > 1e-300) {
        return None;
    }
    let inv = [
        [m[1][1] * m[2][2] - m[1][2] * m[2][1], m[0][2] * m[2][1] - m[0][1] * m[2][2], m[0][1] * m[1][2] - m[0][2] * m[1][1]],
        [m[1][2] * m[2][0] - m[1][0] * m[2][2], m[0][0] * m[2][2] - m[0][2] * m[2][0], m[0][2] * m[1][0] - m[0][0] * m[1][2]],
        [m[1][0] * m[2][1] - m[1][1] * m[2][0], m[0][1] * m[2][0] - m[0][0] * m[2][1], m[0][0] * m[1][1] - m[0][1] * m[1][0]],
    ];
    Some(inv.map(|row| row.map(|v| v / det)))
}

fn mad_sigma(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    for x in v.iter_mut() {
        *x = x.abs();
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let med = if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) };
    1.4826 * med
}

/// Estimates the tracking noise from the frames alone.
pub fn estimate_noise(runs: &[RunFrames]) -> NoiseEstimate {
    let mut all = Vec::new();
    let mut per_axis = [0.0; 3];
    for (a, pa) in per_axis.iter_mut().enumerate() {
        let mut axis = Vec::new();
        for r in runs {
            let x: Vec<f64> = r.pos.iter().map(|p| p[a]).collect();
            local_residuals(&r.t, &x, &mut axis);
        }
        all.extend_from_slice(&axis);
        *pa = mad_sigma(&mut axis);
    }
    let samples = all.len();
    let sigma = mad_sigma(&mut all);
    // Correlation of overlapping residuals for evenly spaced frames: the filter is
    // c = e₂ − H row 2 of the 5-point quadratic fit; ρ_k = Σ c_j c_{j+k} / Σ c_j².
    let c = [3.0 / 35.0, -12.0 / 35.0, 18.0 / 35.0, -12.0 / 35.0, 3.0 / 35.0];
    let c0: f64 = c.iter().map(|v| v * v).sum();
    let mut rho2 = 0.0;
    for k in 1..5 {
        let r: f64 = (0..5 - k).map(|j| c[j] * c[j + k]).sum::<f64>() / c0;
        rho2 += r * r;
    }
    let dof = 0.367 * samples as f64 / (1.0 + 2.0 * rho2);
    NoiseEstimate { sigma_m: sigma, per_axis_m: per_axis, samples, dof, method: NOISE_METHOD, per_run_m: vec![], per_run_dof: vec![], runs_weighted: false }
}

/// [`estimate_noise`] of all runs, with each run's own estimate; the runs weighted by their own
/// σ when `weighted` (a `noise_change` across runs, [`super::data`]).
pub fn estimate_noise_per_run(runs: &[RunFrames], weighted: bool) -> NoiseEstimate {
    let mut n = estimate_noise(runs);
    for r in runs {
        let own = estimate_noise(std::slice::from_ref(r));
        n.per_run_m.push(own.sigma_m);
        n.per_run_dof.push(own.dof);
    }
    n.runs_weighted = weighted;
    n
}

/// The variance-ratio test of residuals against the noise: F = mean(r²)/σ_tot², with
/// ln F ≈ N(0, 2/ν_r + 2/ν_σ) under "the model explains the data within its noise".
#[derive(Clone, Debug, Serialize)]
pub struct VarianceTest {
    pub name: &'static str,
    /// Σ r²/σ_tot² over every coordinate of every frame.
    pub chi2: f64,
    /// Number of residual components.
    pub dof: f64,
    /// Integrated autocorrelation time of the residuals along the runs (1: independent).
    pub autocorrelation_time: f64,
    /// dof / τ: the number of independent residuals they are worth.
    pub effective_dof: f64,
    /// F = χ²/dof.
    pub variance_ratio: f64,
    pub z: f64,
    pub p_value: f64,
    pub alpha: f64,
    /// σ_tot = √(σ_noise² + σ_numerical²) [m].
    pub sigma_total_m: f64,
    /// RMS per coordinate beyond the noise, σ_tot √(max(0, F − 1)) [m].
    pub excess_rms_m: f64,
    /// The model-form tolerance the excess is compared with [m].
    pub tolerance_m: f64,
    /// p < α.
    pub significant: bool,
    /// Not a discrepancy: not significant, or an excess within the tolerance.
    pub consistent: bool,
}

pub const TEST_NAME: &str = "variance ratio F = Σr²/(N σ_tot²) of the residual against the noise estimated from the data, \
σ_tot² = σ_noise² + σ_numerical²; one-sided test on ln F ~ N(0, 2τ/N + 2/ν_noise) with τ the residuals' integrated \
autocorrelation time along the runs; discrepancy when p < α and the excess σ_tot √(F − 1) exceeds the model-form tolerance";

/// Significance level of every test `diagnose` makes.
pub const ALPHA: f64 = 1e-3;

/// The test of `n` residual components with sum of squares `sum_sq_m2` whose integrated
/// autocorrelation time is `tau` (1 for independent frames): ln F has variance 2 τ/N + 2/ν_σ.
/// The excess is σ_tot √(max(0, F − 1)), the RMS per coordinate the residual has beyond the
/// noise; `consistent` when the excess is not significant (p ≥ α) or not larger than the
/// model-form tolerance.
pub fn variance_test(sum_sq_m2: f64, n: usize, tau: f64, noise: &NoiseEstimate, numerical_m: f64, tolerance_m: f64) -> VarianceTest {
    let s2 = noise.sigma_m * noise.sigma_m + numerical_m * numerical_m;
    variance_test_runs(&[(sum_sq_m2, n, s2.sqrt())], tau, 2.0 / noise.dof.max(1.0), tolerance_m)
}

/// The test of residuals from several runs, each judged by its own σ_tot: `runs` holds per run
/// (Σ r² [m²], number of residual components, σ_tot [m]); F = Σ_k Σ r²/σ_k² / N; ln F has
/// variance 2 τ/N + `ln_var_noise` (the noise estimate's Var(ln σ̂²)). The excess is the RMS per
/// coordinate beyond the noise, √(max(0, Σ r²/N − Σ N_k σ_k²/N)) (σ_tot √(F − 1) with one σ),
/// and `sigma_total_m` the RMS of the σ_k over the components.
pub fn variance_test_runs(runs: &[(f64, usize, f64)], tau: f64, ln_var_noise: f64, tolerance_m: f64) -> VarianceTest {
    let n: usize = runs.iter().map(|r| r.1).sum();
    let dof = n as f64;
    let chi2: f64 = runs.iter().map(|&(sse, _, s)| sse / (s * s)).sum();
    let s2 = runs.iter().map(|&(_, m, s)| m as f64 * s * s).sum::<f64>() / dof.max(1.0);
    let f = chi2 / dof.max(1.0);
    let tau = tau.max(1.0);
    let var = 2.0 * tau / dof.max(1.0) + ln_var_noise;
    let z = f.ln() / var.sqrt();
    let p = normal_upper_tail(z);
    let same_sigma = runs.windows(2).all(|w| w[0].2 == w[1].2);
    let excess = if same_sigma {
        s2.sqrt() * (f - 1.0).max(0.0).sqrt()
    } else {
        (runs.iter().map(|r| r.0).sum::<f64>() / dof.max(1.0) - s2).max(0.0).sqrt()
    };
    VarianceTest {
        name: TEST_NAME,
        chi2,
        dof,
        autocorrelation_time: tau,
        effective_dof: dof / tau,
        variance_ratio: f,
        z,
        p_value: p,
        alpha: ALPHA,
        sigma_total_m: s2.sqrt(),
        excess_rms_m: excess,
        tolerance_m,
        significant: p < ALPHA,
        consistent: p >= ALPHA || excess <= tolerance_m,
    }
}

/// A p-value as text: "p = 3.1e-5", or "p < 1e-300" where the tail underflows.
pub fn format_p(p: f64) -> String {
    if p < 1e-300 { "p < 1e-300".into() } else { format!("p = {p:.2e}") }
}

/// Integrated autocorrelation time τ = 1 + 2 Σ_k ρ_k of an evenly sampled series (ρ_k summed
/// while positive, Geyer's initial positive sequence; k < n/2). Independent samples give 1; a
/// series of n correlated samples carries as much information as n/τ independent ones.
pub fn autocorrelation_time(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 8 {
        return 1.0;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let c0: f64 = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
    if !(c0 > 0.0) {
        return 1.0;
    }
    let mut tau = 1.0;
    for k in 1..n / 2 {
        let ck: f64 = (0..n - k).map(|i| (x[i] - mean) * (x[i + k] - mean)).sum::<f64>() / n as f64;
        let rho = ck / c0;
        if rho <= 0.0 {
            break;
        }
        tau += 2.0 * rho;
    }
    tau
}

/// τ pooled over several series, weighted by their lengths (the effective sample size of all
/// of them is Σ n / τ).
pub fn pooled_autocorrelation_time(series: &[Vec<f64>]) -> f64 {
    let n: usize = series.iter().map(|s| s.len()).sum();
    if n == 0 {
        return 1.0;
    }
    series.iter().map(|s| s.len() as f64 * autocorrelation_time(s)).sum::<f64>() / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tails() {
        assert!((normal_upper_tail(0.0) - 0.5).abs() < 1e-7);
        assert!((normal_upper_tail(3.090232) - 1e-3).abs() < 1e-6);
        assert!((chi2_upper_tail(10.827566, 1.0) - 1e-3).abs() < 1e-6);
        assert!((chi2_upper_tail(13.815511, 2.0) - 1e-3).abs() < 1e-6);
        // Even ν: Q = e^{−x/2} Σ_{k<ν/2} (x/2)^k / k! = 0.014 614 … (summed in log space).
        assert!((chi2_upper_tail(1100.0, 1000.0) / 0.014614 - 1.0).abs() < 1e-3);
    }

    /// An underflowed tail is printed as a bound, not as `p = 0.00e0`; τ of white noise is ≈ 1
    /// and of a slowly varying series large.
    #[test]
    fn p_text_and_autocorrelation_time() {
        assert_eq!(format_p(0.0), "p < 1e-300");
        assert_eq!(format_p(normal_upper_tail(60.0)), "p < 1e-300");
        assert_eq!(format_p(3.1e-5), "p = 3.10e-5");
        let mut g = millstone_kernel::rng::SplitMix64(3);
        let white: Vec<f64> = (0..4000).map(|_| g.next_f64() - 0.5).collect();
        let tau = autocorrelation_time(&white);
        assert!((tau - 1.0).abs() < 0.2, "white noise τ = {tau}");
        let slow: Vec<f64> = (0..4000).map(|i| (i as f64 / 300.0).sin()).collect();
        assert!(autocorrelation_time(&slow) > 50.0);
    }

    #[test]
    fn noise_of_a_parabola_with_gaps() {
        let mut rng = millstone_kernel::rng::SplitMix64(7);
        let mut gauss = || {
            let (u, v) = (rng.next_f64().max(1e-300), rng.next_f64());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let sigma = 2e-4;
        let mut t = vec![];
        let mut pos = vec![];
        for k in 0..3000 {
            if k % 37 == 5 {
                continue;
            }
            let tt = k as f64 * 1e-3;
            t.push(tt);
            pos.push([0.3 * tt + sigma * gauss(), sigma * gauss(), 1.0 - 4.905 * tt * tt + sigma * gauss()]);
        }
        let n = estimate_noise(&[RunFrames { id: 1, t, lines: vec![0; pos.len()], pos }]);
        println!("{n:?}");
        assert!((n.sigma_m / sigma - 1.0).abs() < 0.03);
    }
}
