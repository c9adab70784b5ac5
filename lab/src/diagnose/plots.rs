//! Plots of a diagnosis (PNG and SVG): per run the measured height against the baseline and
//! the extended model, on the plate also the horizontal coordinates x and y (an oblique run's
//! discrepancy is in x), the residuals of both, frames the data checks dropped (outliers) in
//! their own colour, and a rig summary — restitution against impact
//! speed for drops, turning-point height against swing number for the wall release.

use super::error::DiagnoseError;
use super::experiment::Rig;
use super::model::ModelSpec;
use super::report::Report;
use super::signatures;
use super::fit::Context;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// The lab's plot font (one registration for the whole process).
fn ensure_font() -> Result<(), DiagnoseError> {
    crate::plots::ensure_font().map_err(|e| DiagnoseError::Other(e.to_string()))
}

/// A series of a chart: dots (measured) or a line (simulated).
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// Dot radius in pixels; 0 draws a line.
    pub dots: i32,
    pub color: RGBColor,
    /// Symmetric error bars of the dots (same length as points), if any.
    pub errors: Option<Vec<f64>>,
}

/// Okabe & Ito's colour-blind-safe palette, as the lab's plots (`crate::plots`): the measured
/// data near-black, the baseline vermillion, the extended model blue, dropped frames reddish
/// purple.
const MEASURED: RGBColor = RGBColor(40, 40, 40);
const BASELINE: RGBColor = RGBColor(213, 94, 0);
const EXTENDED: RGBColor = RGBColor(0, 114, 178);
const DROPPED: RGBColor = RGBColor(204, 121, 167);

/// Writes `<base>.png` and `<base>.svg`.
pub fn chart(base: &Path, title: &str, x_label: &str, y_label: &str, series: &[Series]) -> Result<(), DiagnoseError> {
    ensure_font()?;
    if let Some(d) = base.parent() {
        std::fs::create_dir_all(d).map_err(super::error::io(d))?;
    }
    let png = base.with_extension("png");
    let svg = base.with_extension("svg");
    let err = |p: &Path, m: String| DiagnoseError::Other(format!("{}: plotting failed: {m}", p.display()));
    // The PNG at the lab's scale (1800 px wide and more: 300 dpi at a column and a half).
    let k = crate::plots::PNG_SCALE;
    crate::plots::write_png(&png, (1000 * k, 600 * k), |a| draw(a, title, x_label, y_label, series, k)).map_err(|m| err(&png, m))?;
    crate::plots::write_svg(&svg, (1000, 600), |a| draw(a, title, x_label, y_label, series, 1)).map_err(|m| err(&svg, m))?;
    Ok(())
}

/// Draws the chart at `k` pixels per SVG unit (text, margins, marks and lines scaled by `k`).
fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, title: &str, xl: &str, yl: &str, series: &[Series], k: u32) -> Result<(), String> {
    let font = |size: u32| ("sans-serif", f64::from(size * k));
    let ki = k as i32;
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for (k, &(x, y)) in s.points.iter().enumerate() {
            if x.is_finite() && y.is_finite() {
                let err = s.errors.as_ref().map_or(0.0, |e| e[k]);
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y - err);
                y1 = y1.max(y + err);
            }
        }
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y1 = y0 + 1.0;
    }
    // Room on both axes, so that no dot is cut by the frame.
    let (px, py) = (0.02 * (x1 - x0), 0.05 * (y1 - y0));
    let ranges = ((x0 - px, x1 + px), (y0 - py, y1 + py));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, font(20))
        .margin(15 * k)
        .x_label_area_size(45 * k)
        .y_label_area_size(80 * k)
        .build_cartesian_2d(ranges.0.0..ranges.0.1, ranges.1.0..ranges.1.1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(xl)
        .y_desc(yl)
        .label_style(font(14))
        .axis_desc_style(font(15))
        .axis_style(BLACK.stroke_width(k))
        .bold_line_style(RGBColor(225, 225, 225).stroke_width(k))
        .light_line_style(RGBColor(242, 242, 242).stroke_width(k))
        .x_label_formatter(&crate::plots::axis_ticks(ranges.0.0, ranges.0.1, false))
        .y_label_formatter(&crate::plots::axis_ticks(ranges.1.0, ranges.1.1, false))
        .draw()
        .map_err(e)?;
    // Measured dots first, then the simulated lines over them: a dense measured series would
    // otherwise hide the model that follows it.
    let order = series.iter().filter(|s| s.dots > 0).chain(series.iter().filter(|s| s.dots == 0));
    for s in order {
        let c = s.color;
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
        if s.dots > 0 {
            let r = s.dots * ki;
            let cap = 4 * ki;
            if let Some(errs) = &s.errors {
                // Error bars with caps.
                for (&(x, y), &err) in s.points.iter().zip(errs) {
                    if err > 0.0 && x.is_finite() && y.is_finite() {
                        let style = c.stroke_width(k);
                        chart.draw_series(std::iter::once(PathElement::new(vec![(x, y - err), (x, y + err)], style))).map_err(e)?;
                        for end in [y - err, y + err] {
                            chart.draw_series(std::iter::once(EmptyElement::at((x, end)) + PathElement::new(vec![(-cap, 0), (cap, 0)], style))).map_err(e)?;
                        }
                    }
                }
            }
            let bars = s.errors.is_some();
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, r, c.filled())))
                .map_err(e)?
                .label(s.name.clone())
                .legend(move |(x, y)| {
                    let (bar, cap) = if bars { (7 * ki, cap) } else { (0, 0) };
                    EmptyElement::at((x + 10 * ki, y))
                        + Circle::new((0, 0), 4 * ki, c.filled())
                        + PathElement::new(vec![(0, -bar), (0, bar)], c.stroke_width(k))
                        + PathElement::new(vec![(-cap, -bar), (cap, -bar)], c.stroke_width(k))
                        + PathElement::new(vec![(-cap, bar), (cap, bar)], c.stroke_width(k))
                });
        } else {
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2 * k)))
                .map_err(e)?
                .label(s.name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20 * ki, y)], c.stroke_width(2 * k)));
        }
    }
    let corner = crate::plots::emptiest_corner(series.iter().flat_map(|s| s.points.iter().copied()), ranges, (false, false));
    chart
        .configure_series_labels()
        .position(corner)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.stroke_width(k))
        .legend_area_size(25 * k)
        .margin(10 * k)
        .label_font(font(14))
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

fn dot(p: [f64; 3], u: [f64; 3]) -> f64 {
    p[0] * u[0] + p[1] * u[1] + p[2] * u[2]
}

/// Every plot of a diagnosis into `dir`.
pub(crate) fn write_all(dir: &Path, ctx: &Context, report: &Report, base: &ModelSpec, ext: &ModelSpec) -> Result<(), DiagnoseError> {
    let exp = ctx.exp;
    let up = exp.up().to_array();
    let sigma = report.noise.sigma_m;
    let mut summary_m: Vec<(f64, f64)> = vec![];
    // Half-widths of the measured summary points' 95 % intervals: 1.96 σ, with σ the bounce's
    // restitution σ, or the tracking noise σ for a turning-point height.
    let mut summary_m_err: Vec<f64> = vec![];
    let mut summary_b: Vec<(f64, f64)> = vec![];
    let mut summary_e: Vec<(f64, f64)> = vec![];
    let ext_name = format!("extended ({})", report.extended.cause);
    for (k, run) in ctx.meas.runs.iter().enumerate() {
        let sim = |m: &ModelSpec| super::rig::simulate(exp, m, k, &run.t, ctx.settings, Some(1e-3), ctx.exp_file);
        let (b, x) = (sim(base)?, sim(ext)?);
        let height = |p: &[f64; 3]| 1e3 * dot(*p, up);
        let held = if ctx.heldout_runs.contains(&k) { ", held out" } else { ", fitted" };
        chart(
            &dir.join(format!("run{}_height", run.id)),
            &format!("run {}{held}: height of the ball centre", run.id),
            "t [s]",
            if exp.rig == Rig::Plate { "z [mm]" } else { "height along −g [mm]" },
            &[
                Series { name: "baseline".into(), points: b.dense_t.iter().zip(&b.dense).map(|(t, p)| (*t, height(p))).collect(), dots: 0, color: BASELINE, errors: None },
                Series { name: ext_name.clone(), points: x.dense_t.iter().zip(&x.dense).map(|(t, p)| (*t, height(p))).collect(), dots: 0, color: EXTENDED, errors: None },
                Series { name: "measured".into(), points: run.t.iter().zip(&run.pos).map(|(t, p)| (*t, height(p))).collect(), dots: 2, color: MEASURED, errors: None },
            ],
        )?;
        // Frames the data checks set aside, where they were measured.
        let dropped: Vec<(f64, [f64; 3])> =
            report.data_issues.iter().filter(|d| d.run == run.id && d.kind == "outliers").flat_map(|d| d.points.iter().copied()).collect();
        if !dropped.is_empty() {
            chart(
                &dir.join(format!("run{}_outliers", run.id)),
                &format!("run {}: height, with the {} outlier frame(s) dropped by the data checks", run.id, dropped.len()),
                "t [s]",
                "height [mm]",
                &[
                    Series { name: "measured (kept)".into(), points: run.t.iter().zip(&run.pos).map(|(t, p)| (*t, height(p))).collect(), dots: 1, color: MEASURED, errors: None },
                    Series { name: "outliers (dropped)".into(), points: dropped.iter().map(|(t, p)| (*t, height(p))).collect(), dots: 4, color: DROPPED, errors: None },
                ],
            )?;
        }
        if exp.rig == Rig::Plate {
            // What moves on the plate besides the height: the horizontal coordinates.
            for (axis, name) in [(0usize, "x"), (1, "y")] {
                let coord = |p: &[f64; 3]| 1e3 * p[axis];
                chart(
                    &dir.join(format!("run{}_{name}", run.id)),
                    &format!("run {}{held}: {name} of the ball centre", run.id),
                    "t [s]",
                    &format!("{name} [mm]"),
                    &[
                        Series { name: "baseline".into(), points: b.dense_t.iter().zip(&b.dense).map(|(t, p)| (*t, coord(p))).collect(), dots: 0, color: BASELINE, errors: None },
                        Series { name: ext_name.clone(), points: x.dense_t.iter().zip(&x.dense).map(|(t, p)| (*t, coord(p))).collect(), dots: 0, color: EXTENDED, errors: None },
                        Series { name: "measured".into(), points: run.t.iter().zip(&run.pos).map(|(t, p)| (*t, coord(p))).collect(), dots: 2, color: MEASURED, errors: None },
                    ],
                )?;
            }
        }
        let res = |s: &[[f64; 3]]| -> Vec<(f64, f64)> {
            run.t.iter().zip(&run.pos).zip(s).map(|((t, m), s)| (*t, 1e3 * ((0..3).map(|a| (m[a] - s[a]).powi(2)).sum::<f64>()).sqrt())).collect()
        };
        chart(
            &dir.join(format!("run{}_residual", run.id)),
            &format!("run {}{held}: distance measured − simulated (noise alone ≈ {:.2} mm)", run.id, 1e3 * 3f64.sqrt() * sigma),
            "t [s]",
            "|residual| [mm]",
            &[
                Series { name: "baseline".into(), points: res(&b.at_frames), dots: 2, color: BASELINE, errors: None },
                Series { name: ext_name.clone(), points: res(&x.at_frames), dots: 2, color: EXTENDED, errors: None },
            ],
        )?;
        match exp.rig {
            Rig::Plate => {
                let z = |v: &[[f64; 3]]| v.iter().map(|p| p[2]).collect::<Vec<f64>>();
                for (k, (dst, t, zz)) in [
                    (&mut summary_m, &run.t, z(&run.pos)),
                    (&mut summary_b, &b.dense_t, z(&b.dense)),
                    (&mut summary_e, &x.dense_t, z(&x.dense)),
                ]
                .into_iter()
                .enumerate()
                {
                    let a = signatures::bounces(t, &zz, exp.radius(), sigma);
                    // Bounces too small to measure well through the noise are left out.
                    let kept = a.bounces.iter().filter(|b| b.restitution_sigma <= 0.05);
                    if k == 0 {
                        summary_m_err.extend(kept.clone().map(|b| 1.96 * b.restitution_sigma));
                    }
                    dst.extend(kept.map(|b| (b.impact_speed_m_s, b.restitution)));
                }
            }
            Rig::Jar => {
                for (k, (dst, t, p)) in [(&mut summary_m, &run.t, &run.pos), (&mut summary_b, &b.dense_t, &b.dense), (&mut summary_e, &x.dense_t, &x.dense)]
                    .into_iter()
                    .enumerate()
                {
                    let a = signatures::swings(t, p, up, sigma);
                    if k == 0 {
                        summary_m_err.extend(a.amplitudes.iter().map(|_| 1.96e3 * sigma));
                    }
                    dst.extend(a.amplitudes.iter().enumerate().map(|(i, h)| (i as f64 + 1.0, 1e3 * h)));
                }
            }
        }
    }
    let (title, xl, yl) = match exp.rig {
        Rig::Plate => ("restitution of each bounce (σ ≤ 0.05) against its impact speed", "impact speed [m/s]", "restitution [dimensionless]"),
        Rig::Jar => ("turning-point height of each swing", "swing number [dimensionless]", "height above the lowest point [mm]"),
    };
    chart(
        &dir.join("summary"),
        title,
        xl,
        yl,
        &[
            Series { name: "baseline".into(), points: summary_b, dots: 5, color: BASELINE, errors: None },
            Series { name: ext_name, points: summary_e, dots: 5, color: EXTENDED, errors: None },
            Series { name: "measured, 95 % interval".into(), points: summary_m, dots: 3, color: MEASURED, errors: Some(summary_m_err) },
        ],
    )?;
    Ok(())
}
