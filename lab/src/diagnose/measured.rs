//! `measured.csv` of the contract: `run,t_s,x_m,y_m,z_m`, one row per tracked frame. A row
//! that cannot be parsed, a run id the experiment does not declare, a non-finite number, a
//! column with an unknown unit, a frame outside its run, two frames at one time, or a run with
//! too few frames is an error naming the file, the line and the column (or the run).

use super::error::DiagnoseError;
use super::experiment::Experiment;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Fewest frames a run needs: the noise estimate uses 5-frame windows and a fit needs many
/// more frames than parameters.
pub const MIN_FRAMES: usize = 20;

/// The header of the contract.
pub const HEADER: [&str; 5] = ["run", "t_s", "x_m", "y_m", "z_m"];

/// The tracked frames of one run, sorted by time.
#[derive(Clone, Debug, PartialEq)]
pub struct RunFrames {
    pub id: u64,
    pub t: Vec<f64>,
    pub pos: Vec<[f64; 3]>,
    /// Line of each frame in the file (1-based).
    pub lines: Vec<usize>,
}

/// All runs, in the order of the experiment's `[[run]]` tables.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    pub file: PathBuf,
    pub runs: Vec<RunFrames>,
}

impl Measured {
    pub fn frames(&self) -> usize {
        self.runs.iter().map(|r| r.t.len()).sum()
    }

    /// Reads and checks measured.csv against the experiment.
    pub fn load(path: &Path, exp: &Experiment, exp_file: &Path) -> Result<Measured, DiagnoseError> {
        let text = super::error::read_text(path)?;
        Measured::parse(&text, path, exp, exp_file)
    }

    /// Parses and checks CSV text; `file` names it in errors.
    pub fn parse(text: &str, file: &Path, exp: &Experiment, exp_file: &Path) -> Result<Measured, DiagnoseError> {
        let err = |line: usize, column: usize, message: String| DiagnoseError::Csv { file: file.to_path_buf(), line, column, message: crate::error::visible(&message) };
        let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l.strip_suffix('\r').unwrap_or(l)));
        // Header (the first non-empty line).
        let (hline, header) = loop {
            match lines.next() {
                Some((_, l)) if l.trim().is_empty() => continue,
                Some(x) => break x,
                None => return Err(err(1, 1, "empty file: expected the header `run,t_s,x_m,y_m,z_m` and frames".into())),
            }
        };
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        for (k, expected) in HEADER.iter().enumerate() {
            match names.get(k) {
                Some(n) if n == expected => {}
                Some(n) => {
                    let stem = expected.split('_').next().unwrap_or(expected);
                    let msg = match n.strip_prefix(stem).and_then(|u| u.strip_prefix('_')) {
                        Some(unit) if k > 0 => format!("unknown unit `{unit}` in column `{n}`: expected `{expected}` (SI units)"),
                        _ => format!("column {} is `{n}`, expected `{expected}` (header `run,t_s,x_m,y_m,z_m`)", k + 1),
                    };
                    return Err(err(hline, column_of(header, k), msg));
                }
                None => return Err(err(hline, header.len() + 1, format!("header has {} columns, expected 5: `run,t_s,x_m,y_m,z_m`", names.len()))),
            }
        }
        if names.len() > 5 {
            return Err(err(hline, column_of(header, 5), format!("unknown column `{}`: the header is `run,t_s,x_m,y_m,z_m`", names[5])));
        }
        let declared: BTreeMap<u64, usize> = exp.runs.iter().enumerate().map(|(k, r)| (r.id, k)).collect();
        let mut runs: Vec<RunFrames> =
            exp.runs.iter().map(|r| RunFrames { id: r.id, t: vec![], pos: vec![], lines: vec![] }).collect();
        for (line, row) in lines {
            if row.trim().is_empty() {
                continue;
            }
            let fields: Vec<&str> = row.split(',').collect();
            if fields.len() != 5 {
                let column = if fields.len() < 5 { row.len() + 1 } else { column_of(row, 5) };
                return Err(err(line, column, format!("expected 5 fields (run,t_s,x_m,y_m,z_m), found {}", fields.len())));
            }
            let id_text = fields[0].trim();
            let id: u64 = id_text
                .parse()
                .map_err(|_| err(line, column_of(row, 0), format!("run id `{id_text}` is not a non-negative integer")))?;
            let Some(&k) = declared.get(&id) else {
                let list: Vec<String> = declared.keys().map(|i| i.to_string()).collect();
                return Err(err(
                    line,
                    column_of(row, 0),
                    format!("run id {id} is not declared in {} (its runs: {})", exp_file.display(), list.join(", ")),
                ));
            };
            let mut v = [0.0f64; 4];
            for c in 1..5 {
                let s = fields[c].trim();
                let x: f64 = s.parse().map_err(|_| err(line, column_of(row, c), format!("`{s}` in column `{}` is not a number", HEADER[c])))?;
                if !x.is_finite() {
                    return Err(err(line, column_of(row, c), format!("non-finite value `{s}` in column `{}`", HEADER[c])));
                }
                v[c - 1] = x;
            }
            let duration = exp.runs[k].duration_s;
            if !(v[0] >= 0.0 && v[0] <= duration * (1.0 + 1e-9)) {
                return Err(err(line, column_of(row, 1), format!("t_s = {} is outside run {id}'s [0, duration_s = {duration}] s", v[0])));
            }
            let r = &mut runs[k];
            r.t.push(v[0]);
            r.pos.push([v[1], v[2], v[3]]);
            r.lines.push(line);
        }
        for (k, r) in runs.iter_mut().enumerate() {
            let mut order: Vec<usize> = (0..r.t.len()).collect();
            order.sort_by(|&a, &b| r.t[a].total_cmp(&r.t[b]).then(a.cmp(&b)));
            let t: Vec<f64> = order.iter().map(|&i| r.t[i]).collect();
            let pos: Vec<[f64; 3]> = order.iter().map(|&i| r.pos[i]).collect();
            let lines: Vec<usize> = order.iter().map(|&i| r.lines[i]).collect();
            for w in 1..t.len() {
                if t[w] <= t[w - 1] {
                    let (a, b) = (lines[w - 1].min(lines[w]), lines[w - 1].max(lines[w]));
                    return Err(err(b, column_of_text_line(text, b, 1), format!("run {} has two frames at t_s = {} (lines {a} and {b})", r.id, t[w])));
                }
            }
            if t.len() < MIN_FRAMES {
                return Err(DiagnoseError::Run {
                    file: file.to_path_buf(),
                    experiment: exp_file.to_path_buf(),
                    run: r.id,
                    message: if t.is_empty() {
                        format!("declared as run[{k}] but has no frames: a fit on the other runs alone would be a fit on partial data")
                    } else {
                        format!("has {} frames, too few to fit (at least {MIN_FRAMES})", t.len())
                    },
                });
            }
            r.t = t;
            r.pos = pos;
            r.lines = lines;
        }
        Ok(Measured { file: file.to_path_buf(), runs })
    }

    /// Writes the frames in the contract's format.
    pub fn write_csv(&self, path: &Path) -> Result<(), DiagnoseError> {
        crate::fsutil::write_atomic(path, self.to_csv().as_bytes()).map_err(|e| DiagnoseError::Other(e.to_string()))
    }

    /// The frames as measured.csv, every value to its full precision (read back, the same).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("run,t_s,x_m,y_m,z_m\n");
        for r in &self.runs {
            for (t, p) in r.t.iter().zip(&r.pos) {
                s.push_str(&format!("{},{},{},{},{}\n", r.id, t, p[0], p[1], p[2]));
            }
        }
        s
    }
}

/// 1-based character column where field `k` of a comma-separated row starts.
fn column_of(row: &str, k: usize) -> usize {
    let mut col = 1;
    for (i, f) in row.split(',').enumerate() {
        if i == k {
            return col + (f.len() - f.trim_start().len());
        }
        col += f.chars().count() + 1;
    }
    col
}

fn column_of_text_line(text: &str, line: usize, field: usize) -> usize {
    text.lines().nth(line - 1).map(|l| column_of(l, field)).unwrap_or(1)
}
