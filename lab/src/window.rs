//! The measured window of a run: where its steady state starts (found from its own series),
//! whether the window is stationary, the headline numbers over the window and the 95 %
//! interval of each (batch means of whole revolutions of the jar).
//!
//! Everything is computed from `series.csv`, whose rows hold the cumulative sums the kernel's
//! statistics are made of ([`crate::series::EXTRA`]): the value of a window is a difference of
//! two rows, so a resumed run, a run from a shared settling and a run in one go give the same.

use crate::error::LabError;
use crate::results::Results;
use crate::scenario::Scenario;
use crate::stats::{self, Interval};
use millstone_kernel::collisions::PaperTangential;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;

/// Where the measured window is and how it was found.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SteadyState {
    /// The measured window, simulated time since the run started [s].
    pub start_s: f64,
    pub end_s: f64,
    /// Where driving at the scenario's rpm started [s].
    pub drive_start_s: f64,
    /// Whether drive power and kinetic energy are stationary over the window (no drift at
    /// p < 0.01, and MSER found a start in the first half of the drive).
    pub stationary: bool,
    /// Length of the window [s] (`drive_s` is the whole drive).
    pub window_s: f64,
    /// Revolutions of the jar in the window.
    pub revolutions: f64,
    /// Drift tests over the window: p values of the slope of drive power and kinetic energy.
    pub drift_p_drive_power: Option<f64>,
    pub drift_p_kinetic: Option<f64>,
    pub method: String,
    /// What the user should know (why not stationary, what is not windowed).
    pub note: String,
}

/// A series CSV read back: named columns.
pub struct Table {
    names: Vec<String>,
    cols: Vec<Vec<f64>>,
    phase: Vec<String>,
}

impl Table {
    pub fn read(path: &Path) -> Result<Table, LabError> {
        let text = std::fs::read_to_string(path).map_err(crate::error::io(path))?;
        Table::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Table, LabError> {
        let mut lines = text.lines();
        let names: Vec<String> = lines.next().unwrap_or("").split(',').map(str::to_string).collect();
        let pi = names.iter().position(|n| n == "phase");
        let mut cols = vec![Vec::new(); names.len()];
        let mut phase = Vec::new();
        for (k, line) in lines.enumerate() {
            let f: Vec<&str> = line.split(',').collect();
            if f.len() != names.len() {
                return Err(LabError::Invalid {
                    file: path.to_path_buf(),
                    key: format!("row {}", k + 2),
                    value: format!("{} fields", f.len()),
                    expected: format!("{} (the header's)", names.len()),
                });
            }
            for (c, v) in f.iter().enumerate() {
                cols[c].push(if Some(c) == pi { 0.0 } else { v.parse().unwrap_or(f64::NAN) });
            }
            phase.push(pi.map(|p| f[p].to_string()).unwrap_or_default());
        }
        Ok(Table { names, cols, phase })
    }

    pub fn col(&self, name: &str) -> Option<&[f64]> {
        self.names.iter().position(|n| n == name).map(|i| self.cols[i].as_slice())
    }

    /// Indices of the driven rows.
    pub fn drive_rows(&self) -> Vec<usize> {
        (0..self.phase.len()).filter(|&i| self.phase[i] == "drive").collect()
    }
}

/// Every number of results.json that carries an interval (paths into its JSON).
pub const HEADLINE: &[&str] = &[
    "collisions.ball_ball.mean_normal_j",
    "collisions.ball_ball.mean_tangential_j",
    "collisions.ball_ball.mean_sliding_j",
    "collisions.ball_ball.mean_rolling_j",
    "collisions.ball_ball.mean_duration_s",
    "collisions.ball_wall.mean_normal_j",
    "collisions.ball_wall.mean_tangential_j",
    "collisions.ball_wall.mean_sliding_j",
    "collisions.ball_wall.mean_rolling_j",
    "collisions.ball_wall.mean_duration_s",
    "collisions.all.mean_normal_j",
    "collisions.all.mean_tangential_j",
    "collisions.all.mean_sliding_j",
    "collisions.all.mean_rolling_j",
    "collisions.all.mean_duration_s",
    "collisions.frequency_hz",
    "collisions.frequency_per_ball_hz",
    "mean_tangential_with_sliding_j",
    "power.normal_w",
    "power.tangential_w",
    "power.ratio_t_n",
    "power.total_dissipated_w",
    "power.sliding_w",
    "power.rolling_w",
    "master.p_spec_normal",
    "master.p_spec_tangential",
    "master.p_spec_tangential_with_sliding",
    "master.f_spec",
    "master.universal_p_spec_normal",
    "master.universal_p_spec_tangential",
    "master.universal_f_spec",
    "drive.mean_power_w",
    "drive.omega_torque_w",
    "drive.mean_torque_n_m",
    "drive.eq24_torque_n_m",
    "drive.eq24_power_w",
    "granular_temperature_m2_s2",
    "contacts.mean_ball_ball",
    "contacts.mean_ball_wall",
    "contacts.mean_balls_on_wall",
    "kinetic.mean_lab_j",
    "kinetic.mean_jar_frame_j",
    "kinetic.mean_rotational_j",
    "ledger.jar_work_j",
    "ledger.delta_kinetic_j",
    "ledger.delta_potential_j",
    "ledger.delta_elastic_j",
    "ledger.dissipated_j",
    "ledger.spring_term_j",
    "ledger.drag_j",
    "ledger.ball_ball.normal_damping_j",
    "ledger.ball_ball.tangential_damping_j",
    "ledger.ball_ball.sliding_j",
    "ledger.ball_ball.rolling_j",
    "ledger.ball_ball.cohesion_j",
    "ledger.ball_ball.spring_term_j",
    "ledger.ball_wall.normal_damping_j",
    "ledger.ball_wall.tangential_damping_j",
    "ledger.ball_wall.sliding_j",
    "ledger.ball_wall.rolling_j",
    "ledger.ball_wall.cohesion_j",
    "ledger.ball_wall.spring_term_j",
    "paper.mean_normal_j",
    "paper.mean_tangential_j",
    "paper.frequency_hz",
    "paper.frequency_per_ball_hz",
    "paper.power_normal_w",
    "paper.power_tangential_w",
    "paper.ratio_t_n",
    "paper.p_spec_normal",
    "paper.p_spec_tangential",
    "paper.f_spec",
    "paper.universal_p_spec_normal",
    "paper.universal_p_spec_tangential",
    "paper.universal_f_spec",
    "paper.tangential_readings.applied_j",
    "paper.tangential_readings.with_sliding_j",
    "paper.tangential_readings.uncapped_j",
    "paper.tangential_readings.scaled_j",
];

/// The value at a dotted path of a JSON object (`None` if absent or not a number).
pub fn get(v: &Value, path: &str) -> Option<f64> {
    path.split('.').try_fold(v, |v, k| v.get(k))?.as_f64()
}

/// Sets the number at a dotted path, creating objects on the way.
pub fn set(v: &mut Value, path: &str, x: Value) {
    let mut cur = v;
    for k in path.split('.') {
        if !cur.is_object() {
            *cur = Value::Object(Default::default());
        }
        cur = cur.as_object_mut().expect("object").entry(k.to_string()).or_insert(Value::Null);
    }
    *cur = x;
}

/// The half-width of the 95 % interval of the value at `path` of `r`, if it has one.
pub fn half_width(r: &Results, path: &str) -> Option<f64> {
    get(&r.uncertainty, path)
}

fn num(x: f64) -> Value {
    if x.is_finite() { Value::from(x) } else { Value::from(0.0) }
}

/// Replaces the headline numbers of `r` (computed by the kernel over the whole drive) by
/// their values over the steady-state window found in `table`, and fills `r.steady_state`
/// and `r.uncertainty`. With too few driven rows for the tests, the whole drive stays the
/// window, marked not stationary, without intervals.
pub fn apply(r: &mut Results, table: &Table, s: &Scenario) -> Result<(), LabError> {
    let d = Driven::new(table, s);
    if !d.has_sums || d.n < 2 * stats::MIN_BATCHES {
        whole_drive(r, &d, s);
        return Ok(());
    }
    let (k0, ss) = find_window(&d, s);
    let w = Window::new(&d, k0);
    let mut o = Out { v: serde_json::to_value(&*r).map_err(|e| LabError::Other(e.to_string()))?, unc: Value::Object(Default::default()) };
    let c = put_collisions(&mut o, &w, r.balls, s.run.dt_s);
    put_ledger(&mut o, &w);
    put_drive(&mut o, &w);
    put_instantaneous(&mut o, &w);
    put_master_and_paper(&mut o, &w, &c, r, s);
    let mut out: Results = serde_json::from_value(o.v).map_err(|e| LabError::Other(format!("windowed results: {e}")))?;
    out.steady_state = ss;
    out.uncertainty = o.unc;
    *r = out;
    Ok(())
}

/// The driven rows of a series: their columns, times and where driving started.
struct Driven<'a> {
    table: &'a Table,
    rows: Vec<usize>,
    /// Simulated time of each driven row [s].
    t: Vec<f64>,
    n: usize,
    /// Whether the series has the cumulative sums (series of older runs do not).
    has_sums: bool,
    drive_start_s: f64,
    /// Rows per revolution of the jar (the batch unit of every interval).
    rev_rows: usize,
}

impl<'a> Driven<'a> {
    fn new(table: &'a Table, s: &Scenario) -> Driven<'a> {
        let rows = table.drive_rows();
        let mut d = Driven { table, n: rows.len(), rows, t: Vec::new(), has_sums: table.col("drive_time_s").is_some(), drive_start_s: 0.0, rev_rows: 1 };
        d.t = d.col("t_s");
        d.drive_start_s = match (d.t.first(), d.col("drive_time_s").first()) {
            (Some(t0), Some(d0)) => t0 - d0,
            _ => 0.0,
        };
        d.rev_rows = rows_per_revolution(s);
        d
    }

    /// A column over the driven rows (zeros where it is absent).
    fn col(&self, name: &str) -> Vec<f64> {
        let c = self.table.col(name).unwrap_or(&[]);
        self.rows.iter().map(|&i| c.get(i).copied().unwrap_or(0.0)).collect()
    }

    /// Increments of a cumulative column per driven row (statistics start at zero when
    /// driving starts).
    fn inc(&self, name: &str) -> Vec<f64> {
        let mut prev = 0.0;
        self.col(name)
            .iter()
            .map(|&x| {
                let d = x - prev;
                prev = x;
                d
            })
            .collect()
    }

    /// The steady state before the window is found: the whole drive.
    fn steady_state(&self) -> SteadyState {
        let rev_rows = self.rev_rows;
        let method = format!(
            "MSER on means of {rev_rows}-row (one revolution) batches of drive power and kinetic energy; \
             drift test (slope of batch means, p < 0.01); 95 % intervals from batch means of whole revolutions \
             (batch count halved while the batch means are correlated)"
        );
        let drive_start_s = self.drive_start_s;
        SteadyState { drive_start_s, start_s: drive_start_s, end_s: self.t.last().copied().unwrap_or(drive_start_s), method, ..Default::default() }
    }

    /// Drive power per driven row [W].
    fn power(&self) -> Vec<f64> {
        let dt = self.inc("drive_time_s");
        self.inc("drive_energy_j").iter().zip(&dt).map(|(e, d)| if *d > 0.0 { e / d } else { 0.0 }).collect()
    }
}

/// Series rows per revolution of the jar: the batch unit of every interval and the unit the
/// window's start is chosen in.
pub fn rows_per_revolution(s: &Scenario) -> usize {
    ((60.0 / s.run.rpm / s.output.series_every_s).round() as usize).max(1)
}

/// Too few driven rows for a steady-state test: the whole drive is the window, the
/// instantaneous means are plain means over it, and there are no intervals.
fn whole_drive(r: &mut Results, d: &Driven, s: &Scenario) {
    let mut ss = d.steady_state();
    let n = d.n;
    ss.note = format!("{n} driven series rows: too few for a steady-state test and intervals; the whole drive is the window");
    ss.window_s = ss.end_s - ss.start_s;
    ss.revolutions = ss.window_s * s.run.rpm / 60.0;
    let mean = |name: &str| {
        let c = d.col(name);
        if c.is_empty() { 0.0 } else { c.iter().sum::<f64>() / c.len() as f64 }
    };
    r.granular_temperature_m2_s2 = mean("granular_temperature_m2_s2");
    if d.table.col("open_ball_ball").is_some() {
        r.contacts.mean_ball_ball = mean("open_ball_ball");
        r.contacts.mean_ball_wall = mean("open_ball_wall");
        r.contacts.mean_balls_on_wall = mean("balls_on_wall");
        r.kinetic.mean_lab_j = mean("kinetic_lab_j");
        r.kinetic.mean_jar_frame_j = mean("kinetic_jar_frame_j");
        r.kinetic.mean_rotational_j = mean("kinetic_rotational_j");
    }
    r.steady_state = ss;
    r.uncertainty = Value::Object(Default::default());
}

/// Where the steady state starts (the later of the MSER cuts of drive power and kinetic
/// energy; the second half when MSER finds none) and whether the window drifts. Returns the
/// first driven row of the window and the steady state that describes it.
fn find_window(d: &Driven, s: &Scenario) -> (usize, SteadyState) {
    let (n, rev_rows, t) = (d.n, d.rev_rows, &d.t);
    let mut ss = d.steady_state();
    let power = d.power();
    let kinetic = d.col("kinetic_j");
    let mser_batch = if n / rev_rows >= 10 { rev_rows } else { (n / 20).max(1) };
    let cuts = [stats::mser_start(&power, mser_batch), stats::mser_start(&kinetic, mser_batch)];
    let mut notes = Vec::new();
    let k0 = match cuts {
        [Some(a), Some(b)] => {
            ss.stationary = true;
            a.max(b)
        }
        _ => {
            notes.push("MSER finds no steady start in the first half of the drive (the charge is still settling): the window is the second half".to_string());
            n / 2
        }
    };
    let dp = stats::drift_in(&power[k0..n], rev_rows);
    let dk = stats::drift_in(&kinetic[k0..n], rev_rows);
    ss.drift_p_drive_power = dp.map(|d| d.p);
    ss.drift_p_kinetic = dk.map(|d| d.p);
    let span = |k: usize| t[n - 1] - if k == 0 { d.drive_start_s } else { t[k - 1] };
    for (name, d) in [("drive power", dp), ("kinetic energy", dk)] {
        if let Some(d) = d {
            if d.p < 0.01 {
                ss.stationary = false;
                notes.push(format!(
                    "{name} drifts over the window ({:+.3e} per second, p = {:.1e}): not stationary, drive longer",
                    d.slope * rev_rows as f64 / (60.0 / s.run.rpm),
                    d.p
                ));
            }
        }
    }
    ss.start_s = if k0 == 0 { d.drive_start_s } else { t[k0 - 1] };
    ss.window_s = span(k0);
    ss.revolutions = span(k0) * s.run.rpm / 60.0;
    notes.push("counts, means, std_* and cv_* are of the collisions that ended in the window; the distributions cover the whole drive, the maps the window (maps.from_s to maps.to_s)".into());
    ss.note = notes.join("; ");
    (k0, ss)
}

/// The measured window: driven rows `k0..n`.
struct Window<'a> {
    d: &'a Driven<'a>,
    k0: usize,
    /// Time step of each row in the window and their sum [s].
    dt: Vec<f64>,
    total_t: f64,
}

impl<'a> Window<'a> {
    fn new(d: &'a Driven<'a>, k0: usize) -> Window<'a> {
        let mut w = Window { d, k0, dt: Vec::new(), total_t: 0.0 };
        w.dt = w.win(d.inc("drive_time_s"));
        w.total_t = w.dt.iter().sum();
        w
    }

    fn len(&self) -> usize {
        self.d.n - self.k0
    }

    /// The window's part of a per-row vector.
    fn win(&self, v: Vec<f64>) -> Vec<f64> {
        v[self.k0..self.d.n].to_vec()
    }

    /// The window's increments of a cumulative column.
    fn inc(&self, name: &str) -> Vec<f64> {
        self.win(self.d.inc(name))
    }

    /// Σa / Σb over the window and its 95 % interval (batch means of whole revolutions).
    fn ratio(&self, a: &[f64], b: &[f64]) -> (f64, Option<Interval>) {
        let sb: f64 = b.iter().sum();
        let value = if sb != 0.0 { a.iter().sum::<f64>() / sb } else { 0.0 };
        (value, stats::ratio_interval_in(a, b, self.d.rev_rows))
    }

    /// A quantity per unit time over the window: Σx / Σdt.
    fn rate(&self, x: &[f64]) -> (f64, Option<Interval>) {
        self.ratio(x, &self.dt)
    }

    /// Per-row sums of a collision column `ball_ball_{field}`, `ball_wall_{field}` and both.
    fn sums(&self, field: &str) -> [Vec<f64>; 3] {
        by_kind(self.inc(&format!("ball_ball_{field}")), self.inc(&format!("ball_wall_{field}")))
    }
}

/// Ball–ball, ball–wall and their sum, row by row.
fn by_kind(a: Vec<f64>, b: Vec<f64>) -> [Vec<f64>; 3] {
    let all = add(&a, &b);
    [a, b, all]
}

fn add(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + y).collect()
}

const KINDS: [&str; 2] = ["ball_ball", "ball_wall"];

/// Per-row collision sums over the window (ball–ball, ball–wall, all) that the later groups of
/// numbers are made of, and the rates every group shares.
struct CollisionSums {
    counts: [Vec<f64>; 3],
    normal: [Vec<f64>; 3],
    tangential: [Vec<f64>; 3],
    /// Ē_t with the sliding work, all collisions.
    tangential_with_sliding: Vec<f64>,
    /// Collision frequency [1/s], normal and tangential power [W], tangential with sliding [W].
    freq: (f64, Option<Interval>),
    p_normal: (f64, Option<Interval>),
    p_tangential: (f64, Option<Interval>),
    p_tangential_with_sliding: (f64, Option<Interval>),
}

/// Counts, means and spreads per collision kind, the frequency, Ē_t with sliding and the
/// normal and tangential powers.
fn put_collisions(o: &mut Out, w: &Window, balls: usize, dt_s: f64) -> CollisionSums {
    let counts = by_kind(w.inc("collisions_ball_ball"), w.inc("collisions_ball_wall"));
    let (sn, sn2, st, st2, ssl, sr, sd) = (
        w.sums("sum_normal_j"),
        w.sums("sum_normal_sq_j2"),
        w.sums("sum_tangential_j"),
        w.sums("sum_tangential_sq_j2"),
        w.sums("sum_sliding_j"),
        w.sums("sum_rolling_j"),
        w.sums("sum_duration_steps"),
    );
    for (k, kind) in KINDS.iter().chain(["all"].iter()).enumerate() {
        let cnt = &counts[k];
        let total: f64 = cnt.iter().sum();
        set(&mut o.v, &format!("collisions.{kind}.count"), Value::from(total.round() as u64));
        for (field, s) in [("mean_normal_j", &sn[k]), ("mean_tangential_j", &st[k]), ("mean_sliding_j", &ssl[k]), ("mean_rolling_j", &sr[k])] {
            let (x, i) = w.ratio(s, cnt);
            o.put(&format!("collisions.{kind}.{field}"), x, i, 1.0);
        }
        let (x, i) = w.ratio(&sd[k], cnt);
        o.put(&format!("collisions.{kind}.mean_duration_s"), x, i, dt_s);
        // Spread of the per-collision energies over the window (no interval).
        for (name, s1, s2) in [("normal", &sn[k], &sn2[k]), ("tangential", &st[k], &st2[k])] {
            let (m, m2) = if total > 0.0 { (s1.iter().sum::<f64>() / total, s2.iter().sum::<f64>() / total) } else { (0.0, 0.0) };
            let sd = (m2 - m * m).max(0.0).sqrt();
            set(&mut o.v, &format!("collisions.{kind}.std_{name}_j"), num(sd));
            set(&mut o.v, &format!("collisions.{kind}.cv_{name}"), num(if m > 0.0 { sd / m } else { 0.0 }));
        }
    }
    let n_ball = balls.max(1) as f64;
    let freq = w.rate(&counts[2]);
    o.put("collisions.frequency_hz", freq.0, freq.1, 1.0);
    o.put("collisions.frequency_per_ball_hz", freq.0, freq.1, 1.0 / n_ball);
    let ts = add(&st[2], &ssl[2]);
    let (x, i) = w.ratio(&ts, &counts[2]);
    o.put("mean_tangential_with_sliding_j", x, i, 1.0);
    let (p_normal, p_tangential, p_tangential_with_sliding) = (w.rate(&sn[2]), w.rate(&st[2]), w.rate(&ts));
    o.put("power.normal_w", p_normal.0, p_normal.1, 1.0);
    o.put("power.tangential_w", p_tangential.0, p_tangential.1, 1.0);
    let (x, i) = w.ratio(&st[2], &sn[2]);
    o.put("power.ratio_t_n", x, i, 1.0);
    CollisionSums { counts, normal: sn, tangential: st, tangential_with_sliding: ts, freq, p_normal, p_tangential, p_tangential_with_sliding }
}

/// The ledger's flows by kind and channel, their totals, the dissipated powers, and the
/// energies the charge holds (differences across the window).
fn put_ledger(o: &mut Out, w: &Window) {
    let channels = ["normal_damping_j", "tangential_damping_j", "sliding_j", "rolling_j", "cohesion_j", "spring_term_j"];
    let mut dissipated = w.inc("drag_j");
    let mut spring = vec![0.0; dissipated.len()];
    let mut sliding = vec![0.0; dissipated.len()];
    let mut rolling = vec![0.0; dissipated.len()];
    for kind in KINDS {
        for ch in channels {
            let x = w.inc(&format!("{kind}_{ch}"));
            let (rate, i) = w.rate(&x);
            o.put(&format!("ledger.{kind}.{ch}"), rate, i, w.total_t);
            let target = match ch {
                "spring_term_j" => &mut spring,
                _ => &mut dissipated,
            };
            *target = add(target, &x);
            if ch == "sliding_j" {
                sliding = add(&sliding, &x);
            }
            if ch == "rolling_j" {
                rolling = add(&rolling, &x);
            }
        }
    }
    for (path, x) in [("ledger.dissipated_j", &dissipated), ("ledger.spring_term_j", &spring), ("ledger.drag_j", &w.inc("drag_j")), ("ledger.jar_work_j", &w.inc("jar_work_j"))] {
        let (rate, i) = w.rate(x);
        o.put(path, rate, i, w.total_t);
    }
    for (path, x) in [("power.total_dissipated_w", &dissipated), ("power.sliding_w", &sliding), ("power.rolling_w", &rolling)] {
        let (rate, i) = w.rate(x);
        o.put(path, rate, i, 1.0);
    }
    // Energies held by the charge: differences across the window; their uncertainty is that of
    // a difference of two instantaneous values, 1.96 √2 σ with σ their spread over the window.
    let held = [("ledger.delta_kinetic_j", "kinetic_j"), ("ledger.delta_potential_j", "potential_j"), ("ledger.delta_elastic_j", "elastic_j")];
    let (d, k0, n) = (w.d, w.k0, w.d.n);
    if k0 > 0 {
        for (path, name) in held {
            let c = d.col(name);
            set(&mut o.v, path, num(c[n - 1] - c[k0 - 1]));
        }
        let res = d.col("residual_j");
        let residual = res[n - 1] - res[k0 - 1];
        let jar = get(&o.v, "ledger.jar_work_j").unwrap_or(0.0);
        set(&mut o.v, "ledger.residual_j", num(residual));
        set(&mut o.v, "ledger.residual_relative", num(if jar != 0.0 { residual / jar } else { 0.0 }));
    }
    for (path, name) in held {
        let c = w.win(d.col(name));
        let m = c.iter().sum::<f64>() / c.len() as f64;
        let sd = (c.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (c.len() as f64 - 1.0)).sqrt();
        set(&mut o.unc, path, num(1.96 * std::f64::consts::SQRT_2 * sd));
    }
}

/// Drive power and torque (the jar's and Eq. (24)'s) over the window.
fn put_drive(o: &mut Out, w: &Window) {
    for (path, name, sign) in [
        ("drive.mean_power_w", "drive_energy_j", 1.0),
        ("drive.omega_torque_w", "drive_omega_torque_dt_j", 1.0),
        ("drive.mean_torque_n_m", "drive_torque_z_dt_n_m_s", 1.0),
        ("drive.eq24_torque_n_m", "eq24_torque_z_dt_n_m_s", 1.0),
        ("drive.eq24_power_w", "eq24_omega_torque_dt_j", -1.0),
    ] {
        let (x, i) = w.rate(&w.inc(name));
        o.put(path, x, i, sign);
    }
}

/// Instantaneous rows: time means over the window, batch-means intervals (series written
/// before a column existed keep the kernel's end-of-run value, without an interval).
fn put_instantaneous(o: &mut Out, w: &Window) {
    let ones = vec![1.0; w.len()];
    for (path, name) in [
        ("granular_temperature_m2_s2", "granular_temperature_m2_s2"),
        ("contacts.mean_ball_ball", "open_ball_ball"),
        ("contacts.mean_ball_wall", "open_ball_wall"),
        ("contacts.mean_balls_on_wall", "balls_on_wall"),
        ("kinetic.mean_lab_j", "kinetic_lab_j"),
        ("kinetic.mean_jar_frame_j", "kinetic_jar_frame_j"),
        ("kinetic.mean_rotational_j", "kinetic_rotational_j"),
    ] {
        if w.d.table.col(name).is_some() {
            let (x, i) = w.ratio(&w.win(w.d.col(name)), &ones);
            o.put(path, x, i, 1.0);
        }
    }
}

/// The master values (the powers and frequency over the scale of Eqs. (28)-(29)) and the
/// paper's definitions (`results::PaperView`), Ē_t in the scenario's reading of Eq. (18).
fn put_master_and_paper(o: &mut Out, w: &Window, c: &CollisionSums, r: &Results, s: &Scenario) {
    let n_ball = r.balls.max(1) as f64;
    let ((freq, fi), (pn, pni), (pt, pti), (pts, ptsi)) = (c.freq, c.p_normal, c.p_tangential, c.p_tangential_with_sliding);
    let omega_hz = s.run.rpm / 60.0;
    let scale = s.material.density_kg_m3 * omega_hz.powi(3) * s.jar.amplitude_m.powi(2) * s.balls.diameter_m.powi(3) * n_ball;
    let uni = (1.0 - r.master.effective_restitution).max(0.0).sqrt();
    for (u, prefix) in [(1.0, "master."), (uni, "master.universal_")] {
        o.put(&format!("{prefix}p_spec_normal"), pn, pni, u / scale);
        o.put(&format!("{prefix}p_spec_tangential"), pt, pti, u / scale);
        o.put(&format!("{prefix}f_spec"), freq, fi, u / (omega_hz * n_ball));
    }
    o.put("master.p_spec_tangential_with_sliding", pts, ptsi, 1.0 / scale);
    // A series written before the uncapped and scaled readings had columns keeps the kernel's
    // whole-drive values for those two, without intervals.
    let (counts, sn, st, ts) = (&c.counts[2], &c.normal[2], &c.tangential[2], &c.tangential_with_sliding);
    let has_readings = w.d.table.col("ball_ball_sum_tangential_uncapped_j").is_some();
    let (su, ssc) = (w.sums("sum_tangential_uncapped_j"), w.sums("sum_tangential_scaled_j"));
    let mut readings = vec![("applied_j", st.clone()), ("with_sliding_j", ts.clone())];
    if has_readings {
        readings.extend([("uncapped_j", su[2].clone()), ("scaled_j", ssc[2].clone())]);
    }
    for (name, x) in &readings {
        let (v, i) = w.ratio(x, counts);
        o.put(&format!("paper.tangential_readings.{name}"), v, i, 1.0);
    }
    let chosen = s.paper_tangential(Path::new("<scenario>")).expect("validated");
    if has_readings || matches!(chosen, PaperTangential::Applied | PaperTangential::WithSliding) {
        let e_t = match chosen {
            PaperTangential::Applied => st,
            PaperTangential::WithSliding => ts,
            PaperTangential::Uncapped => &su[2],
            PaperTangential::Scaled => &ssc[2],
        };
        let (x, i) = w.ratio(e_t, counts);
        o.put("paper.mean_tangential_j", x, i, 1.0);
        let (ppt, ppti) = w.rate(e_t);
        o.put("paper.power_tangential_w", ppt, ppti, 1.0);
        let (x, i) = w.ratio(e_t, sn);
        o.put("paper.ratio_t_n", x, i, 1.0);
        o.put("paper.p_spec_tangential", ppt, ppti, 1.0 / scale);
        o.put("paper.universal_p_spec_tangential", ppt, ppti, uni / scale);
    }
    let (x, i) = w.ratio(sn, counts);
    o.put("paper.mean_normal_j", x, i, 1.0);
    o.put("paper.frequency_hz", freq, fi, 1.0);
    o.put("paper.frequency_per_ball_hz", freq, fi, 1.0 / n_ball);
    o.put("paper.power_normal_w", pn, pni, 1.0);
    for (u, prefix) in [(1.0, "paper."), (uni, "paper.universal_")] {
        o.put(&format!("{prefix}p_spec_normal"), pn, pni, u / scale);
        o.put(&format!("{prefix}f_spec"), freq, fi, u / (omega_hz * n_ball));
    }
}

/// The results being rewritten and their uncertainty object.
struct Out {
    v: Value,
    unc: Value,
}

impl Out {
    /// Sets `value × scale` at `path` and, with an interval, its half-width × |scale|.
    fn put(&mut self, path: &str, value: f64, i: Option<Interval>, scale: f64) {
        set(&mut self.v, path, num(value * scale));
        if let Some(i) = i {
            set(&mut self.unc, path, num(i.half_width * scale.abs()));
        }
    }
}
