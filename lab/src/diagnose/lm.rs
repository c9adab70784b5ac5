//! Levenberg–Marquardt for box-bounded nonlinear least squares, linear algebra in faer.
//!
//! Minimises χ²(θ) = |r(θ)|² for residuals already divided by their standard deviation.
//! Parameters are scaled (u = θ / scale); the Jacobian is by forward differences (the
//! residuals come from simulations, which have no derivatives), with steps large enough that a
//! step's effect stands above the simulation's own round-off; each iteration solves the damped
//! normal equations (JᵀJ + λ diag(JᵀJ)) δ = −Jᵀr as the least-squares problem
//! [J; √λ D] δ ≈ [−r; 0] by QR, and keeps the step if χ² falls (λ ÷ 3) or retries with λ × 4
//! (with one parameter λ ← max(4 λ, 1), half the step: λ × 4 would retry the same step); a step
//! whose gain in the linear model, χ² − |r + J δ|², is below the tolerance is not tried
//! (converged).
//! The covariance of the estimate is (JᵀJ)⁻¹ at the solution (σ² = 1 in these units), scaled by
//! χ²/ν when that exceeds 1 (a model that does not fit has less certain parameters).

use faer::prelude::*;
use faer::Side;

/// The result of a fit.
#[derive(Clone, Debug)]
pub struct LmFit {
    pub theta: Vec<f64>,
    /// Standard errors of θ (∞ for a parameter the data do not determine).
    pub sigma: Vec<f64>,
    /// Covariance of θ.
    pub covariance: Vec<Vec<f64>>,
    pub chi2: f64,
    pub iterations: usize,
    pub evaluations: usize,
    /// Why it stopped.
    pub status: &'static str,
    /// Jacobian at the solution, in units of each parameter's scale, and the residuals there.
    pub jacobian: Mat<f64>,
    pub residuals: Vec<f64>,
    pub scale: Vec<f64>,
}



pub struct LmOptions {
    pub max_iterations: usize,
    /// Stop when χ² falls by less than max(this, `chi2_relative` χ²) in an iteration (in χ²
    /// units: 0.1 is well below what the data can tell; a model far from the data stops once
    /// its steps gain less than 1e-4 of its χ²).
    pub chi2_tolerance: f64,
    pub chi2_relative: f64,
    /// Relative finite-difference step, of max(|θ|, scale).
    pub fd_step: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions { max_iterations: 20, chi2_tolerance: 0.1, chi2_relative: 1e-4, fd_step: 0.02 }
    }
}

/// Fits θ within [lower, upper]; `f(θ)` returns the normalised residuals (or an error, which
/// aborts the fit). `scale` sets the units the fit and its steps work in.
pub fn fit<E>(
    mut f: impl FnMut(&[f64]) -> Result<Vec<f64>, E>,
    theta0: &[f64],
    scale: &[f64],
    lower: &[f64],
    upper: &[f64],
    opt: &LmOptions,
) -> Result<LmFit, E> {
    let p = theta0.len();
    let clamp = |t: &mut Vec<f64>| {
        for j in 0..p {
            t[j] = t[j].clamp(lower[j], upper[j]);
        }
    };
    let mut theta = theta0.to_vec();
    clamp(&mut theta);
    let mut r = f(&theta)?;
    let mut evaluations = 1;
    let mut chi2 = sq(&r);
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut status = "iteration limit";
    let jacobian = |f: &mut dyn FnMut(&[f64]) -> Result<Vec<f64>, E>, theta: &[f64], r: &[f64], evals: &mut usize| -> Result<Mat<f64>, E> {
        let n = r.len();
        let mut j = Mat::<f64>::zeros(n, p);
        for c in 0..p {
            let mut h = opt.fd_step * theta[c].abs().max(scale[c]);
            if theta[c] + h > upper[c] {
                h = -h;
            }
            let mut t = theta.to_vec();
            t[c] += h;
            let rc = f(&t)?;
            *evals += 1;
            // Column in units of the parameter's scale.
            let s = scale[c] / h;
            for i in 0..n {
                j[(i, c)] = (rc[i] - r[i]) * s;
            }
        }
        Ok(j)
    };
    let mut jac = jacobian(&mut f, &theta, &r, &mut evaluations)?;
    while iterations < opt.max_iterations {
        iterations += 1;
        let n = r.len();
        let jtj = jac.transpose() * &jac;
        let mut accepted = false;
        for _ in 0..6 {
            // Augmented system [J; √λ D] δ = [−r; 0], D² = diag(JᵀJ) (floored).
            let a = Mat::<f64>::from_fn(n + p, p, |i, c| {
                if i < n {
                    jac[(i, c)]
                } else if i - n == c {
                    (lambda * jtj[(c, c)].max(1e-12)).sqrt()
                } else {
                    0.0
                }
            });
            let b = Mat::<f64>::from_fn(n + p, 1, |i, _| if i < n { -r[i] } else { 0.0 });
            let d = a.qr().solve_lstsq(&b);
            let mut t = theta.clone();
            for c in 0..p {
                t[c] += d[(c, 0)] * scale[c];
            }
            clamp(&mut t);
            // The gain the linear model promises for this (clamped) step, χ² − |r + J δ|²: a step
            // that cannot gain the tolerance is not simulated (on the rough χ² of a simulation, a
            // rejected step is retried with more damping, and the retries' gains shrink with it).
            let tolerance = opt.chi2_tolerance.max(opt.chi2_relative * chi2);
            let promised = chi2 - (0..n).map(|i| (r[i] + (0..p).map(|c| jac[(i, c)] * (t[c] - theta[c]) / scale[c]).sum::<f64>()).powi(2)).sum::<f64>();
            if !(promised >= tolerance) {
                status = "converged (the promised χ² gain is below tolerance)";
                break;
            }
            let rt = f(&t)?;
            evaluations += 1;
            let chi2_t = sq(&rt);
            if chi2_t.is_finite() && chi2_t < chi2 {
                let gain = chi2 - chi2_t;
                theta = t;
                r = rt;
                chi2 = chi2_t;
                lambda = (lambda / 3.0).max(1e-9);
                accepted = true;
                if gain < opt.chi2_tolerance.max(opt.chi2_relative * chi2) {
                    status = "converged (χ² change below tolerance)";
                }
                break;
            }
            // Rejected: a retry must be a different step. With several parameters λ × 4 turns
            // the step towards the gradient (in a narrow valley, a small λ already shortens the
            // step along the valley: `diagnose_causes::hidden_air_drag` needs those steps); with
            // one parameter the damped step is the same step scaled by 1/(1 + λ), so λ × 4 from
            // 1e-3 would retry it at 0.996, 0.98, 0.94 of its length: it jumps to λ ≥ 1 (half).
            lambda = if p == 1 { (lambda * 4.0).max(1.0) } else { lambda * 4.0 };
        }
        if !accepted {
            if !status.starts_with("converged (the promised") {
                status = "converged (no step lowers χ²)";
            }
            break;
        }
        jac = jacobian(&mut f, &theta, &r, &mut evaluations)?;
        if status.starts_with("converged") {
            break;
        }
    }
    // Covariance from the Jacobian at the solution.
    let jtj = jac.transpose() * &jac;
    let nu = (r.len() as f64 - p as f64).max(1.0);
    let inflate = (chi2 / nu).max(1.0);
    let mut covariance = vec![vec![0.0; p]; p];
    let mut sigma = vec![f64::INFINITY; p];
    let eig = jtj.self_adjoint_eigen(Side::Lower);
    if let Ok(eig) = eig {
        let u = eig.U();
        let s = eig.S().column_vector();
        let smax = (0..p).map(|k| s[k]).fold(0.0f64, f64::max);
        for a in 0..p {
            for b in 0..p {
                let mut v = 0.0;
                let mut undetermined = false;
                for k in 0..p {
                    if s[k] > 1e-12 * smax && s[k] > 0.0 {
                        v += u[(a, k)] * u[(b, k)] / s[k];
                    } else if u[(a, k)].abs() > 1e-6 && u[(b, k)].abs() > 1e-6 {
                        undetermined = true;
                    }
                }
                covariance[a][b] = if undetermined { f64::INFINITY } else { v * inflate * scale[a] * scale[b] };
            }
        }
        for a in 0..p {
            sigma[a] = covariance[a][a].sqrt();
        }
    }
    Ok(LmFit { theta, sigma, covariance, chi2, iterations, evaluations, status, jacobian: jac, residuals: r, scale: scale.to_vec() })
}

fn sq(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y = a exp(−b x) + noise: LM recovers (a, b) and its σ matches the scatter of repeated fits.
    #[test]
    fn exponential_fit_and_its_uncertainty() {
        let mut rng = millstone_kernel::rng::SplitMix64(11);
        let mut gauss = || {
            let (u, v) = (rng.next_f64().max(1e-300), rng.next_f64());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let xs: Vec<f64> = (0..200).map(|k| k as f64 * 0.02).collect();
        let (a, b, s) = (2.0, 1.3, 0.05);
        let mut est = vec![];
        let mut sig = vec![];
        for _ in 0..40 {
            let ys: Vec<f64> = xs.iter().map(|x| a * (-b * x).exp() + s * gauss()).collect();
            let fitted = fit(
                |t: &[f64]| -> Result<Vec<f64>, ()> { Ok(xs.iter().zip(&ys).map(|(x, y)| (y - t[0] * (-t[1] * x).exp()) / s).collect()) },
                &[1.0, 0.5],
                &[0.1, 0.1],
                &[0.0, 0.0],
                &[10.0, 10.0],
                &LmOptions::default(),
            )
            .unwrap();
            est.push(fitted.theta[1]);
            sig.push(fitted.sigma[1]);
        }
        let mean = est.iter().sum::<f64>() / est.len() as f64;
        let sd = (est.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (est.len() - 1) as f64).sqrt();
        let sig_mean = sig.iter().sum::<f64>() / sig.len() as f64;
        println!("b: mean {mean:.4} sd {sd:.4} predicted σ {sig_mean:.4}");
        assert!((mean - b).abs() < 3.0 * sd / (est.len() as f64).sqrt() + 1e-3);
        assert!((sig_mean / sd - 1.0).abs() < 0.35);
    }
}
