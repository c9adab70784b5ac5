//! Master curves (Section 3.3, Figs. 11–12) and universal master curves (Section 3.5, Fig. 14):
//! specific powers and collision frequency against fill ratio, averaged over the swept
//! configurations (ball size, rpm) with their standard deviation, fitted with faer so they can
//! be evaluated between the swept fill ratios.
//!
//! ω is in Hz (revolutions per second) in Eqs. (28)–(29), as the paper says.

use crate::error::{io, LabError};
use crate::fit::PolyFit;
use crate::fsutil::write_atomic;
use crate::plots::{Curve, XyPlot};
use crate::results::Results;
use crate::sweep::Collected;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// JSON has no NaN: it is written as null and read back as NaN.
fn nan_from_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Mean and sample standard deviation over configurations, and the half-width of the 95 %
/// interval of the mean from the cases' own intervals, √(Σ h_i²) / n (NaN when a case has
/// none): the statistical uncertainty of the point, where `std` is the spread of the
/// configurations the master curve collapses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    #[serde(deserialize_with = "nan_from_null")]
    pub mean: f64,
    #[serde(deserialize_with = "nan_from_null")]
    pub std: f64,
    #[serde(default = "nan", deserialize_with = "nan_from_null")]
    pub half_width: f64,
}

fn nan() -> f64 {
    f64::NAN
}

impl Stat {
    pub fn of(v: &[f64]) -> Stat {
        Stat::with_intervals(v, &vec![f64::NAN; v.len()])
    }

    /// `v` with the half-widths `h` of each value's 95 % interval.
    pub fn with_intervals(v: &[f64], h: &[f64]) -> Stat {
        let (v, h): (Vec<f64>, Vec<f64>) = v.iter().zip(h).filter(|(x, _)| x.is_finite()).map(|(x, h)| (*x, *h)).unzip();
        if v.is_empty() {
            return Stat { mean: f64::NAN, std: f64::NAN, half_width: f64::NAN };
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let std = if v.len() > 1 { (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() } else { 0.0 };
        let half_width = h.iter().map(|h| h * h).sum::<f64>().sqrt() / n;
        Stat { mean, std, half_width }
    }
}

/// One fill ratio of a master curve.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MasterPoint {
    pub fill_ratio: f64,
    /// Configurations (ball size × rpm) averaged.
    pub configurations: usize,
    /// P̄_spec,n (Eq. 28 with Ē_n) [-].
    pub p_spec_normal: Stat,
    /// P̄_spec,t (Eq. 28 with Ē_t of Eq. 18) [-].
    pub p_spec_tangential: Stat,
    /// P̄_spec,t with the sliding work included [-].
    pub p_spec_tangential_with_sliding: Stat,
    /// f̃_coll (Eq. 29) [-].
    pub f_spec: Stat,
    /// P̄_spec,t / P̄_spec,n per configuration, averaged [-].
    pub ratio_t_n: Stat,
    /// Of the configurations, those whose window is not stationary (kept only with
    /// `--include-unsettled`).
    #[serde(default)]
    pub unsettled: usize,
}

/// A case whose window never became stationary: its values, shown apart from the points.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UnsettledCase {
    pub case: String,
    pub fill_ratio: f64,
    #[serde(deserialize_with = "nan_from_null")]
    pub p_spec_normal: f64,
    #[serde(deserialize_with = "nan_from_null")]
    pub p_spec_tangential: f64,
    #[serde(deserialize_with = "nan_from_null")]
    pub p_spec_tangential_with_sliding: f64,
    #[serde(deserialize_with = "nan_from_null")]
    pub f_spec: f64,
    #[serde(deserialize_with = "nan_from_null")]
    pub ratio_t_n: f64,
    /// Whether it is in the points' means and the fits (`--include-unsettled`).
    pub included: bool,
    /// Why it is not stationary (its `steady_state.note`).
    pub note: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fits {
    pub p_spec_normal: Option<PolyFit>,
    pub p_spec_tangential: Option<PolyFit>,
    pub p_spec_tangential_with_sliding: Option<PolyFit>,
    pub f_spec: Option<PolyFit>,
    pub ratio_t_n: Option<PolyFit>,
}

/// The master curves of one coefficient set (or the universal ones).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MasterCurves {
    pub set: String,
    /// ε of Eq. (30) for this set (NaN for the pooled universal curves).
    #[serde(deserialize_with = "nan_from_null")]
    pub effective_restitution: f64,
    pub points: Vec<MasterPoint>,
    pub fits: Fits,
    /// The cases of this set whose window is not stationary.
    #[serde(default)]
    pub unsettled: Vec<UnsettledCase>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Master {
    pub note: String,
    /// Whether cases that never became stationary are in the means and fits.
    #[serde(default)]
    pub include_unsettled: bool,
    pub sets: Vec<MasterCurves>,
    /// Eqs. (31)–(32): every set, each value × (1 − ε)^½, pooled.
    pub universal: MasterCurves,
}

/// Degree of the fitted polynomials in the fill ratio (of ln y for the positive quantities).
pub const FIT_DEGREE: usize = 3;

fn curves(set: &str, eps: f64, cases: &[(&Results, f64)], include_unsettled: bool) -> MasterCurves {
    let mut by_fill: BTreeMap<i64, Vec<(&Results, f64)>> = BTreeMap::new();
    let mut unsettled = Vec::new();
    for &(r, w) in cases {
        if !r.steady_state.stationary {
            let ratio = if r.master.p_spec_normal > 0.0 { r.master.p_spec_tangential / r.master.p_spec_normal } else { f64::NAN };
            unsettled.push(UnsettledCase {
                case: r.scenario.clone(),
                fill_ratio: r.fill_ratio,
                p_spec_normal: r.master.p_spec_normal * w,
                p_spec_tangential: r.master.p_spec_tangential * w,
                p_spec_tangential_with_sliding: r.master.p_spec_tangential_with_sliding * w,
                f_spec: r.master.f_spec * w,
                ratio_t_n: ratio,
                included: include_unsettled,
                note: r.steady_state.note.clone(),
            });
            if !include_unsettled {
                continue;
            }
        }
        by_fill.entry((r.fill_ratio * 1e6).round() as i64).or_default().push((r, w));
    }
    let points: Vec<MasterPoint> = by_fill
        .values()
        .map(|rs| {
            // The value at `path` of each case (× its weight) and its interval's half-width.
            let stat = |path: &str| -> Stat {
                let v: Vec<f64> = rs.iter().map(|(r, w)| crate::window::get(&serde_json::to_value(r).unwrap_or_default(), path).unwrap_or(f64::NAN) * w).collect();
                let h: Vec<f64> = rs.iter().map(|(r, w)| crate::window::half_width(r, path).unwrap_or(f64::NAN) * w).collect();
                Stat::with_intervals(&v, &h)
            };
            MasterPoint {
                fill_ratio: rs[0].0.fill_ratio,
                configurations: rs.len(),
                p_spec_normal: stat("master.p_spec_normal"),
                p_spec_tangential: stat("master.p_spec_tangential"),
                p_spec_tangential_with_sliding: stat("master.p_spec_tangential_with_sliding"),
                f_spec: stat("master.f_spec"),
                ratio_t_n: Stat::with_intervals(
                    &rs.iter()
                        .map(|(r, _)| if r.master.p_spec_normal > 0.0 { r.master.p_spec_tangential / r.master.p_spec_normal } else { f64::NAN })
                        .collect::<Vec<_>>(),
                    &rs.iter().map(|(r, _)| crate::window::half_width(r, "power.ratio_t_n").unwrap_or(f64::NAN)).collect::<Vec<_>>(),
                ),
                unsettled: rs.iter().filter(|(r, _)| !r.steady_state.stationary).count(),
            }
        })
        .collect();
    // Weighted by each point's own uncertainty (σ = half-width / 1.96) when every case has an
    // interval; unweighted otherwise.
    let fit = |f: &dyn Fn(&MasterPoint) -> Stat| {
        let pts: Vec<(f64, f64, f64)> = points.iter().map(|p| (p.fill_ratio, f(p).mean, f(p).half_width / 1.96)).collect();
        PolyFit::fit_weighted(&pts, FIT_DEGREE, true)
    };
    MasterCurves {
        set: set.to_string(),
        effective_restitution: eps,
        fits: Fits {
            p_spec_normal: fit(&|p| p.p_spec_normal),
            p_spec_tangential: fit(&|p| p.p_spec_tangential),
            p_spec_tangential_with_sliding: fit(&|p| p.p_spec_tangential_with_sliding),
            f_spec: fit(&|p| p.f_spec),
            ratio_t_n: fit(&|p| p.ratio_t_n),
        },
        points,
        unsettled,
    }
}

/// Builds the master curves of a collected sweep. Cases whose window never became stationary
/// are left out of the means and fits (listed apart, drawn as crosses) unless
/// `include_unsettled`.
pub fn build(c: &Collected, include_unsettled: bool) -> Master {
    let mut sets: BTreeMap<String, Vec<&Results>> = BTreeMap::new();
    for r in &c.cases {
        sets.entry(r.coefficient_set.clone()).or_default().push(r);
    }
    let mut out = Vec::new();
    let mut pooled = Vec::new();
    for (name, rs) in &sets {
        let eps = rs[0].master.effective_restitution;
        let cases: Vec<(&Results, f64)> = rs.iter().map(|r| (*r, 1.0)).collect();
        out.push(curves(name, eps, &cases, include_unsettled));
        for r in rs {
            pooled.push((*r, (1.0 - r.master.effective_restitution).max(0.0).sqrt()));
        }
    }
    Master {
        note: "P_spec = f_coll E / (rho omega^3 A^2 d^3 n_ball), f_spec = f_coll / (omega n_ball), omega in Hz (rev/s) as the paper states; universal curves × (1 − ε)^½ with ε = e − 3/2 μ exp(−3μ)".into(),
        sets: out,
        universal: curves("universal", f64::NAN, &pooled, include_unsettled),
        include_unsettled,
    }
}

/// The value of quantity `file` (as the plots name them) of an unsettled case.
fn unsettled_value(file: &str, u: &UnsettledCase) -> f64 {
    match file {
        "p_spec_normal" => u.p_spec_normal,
        "p_spec_tangential" => u.p_spec_tangential,
        "p_spec_tangential_sliding" => u.p_spec_tangential_with_sliding,
        "f_spec" => u.f_spec,
        _ => u.ratio_t_n,
    }
}

/// master.md's paragraph on the cases of `c` that are not stationary.
fn unsettled_md(c: &MasterCurves) -> String {
    if c.unsettled.is_empty() {
        return String::new();
    }
    let included = c.unsettled.iter().any(|u| u.included);
    let mut md = if included {
        format!("\n**Not stationary, kept in the means and fits (`--include-unsettled`)**: {} case(s), crosses in the plots:\n\n", c.unsettled.len())
    } else {
        format!(
            "\n**Not stationary, left out of the means and fits** (crosses in the plots; `millstone master --include-unsettled` keeps them): {} case(s):\n\n",
            c.unsettled.len()
        )
    };
    for u in &c.unsettled {
        md += &format!("- {} (f_r {:.2}): P_spec,n {:.4e}, f_spec {:.4e}: {}\n", u.case, u.fill_ratio, u.p_spec_normal, u.f_spec, u.note);
    }
    md
}

/// Reads the master curves written by [`write`].
pub fn load(dir: &Path) -> Result<Master, LabError> {
    let p = dir.join("master.json");
    let text = std::fs::read_to_string(&p).map_err(io(&p))?;
    serde_json::from_str(&text).map_err(|e| LabError::Invalid {
        file: p.clone(),
        key: "master".into(),
        value: e.to_string(),
        expected: "master.json written by `millstone master`".into(),
    })
}

/// master.json, master.md, one CSV per curve set, and the plots of Figs. 11, 12 and 14.
pub fn write(out: &Path, m: &Master) -> Result<(), LabError> {
    std::fs::create_dir_all(out).map_err(io(out))?;
    let json = serde_json::to_string_pretty(m).map_err(|e| LabError::Other(e.to_string()))?;
    write_atomic(&out.join("master.json"), json.as_bytes())?;
    let mut md = format!("# Master curves\n\n{}\n\n", m.note);
    for c in m.sets.iter().chain(std::iter::once(&m.universal)) {
        if c.effective_restitution.is_finite() {
            md += &format!("## {} (ε = {:.4})\n\n", c.set, c.effective_restitution);
        } else {
            md += &format!("## {} (every set, each value × (1 − ε)^½ with its own ε)\n\n", c.set);
        }
        md += "Each value: mean over the configurations; s: their standard deviation; ±: half-width of the 95 % interval of the mean \
               from the cases' own intervals.\n\n";
        md += "| f_r | configs | P_spec,n | s | ± | P_spec,t (Eq. 18) | s | ± | P_spec,t + sliding | s | ± | f_spec | s | ± | P_t/P_n | s | ± |\n";
        md += "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
        let mut csv = String::from("fill_ratio,configurations,p_spec_n,p_spec_n_std,p_spec_n_hw95,p_spec_t,p_spec_t_std,p_spec_t_hw95,p_spec_t_sliding,p_spec_t_sliding_std,p_spec_t_sliding_hw95,f_spec,f_spec_std,f_spec_hw95,ratio_t_n,ratio_t_n_std,ratio_t_n_hw95\n");
        for p in &c.points {
            let s = [p.p_spec_normal, p.p_spec_tangential, p.p_spec_tangential_with_sliding, p.f_spec, p.ratio_t_n];
            let configs = if p.unsettled > 0 { format!("{} ({} not stationary)", p.configurations, p.unsettled) } else { p.configurations.to_string() };
            md += &format!("| {:.2} | {configs} |", p.fill_ratio);
            csv += &format!("{},{}", p.fill_ratio, p.configurations);
            let cell = |x: f64, f: &dyn Fn(f64) -> String| if x.is_finite() { f(x) } else { "–".into() };
            for v in s {
                md += &format!(" {} | {} | {} |", cell(v.mean, &|x| format!("{x:.4e}")), cell(v.std, &|x| format!("{x:.2e}")), cell(v.half_width, &|x| format!("{x:.2e}")));
                csv += &format!(",{:.6e},{:.6e},{:.6e}", v.mean, v.std, v.half_width);
            }
            md += "\n";
            csv += "\n";
        }
        md += "\nFits (ln y = Σ c_k f_r^k):\n\n";
        for (name, f) in [
            ("P_spec,n", &c.fits.p_spec_normal),
            ("P_spec,t", &c.fits.p_spec_tangential),
            ("P_spec,t + sliding", &c.fits.p_spec_tangential_with_sliding),
            ("f_spec", &c.fits.f_spec),
            ("P_t/P_n", &c.fits.ratio_t_n),
        ] {
            if let Some(f) = f {
                md += &format!("- {name}: {}\n", f.describe());
            }
        }
        md += &unsettled_md(c);
        md += "\n";
        write_atomic(&out.join(format!("master_{}.csv", c.set)), csv.as_bytes())?;
    }
    write_atomic(&out.join("master.md"), md.as_bytes())?;
    // Plots: one per quantity, one curve (with error bars) and its fit per set.
    let quantities: [(&str, &str, fn(&MasterPoint) -> Stat, fn(&Fits) -> &Option<PolyFit>); 5] = [
        ("p_spec_normal", "P_spec,n (Eq. 28)", |p| p.p_spec_normal, |f| &f.p_spec_normal),
        ("p_spec_tangential", "P_spec,t (Eq. 28, Eq. 18)", |p| p.p_spec_tangential, |f| &f.p_spec_tangential),
        ("p_spec_tangential_sliding", "P_spec,t with sliding work", |p| p.p_spec_tangential_with_sliding, |f| &f.p_spec_tangential_with_sliding),
        ("f_spec", "f_spec (Eq. 29)", |p| p.f_spec, |f| &f.f_spec),
        ("ratio_t_n", "P_spec,t / P_spec,n", |p| p.ratio_t_n, |f| &f.ratio_t_n),
    ];
    for (group, list) in [("sets", m.sets.iter().collect::<Vec<_>>()), ("universal", vec![&m.universal])] {
        for (file, label, get, fit) in quantities.iter() {
            let mut curves = Vec::new();
            for (k, c) in list.iter().enumerate() {
                curves.push(Curve::data(
                    c.set.clone(),
                    c.points.iter().map(|p| (p.fill_ratio, get(p).mean)).collect(),
                    // Error bars: the 95 % interval of each point where the cases have one,
                    // else the spread of the configurations.
                    c.points.iter().map(|p| if get(p).half_width.is_finite() { get(p).half_width } else { get(p).std }).collect(),
                ).colored(k));
                if !c.unsettled.is_empty() {
                    let what = if m.include_unsettled { "not stationary, in the fit" } else { "not stationary, left out" };
                    curves.push(Curve::crosses(
                        format!("{} {what}", c.set),
                        c.unsettled.iter().map(|u| (u.fill_ratio, unsettled_value(file, u))).collect(),
                        vec![0.0; c.unsettled.len()],
                    ).colored(k));
                }
                if let Some(f) = fit(&c.fits) {
                    // Dense enough that the exponential of the polynomial draws as a smooth line.
                    let n = 240;
                    let what = if f.is_interpolation() {
                        format!("{} interpolation ({} points, {} coefficients)", c.set, f.points, f.coefficients.len())
                    } else {
                        format!("{} fit ({} dof)", c.set, f.degrees_of_freedom)
                    };
                    curves.push(Curve::line(
                        what,
                        (0..=n).map(|k| {
                            let x = f.x_min + (f.x_max - f.x_min) * k as f64 / n as f64;
                            (x, f.eval(x))
                        }).collect(),
                    ).colored(k));
                }
            }
            let y_label = format!("{label} [dimensionless]");
            let title = if group == "sets" { format!("{label}: master curve of each coefficient set (Figs. 11-12)") } else { format!("{label}: universal curve (Fig. 14)") };
            XyPlot { title: &title, x_label: "fill ratio f_r [dimensionless]", y_label: &y_label, log_x: false, log_y: true, curves }
                .write(&out.join("plots").join(format!("{group}_{file}")))?;
        }
    }
    Ok(())
}
