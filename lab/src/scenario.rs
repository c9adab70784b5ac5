//! Scenarios in TOML: every key in SI units and named so, unknown keys refused, every value
//! checked with an error naming the file, the key and what was expected.

use crate::error::LabError;
use millstone_kernel::collisions::PaperTangential;
use millstone_kernel::fill::{ball_count_for_fill, TABLE4_JAR_VOLUME_M3};
use millstone_kernel::timestep::StepLimits;
use millstone_kernel::{Coefficients, Material, Stadium, Vec3, WorldConfig};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A simulation scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free-text name; also the default output folder `out/<name>`.
    pub name: String,
    #[serde(default)]
    pub jar: JarSection,
    pub balls: BallsSection,
    /// Ball material.
    #[serde(default)]
    pub material: MaterialSection,
    /// Wall material.
    #[serde(default)]
    pub wall: WallSection,
    pub coefficients: CoefficientsSection,
    /// An extended contact model (what `millstone diagnose --model-out` writes); absent: the
    /// paper's Hertz–Mindlin model with constant rolling torque.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<crate::diagnose::model::ModelSection>,
    pub run: RunSection,
    #[serde(default)]
    pub output: OutputSection,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JarSection {
    pub straight_length_m: f64,
    pub end_radius_m: f64,
    pub depth_m: f64,
    /// Orbit radius A [m].
    pub amplitude_m: f64,
    /// Largest |dΩ/dt| of the rpm ramp [rad/s²].
    pub ramp_rad_s2: f64,
    /// A triangle-mesh wall (ASCII or binary STL, jar frame: centred like the stadium, normals
    /// into the jar) in place of the analytic stadium; relative to the scenario file's folder.
    /// The stadium's dimensions still give the fill lattice, the maps and the fill volume.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh_file: Option<PathBuf>,
    /// Metres per file unit (1 for metres, 0.001 for millimetres); default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh_scale: Option<f64>,
    /// A wall contact's tangential history across the triangles of a smooth patch: "carry"
    /// (one contact per patch, the default) or "reset" (a new contact on each triangle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh_history: Option<String>,
    /// Triangles joined at less than this angle form one smooth patch (one contact) [deg];
    /// default 20; 0.256 is LIGGGHTS' coplanarity (each facet of a curved wall its own patch).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh_smooth_angle_deg: Option<f64>,
    /// Which edge and vertex contacts count beside the face contacts: "nearest" (the ball's
    /// nearest points only, the default) or "liggghts" (an edge or vertex contact counts when
    /// LIGGGHTS marks that feature active on its triangle; `EdgeContacts` in the kernel).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh_edges: Option<String>,
    /// The jar's walls: "analytic" (the stadium's exact surfaces, the default) or "paper" (the
    /// stadium faceted as the paper's Table 1 meshes its CAD jar: `crate::mesh::PAPER_FACETS`
    /// facets per semicircle, built in memory; `docs/mesh.md`). Not with `mesh_file`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<String>,
    /// Facets per semicircle of the curved ends for `shape = "paper"` (default: what Table 1's
    /// criteria give, 12); the band the criteria leave open is 12–24.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub facets_per_semicircle: Option<usize>,
}

impl Default for JarSection {
    fn default() -> Self {
        let s = Stadium::EMAX_125ML;
        JarSection {
            straight_length_m: s.straight_length_m,
            end_radius_m: s.end_radius_m,
            depth_m: s.depth_m,
            amplitude_m: 0.017,
            ramp_rad_s2: 500.0,
            mesh_file: None,
            mesh_scale: None,
            mesh_history: None,
            mesh_smooth_angle_deg: None,
            mesh_edges: None,
            shape: None,
            facets_per_semicircle: None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BallsSection {
    pub diameter_m: f64,
    /// Fill ratio f_r: ball volume over jar volume (Table 4). Give this or `count`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fill_ratio: Option<f64>,
    /// Number of balls. Give this or `fill_ratio`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<usize>,
    /// Jar volume the fill ratio refers to [m³]; default: the volume Table 4's counts imply
    /// (125.05 ml, see `millstone_kernel::fill`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fill_volume_m3: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSection {
    pub density_kg_m3: f64,
    pub youngs_modulus_pa: f64,
    pub poisson_ratio: f64,
}

impl Default for MaterialSection {
    fn default() -> Self {
        let m = Material::STEEL_SOFT;
        MaterialSection { density_kg_m3: m.density_kg_m3, youngs_modulus_pa: m.youngs_modulus_pa, poisson_ratio: m.poisson_ratio }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSection {
    pub youngs_modulus_pa: f64,
    pub poisson_ratio: f64,
}

impl Default for WallSection {
    fn default() -> Self {
        let m = Material::STEEL_SOFT;
        WallSection { youngs_modulus_pa: m.youngs_modulus_pa, poisson_ratio: m.poisson_ratio }
    }
}

/// A named coefficient set of Table 2 (`standard`, `calibrated`), explicit values, or a set
/// with some values overridden.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoefficientsSection {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub set: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restitution: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sliding_friction: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling_friction: Option<f64>,
    /// `[coefficients.ball_wall]`: values for the ball–wall contacts that override the
    /// ball–ball ones (each key left out keeps the ball–ball value).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ball_wall: Option<KindCoefficients>,
}

/// Per-kind coefficient overrides.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KindCoefficients {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restitution: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sliding_friction: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling_friction: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    pub rpm: f64,
    /// Settling time with the jar at rest [s] (paper: 5).
    pub settle_s: f64,
    /// Driven time at the rpm, after the ramp, over which every statistic is taken [s]
    /// (paper: 15). The ramp to the rpm (Ω / `jar.ramp_rad_s2`) comes on top.
    pub drive_s: f64,
    #[serde(default = "default_dt")]
    pub dt_s: f64,
    #[serde(default = "default_seed")]
    pub seed: u64,
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: [f64; 3],
    /// Largest rpm a command may ask for (the Emax's 2000 by default); also sets the impact
    /// speed the time-step check assumes.
    #[serde(default = "default_max_rpm")]
    pub max_rpm: f64,
}

fn default_dt() -> f64 {
    9.5e-7
}
fn default_seed() -> u64 {
    1
}
fn default_gravity() -> [f64; 3] {
    [0.0, -9.81, 0.0]
}
fn default_max_rpm() -> f64 {
    2000.0
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Output folder; default `out/<name>`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dir: Option<PathBuf>,
    /// Interval of the CSV time series [s of simulated time].
    #[serde(default = "default_series")]
    pub series_every_s: f64,
    /// Steps between samples of the occupancy / granular-temperature grid.
    #[serde(default = "default_grid")]
    pub grid_every_steps: u32,
    /// Write PNG and SVG plots.
    #[serde(default = "default_true")]
    pub plots: bool,
    /// Which reading of Eq. (18) results.json's `paper` block reports as `mean_tangential_j`:
    /// "with_sliding" (the default), "applied", "uncapped" or "scaled"
    /// (`millstone_kernel::collisions::PaperTangential`); every reading is in
    /// `paper.tangential_readings` whatever this says. An output choice: the run is the same.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper_tangential: Option<String>,
}

fn default_series() -> f64 {
    1e-3
}
fn default_grid() -> u32 {
    100
}
fn default_true() -> bool {
    true
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection { dir: None, series_every_s: default_series(), grid_every_steps: default_grid(), plots: true, paper_tangential: None }
    }
}

fn invalid(file: &Path, key: &str, value: impl std::fmt::Display, expected: &str) -> LabError {
    LabError::Invalid {
        file: file.to_path_buf(),
        key: key.to_string(),
        value: crate::error::visible(&value.to_string()),
        expected: crate::error::one_line(expected),
    }
}

fn check(file: &Path, key: &str, v: f64, ok: bool, expected: &str) -> Result<(), LabError> {
    if v.is_finite() && ok { Ok(()) } else { Err(invalid(file, key, crate::error::num(v), expected)) }
}

/// Most cells of the fill lattice a jar may span (its bounding box over the FCC cell of its
/// balls): placing the charge looks at every site 64 times; 10⁵ cells (1 mm balls in the
/// Emax jar need 7·10⁴) take well under a second.
pub const MAX_LATTICE_CELLS: f64 = 1e5;

impl Scenario {
    /// Reads and checks a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, LabError> {
        let text = crate::error::read_text(path)?;
        Scenario::parse(&text, path)
    }

    /// Parses and checks scenario text; `file` names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<Scenario, LabError> {
        let mut s: Scenario = toml::from_str(text).map_err(|e| crate::error::toml_error(file, text, &e))?;
        // The mesh file: relative to the scenario's folder, kept absolute (the scenario is
        // written again elsewhere: sweep cases, seeds, checkpoints).
        if let Some(m) = &s.jar.mesh_file {
            let joined = file.parent().unwrap_or(Path::new(".")).join(m);
            let abs = joined.canonicalize().map_err(|e| invalid(file, "jar.mesh_file", format!("\"{}\"", m.display()), &format!("a readable STL file ({}: {e})", joined.display())))?;
            s.jar.mesh_file = Some(abs);
        }
        s.validate(file)?;
        Ok(s)
    }

    /// Checks every value; the errors name the file and the key.
    pub fn validate(&self, file: &Path) -> Result<(), LabError> {
        let j = &self.jar;
        check(file, "jar.straight_length_m", j.straight_length_m, j.straight_length_m >= 0.0, "finite and >= 0")?;
        check(file, "jar.end_radius_m", j.end_radius_m, j.end_radius_m > 0.0, "finite and > 0")?;
        check(file, "jar.depth_m", j.depth_m, j.depth_m > 0.0, "finite and > 0")?;
        check(file, "jar.amplitude_m", j.amplitude_m, j.amplitude_m >= 0.0, "finite and >= 0")?;
        check(file, "jar.ramp_rad_s2", j.ramp_rad_s2, j.ramp_rad_s2 > 0.0, "finite and > 0")?;
        crate::mesh::validate(self, file)?;
        let b = &self.balls;
        check(file, "balls.diameter_m", b.diameter_m, b.diameter_m > 0.0, "finite and > 0")?;
        match (b.fill_ratio, b.count) {
            (Some(_), Some(_)) => return Err(invalid(file, "balls.count", b.count.unwrap(), "either `fill_ratio` or `count`, not both")),
            (None, None) => return Err(invalid(file, "balls", "no fill_ratio or count", "`fill_ratio` (0 < f_r, as many balls as the jar's fill lattice holds) or `count`")),
            (Some(f), None) => check(file, "balls.fill_ratio", f, f > 0.0 && f < 1.0, "in (0, 1), and as many balls as the jar's fill lattice holds")?,
            (None, Some(n)) => {
                if n == 0 {
                    return Err(invalid(file, "balls.count", n, &format!("in 1..={}", crate::sim::MAX_BALLS)));
                }
            }
        }
        if let Some(v) = b.fill_volume_m3 {
            check(file, "balls.fill_volume_m3", v, v > 0.0, "finite and > 0")?;
        }
        let m = &self.material;
        check(file, "material.density_kg_m3", m.density_kg_m3, m.density_kg_m3 > 0.0, "finite and > 0")?;
        check(file, "material.youngs_modulus_pa", m.youngs_modulus_pa, m.youngs_modulus_pa > 0.0, "finite and > 0")?;
        check(file, "material.poisson_ratio", m.poisson_ratio, (0.0..0.5).contains(&m.poisson_ratio), "in [0, 0.5)")?;
        let w = &self.wall;
        check(file, "wall.youngs_modulus_pa", w.youngs_modulus_pa, w.youngs_modulus_pa > 0.0, "finite and > 0")?;
        check(file, "wall.poisson_ratio", w.poisson_ratio, (0.0..0.5).contains(&w.poisson_ratio), "in [0, 0.5)")?;
        self.wall_coefficient_values(file)?;
        self.conventions(file)?;
        if let Some(m) = &self.model {
            m.validate().map_err(|(key, msg)| invalid(file, &key, "", &msg))?;
            if m.bridge.is_some() && self.jar.mesh_file.is_some() {
                return Err(invalid(file, "model.bridge", "", "no [model.bridge] with jar.mesh_file: liquid bridges act on the analytic walls only"));
            }
        }
        let r = &self.run;
        check(file, "run.max_rpm", r.max_rpm, r.max_rpm > 0.0, "finite and > 0")?;
        check(file, "run.rpm", r.rpm, r.rpm >= 0.0 && r.rpm <= r.max_rpm, &format!("in [0, run.max_rpm = {}]", r.max_rpm))?;
        check(file, "run.settle_s", r.settle_s, r.settle_s >= 0.0, "finite and >= 0")?;
        check(file, "run.drive_s", r.drive_s, r.drive_s > 0.0, "finite and > 0")?;
        check(file, "run.dt_s", r.dt_s, r.dt_s > 0.0 && r.dt_s < 1e-3, "in (0, 1e-3)")?;
        for (k, g) in r.gravity_m_s2.iter().enumerate() {
            check(file, &format!("run.gravity_m_s2[{k}]"), *g, true, "finite")?;
        }
        let o = &self.output;
        check(file, "output.series_every_s", o.series_every_s, o.series_every_s > 0.0, "finite and > 0")?;
        self.paper_tangential(file)?;
        if o.grid_every_steps == 0 {
            return Err(invalid(file, "output.grid_every_steps", 0, "at least 1 (steps between samples of the occupancy and temperature maps)"));
        }
        self.check_placeable(file)?;
        // The kernel checks the rest (time step against the Rayleigh and Hertz times, fit).
        let cfg = self.world_config();
        cfg.check_time_step(0.5 * b.diameter_m).map_err(|e| invalid(file, "run.dt_s", r.dt_s, &e.to_string()))?;
        Ok(())
    }

    /// The charge must have balls, fit the lab's world and fit the jar's fill lattice (the
    /// documented fill range is the one that can be placed: this check).
    fn check_placeable(&self, file: &Path) -> Result<(), LabError> {
        let b = &self.balls;
        let n = self.ball_count();
        let key = if b.count.is_some() { "balls.count" } else { "balls.fill_ratio" };
        let value = b.fill_ratio.map(|f| f.to_string()).unwrap_or_else(|| n.to_string());
        if n == 0 {
            return Err(invalid(
                file,
                key,
                &value,
                &format!("at least one ball: fill_ratio × jar volume / ball volume rounds to 0 balls of {} mm", b.diameter_m * 1e3),
            ));
        }
        if n > crate::sim::MAX_BALLS {
            return Err(invalid(file, key, &value, &format!("at most {} balls (this one gives {n})", crate::sim::MAX_BALLS)));
        }
        let cfg = self.world_config();
        let fill = crate::mesh::fill_stadium(self);
        let a = b.diameter_m * (1.0 + millstone_kernel::fill::LATTICE_GAP) * std::f64::consts::SQRT_2;
        let cells = [fill.straight_length_m + 2.0 * fill.end_radius_m, 2.0 * fill.end_radius_m, fill.depth_m].iter().map(|l| l / a + 3.0).product::<f64>();
        if !(cells <= MAX_LATTICE_CELLS) {
            return Err(invalid(
                file,
                "jar.straight_length_m",
                crate::error::num(self.jar.straight_length_m),
                &format!(
                    "a jar of at most {MAX_LATTICE_CELLS:e} fill-lattice cells of {} mm balls (this one spans {cells:.3e}: far larger than its balls)",
                    b.diameter_m * 1e3
                ),
            ));
        }
        let sites = lattice_sites(&fill, 0.5 * b.diameter_m, cfg.gravity);
        if sites < n {
            let requested = n;
            let most = match b.fill_ratio {
                Some(f) => format!(" (fill_ratio ≤ {:.3})", f * sites as f64 / requested as f64),
                None => String::new(),
            };
            return Err(invalid(
                file,
                key,
                &value,
                &format!("a charge the jar's fill lattice can hold: {requested} balls of {} mm requested, at most {sites} fit{most}", b.diameter_m * 1e3),
            ));
        }
        Ok(())
    }

    /// The coefficients: the named set with any explicit value overriding it.
    pub fn coefficient_values(&self, file: &Path) -> Result<Coefficients, LabError> {
        let c = &self.coefficients;
        let base = match c.set.as_deref() {
            Some("standard") => Some(Coefficients::STANDARD),
            Some("calibrated") => Some(Coefficients::CALIBRATED),
            Some(other) => return Err(invalid(file, "coefficients.set", format!("\"{other}\""), "\"standard\" or \"calibrated\"")),
            None => None,
        };
        let pick = |key: &str, v: Option<f64>, from: Option<f64>| -> Result<f64, LabError> {
            v.or(from).ok_or_else(|| invalid(file, &format!("coefficients.{key}"), "missing", "a value, or `set`"))
        };
        let out = Coefficients {
            restitution: pick("restitution", c.restitution, base.map(|b| b.restitution))?,
            sliding_friction: pick("sliding_friction", c.sliding_friction, base.map(|b| b.sliding_friction))?,
            rolling_friction: pick("rolling_friction", c.rolling_friction, base.map(|b| b.rolling_friction))?,
        };
        check_coefficients(file, "coefficients", &out)?;
        Ok(out)
    }

    /// The coefficients of ball–wall contacts: the ball–ball ones with `[coefficients.ball_wall]`
    /// over them.
    pub fn wall_coefficient_values(&self, file: &Path) -> Result<Coefficients, LabError> {
        let c = self.coefficient_values(file)?;
        let Some(w) = &self.coefficients.ball_wall else { return Ok(c) };
        let out = Coefficients {
            restitution: w.restitution.unwrap_or(c.restitution),
            sliding_friction: w.sliding_friction.unwrap_or(c.sliding_friction),
            rolling_friction: w.rolling_friction.unwrap_or(c.rolling_friction),
        };
        check_coefficients(file, "coefficients.ball_wall", &out)?;
        Ok(out)
    }

    /// The contact conventions of `[model]` (the paper's without one).
    pub fn conventions(&self, file: &Path) -> Result<millstone_kernel::law::Conventions, LabError> {
        match &self.model {
            None => Ok(millstone_kernel::law::Conventions::PAPER),
            Some(m) => m.conventions().map_err(|(key, value, expected)| invalid(file, &key, value, &expected)),
        }
    }

    /// The reading of Eq. (18) the `paper` block reports (`[output] paper_tangential`).
    pub fn paper_tangential(&self, file: &Path) -> Result<PaperTangential, LabError> {
        match self.output.paper_tangential.as_deref() {
            None => Ok(PaperTangential::default()),
            Some(name) => PaperTangential::ALL.into_iter().find(|r| r.name() == name).ok_or_else(|| {
                invalid(
                    file,
                    "output.paper_tangential",
                    format!("\"{name}\""),
                    "\"with_sliding\" (damping + Coulomb sliding work), \"applied\" (the damping applied), \"uncapped\" (−γ_t V_t before the Coulomb limit) or \"scaled\" (that term scaled with the trial force)",
                )
            }),
        }
    }

    /// A short label of the coefficient set.
    pub fn coefficient_label(&self) -> String {
        let c = &self.coefficients;
        match (&c.set, c.restitution, c.sliding_friction, c.rolling_friction, &c.ball_wall) {
            (Some(s), None, None, None, None) => s.clone(),
            _ => "explicit".into(),
        }
    }

    /// Number of balls (from the count or the fill ratio).
    pub fn ball_count(&self) -> usize {
        match (self.balls.count, self.balls.fill_ratio) {
            (Some(n), _) => n,
            (None, Some(f)) => {
                ball_count_for_fill(f, self.balls.fill_volume_m3.unwrap_or(TABLE4_JAR_VOLUME_M3), self.balls.diameter_m)
            }
            (None, None) => 0,
        }
    }

    /// Fill ratio: the given one, or the count's ball volume over the jar volume.
    pub fn fill_ratio(&self) -> f64 {
        match self.balls.fill_ratio {
            Some(f) => f,
            None => {
                let d = self.balls.diameter_m;
                self.ball_count() as f64 * std::f64::consts::PI * d * d * d / 6.0
                    / self.balls.fill_volume_m3.unwrap_or(TABLE4_JAR_VOLUME_M3)
            }
        }
    }

    pub fn stadium(&self) -> Stadium {
        Stadium { straight_length_m: self.jar.straight_length_m, end_radius_m: self.jar.end_radius_m, depth_m: self.jar.depth_m }
    }

    pub fn world_config(&self) -> WorldConfig {
        let m = &self.material;
        let w = &self.wall;
        WorldConfig {
            dt: self.run.dt_s,
            gravity: Vec3::from_array(self.run.gravity_m_s2),
            jar: self.stadium(),
            walls: millstone_kernel::WallShape::Jar,
            amplitude_m: self.jar.amplitude_m,
            max_angular_acceleration_rad_s2: self.jar.ramp_rad_s2,
            max_rpm: self.run.max_rpm,
            ball: Material { youngs_modulus_pa: m.youngs_modulus_pa, poisson_ratio: m.poisson_ratio, density_kg_m3: m.density_kg_m3 },
            wall: Material { youngs_modulus_pa: w.youngs_modulus_pa, poisson_ratio: w.poisson_ratio, density_kg_m3: m.density_kg_m3 },
            skin_fraction: 0.2,
            limits: StepLimits::default(),
            grid_every: self.output.grid_every_steps,
            drag: self.model.as_ref().map(|m| m.drag()).unwrap_or_default(),
            bridge: self.model.as_ref().map(|m| m.bridge()).unwrap_or_default(),
        }
    }

    /// Output folder.
    pub fn output_dir(&self) -> PathBuf {
        self.output.dir.clone().unwrap_or_else(|| PathBuf::from("out").join(sanitize(&self.name)))
    }

    /// A stable fingerprint of everything that determines the simulation (not the outputs).
    pub fn fingerprint(&self) -> u64 {
        let mut s = self.clone();
        s.output = OutputSection::default();
        s.run.drive_s = 0.0;
        let mut text = serde_json::to_string(&s).expect("scenario serialises").into_bytes();
        // The mesh's content, not only its path: an edited STL is another simulation.
        if let Some(bytes) = s.jar.mesh_file.as_ref().and_then(|p| std::fs::read(p).ok()) {
            text.extend_from_slice(&bytes);
        }
        fnv1a(&text)
    }

    /// Fingerprint of what the settling depends on: the scenario without its name, outputs,
    /// rpm and drive. Cases that differ only in those settle to the same state bit for bit
    /// (the jar is at rest until the settling ends), so a sweep settles them once.
    pub fn settle_fingerprint(&self) -> u64 {
        let mut s = self.clone();
        s.name = String::new();
        s.run.rpm = 0.0;
        s.fingerprint()
    }

    /// The scenario as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("scenario serialises to TOML")
    }
}

/// Sites of the fill lattice of balls of `radius` in `jar` under `gravity` (what
/// `place_lattice` finds room for; it does not depend on the seed), remembered per process:
/// finding them looks at every site 64 times, and sweeps, seeds and checkpoints check the same
/// jar again and again.
fn lattice_sites(jar: &Stadium, radius: f64, gravity: Vec3) -> usize {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static SITES: OnceLock<Mutex<HashMap<[u64; 7], usize>>> = OnceLock::new();
    let key = [jar.straight_length_m, jar.end_radius_m, jar.depth_m, radius, gravity.x, gravity.y, gravity.z].map(f64::to_bits);
    let memo = SITES.get_or_init(Default::default);
    if let Some(&n) = memo.lock().unwrap().get(&key) {
        return n;
    }
    let n = match millstone_kernel::fill::place_lattice(jar, radius, usize::MAX, 0, gravity, |_| Ok(())) {
        Err(millstone_kernel::ConfigError::FillDoesNotFit { sites, .. }) => sites,
        _ => usize::MAX,
    };
    memo.lock().unwrap().insert(key, n);
    n
}

fn check_coefficients(file: &Path, table: &str, c: &Coefficients) -> Result<(), LabError> {
    check(file, &format!("{table}.restitution"), c.restitution, c.restitution > 0.0 && c.restitution <= 1.0, "in (0, 1]")?;
    check(file, &format!("{table}.sliding_friction"), c.sliding_friction, c.sliding_friction >= 0.0, "finite and >= 0")?;
    check(file, &format!("{table}.rolling_friction"), c.rolling_friction, c.rolling_friction >= 0.0, "finite and >= 0")
}

/// Keeps letters, digits, '-', '_' and '.'; the rest becomes '_'.
pub fn sanitize(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect()
}

pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    h
}
