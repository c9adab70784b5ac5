//! Statistics of a run's time series: where its steady state starts (MSER), whether it is
//! stationary (a drift test on batch means), and 95 % intervals of means and ratios from
//! batch means, whose batch count is lowered until the batch means are uncorrelated.

use crate::diagnose::stats::ln_gamma;

/// Continued fraction of the regularised incomplete beta function (modified Lentz).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..300 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < TINY { TINY } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < TINY { TINY } else { c };
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < TINY { TINY } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < TINY { TINY } else { c };
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// Regularised incomplete beta I_x(a, b).
fn beta_inc(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front = (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

/// P(|T| > t) for Student's t with `dof` degrees of freedom.
pub fn t_two_sided_p(t: f64, dof: f64) -> f64 {
    beta_inc(0.5 * dof, 0.5, dof / (dof + t * t))
}

/// The two-sided quantile t with P(|T| > t) = `alpha` (e.g. 0.05 for a 95 % interval).
pub fn t_quantile(alpha: f64, dof: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1e3);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_two_sided_p(mid, dof) > alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A 95 % interval of a mean or a ratio.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub value: f64,
    /// Half-width of the 95 % interval.
    pub half_width: f64,
    /// Batches the interval is built from (its degrees of freedom are one fewer).
    pub batches: usize,
}

/// Most batches an interval starts from; fewer if the series is short.
pub const MAX_BATCHES: usize = 32;
/// Fewest batches an interval is built from.
pub const MIN_BATCHES: usize = 8;

/// Sums of `x` over `b` consecutive batches of `size` rows each, the last `b size` rows (the
/// remainder at the start is dropped: the end of a window is the better-settled part).
fn batch_sums(x: &[f64], b: usize, size: usize) -> Vec<f64> {
    x[x.len() - size * b..].chunks(size).map(|c| c.iter().sum()).collect()
}

/// The batch counts to try, largest first, and the batch size of each: batches are whole
/// multiples of `unit` rows (e.g. one revolution of the jar, so a periodic signal does not
/// leak into the batch means) when the series holds at least `MIN_BATCHES` units, else of
/// single rows. Empty when the series is too short for `MIN_BATCHES` batches of 2 rows.
fn batch_plan(n: usize, unit: usize) -> Vec<(usize, usize)> {
    let unit = if unit >= 1 && n / unit >= MIN_BATCHES { unit } else { 1 };
    let units = n / unit;
    if units < MIN_BATCHES || n < 2 * MIN_BATCHES {
        return Vec::new();
    }
    let mut b = MAX_BATCHES.min(if unit == 1 { n / 2 } else { units });
    let mut plan = Vec::new();
    while b >= MIN_BATCHES {
        plan.push((b, units / b * unit));
        b /= 2;
    }
    plan
}

/// Lag-1 autocorrelation of `z` about its mean.
fn lag1(z: &[f64]) -> f64 {
    let m = z.iter().sum::<f64>() / z.len() as f64;
    let var: f64 = z.iter().map(|v| (v - m) * (v - m)).sum();
    if var <= 0.0 {
        return 0.0;
    }
    z.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum::<f64>() / var
}

/// Whether the lag-1 autocorrelation of `b` batch values is significant (one-sided 5 %).
fn correlated(z: &[f64]) -> bool {
    lag1(z) > 1.645 / (z.len() as f64).sqrt()
}

/// 95 % interval of the ratio Σnum / Σden from per-row increments (`den` all ones for a plain
/// mean): batch sums X_b, Y_b, R = ΣX/ΣY, the residuals z_b = X_b − R Y_b give
/// Var R ≈ Σz_b² / (B (B − 1) Ȳ²) (delta method), t quantile with B − 1 degrees of freedom.
/// The batch count starts at `MAX_BATCHES` (fewer for short series) and is halved while the
/// residuals' lag-1 autocorrelation is significant, so that batches outlast the series'
/// correlation. `None` when the series is too short or the denominator sums to zero.
pub fn ratio_interval(num: &[f64], den: &[f64]) -> Option<Interval> {
    ratio_interval_in(num, den, 1)
}

/// [`ratio_interval`] with batches of whole multiples of `unit` rows.
pub fn ratio_interval_in(num: &[f64], den: &[f64], unit: usize) -> Option<Interval> {
    assert_eq!(num.len(), den.len());
    let total_den: f64 = den.iter().sum();
    if total_den == 0.0 || !total_den.is_finite() {
        return None;
    }
    let value = num.iter().sum::<f64>() / total_den;
    let plan = batch_plan(num.len(), unit);
    for (k, &(b, size)) in plan.iter().enumerate() {
        let (xs, ys) = (batch_sums(num, b, size), batch_sums(den, b, size));
        let r = xs.iter().sum::<f64>() / ys.iter().sum::<f64>();
        let z: Vec<f64> = xs.iter().zip(&ys).map(|(x, y)| x - r * y).collect();
        if correlated(&z) && k + 1 < plan.len() {
            continue;
        }
        let y_mean = ys.iter().sum::<f64>() / b as f64;
        let var = z.iter().map(|v| v * v).sum::<f64>() / (b as f64 * (b as f64 - 1.0)) / (y_mean * y_mean);
        let half_width = t_quantile(0.05, (b - 1) as f64) * var.sqrt();
        return Some(Interval { value, half_width, batches: b });
    }
    None
}

/// 95 % interval of the mean of `x` (batch means).
pub fn mean_interval(x: &[f64]) -> Option<Interval> {
    ratio_interval(x, &vec![1.0; x.len()])
}

/// [`mean_interval`] with batches of whole multiples of `unit` rows.
pub fn mean_interval_in(x: &[f64], unit: usize) -> Option<Interval> {
    ratio_interval_in(x, &vec![1.0; x.len()], unit)
}

/// 95 % interval of the mean of independent values (e.g. one per seed): t_{n−1} s / √n.
pub fn independent_interval(x: &[f64]) -> Option<Interval> {
    let n = x.len();
    if n < 2 {
        return None;
    }
    let m = x.iter().sum::<f64>() / n as f64;
    let var = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n as f64 - 1.0);
    Some(Interval { value: m, half_width: t_quantile(0.05, (n - 1) as f64) * (var / n as f64).sqrt(), batches: n })
}

/// MSER (White 1997) on batch means of `batch` rows: the truncation d (in rows) that
/// minimises Σ_{i≥d}(Y_i − Ȳ_d)² / (n − d)² over the first half. `None` if the minimum is at
/// the edge of the searched half (the series is still settling) or the series is too short.
pub fn mser_start(x: &[f64], batch: usize) -> Option<usize> {
    let batch = batch.max(1);
    let y: Vec<f64> = x.chunks_exact(batch).map(|c| c.iter().sum::<f64>() / batch as f64).collect();
    let n = y.len();
    if n < 10 {
        return None;
    }
    let (mut best, mut best_d) = (f64::INFINITY, 0);
    let last = n / 2;
    for d in 0..=last {
        let tail = &y[d..];
        let m = tail.iter().sum::<f64>() / tail.len() as f64;
        let s: f64 = tail.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (tail.len() as f64).powi(2);
        if s < best {
            best = s;
            best_d = d;
        }
    }
    if best_d == last { None } else { Some(best_d * batch) }
}

/// A drift test: the slope of the least-squares line through `MIN_BATCHES` .. batch means,
/// its t statistic with B − 2 degrees of freedom, and its two-sided p value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drift {
    /// Slope per row.
    pub slope: f64,
    pub t: f64,
    pub p: f64,
    pub batches: usize,
}

/// Drift of `x`: the batch count is chosen as in [`ratio_interval`] (halved while the
/// residuals about the line are correlated), then the batch means are regressed on time.
pub fn drift(x: &[f64]) -> Option<Drift> {
    drift_in(x, 1)
}

/// [`drift`] with batches of whole multiples of `unit` rows.
pub fn drift_in(x: &[f64], unit: usize) -> Option<Drift> {
    let plan = batch_plan(x.len(), unit);
    for (k, &(b, size)) in plan.iter().enumerate() {
        let y: Vec<f64> = batch_sums(x, b, size).iter().map(|s| s / size as f64).collect();
        let bf = b as f64;
        let tm = (bf - 1.0) / 2.0;
        let ym = y.iter().sum::<f64>() / bf;
        let sxx: f64 = (0..b).map(|i| (i as f64 - tm).powi(2)).sum();
        let sxy: f64 = y.iter().enumerate().map(|(i, v)| (i as f64 - tm) * (v - ym)).sum();
        let slope = sxy / sxx;
        let res: Vec<f64> = y.iter().enumerate().map(|(i, v)| v - ym - slope * (i as f64 - tm)).collect();
        if correlated(&res) && k + 1 < plan.len() {
            continue;
        }
        let s2 = res.iter().map(|r| r * r).sum::<f64>() / (bf - 2.0);
        let se = (s2 / sxx).sqrt();
        let t = if se > 0.0 { slope / se } else if slope == 0.0 { 0.0 } else { f64::INFINITY };
        return Some(Drift { slope: slope / size as f64, t, p: t_two_sided_p(t.abs(), bf - 2.0), batches: b });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_tables() {
        for (dof, q) in [(1.0, 12.706), (4.0, 2.776), (7.0, 2.365), (15.0, 2.131), (31.0, 2.040), (1e6, 1.960)] {
            assert!((t_quantile(0.05, dof) - q).abs() < 1e-3, "dof {dof}: {}", t_quantile(0.05, dof));
        }
        assert!((t_quantile(0.01, 10.0) - 3.169).abs() < 1e-3);
    }

    #[test]
    fn independent_interval_of_known_values() {
        let i = independent_interval(&[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(i.value, 2.0);
        assert!((i.half_width - 4.303 * (1.0f64 / 3.0).sqrt()).abs() < 1e-3);
    }
}
