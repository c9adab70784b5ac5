//! The steady-state and interval statistics against series whose answer is known: AR(1)
//! processes with a known mean and variance, ratios of correlated sums, trends, transients.

use crate::common;
use common::Rng;
use millstone_lab::stats::{drift, mean_interval, mser_start, ratio_interval};


/// x_i = μ + e_i, e_i = φ e_{i−1} + σ ε_i, started in its stationary distribution.
fn ar1(rng: &mut Rng, n: usize, mu: f64, phi: f64, sigma: f64) -> Vec<f64> {
    let mut e = rng.normal() * sigma / (1.0 - phi * phi).sqrt();
    (0..n)
        .map(|_| {
            e = phi * e + sigma * rng.normal();
            mu + e
        })
        .collect()
}

/// The 95 % interval of an AR(1) mean covers the true mean 95 % of the time, and its width is
/// the true standard error's: σ/(1−φ)/√n for large n.
#[test]
fn ar1_mean_intervals_cover_at_the_nominal_rate() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (n, mu, phi, sigma, reps) = (4000, 5.0, 0.9, 1.0, 400);
    let mut covered = 0;
    let mut widths = 0.0;
    for _ in 0..reps {
        let x = ar1(&mut rng, n, mu, phi, sigma);
        let i = mean_interval(&x).unwrap();
        if (i.value - mu).abs() <= i.half_width {
            covered += 1;
        }
        widths += i.half_width;
    }
    let rate = covered as f64 / reps as f64;
    assert!((0.91..=0.985).contains(&rate), "coverage {rate}");
    // Mean half-width against 1.96 × the true standard error (the t quantile is a bit larger).
    let se = sigma / (1.0 - phi) / (n as f64).sqrt();
    let ratio = widths / reps as f64 / (1.96 * se);
    assert!((0.85..=1.25).contains(&ratio), "width ratio {ratio}");
}

/// Treating correlated rows as independent would give intervals ~4× too narrow (φ = 0.9):
/// the batch count must follow the correlation. A white series keeps every batch.
#[test]
fn batch_count_follows_the_correlation() {
    let mut rng = Rng(7);
    let white = ar1(&mut rng, 4000, 0.0, 0.0, 1.0);
    assert_eq!(mean_interval(&white).unwrap().batches, 32);
    let sticky = ar1(&mut rng, 4000, 0.0, 0.995, 1.0);
    assert!(mean_interval(&sticky).unwrap().batches < 32);
}

/// A ratio of sums (energy per collision: Σ energy / Σ count per row) with correlated
/// numerator and denominator: the interval covers the true ratio at the nominal rate.
#[test]
fn ratio_intervals_cover_at_the_nominal_rate() {
    let mut rng = Rng(42);
    let (n, reps, true_ratio) = (3000, 300, 2.5e-4);
    let mut covered = 0;
    for _ in 0..reps {
        // Counts per row follow a slow AR(1) around 20; each collision's energy is the true
        // ratio times a factor that itself drifts (AR(1)) — both sums correlated in time.
        let rate = ar1(&mut rng, n, 20.0, 0.8, 2.0);
        let factor = ar1(&mut rng, n, 1.0, 0.7, 0.1);
        let den: Vec<f64> = rate.iter().map(|r| r.max(0.0).round()).collect();
        let num: Vec<f64> = den.iter().zip(&factor).map(|(c, f)| c * true_ratio * f * (1.0 + 0.5 * rng.normal() / c.max(1.0).sqrt())).collect();
        let i = ratio_interval(&num, &den).unwrap();
        if (i.value - true_ratio).abs() <= i.half_width {
            covered += 1;
        }
    }
    let rate = covered as f64 / reps as f64;
    assert!((0.91..=0.99).contains(&rate), "coverage {rate}");
}

/// A drift of twice the noise's standard deviation over the window is flagged at p < 0.01
/// nearly always (32 batch means of 62 rows, τ ≈ 9 rows: t ≈ 8.6 expected, the test needs
/// 2.75); a stationary series is flagged about 1 % of the time.
#[test]
fn trends_are_flagged_and_stationary_series_are_not() {
    let mut rng = Rng(3);
    let (n, reps) = (2000, 300);
    let (mut flagged_trend, mut flagged_flat) = (0, 0);
    let sd = 1.0 / (1.0f64 - 0.8 * 0.8).sqrt();
    for _ in 0..reps {
        let flat = ar1(&mut rng, n, 1.0, 0.8, 1.0);
        let trend: Vec<f64> = ar1(&mut rng, n, 1.0, 0.8, 1.0).iter().enumerate().map(|(i, v)| v + 2.0 * sd * i as f64 / n as f64).collect();
        if drift(&flat).unwrap().p < 0.01 {
            flagged_flat += 1;
        }
        if drift(&trend).unwrap().p < 0.01 {
            flagged_trend += 1;
        }
    }
    assert!(flagged_trend as f64 / reps as f64 > 0.95, "trend flagged {flagged_trend}/{reps}");
    assert!((flagged_flat as f64 / reps as f64) < 0.04, "flat flagged {flagged_flat}/{reps}");
    // The slope is per row.
    let line: Vec<f64> = (0..1000).map(|i| 3.0 * i as f64 + 0.01 * rng.normal()).collect();
    assert!((drift(&line).unwrap().slope - 3.0).abs() < 1e-3);
}

/// MSER cuts a decaying transient: the cut lies past where the transient fell below the
/// noise, not far beyond it; a series that ramps throughout has no steady start.
#[test]
fn mser_finds_the_end_of_a_transient() {
    let mut rng = Rng(11);
    for _ in 0..20 {
        let x: Vec<f64> = ar1(&mut rng, 4000, 0.0, 0.5, 1.0).iter().enumerate().map(|(i, v)| v + 20.0 * (-(i as f64) / 150.0).exp()).collect();
        let d = mser_start(&x, 10).unwrap();
        // The transient is below 0.05 (a twentieth of the noise) after 150 ln 400 = 900 rows
        // and at 20 e^-1 = 7 at 150 rows.
        assert!((150..=1200).contains(&d), "cut at {d}");
    }
    let ramp: Vec<f64> = (0..4000).map(|i| i as f64 * 1e-3 + 0.1 * rng.normal()).collect();
    assert_eq!(mser_start(&ramp, 10), None);
    // Stationary from the start: a cut near the start.
    let flat = ar1(&mut rng, 4000, 0.0, 0.5, 1.0);
    assert!(mser_start(&flat, 10).unwrap() < 1000);
}
