//! Least-squares fits with faer: polynomials in x, optionally of ln y (for quantities that
//! are positive and span decades).

use faer::prelude::*;
use serde::{Deserialize, Serialize};

/// y ≈ Σ c_k x^k (or ln y ≈ Σ c_k x^k when `log_y`), fitted on [x_min, x_max], weighted by the
/// points' own uncertainties when they have them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolyFit {
    pub coefficients: Vec<f64>,
    /// Standard uncertainties of the coefficients, propagated from the points' uncertainties
    /// ((AᵀWA)⁻¹ with W = 1/σ²); empty for an unweighted fit.
    #[serde(default)]
    pub coefficient_sigmas: Vec<f64>,
    /// Their covariance, row-major (p × p); empty for an unweighted fit.
    #[serde(default)]
    pub covariance: Vec<f64>,
    pub log_y: bool,
    pub x_min: f64,
    pub x_max: f64,
    /// Points fitted and degrees of freedom (points − coefficients). Zero degrees of freedom
    /// is an interpolation: it passes through every point and says nothing of goodness of fit.
    #[serde(default)]
    pub points: usize,
    #[serde(default)]
    pub degrees_of_freedom: usize,
    /// Root-mean-square residual of the fitted variable (y, or ln y).
    pub rms_residual: f64,
    /// Coefficient of determination of the fitted variable; `None` for an interpolation.
    pub r_squared: Option<f64>,
    /// χ² / dof of the weighted fit (≈ 1 when the curve is as good as the points' intervals
    /// allow); `None` unweighted or for an interpolation.
    #[serde(default)]
    pub chi2_per_dof: Option<f64>,
}

impl PolyFit {
    /// Fits a polynomial of degree `degree` (lowered to points − 1) by QR least squares.
    /// Points with non-finite values, or y ≤ 0 when `log_y`, are left out. `None` without points.
    pub fn fit(points: &[(f64, f64)], degree: usize, log_y: bool) -> Option<PolyFit> {
        let pts: Vec<(f64, f64, f64)> = points.iter().map(|&(x, y)| (x, y, f64::NAN)).collect();
        PolyFit::fit_weighted(&pts, degree, log_y)
    }

    /// Like [`PolyFit::fit`] with each point's standard uncertainty σ_y (x, y, σ_y): a weighted
    /// fit (weights 1/σ², of ln y with σ_ln y = σ_y / y) whose coefficient covariance is
    /// (AᵀWA)⁻¹. If any σ is missing, zero or not finite, the fit is unweighted.
    pub fn fit_weighted(points: &[(f64, f64, f64)], degree: usize, log_y: bool) -> Option<PolyFit> {
        let pts: Vec<(f64, f64, f64)> = points
            .iter()
            .copied()
            .filter(|&(x, y, _)| x.is_finite() && y.is_finite() && (!log_y || y > 0.0))
            .map(|(x, y, s)| if log_y { (x, y.ln(), s / y) } else { (x, y, s) })
            .collect();
        if pts.is_empty() {
            return None;
        }
        let weighted = pts.iter().all(|p| p.2.is_finite() && p.2 > 0.0);
        let w = |i: usize| if weighted { 1.0 / pts[i].2 } else { 1.0 };
        let n = pts.len();
        let p = degree.min(n - 1) + 1;
        let a = Mat::<f64>::from_fn(n, p, |i, j| pts[i].0.powi(j as i32) * w(i));
        let b = Mat::<f64>::from_fn(n, 1, |i, _| pts[i].1 * w(i));
        let x = a.qr().solve_lstsq(&b);
        let coefficients: Vec<f64> = (0..p).map(|j| x[(j, 0)]).collect();
        let eval = |v: f64| coefficients.iter().rev().fold(0.0, |acc, c| acc * v + c);
        let mean = pts.iter().map(|p| p.1).sum::<f64>() / n as f64;
        let ss_res: f64 = pts.iter().map(|&(x, y, _)| (y - eval(x)).powi(2)).sum();
        let ss_tot: f64 = pts.iter().map(|&(_, y, _)| (y - mean).powi(2)).sum();
        let dof = n - p;
        let (covariance, coefficient_sigmas, chi2_per_dof) = if weighted {
            let ata = a.transpose() * &a;
            let cov = ata.partial_piv_lu().solve(Mat::<f64>::identity(p, p));
            let chi2: f64 = pts.iter().map(|&(x, y, s)| ((y - eval(x)) / s).powi(2)).sum();
            (
                (0..p * p).map(|k| cov[(k / p, k % p)]).collect(),
                (0..p).map(|j| cov[(j, j)].max(0.0).sqrt()).collect(),
                if dof > 0 { Some(chi2 / dof as f64) } else { None },
            )
        } else {
            (Vec::new(), Vec::new(), None)
        };
        Some(PolyFit {
            x_min: pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min),
            x_max: pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max),
            rms_residual: (ss_res / n as f64).sqrt(),
            r_squared: if dof == 0 { None } else if ss_tot > 0.0 { Some(1.0 - ss_res / ss_tot) } else { Some(1.0) },
            points: n,
            degrees_of_freedom: dof,
            chi2_per_dof,
            covariance,
            coefficient_sigmas,
            coefficients,
            log_y,
        })
    }

    /// Whether the fit has as many coefficients as points.
    pub fn is_interpolation(&self) -> bool {
        self.degrees_of_freedom == 0
    }

    /// The fitted value at x and its standard uncertainty from the coefficients' covariance
    /// (gᵀ C g with g = (1, x, x², …); relative for a fit of ln y). σ is NaN unweighted.
    pub fn eval_with_sigma(&self, x: f64) -> (f64, f64) {
        let y = self.eval(x);
        let p = self.coefficients.len();
        if self.covariance.len() != p * p {
            return (y, f64::NAN);
        }
        let g: Vec<f64> = (0..p).map(|j| x.powi(j as i32)).collect();
        let var: f64 = (0..p).flat_map(|i| (0..p).map(move |j| (i, j))).map(|(i, j)| g[i] * self.covariance[i * p + j] * g[j]).sum();
        let s = var.max(0.0).sqrt();
        (y, if self.log_y { y * s } else { s })
    }

    /// ln(y(x1) / y(x0)) and its standard uncertainty from the coefficients' covariance,
    /// √(uᵀ C u) with u = g(x1) − g(x0) for a fit of ln y, u = g(x1)/y(x1) − g(x0)/y(x0) (first
    /// order) for a fit of y: the correlation of the two values through the shared coefficients
    /// is kept. σ is NaN unweighted.
    pub fn log_ratio_with_sigma(&self, x0: f64, x1: f64) -> (f64, f64) {
        let (y0, y1) = (self.eval(x0), self.eval(x1));
        let r = (y1 / y0).ln();
        let p = self.coefficients.len();
        if self.covariance.len() != p * p {
            return (r, f64::NAN);
        }
        let (s0, s1) = if self.log_y { (1.0, 1.0) } else { (1.0 / y0, 1.0 / y1) };
        let u: Vec<f64> = (0..p).map(|j| x1.powi(j as i32) * s1 - x0.powi(j as i32) * s0).collect();
        let var: f64 = (0..p).flat_map(|i| (0..p).map(move |j| (i, j))).map(|(i, j)| u[i] * self.covariance[i * p + j] * u[j]).sum();
        (r, var.max(0.0).sqrt())
    }

    /// "c = […] ± […], 5 points, 1 dof, R² = 0.98, χ²/dof = 1.2" or, with as many coefficients
    /// as points, "interpolation through 4 points (no degrees of freedom)".
    pub fn describe(&self) -> String {
        let c: Vec<String> = self.coefficients.iter().map(|c| format!("{c:.4e}")).collect();
        let mut s = format!("c = [{}]", c.join(", "));
        if !self.coefficient_sigmas.is_empty() {
            let e: Vec<String> = self.coefficient_sigmas.iter().map(|c| format!("{c:.2e}")).collect();
            s += &format!(" ± [{}] (1σ, from the points' intervals)", e.join(", "));
        }
        if self.is_interpolation() {
            s += &format!("; interpolation through {} points (as many coefficients as points: no degrees of freedom, no goodness of fit)", self.points);
        } else {
            s += &format!("; {} points, {} degrees of freedom", self.points, self.degrees_of_freedom);
            if let Some(r2) = self.r_squared {
                s += &format!(", R² = {r2:.4}");
            }
            if let Some(c) = self.chi2_per_dof {
                s += &format!(", χ²/dof = {c:.2}");
            }
        }
        s + &format!(" on f_r ∈ [{}, {}]", self.x_min, self.x_max)
    }

    /// The fitted value at x (extrapolation beyond [x_min, x_max] is allowed but flagged by
    /// [`PolyFit::covers`]).
    pub fn eval(&self, x: f64) -> f64 {
        let v = self.coefficients.iter().rev().fold(0.0, |acc, c| acc * x + c);
        if self.log_y { v.exp() } else { v }
    }

    pub fn covers(&self, x: f64) -> bool {
        x >= self.x_min - 1e-12 && x <= self.x_max + 1e-12
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_cubic_and_an_exponential() {
        let pts: Vec<(f64, f64)> = (0..10).map(|k| {
            let x = k as f64 * 0.05;
            (x, 1.0 - 2.0 * x + 3.0 * x * x - 0.5 * x * x * x)
        }).collect();
        let f = PolyFit::fit(&pts, 3, false).unwrap();
        for (c, want) in f.coefficients.iter().zip([1.0, -2.0, 3.0, -0.5]) {
            assert!((c - want).abs() < 1e-9, "{:?}", f.coefficients);
        }
        assert!(f.r_squared.unwrap() > 1.0 - 1e-12);
        assert_eq!(f.degrees_of_freedom, 6);
        let e: Vec<(f64, f64)> = (0..8).map(|k| (k as f64, 2.0 * (0.3 * k as f64).exp())).collect();
        let g = PolyFit::fit(&e, 1, true).unwrap();
        assert!((g.eval(3.5) / (2.0 * (1.05f64).exp()) - 1.0).abs() < 1e-9);
        assert!(g.covers(3.5) && !g.covers(8.5));
    }

    /// Four points and a cubic: an interpolation, said so, never R² = 1.
    #[test]
    fn as_many_coefficients_as_points_is_an_interpolation() {
        let pts = [(0.04, 1.0), (0.1, 2.0), (0.2, 1.5), (0.4, 3.0)];
        let f = PolyFit::fit(&pts, 3, true).unwrap();
        assert!(f.is_interpolation() && f.r_squared.is_none());
        assert!(f.describe().contains("interpolation through 4 points"));
        assert!(!f.describe().contains("R²"));
    }

    /// A weighted straight line: the coefficient uncertainties are those of the textbook
    /// formulas (σ_b² = Σw / Δ, σ_m² = Σw x² / Δ for y = m + b x), and the prediction's
    /// uncertainty at a point is gᵀ C g.
    #[test]
    fn weighted_line_propagates_point_uncertainties() {
        let pts: Vec<(f64, f64, f64)> = (0..6).map(|k| (k as f64, 1.0 + 0.5 * k as f64 + if k % 2 == 0 { 0.01 } else { -0.01 }, 0.05 * (1.0 + k as f64))).collect();
        let f = PolyFit::fit_weighted(&pts, 1, false).unwrap();
        let (sw, swx, swx2) = pts.iter().fold((0.0, 0.0, 0.0), |(a, b, c), &(x, _, s)| (a + 1.0 / (s * s), b + x / (s * s), c + x * x / (s * s)));
        let delta = sw * swx2 - swx * swx;
        assert!((f.coefficient_sigmas[0] - (swx2 / delta).sqrt()).abs() < 1e-12);
        assert!((f.coefficient_sigmas[1] - (sw / delta).sqrt()).abs() < 1e-12);
        assert_eq!(f.degrees_of_freedom, 4);
        let (y, s) = f.eval_with_sigma(2.5);
        let c = &f.covariance;
        assert!((s - (c[0] + 2.0 * 2.5 * c[1] + 2.5 * 2.5 * c[3]).sqrt()).abs() < 1e-12);
        assert!((y - (f.coefficients[0] + 2.5 * f.coefficients[1])).abs() < 1e-12);
        // Doubling every σ doubles every coefficient's σ.
        let g = PolyFit::fit_weighted(&pts.iter().map(|&(x, y, s)| (x, y, 2.0 * s)).collect::<Vec<_>>(), 1, false).unwrap();
        assert!((g.coefficient_sigmas[1] / f.coefficient_sigmas[1] - 2.0).abs() < 1e-9);
    }
}
