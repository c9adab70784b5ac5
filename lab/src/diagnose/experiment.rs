//! `experiment.toml` of the measured-data contract: the rig, the ball, the baseline model the
//! lab calibrated, and the initial state of every run. Unknown keys (and keys with an unknown
//! unit) are errors; every value is checked, the errors name the file and the line and column
//! or the key.

use super::error::DiagnoseError;
use millstone_kernel::timestep::StepLimits;
use millstone_kernel::{Coefficients, Drag, Material, Stadium, Vec3, WallShape, WorldConfig};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Which calibration rig the runs were made in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Rig {
    /// Free-fall drops onto an infinite flat plate through the origin, normal +z.
    Plate,
    /// The stadium jar at rest, centre at the origin (a ball released on its straight wall).
    Jar,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BallSpec {
    pub diameter_m: f64,
    pub density_kg_m3: f64,
    pub youngs_modulus_pa: f64,
    pub poisson_ratio: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    pub youngs_modulus_pa: f64,
    pub poisson_ratio: f64,
}

/// The baseline the lab believes: Hertz–Mindlin with constant-torque rolling friction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineSpec {
    pub restitution: f64,
    pub sliding_friction: f64,
    pub rolling_friction: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JarSpec {
    pub straight_length_m: f64,
    pub end_radius_m: f64,
    pub depth_m: f64,
}

/// One tracked ball.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    pub id: u64,
    /// Ball centre at t = 0 [m].
    pub position_m: [f64; 3],
    #[serde(default)]
    pub velocity_m_s: [f64; 3],
    #[serde(default)]
    pub angular_velocity_rad_s: [f64; 3],
    pub duration_s: f64,
}

/// experiment.toml.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    #[serde(default)]
    pub name: String,
    pub rig: Rig,
    pub gravity_m_s2: [f64; 3],
    pub ball: BallSpec,
    pub wall: WallSpec,
    pub model: BaselineSpec,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jar: Option<JarSpec>,
    #[serde(rename = "run")]
    pub runs: Vec<RunSpec>,
}

/// Unit suffixes of the contract's keys, compound ones first.
const UNITS: [&str; 7] = ["kg_m3", "m_s2", "rad_s", "m_s", "pa", "m", "s"];

/// Splits `velocity_m_s` into ("velocity", "m_s"); keys without a unit give `None`.
fn stem_and_unit(key: &str) -> Option<(&str, &str)> {
    for u in UNITS.iter() {
        if let Some(stem) = key.strip_suffix(u).and_then(|s| s.strip_suffix('_')) {
            if !stem.is_empty() {
                return Some((stem, u));
            }
        }
    }
    None
}

pub(crate) use crate::error::line_column;

/// Rewrites serde's "unknown field `x_mm`, expected one of `x_m`, …" into an unknown-unit message
/// when the key's stem is known.
fn explain_unknown(message: &str) -> String {
    let Some(rest) = message.split("unknown field `").nth(1) else { return message.to_string() };
    let Some(field) = rest.split('`').next() else { return message.to_string() };
    // "x`, expected `a` or `b`" / "x`, expected one of `a`, `b`, `c`": names at odd positions.
    let expected: Vec<&str> = rest.split('`').skip(2).step_by(2).collect();
    for e in &expected {
        if let Some((stem, unit)) = stem_and_unit(e) {
            if let Some(given) = field.strip_prefix(stem).and_then(|s| s.strip_prefix('_')) {
                if given != unit && !given.is_empty() {
                    return format!(
                        "unknown unit `{given}` in key `{field}`: the contract's key is `{e}` (SI units, named in the key)"
                    );
                }
            }
        }
    }
    let list: Vec<String> = expected.iter().map(|e| format!("`{e}`")).collect();
    format!("unknown key `{field}` (unknown keys are errors, not ignored); expected one of {}", list.join(", "))
}

fn key_err(file: &Path, key: impl Into<String>, message: impl Into<String>) -> DiagnoseError {
    DiagnoseError::Key { file: file.to_path_buf(), key: key.into(), message: message.into() }
}

fn check(file: &Path, key: &str, v: f64, ok: bool, expected: &str) -> Result<(), DiagnoseError> {
    if v.is_finite() && ok { Ok(()) } else { Err(key_err(file, key, format!("{v} is not {expected}"))) }
}

impl Experiment {
    /// Reads and checks experiment.toml.
    pub fn load(path: &Path) -> Result<Experiment, DiagnoseError> {
        let text = super::error::read_text(path)?;
        Experiment::parse(&text, path)
    }

    /// Parses and checks experiment text; `file` names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<Experiment, DiagnoseError> {
        let exp: Experiment = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map(|s| line_column(text, s.start)).unwrap_or((0, 0));
            let message = crate::error::one_line(e.message());
            let message = if message.contains("unknown field") { explain_unknown(&message) } else { message };
            DiagnoseError::Toml { file: file.to_path_buf(), line, column, message }
        })?;
        exp.validate(file)?;
        Ok(exp)
    }

    /// The experiment as TOML (what [`Experiment::parse`] reads back).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("an experiment serialises to TOML")
    }

    /// Checks every value; the errors name the file and the key.
    pub fn validate(&self, file: &Path) -> Result<(), DiagnoseError> {
        for (k, g) in self.gravity_m_s2.iter().enumerate() {
            check(file, &format!("gravity_m_s2[{k}]"), *g, true, "finite")?;
        }
        let g = Vec3::from_array(self.gravity_m_s2).norm();
        check(file, "gravity_m_s2", g, g > 0.0, "a non-zero vector")?;
        let b = &self.ball;
        check(file, "ball.diameter_m", b.diameter_m, b.diameter_m > 0.0, "finite and > 0")?;
        check(file, "ball.density_kg_m3", b.density_kg_m3, b.density_kg_m3 > 0.0, "finite and > 0")?;
        check(file, "ball.youngs_modulus_pa", b.youngs_modulus_pa, b.youngs_modulus_pa > 0.0, "finite and > 0")?;
        check(file, "ball.poisson_ratio", b.poisson_ratio, (0.0..0.5).contains(&b.poisson_ratio), "in [0, 0.5)")?;
        let w = &self.wall;
        check(file, "wall.youngs_modulus_pa", w.youngs_modulus_pa, w.youngs_modulus_pa > 0.0, "finite and > 0")?;
        check(file, "wall.poisson_ratio", w.poisson_ratio, (0.0..0.5).contains(&w.poisson_ratio), "in [0, 0.5)")?;
        let m = &self.model;
        check(file, "model.restitution", m.restitution, m.restitution > 0.0 && m.restitution <= 1.0, "in (0, 1]")?;
        check(file, "model.sliding_friction", m.sliding_friction, m.sliding_friction >= 0.0, "finite and >= 0")?;
        check(file, "model.rolling_friction", m.rolling_friction, m.rolling_friction >= 0.0, "finite and >= 0")?;
        match (self.rig, &self.jar) {
            (Rig::Jar, None) => return Err(key_err(file, "jar", "rig = \"jar\" needs a [jar] table (straight_length_m, end_radius_m, depth_m)")),
            (Rig::Plate, Some(_)) => return Err(key_err(file, "jar", "[jar] is for rig = \"jar\" only; this rig is \"plate\"")),
            (Rig::Jar, Some(j)) => {
                check(file, "jar.straight_length_m", j.straight_length_m, j.straight_length_m >= 0.0, "finite and >= 0")?;
                check(file, "jar.end_radius_m", j.end_radius_m, j.end_radius_m > 0.0, "finite and > 0")?;
                check(file, "jar.depth_m", j.depth_m, j.depth_m > 0.0, "finite and > 0")?;
            }
            (Rig::Plate, None) => {}
        }
        if self.runs.is_empty() {
            return Err(key_err(file, "run", "no [[run]]: an experiment needs at least one run"));
        }
        let mut ids = std::collections::BTreeMap::new();
        for (k, r) in self.runs.iter().enumerate() {
            let key = |f: &str| format!("run[{k}].{f} (id = {})", r.id);
            if let Some(prev) = ids.insert(r.id, k) {
                return Err(key_err(file, format!("run[{k}].id"), format!("id {} is already used by run[{prev}]", r.id)));
            }
            for (name, v) in [("position_m", r.position_m), ("velocity_m_s", r.velocity_m_s), ("angular_velocity_rad_s", r.angular_velocity_rad_s)] {
                for (a, x) in v.iter().enumerate() {
                    check(file, &key(&format!("{name}[{a}]")), *x, true, "finite")?;
                }
            }
            check(file, &key("duration_s"), r.duration_s, r.duration_s > 0.0 && r.duration_s <= 600.0, "in (0, 600] s")?;
            let cfg = self.world_config(1e-6, 0.0);
            let p = Vec3::from_array(r.position_m);
            if !cfg.walls.contains_ball(&cfg.jar, p, self.radius()) {
                return Err(key_err(
                    file,
                    key("position_m"),
                    format!("a ball of diameter {} m at {:?} touches or crosses a wall of the {} rig", b.diameter_m, r.position_m, if self.rig == Rig::Plate { "plate" } else { "jar" }),
                ));
            }
        }
        Ok(())
    }

    pub fn radius(&self) -> f64 {
        0.5 * self.ball.diameter_m
    }

    /// Ball mass [kg].
    pub fn mass(&self) -> f64 {
        let r = self.radius();
        self.ball.density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r
    }

    pub fn gravity(&self) -> Vec3 {
        Vec3::from_array(self.gravity_m_s2)
    }

    pub fn baseline(&self) -> Coefficients {
        Coefficients {
            restitution: self.model.restitution,
            sliding_friction: self.model.sliding_friction,
            rolling_friction: self.model.rolling_friction,
        }
    }

    pub fn stadium(&self) -> Stadium {
        match &self.jar {
            Some(j) => Stadium { straight_length_m: j.straight_length_m, end_radius_m: j.end_radius_m, depth_m: j.depth_m },
            None => Stadium::EMAX_125ML,
        }
    }

    /// Largest normal impact speed any run can reach [m/s]: its initial speed plus a fall
    /// through the whole rig (the start height over the plate, the jar's extent), with 20 %
    /// margin; the kernel checks its time step against it.
    pub fn max_impact_speed(&self) -> f64 {
        let g = self.gravity().norm();
        let r = self.radius();
        let mut v_max: f64 = 0.1;
        for run in &self.runs {
            let h = match self.rig {
                Rig::Plate => (run.position_m[2] - r).max(0.0),
                Rig::Jar => {
                    let s = self.stadium();
                    s.straight_length_m + 2.0 * s.end_radius_m + s.depth_m
                }
            };
            let v0 = Vec3::from_array(run.velocity_m_s).norm() + Vec3::from_array(run.angular_velocity_rad_s).norm() * r;
            v_max = v_max.max(v0 + (2.0 * g * h).sqrt());
        }
        1.2 * v_max
    }

    /// The kernel's world for this rig at time step `dt`, with air drag `drag` (the baseline has
    /// none): the plate (jar amplitude 0) or the jar at rest with its centre at the origin.
    pub fn world_config(&self, dt: f64, max_impact_speed: f64) -> WorldConfig {
        let b = &self.ball;
        let w = &self.wall;
        WorldConfig {
            dt,
            gravity: self.gravity(),
            jar: self.stadium(),
            walls: match self.rig {
                Rig::Plate => WallShape::Plate,
                Rig::Jar => WallShape::Jar,
            },
            amplitude_m: 0.0,
            ball: Material { youngs_modulus_pa: b.youngs_modulus_pa, poisson_ratio: b.poisson_ratio, density_kg_m3: b.density_kg_m3 },
            wall: Material { youngs_modulus_pa: w.youngs_modulus_pa, poisson_ratio: w.poisson_ratio, density_kg_m3: b.density_kg_m3 },
            limits: StepLimits { max_impact_speed_m_s: max_impact_speed, ..StepLimits::default() },
            grid_every: 0,
            drag: Drag::default(),
            ..WorldConfig::default()
        }
    }

    /// The largest time step the kernel accepts for this experiment's ball (Rayleigh and Hertz
    /// limits at [`Experiment::max_impact_speed`]), as a step of 9.5e-7 s × 2^k, at most 1.9e-6 s.
    pub fn largest_time_step(&self) -> Option<f64> {
        let v = self.max_impact_speed();
        [1.9e-6, 9.5e-7, 4.75e-7, 2.375e-7, 1.1875e-7].into_iter().find(|&dt| self.world_config(dt, v).check_time_step(self.radius()).is_ok())
    }

    /// The unit "height" direction of the rig: the plate normal (+z) for drops, −ĝ in the jar.
    pub fn up(&self) -> Vec3 {
        match self.rig {
            Rig::Plate => Vec3::new(0.0, 0.0, 1.0),
            Rig::Jar => self.gravity() * (-1.0 / self.gravity().norm()),
        }
    }
}

/// Where an experiment came from, for messages.
#[derive(Clone, Debug)]
pub struct Source {
    pub experiment: PathBuf,
    pub measured: PathBuf,
}
