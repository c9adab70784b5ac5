//! Plots as PNG and SVG: energy distributions (Fig. 5), maps of occupancy and granular
//! temperature (Figs. 9–10), time series, and x–y curves for the master curves.

use crate::error::LabError;
use crate::results::Results;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Fonts tried, in order, for plot text (Debian's fonts-dejavu-core; `.ci/run` installs it).
const FONT_PATHS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

pub(crate) fn ensure_font() -> Result<(), LabError> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let path = std::env::var("MILLSTONE_FONT").ok().map(PathBuf::from).into_iter().chain(FONT_PATHS.iter().map(PathBuf::from));
        for p in path {
            if let Ok(bytes) = std::fs::read(&p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                    .map_err(|_| format!("{}: not a usable TrueType font", p.display()));
            }
        }
        Err(format!(
            "no font for plot text: install Debian's fonts-dejavu-core or set MILLSTONE_FONT to a .ttf file (tried {})",
            FONT_PATHS.join(", ")
        ))
    })
    .clone()
    .map_err(LabError::Other)
}

/// A PNG is drawn at this many pixels per SVG unit: 900-unit-wide figures are 1800 px wide,
/// 300 dpi at 6 inches (a journal's column and a half).
pub(crate) const PNG_SCALE: u32 = 2;

/// Okabe & Ito's colour-blind-safe palette (*Color Universal Design*, 2008) without its yellow,
/// which is unreadable as a line on white: blue, vermillion, bluish green, reddish purple, sky
/// blue, orange, black.
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
    RGBColor(0, 0, 0),
];

/// The colour of palette entry `k` (repeating after seven).
pub(crate) fn pick(k: usize) -> RGBAColor {
    PALETTE[k % PALETTE.len()].to_rgba()
}

/// A font size of `base` SVG units at scale `s`.
fn font(base: u32, s: u32) -> (&'static str, f64) {
    ("sans-serif", f64::from(base * s))
}

fn plot_err(path: &Path) -> impl Fn(String) -> LabError + '_ {
    move |m| LabError::Other(format!("{}: plotting failed: {m}", path.display()))
}

/// Draws into an RGB buffer of `size` pixels and writes it to `path` as an 8-bit RGB PNG (the
/// `png` crate directly: plotters' own encoder pulls in the whole `image` crate, with JPEG and
/// BMP codecs millstone never uses, for a fifth of a fresh build's critical path).
pub(crate) fn write_png(
    path: &Path,
    (w, h): (u32, u32),
    draw: impl FnOnce(DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<(), String> {
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    draw(BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area())?;
    let mut bytes = Vec::new();
    let mut enc = png::Encoder::new(&mut bytes, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(&rgb).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    crate::fsutil::write_atomic(path, &bytes).map_err(|e| e.to_string())
}

/// Draws an SVG of `size` pixels in memory and writes it to `path` atomically.
pub(crate) fn write_svg(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<(), String> {
    let mut text = String::new();
    draw(SVGBackend::with_string(&mut text, size).into_drawing_area())?;
    crate::fsutil::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string())
}

/// A tick label in one of the two forms: `plain` (trailing zeros trimmed, "0.005", "12.5")
/// or scientific ("5.0e-3"). Rounding noise of a zero tick prints as "0".
fn tick_as(v: f64, plain: bool) -> String {
    if v == 0.0 || (plain && v.abs() < 1e-9) {
        "0".into()
    } else if plain {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" { "0".into() } else { s.to_string() }
    } else {
        format!("{v:.1e}")
    }
}

/// The tick labeller of one axis over `lo..hi`: every label of the axis in the same form, so
/// that 0.005 and 0.01 are not printed as "5.0e-3" and "0.01" side by side. A linear axis is
/// plain when its largest magnitude is between 0.01 and 10⁵; a log axis when both ends are. A
/// log axis labels only 1, 2 and 5 × 10^k (only 10^k over four decades or more): plotters puts a
/// tick at every multiple, whose labels would run into each other.
pub(crate) fn axis_ticks(lo: f64, hi: f64, log: bool) -> impl Fn(&f64) -> String {
    let plain = if log {
        let r = 1e-2..1e5;
        r.contains(&lo.abs()) && r.contains(&hi.abs())
    } else {
        (1e-2..1e5).contains(&lo.abs().max(hi.abs()))
    };
    let mantissas: &'static [f64] = if !log { &[] } else if hi / lo >= 1e4 { &[1.0] } else { &[1.0, 2.0, 5.0] };
    move |v: &f64| {
        if log && *v > 0.0 {
            let m = *v / 10f64.powf(v.log10().floor());
            let m = if m > 9.999 { m / 10.0 } else { m };
            if !mantissas.iter().any(|k| (m - k).abs() < 1e-3 * k) {
                return String::new();
            }
        }
        tick_as(*v, plain)
    }
}

/// The lower end of an error bar y − e on a log axis: where it would reach zero or below, a
/// thousandth of y (the bar is drawn to there and the axis includes it).
fn error_low(y: f64, e: f64) -> f64 {
    (y - e).max(y * 1e-3)
}

/// The corner of a plot over `((x0, x1), (y0, y1))` (the outer 40 % of each axis) with the
/// fewest of `points`: where the legend hides the least data.
pub(crate) fn emptiest_corner(
    points: impl Iterator<Item = (f64, f64)>,
    ranges: ((f64, f64), (f64, f64)),
    logs: (bool, bool),
) -> SeriesLabelPosition {
    emptiest_corner_weighted(points.map(|(x, y)| (x, y, 1)), ranges, logs).0
}

/// [`emptiest_corner`] with a weight per point: the corner of least total weight, and that
/// weight.
fn emptiest_corner_weighted(
    points: impl Iterator<Item = (f64, f64, usize)>,
    ((x0, x1), (y0, y1)): ((f64, f64), (f64, f64)),
    (log_x, log_y): (bool, bool),
) -> (SeriesLabelPosition, usize) {
    let frac = |v: f64, a: f64, b: f64, log: bool| if log { (v.ln() - a.ln()) / (b.ln() - a.ln()) } else { (v - a) / (b - a) };
    let mut counts = [0usize; 4]; // upper left, upper right, lower left, lower right
    for (x, y, weight) in points {
        let (u, v) = (frac(x, x0, x1, log_x), frac(y, y0, y1, log_y));
        let (left, right, top, bottom) = (u < 0.4, u > 0.6, v > 0.6, v < 0.4);
        for (k, hit) in [left && top, right && top, left && bottom, right && bottom].into_iter().enumerate() {
            if hit {
                counts[k] += weight;
            }
        }
    }
    let best = (0..4).min_by_key(|&k| counts[k]).unwrap_or(1);
    let corner = [SeriesLabelPosition::UpperLeft, SeriesLabelPosition::UpperRight, SeriesLabelPosition::LowerLeft, SeriesLabelPosition::LowerRight][best].clone();
    (corner, counts[best])
}

/// One curve of an x–y plot.
pub struct Curve {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// Symmetric error bars (same length as points), if any: then the curve is data, drawn as
    /// points with error bars and no line.
    pub errors: Option<Vec<f64>>,
    /// A marker on each point of the line (only if it has at most [`MARKERS_UP_TO`] points):
    /// for values that are each a measurement (one per revolution), not for dense series,
    /// means, intervals or fits.
    pub markers: bool,
    /// Palette index of its colour (default: its place in the plot), so that a curve's mean
    /// or fit can share its colour.
    pub color: Option<usize>,
    /// Data drawn as crosses instead of filled points (values that are not what the filled
    /// points are: cases that never became stationary).
    pub crosses: bool,
    /// The points are the outline of a shaded band (an interval), drawn filled and translucent.
    pub band: bool,
}

impl Curve {
    /// A line without markers (a dense series, a mean, a fit). An empty name: no legend entry.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Curve {
        Curve { name: name.into(), points, errors: None, markers: false, color: None, crosses: false, band: false }
    }

    /// Data: points with symmetric error bars.
    pub fn data(name: impl Into<String>, points: Vec<(f64, f64)>, errors: Vec<f64>) -> Curve {
        Curve { name: name.into(), points, errors: Some(errors), markers: false, color: None, crosses: false, band: false }
    }

    /// Data drawn as crosses, with its error bars.
    pub fn crosses(name: impl Into<String>, points: Vec<(f64, f64)>, errors: Vec<f64>) -> Curve {
        Curve { crosses: true, ..Curve::data(name, points, errors) }
    }

    /// A shaded band between `lower` and `upper` over the same x (an interval).
    pub fn band(name: impl Into<String>, lower: &[(f64, f64)], upper: &[(f64, f64)]) -> Curve {
        let outline = upper.iter().chain(lower.iter().rev()).copied().collect();
        Curve { band: true, ..Curve::line(name, outline) }
    }

    /// The same curve in the colour of palette entry `k`.
    pub fn colored(self, k: usize) -> Curve {
        Curve { color: Some(k), ..self }
    }
}

/// Curves with at most this many points get a marker per point (where they ask for markers).
pub const MARKERS_UP_TO: usize = 40;

/// An x–y plot, written as `<base>.png` and `<base>.svg`.
pub struct XyPlot<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub log_x: bool,
    pub log_y: bool,
    pub curves: Vec<Curve>,
}

impl XyPlot<'_> {
    pub fn write(&self, base: &Path) -> Result<(), LabError> {
        ensure_font()?;
        if let Some(dir) = base.parent() {
            std::fs::create_dir_all(dir).map_err(crate::error::io(dir))?;
        }
        let png = base.with_extension("png");
        let svg = base.with_extension("svg");
        write_png(&png, (900 * PNG_SCALE, 600 * PNG_SCALE), |a| self.draw(a, PNG_SCALE)).map_err(plot_err(&png))?;
        write_svg(&svg, (900, 600), |a| self.draw(a, 1)).map_err(plot_err(&svg))?;
        Ok(())
    }

    /// Several plots stacked in one figure (`<base>.png`, `<base>.svg`), sharing its width;
    /// `heights` are the panels' pixel heights (the figure is 900 wide).
    pub fn write_stacked(base: &Path, panels: &[XyPlot<'_>], heights: &[u32]) -> Result<(), LabError> {
        ensure_font()?;
        let png = base.with_extension("png");
        let svg = base.with_extension("svg");
        let size = (900, heights.iter().sum::<u32>());
        fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, panels: &[XyPlot<'_>], heights: &[u32], s: u32) -> Result<(), String> {
            let mut rest = root.clone();
            for (p, &h) in panels.iter().zip(heights) {
                let (top, bottom) = rest.split_vertically(h * s);
                p.draw_into(&top, s)?;
                rest = bottom;
            }
            root.present().map_err(|e| e.to_string())
        }
        write_png(&png, (size.0 * PNG_SCALE, size.1 * PNG_SCALE), |a| draw(a, panels, heights, PNG_SCALE)).map_err(plot_err(&png))?;
        write_svg(&svg, size, |a| draw(a, panels, heights, 1)).map_err(plot_err(&svg))?;
        Ok(())
    }

    /// The axes' ranges with room around the data; `log_y` as the y axis will be drawn. A log
    /// axis starts at a power of ten (plotters draws no grid below the first one in range).
    fn range(&self, log_y: bool) -> ((f64, f64), (f64, f64)) {
        let (xs, ys) = self.extents(log_y);
        let pad = |(a, b): (f64, f64), log: bool| {
            if log {
                // Just below the power of ten: plotters finds its first grid line by rounding
                // log10 of the lower end up, which 10^-1 (−0.999…) would skip.
                (10f64.powf((a / 1.5).log10().floor()) * (1.0 - 1e-9), b * 1.5)
            } else if a == b {
                (a - 1.0, b + 1.0)
            } else {
                let d = 0.05 * (b - a);
                (a - d, b + d)
            }
        };
        (pad(xs, self.log_x), pad(ys, log_y))
    }

    /// The smallest and largest x and y of the curves, error bars included.
    fn extents(&self, log_y: bool) -> ((f64, f64), (f64, f64)) {
        let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
        let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
        for c in &self.curves {
            for (k, &(x, y)) in c.points.iter().enumerate() {
                if !(x.is_finite() && y.is_finite()) || (self.log_x && x <= 0.0) || (self.log_y && y <= 0.0) {
                    continue;
                }
                let e = c.errors.as_ref().map(|e| e[k]).unwrap_or(0.0);
                xs = (xs.0.min(x), xs.1.max(x));
                let lo = if log_y { error_low(y, e) } else { y - e };
                ys = (ys.0.min(lo), ys.1.max(y + e));
            }
        }
        if !xs.0.is_finite() {
            xs = (1.0, 10.0);
            ys = (1.0, 10.0);
        }
        (xs, ys)
    }

    /// Where the legend goes: the corner with the fewest data points (points with error bars,
    /// each weighing as much as a whole line), then the fewest points of lines; and whether
    /// data points lie there.
    fn emptiest_corner(&self, ranges: ((f64, f64), (f64, f64)), log_y: bool) -> (SeriesLabelPosition, bool) {
        const DATA: usize = 10_000;
        let weight = |c: &Curve| if c.errors.is_some() { DATA } else { 1 };
        let (corner, w) = emptiest_corner_weighted(self.curves.iter().flat_map(|c| c.points.iter().map(move |&(x, y)| (x, y, weight(c)))), ranges, (self.log_x, log_y));
        (corner, w >= DATA)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String> {
        self.draw_into(&root, s)?;
        root.present().map_err(|e| e.to_string())
    }

    /// Draws the plot into `root` at `s` pixels per SVG unit (sizes of text, lines and marks).
    fn draw_into<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: u32) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        // A log axis over less than a decade of data has few labelled ticks: draw it linear.
        let (_, (a, b)) = self.extents(self.log_y);
        let log_y = self.log_y && b / a >= 10.0;
        let ((x0, x1), (mut y0, mut y1)) = self.range(log_y);
        // The legend over no data point: where every corner has some, the y axis gets room for
        // the legend on the side of the emptiest one.
        let (corner, data_under) = self.emptiest_corner(((x0, x1), (y0, y1)), log_y);
        if data_under {
            let upper = matches!(corner, SeriesLabelPosition::UpperLeft | SeriesLabelPosition::UpperRight);
            let room = 0.5;
            match (upper, log_y) {
                (true, false) => y1 += room * (y1 - y0),
                (false, false) => y0 -= room * (y1 - y0),
                (true, true) => y1 *= (y1 / y0).powf(room),
                (false, true) => y0 /= (y1 / y0).powf(room),
            }
        }
        let (x_tick, y_tick) = (axis_ticks(x0, x1, self.log_x), axis_ticks(y0, y1, log_y));
        let any_log = self.log_x || log_y;
        let mut b = ChartBuilder::on(root);
        b.caption(self.title, font(22, s)).margin(15 * s).x_label_area_size(45 * s).y_label_area_size(80 * s);
        // Four coordinate combinations; one macro body.
        macro_rules! body {
            ($chart:expr) => {{
                let mut chart = $chart;
                let mut mesh = chart.configure_mesh();
                mesh.x_desc(self.x_label)
                    .y_desc(self.y_label)
                    .x_label_formatter(&x_tick)
                    .y_label_formatter(&y_tick)
                    .label_style(font(14, s))
                    .axis_desc_style(font(15, s))
                    .axis_style(BLACK.stroke_width(s))
                    .bold_line_style(RGBColor(225, 225, 225).stroke_width(s))
                    .light_line_style(RGBColor(242, 242, 242).stroke_width(s));
                if any_log {
                    // plotters' fine grid on a log axis runs past each decade into the next
                    // (a dark band above every power of ten): the main grid alone, asked for
                    // ten lines per decade so that it falls on 1, 2, …, 9 × 10^k.
                    mesh.light_line_style(TRANSPARENT);
                    let per_decade = |a: f64, b: f64| 10 * ((b / a).log10().floor().max(1.0) as usize);
                    if self.log_x {
                        mesh.x_labels(per_decade(x0, x1));
                    }
                    if log_y {
                        mesh.y_labels(per_decade(y0, y1));
                    }
                }
                mesh.draw().map_err(e)?;
                let (line_w, dot, cap) = (2 * s, 4 * s, 4 * s as i32);
                for (k, c) in self.curves.iter().enumerate() {
                    let color = pick(c.color.unwrap_or(k));
                    let pts: Vec<(f64, f64)> =
                        c.points.iter().copied().filter(|&(x, y)| x.is_finite() && y.is_finite() && (!self.log_x || x > 0.0) && (!self.log_y || y > 0.0)).collect();
                    if c.band {
                        let fill = color.mix(0.25);
                        let drawn = chart.draw_series(std::iter::once(Polygon::new(pts.clone(), fill.filled()))).map_err(e)?;
                        if !c.name.is_empty() {
                            let h = 6 * s as i32;
                            drawn.label(c.name.clone()).legend(move |(x, y)| Rectangle::new([(x, y - h), (x + 20 * s as i32, y + h)], fill.filled()));
                        }
                        continue;
                    }
                    if let Some(errs) = &c.errors {
                        // Data: points with error bars, no line; so in the legend too.
                        if c.crosses {
                            chart
                                .draw_series(pts.iter().map(|&p| Cross::new(p, 5 * s, color.stroke_width(line_w))))
                                .map_err(e)?
                                .label(c.name.clone())
                                .legend(move |(x, y)| EmptyElement::at((x + 10 * s as i32, y)) + Cross::new((0, 0), 5 * s, color.stroke_width(line_w)));
                        } else {
                            // The legend's mark has a bar only where the points have bars.
                            let h = if errs.iter().any(|&x| x > 0.0) { 7 * s as i32 } else { 0 };
                            let c_ = if h > 0 { cap } else { 0 };
                            chart
                                .draw_series(pts.iter().map(|&p| Circle::new(p, dot, color.filled())))
                                .map_err(e)?
                                .label(c.name.clone())
                                .legend(move |(x, y)| {
                                    EmptyElement::at((x + 10 * s as i32, y))
                                        + Circle::new((0, 0), dot, color.filled())
                                        + PathElement::new(vec![(0, -h), (0, h)], color.stroke_width(s))
                                        + PathElement::new(vec![(-c_, -h), (c_, -h)], color.stroke_width(s))
                                        + PathElement::new(vec![(-c_, h), (c_, h)], color.stroke_width(s))
                                });
                        }
                        // Error bars with caps.
                        for (&(x, y), &err) in c.points.iter().zip(errs) {
                            if err > 0.0 && x.is_finite() && y.is_finite() && (!self.log_y || y > 0.0) && (!self.log_x || x > 0.0) {
                                let lo = if self.log_y { error_low(y, err) } else { y - err };
                                let style = color.stroke_width(s);
                                chart.draw_series(std::iter::once(PathElement::new(vec![(x, lo), (x, y + err)], style))).map_err(e)?;
                                for end in [lo, y + err] {
                                    chart
                                        .draw_series(std::iter::once(EmptyElement::at((x, end)) + PathElement::new(vec![(-cap, 0), (cap, 0)], style)))
                                        .map_err(e)?;
                                }
                            }
                        }
                        continue;
                    }
                    let drawn = chart.draw_series(LineSeries::new(pts.clone(), color.stroke_width(line_w))).map_err(e)?;
                    if !c.name.is_empty() {
                        drawn.label(c.name.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20 * s as i32, y)], color.stroke_width(line_w)));
                    }
                    // Markers only where points are few enough to be data, not a dense series.
                    if c.markers && pts.len() <= MARKERS_UP_TO {
                        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3 * s, color.filled()))).map_err(e)?;
                    }
                }
                chart
                    .configure_series_labels()
                    .position(corner.clone())
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK.stroke_width(s))
                    .legend_area_size(25 * s)
                    .margin(10 * s)
                    .label_font(font(14, s))
                    .draw()
                    .map_err(e)?;
            }};
        }
        match (self.log_x, log_y) {
            (false, false) => body!(b.build_cartesian_2d(x0..x1, y0..y1).map_err(e)?),
            (true, false) => body!(b.build_cartesian_2d((x0..x1).log_scale(), y0..y1).map_err(e)?),
            (false, true) => body!(b.build_cartesian_2d(x0..x1, (y0..y1).log_scale()).map_err(e)?),
            (true, true) => body!(b.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale()).map_err(e)?),
        }
        Ok(())
    }
}

/// A map of cell values over the jar cross-section, `<base>.png` and `<base>.svg`: the cells
/// at equal x and y scale inside the jar's outline, cells without a value white, a colour bar
/// with its label beside it.
pub struct MapPlot<'a> {
    pub title: &'a str,
    pub half_x: f64,
    pub half_y: f64,
    /// Row-major from y = −half_y; `None` cells (no samples, outside the jar) are left white.
    pub cells: &'a [Vec<Option<f64>>],
    /// What the colour bar measures, with its unit.
    pub unit: &'a str,
    /// The time the map averages, for the caption ("mean over the measured window, 0.80–2.00 s
    /// after driving started"); one line of the caption per line of the text.
    pub window: String,
}

/// The map figure's layout in SVG units: width, title and caption strips, margins, axis label
/// areas and the colour bar's strip.
const MAP_W: u32 = 900;
const MAP_TITLE: u32 = 34;
const MAP_CAPTION: u32 = 24;
const MAP_MARGIN: u32 = 15;
const MAP_X_LABELS: u32 = 45;
const MAP_Y_LABELS: u32 = 60;
const MAP_BAR: u32 = 190;
/// The colour bar's gap to the map, its own width and its tick label area (right of it).
const BAR_GAP: u32 = 24;
const BAR_WIDTH: u32 = 24;
const BAR_TICKS: u32 = 52;

impl MapPlot<'_> {
    /// Width and height of the plotting area [SVG units]: as wide as the figure allows, as
    /// high as equal x and y scale makes it.
    fn plot_size(&self) -> (u32, u32) {
        let w = MAP_W - MAP_BAR - 2 * MAP_MARGIN - MAP_Y_LABELS;
        let h = (w as f64 * self.half_y / self.half_x.max(1e-12)).round() as u32;
        (w, h.max(1))
    }

    fn caption_lines(&self) -> u32 {
        self.window.lines().count().max(1) as u32
    }

    fn size(&self) -> (u32, u32) {
        let (_, h) = self.plot_size();
        (MAP_W, MAP_TITLE + self.caption_lines() * MAP_CAPTION + 2 * MAP_MARGIN + MAP_X_LABELS + h)
    }

    pub fn write(&self, base: &Path) -> Result<(), LabError> {
        ensure_font()?;
        let png = base.with_extension("png");
        let svg = base.with_extension("svg");
        let (w, h) = self.size();
        write_png(&png, (w * PNG_SCALE, h * PNG_SCALE), |a| self.draw(a, PNG_SCALE)).map_err(plot_err(&png))?;
        write_svg(&svg, (w, h), |a| self.draw(a, 1)).map_err(plot_err(&svg))?;
        Ok(())
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String> {
        use plotters::style::text_anchor::{HPos, Pos, VPos};
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let max = self.cells.iter().flatten().flatten().fold(0.0f64, |a, &b| a.max(b));
        let (hx, hy) = (self.half_x * 1e3, self.half_y * 1e3);
        let centred = |size: u32| TextStyle::from(font(size, s).into_font()).pos(Pos::new(HPos::Center, VPos::Center));
        let (title, rest) = root.split_vertically(MAP_TITLE * s);
        let (caption, body) = rest.split_vertically(self.caption_lines() * MAP_CAPTION * s);
        let (tw, th) = title.dim_in_pixel();
        title.draw(&Text::new(self.title, ((tw / 2) as i32, (th / 2) as i32 + 4 * s as i32), centred(20))).map_err(e)?;
        let (map_area, bar_area) = body.split_horizontally((MAP_W - MAP_BAR) * s);
        let (mw, _) = map_area.dim_in_pixel();
        let caption_x = (MAP_MARGIN * s + MAP_Y_LABELS * s + (mw - (MAP_MARGIN + MAP_Y_LABELS) * s) / 2) as i32;
        for (k, line) in self.window.lines().enumerate() {
            let y = ((2 * k as u32 + 1) * MAP_CAPTION * s / 2) as i32;
            caption.draw(&Text::new(line, (caption_x, y), centred(14))).map_err(e)?;
        }
        let mut chart = ChartBuilder::on(&map_area)
            .margin(MAP_MARGIN * s)
            .x_label_area_size(MAP_X_LABELS * s)
            .y_label_area_size(MAP_Y_LABELS * s)
            .build_cartesian_2d(-hx..hx, -hy..hy)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("x [mm]")
            .y_desc("y [mm]")
            .label_style(font(14, s))
            .axis_desc_style(font(15, s))
            .axis_style(BLACK.stroke_width(s))
            .disable_mesh()
            .draw()
            .map_err(e)?;
        let ny = self.cells.len();
        let nx = self.cells.first().map(|r| r.len()).unwrap_or(0);
        let (dx, dy) = (2.0 * hx / nx.max(1) as f64, 2.0 * hy / ny.max(1) as f64);
        let color = |v: f64| if max > 0.0 { ViridisRGB.get_color_normalized(v, 0.0, max).to_rgba() } else { ViridisRGB.get_color(0.0).to_rgba() };
        chart
            .draw_series(self.cells.iter().enumerate().flat_map(|(r, row)| {
                row.iter().enumerate().filter_map(move |(c, v)| {
                    let x = -hx + c as f64 * dx;
                    let y = -hy + r as f64 * dy;
                    v.map(|v| Rectangle::new([(x, y), (x + dx, y + dy)], color(v).filled()))
                })
            }))
            .map_err(e)?;
        // The jar's outline: a stadium of radius half_y with straight walls of half-length
        // half_x − half_y.
        let (a, r) = (hx - hy, hy);
        let arc = |cx: f64, from: f64| (0..=40).map(move |k| {
            let phi = from + std::f64::consts::PI * k as f64 / 40.0;
            (cx + r * phi.cos(), r * phi.sin())
        });
        let outline: Vec<(f64, f64)> = arc(a, -std::f64::consts::FRAC_PI_2).chain(arc(-a, std::f64::consts::FRAC_PI_2)).chain(std::iter::once((a, -r))).collect();
        chart.draw_series(std::iter::once(PathElement::new(outline, BLACK.stroke_width(s)))).map_err(e)?;
        // The colour bar over the plotting area's height, 0 to the largest cell value, its
        // ticks on its right and its label beside them, reading upwards.
        let top = if max > 0.0 { max } else { 1.0 };
        let bar_tick = axis_ticks(0.0, top, false);
        let mut bar = ChartBuilder::on(&bar_area)
            .margin_top(MAP_MARGIN * s)
            .margin_bottom((MAP_MARGIN + MAP_X_LABELS) * s)
            .margin_left(BAR_GAP * s)
            .margin_right((MAP_BAR - BAR_GAP - BAR_WIDTH - BAR_TICKS) * s)
            .right_y_label_area_size(BAR_TICKS * s)
            .build_cartesian_2d(0.0..1.0, 0.0..top)
            .map_err(e)?;
        bar.configure_mesh()
            .disable_x_axis()
            .disable_mesh()
            .label_style(font(14, s))
            .axis_style(BLACK.stroke_width(s))
            .y_labels(6)
            .set_all_tick_mark_size(4 * s)
            .y_label_formatter(&bar_tick)
            .draw()
            .map_err(e)?;
        let steps = 100;
        bar.draw_series((0..steps).map(|k| {
            let (a, b) = (top * k as f64 / steps as f64, top * (k + 1) as f64 / steps as f64);
            Rectangle::new([(0.0, a), (1.0, b)], color(0.5 * (a + b)).filled())
        }))
        .map_err(e)?;
        let (_, plot_h) = self.plot_size();
        let label_x = ((BAR_GAP + BAR_WIDTH + BAR_TICKS + 12) * s) as i32;
        let label_y = ((MAP_MARGIN + plot_h / 2) * s) as i32;
        let label = TextStyle::from(font(14, s).into_font()).transform(FontTransform::Rotate270).pos(Pos::new(HPos::Center, VPos::Center));
        bar_area.draw(&Text::new(self.unit, (label_x, label_y), label)).map_err(e)?;
        root.present().map_err(e)?;
        Ok(())
    }
}

/// The plots of one run, into `<out>/plots/`.
pub fn run_plots(out: &Path, r: &Results) -> Result<(), LabError> {
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir).map_err(crate::error::io(&dir))?;
    // Fig. 5: per-collision energy distributions (probability density per log bin).
    let d = &r.distributions;
    let centres: Vec<f64> = d.edges_j.windows(2).map(|w| (w[0] * w[1]).sqrt()).collect();
    let density = |counts: &[u64]| -> Vec<(f64, f64)> {
        let total: u64 = counts.iter().sum();
        centres.iter().zip(counts).filter(|(_, c)| **c > 0).map(|(&x, &c)| (x, c as f64 / total.max(1) as f64)).collect()
    };
    // Each distribution with its mean over the measured window (Eqs. 20-21) as a vertical line
    // of its colour, named in its legend entry.
    let c = &r.collisions;
    let hists = [
        ("normal, ball-ball", &d.ball_ball_normal, c.ball_ball.mean_normal_j),
        ("tangential, ball-ball", &d.ball_ball_tangential, c.ball_ball.mean_tangential_j),
        ("normal, ball-wall", &d.ball_wall_normal, c.ball_wall.mean_normal_j),
        ("tangential, ball-wall", &d.ball_wall_tangential, c.ball_wall.mean_tangential_j),
    ];
    let mut curves: Vec<Curve> = hists.iter().enumerate().map(|(k, (name, h, mean))| Curve::line(format!("{name} (mean {mean:.2e} J)"), density(h)).colored(k)).collect();
    let top = curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)).fold(0.0f64, f64::max);
    for (k, (_, _, mean)) in hists.iter().enumerate() {
        if *mean > 0.0 {
            curves.push(Curve::line("", vec![(*mean, 0.0), (*mean, top)]).colored(k));
        }
    }
    XyPlot {
        title: "Energy dissipated per collision (Fig. 5); vertical lines: the means",
        x_label: "energy per collision [J]",
        y_label: "fraction of collisions per bin (10 bins per decade) [dimensionless]",
        log_x: true,
        log_y: false,
        curves,
    }
    .write(&dir.join("energy_distributions"))?;
    let m = &r.maps;
    // Cells no ball visited (outside the jar, or empty) are left white.
    let occ: Vec<Vec<Option<f64>>> = m.occupancy.iter().map(|row| row.iter().map(|&v| (v > 0.0).then_some(v)).collect()).collect();
    // Times since driving started, as in the time series.
    let ss = &r.steady_state;
    let window_from = ss.start_s - ss.drive_start_s;
    let (from, to) = (m.from_s, m.to_s);
    let over = if r.seeds.len() > 1 {
        format!("mean over {} seeds, each over its measured window (within {from:.2}–{to:.2} s after driving started)", r.seeds.len())
    } else if (from - window_from).abs() < 1e-6 {
        format!("mean over the measured window, {from:.2}–{to:.2} s after driving started")
    } else if from > window_from {
        format!("mean over the measured window ({window_from:.2}–{to:.2} s after driving started) from its first whole revolution on: {from:.2}–{to:.2} s")
    } else {
        format!("mean over the whole drive, {from:.2}–{to:.2} s after driving started (the run has no copies of the grid for its window)")
    };
    let window = format!("{over}\n{} samples of every ball, projected through the jar's depth; white: no samples", m.samples);
    MapPlot {
        title: "Occupancy (Figs. 9-10)",
        half_x: m.half_x_m,
        half_y: m.half_y_m,
        cells: &occ,
        unit: "fraction of ball samples per cell [dimensionless]",
        window: window.clone(),
    }
    .write(&dir.join("occupancy"))?;
    MapPlot {
        title: "Granular temperature θ (Eq. 26)",
        half_x: m.half_x_m,
        half_y: m.half_y_m,
        cells: &m.granular_temperature,
        unit: "θ [m²/s²]",
        window,
    }
    .write(&dir.join("granular_temperature"))?;
    // Time series from the CSV: the drive only, time from the start of driving.
    let series = out.join("series.csv");
    if let Ok(table) = crate::window::Table::read(&series) {
        let rows = table.drive_rows();
        let col = |name: &str| -> Vec<f64> { table.col(name).map(|c| rows.iter().map(|&i| c[i]).collect()).unwrap_or_default() };
        let t0 = r.steady_state.drive_start_s;
        let t: Vec<f64> = col("t_s").iter().map(|t| t - t0).collect();
        let curve = |name: &str, y: Vec<f64>| Curve::line(name, t.iter().copied().zip(y).collect());
        let mut curves = vec![curve("jar work W_jar", col("jar_work_j"))];
        for (name, key) in [("normal damping", "normal_damping_j"), ("tangential damping", "tangential_damping_j"), ("sliding", "sliding_j"), ("rolling", "rolling_j")] {
            curves.push(curve(name, col(key)));
        }
        // The residual is a thousandth of W_jar or less: on the ledger's axis it would be a
        // line on zero, so it has its own panel below, on the same time axis.
        let w_end = col("jar_work_j").last().copied().unwrap_or(0.0);
        let residual = XyPlot {
            title: &format!("residual W_jar − ΔE − ΣE_diss + E_spring (W_jar at the end: {w_end:.3} J)"),
            x_label: "time since driving started [s]",
            y_label: "residual [J]",
            log_x: false,
            log_y: false,
            curves: vec![curve("residual", col("residual_j"))],
        };
        let ledger = XyPlot {
            title: "Energy ledger, cumulative since driving started",
            x_label: "time since driving started [s]",
            y_label: "energy [J]",
            log_x: false,
            log_y: false,
            curves,
        };
        XyPlot::write_stacked(&dir.join("ledger_series"), &[ledger, residual], &[520, 300])?;
        let pts = revolution_power(&table, t0, r.rpm);
        // Each point is exact (the revolution's work over its time); what a point says about
        // the steady state is in the window's interval (the band), from these same points.
        let n = pts.len();
        let rev = Curve::data("drive power of each revolution (its work over its time)", pts, vec![0.0; n]).colored(0);
        drive_power_plot(&dir, r, rev)?;
    }
    Ok(())
}

/// The drive power of each whole revolution of the drive in `table` (a series.csv): its work
/// over its time [W], at the revolution's middle [s since driving started at `t0`].
fn revolution_power(table: &crate::window::Table, t0: f64, rpm: f64) -> Vec<(f64, f64)> {
    let rows = table.drive_rows();
    let col = |name: &str| -> Vec<f64> { table.col(name).map(|c| rows.iter().map(|&i| c[i]).collect()).unwrap_or_default() };
    let t: Vec<f64> = col("t_s").iter().map(|t| t - t0).collect();
    let rev = ((60.0 / rpm.max(1e-9) / table_step(&t)).round() as usize).max(1);
    let (e, dt) = (col("drive_energy_j"), col("drive_time_s"));
    let mut pts = Vec::new();
    let mut k = rev;
    while k <= e.len().min(dt.len()) {
        let (e0, d0, ta) = if k == rev { (0.0, 0.0, 0.0) } else { (e[k - rev - 1], dt[k - rev - 1], t[k - rev - 1]) };
        if dt[k - 1] > d0 {
            pts.push((0.5 * (t[k - 1] + ta), (e[k - 1] - e0) / (dt[k - 1] - d0)));
        }
        k += rev;
    }
    pts
}

/// `drive_power.png`/`.svg` in `dir`: the per-revolution curve `rev`, the window's mean and
/// its 95 % interval as a band over the window (times since driving started).
fn drive_power_plot(dir: &Path, r: &Results, rev: Curve) -> Result<(), LabError> {
    let ss = &r.steady_state;
    let (a, b) = (ss.start_s - ss.drive_start_s, ss.end_s - ss.drive_start_s);
    let m = r.drive.mean_power_w;
    let mut curves = vec![rev];
    if let Some(h) = crate::window::half_width(r, "drive.mean_power_w") {
        curves.push(Curve::band(format!("95 % interval of the mean (± {h:.2} W)"), &[(a, m - h), (b, m - h)], &[(a, m + h), (b, m + h)]).colored(1));
    }
    curves.push(Curve::line(format!("mean over the window {a:.2}–{b:.2} s"), vec![(a, m), (b, m)]).colored(1));
    XyPlot { title: "Drive power F·v_jar", x_label: "time since driving started [s]", y_label: "power [W]", log_x: false, log_y: false, curves }.write(&dir.join("drive_power"))
}

/// The drive power of pooled seeds, into `<out>/plots/drive_power`: per revolution the mean
/// over the seeds with its 95 % interval across them (t_{N−1} s/√N: independent packings),
/// and the pooled window mean with its interval. `series` are the seeds' series.csv files.
pub fn pooled_drive_power(out: &Path, pooled: &Results, series: &[PathBuf]) -> Result<(), LabError> {
    let mut per_seed = Vec::new();
    for p in series {
        let table = crate::window::Table::read(p)?;
        // The seeds share their settling and ramp: one start of driving.
        per_seed.push(revolution_power(&table, pooled.steady_state.drive_start_s, pooled.rpm));
    }
    let revs = per_seed.iter().map(Vec::len).min().unwrap_or(0);
    let (mut pts, mut bars) = (Vec::new(), Vec::new());
    for k in 0..revs {
        let xs: Vec<f64> = per_seed.iter().map(|s| s[k].1).collect();
        if let Some(i) = crate::stats::independent_interval(&xs) {
            pts.push((per_seed[0][k].0, i.value));
            bars.push(i.half_width);
        }
    }
    let rev = Curve::data(format!("mean over the {} seeds of each revolution's power, 95 % interval across them", series.len()), pts, bars).colored(0);
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir).map_err(crate::error::io(&dir))?;
    drive_power_plot(&dir, pooled, rev)
}

/// The spacing of a series' time column [s] (its median step; 1 ms if it has none).
fn table_step(t: &[f64]) -> f64 {
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).collect();
    if d.is_empty() {
        return 1e-3;
    }
    d.sort_by(|a, b| a.partial_cmp(b).unwrap());
    d[d.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_tick_of_an_axis_has_the_same_form() {
        let f = axis_ticks(0.0, 0.0145, false);
        let labels: Vec<String> = [0.0, 0.005, 0.01, 1.5e-17].iter().map(|v| f(v)).collect();
        assert_eq!(labels, ["0", "0.005", "0.01", "0"]);
        let f = axis_ticks(-0.5e-3, 4e-3, false);
        assert_eq!([f(&1e-3), f(&4e-3)], ["1.0e-3", "4.0e-3"]);
        let f = axis_ticks(1e-10, 1e-2, true);
        assert_eq!([f(&1e-10), f(&1e-3)], ["1.0e-10", "1.0e-3"]);
        let f = axis_ticks(-20.0, 250.0, false);
        assert_eq!([f(&-20.0), f(&12.5), f(&250.0)], ["-20", "12.5", "250"]);
        // A log axis over less than four decades: 1, 2, 5 × 10^k only.
        let f = axis_ticks(0.008, 0.45, true);
        let labels: Vec<String> = [0.01, 0.02, 0.03, 0.05, 0.09, 0.099999999, 0.2].iter().map(|v| f(v)).collect();
        assert_eq!(labels, ["1.0e-2", "2.0e-2", "", "5.0e-2", "", "1.0e-1", "2.0e-1"]);
        let f = axis_ticks(1.0, 30.0, true);
        assert_eq!([f(&2.0), f(&3.0), f(&10.0)], ["2", "", "10"]);
    }

    #[test]
    fn the_legend_goes_where_the_data_is_not() {
        let r = ((0.0, 10.0), (0.0, 10.0));
        // A rising line: it fills lower left and upper right.
        let rising = (0..=100).map(|k| (0.1 * k as f64, 0.1 * k as f64));
        let c = emptiest_corner(rising, r, (false, false));
        assert!(matches!(c, SeriesLabelPosition::UpperLeft | SeriesLabelPosition::LowerRight), "{c:?}");
        let upper_left_full = (0..100).map(|k| (0.03 * k as f64, 10.0 - 0.03 * k as f64)).chain([(9.0, 9.0), (1.0, 1.0), (9.0, 1.0)]);
        assert!(matches!(emptiest_corner(upper_left_full, r, (false, false)), SeriesLabelPosition::UpperRight | SeriesLabelPosition::LowerLeft | SeriesLabelPosition::LowerRight));
    }

    /// The PNG encoder writes what was drawn, at the size asked for: a decoder reads the
    /// dimensions back and finds the drawn colour.
    #[test]
    fn png_is_written_at_its_size_with_what_was_drawn() {
        let dir = std::env::temp_dir().join(format!("millstone-plots-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("square.png");
        write_png(&path, (64, 48), |a| {
            a.fill(&WHITE).map_err(|e| e.to_string())?;
            a.draw(&Rectangle::new([(10, 10), (20, 20)], RGBColor(200, 0, 0).filled())).map_err(|e| e.to_string())?;
            a.present().map_err(|e| e.to_string())
        })
        .unwrap();
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height, info.color_type), (64, 48, png::ColorType::Rgb));
        let px = |x: usize, y: usize| &buf[(y * 64 + x) * 3..(y * 64 + x) * 3 + 3];
        assert_eq!(px(15, 15), [200, 0, 0]);
        assert_eq!(px(40, 40), [255, 255, 255]);
        std::fs::remove_dir_all(&dir).ok();
    }
}
