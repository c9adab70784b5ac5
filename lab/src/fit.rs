//! Least-squares fits with faer: polynomials in x, optionally of ln y (for quantities that
//! are positive and span decades).

use faer::prelude::*;
use serde::{Deserialize, Serialize};

/// y ≈ Σ c_k x^k (or ln y ≈ Σ c_k x^k when `log_y`), fitted on [x_min, x_max].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolyFit {
    pub coefficients: Vec<f64>,
    pub log_y: bool,
    pub x_min: f64,
    pub x_max: f64,
    /// Root-mean-square residual of the fitted variable (y, or ln y).
    pub rms_residual: f64,
    /// Coefficient of determination of the fitted variable.
    pub r_squared: f64,
}

impl PolyFit {
    /// Fits a polynomial of degree `degree` (lowered to points − 1) by QR least squares.
    /// Points with non-finite values, or y ≤ 0 when `log_y`, are left out. `None` without points.
    pub fn fit(points: &[(f64, f64)], degree: usize, log_y: bool) -> Option<PolyFit> {
        let pts: Vec<(f64, f64)> = points
            .iter()
            .copied()
            .filter(|&(x, y)| x.is_finite() && y.is_finite() && (!log_y || y > 0.0))
            .map(|(x, y)| (x, if log_y { y.ln() } else { y }))
            .collect();
        if pts.is_empty() {
            return None;
        }
        let p = degree.min(pts.len() - 1) + 1;
        let a = Mat::<f64>::from_fn(pts.len(), p, |i, j| pts[i].0.powi(j as i32));
        let b = Mat::<f64>::from_fn(pts.len(), 1, |i, _| pts[i].1);
        let x = a.qr().solve_lstsq(&b);
        let coefficients: Vec<f64> = (0..p).map(|j| x[(j, 0)]).collect();
        let eval = |v: f64| coefficients.iter().rev().fold(0.0, |acc, c| acc * v + c);
        let mean = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
        let ss_res: f64 = pts.iter().map(|&(x, y)| (y - eval(x)).powi(2)).sum();
        let ss_tot: f64 = pts.iter().map(|&(_, y)| (y - mean).powi(2)).sum();
        Some(PolyFit {
            x_min: pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min),
            x_max: pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max),
            rms_residual: (ss_res / pts.len() as f64).sqrt(),
            r_squared: if ss_tot > 0.0 { 1.0 - ss_res / ss_tot } else { 1.0 },
            coefficients,
            log_y,
        })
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
        assert!(f.r_squared > 1.0 - 1e-12);
        let e: Vec<(f64, f64)> = (0..8).map(|k| (k as f64, 2.0 * (0.3 * k as f64).exp())).collect();
        let g = PolyFit::fit(&e, 1, true).unwrap();
        assert!((g.eval(3.5) / (2.0 * (1.05f64).exp()) - 1.0).abs() < 1e-9);
        assert!(g.covers(3.5) && !g.covers(8.5));
    }
}
