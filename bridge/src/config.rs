//! The bridge's configuration file (TOML): the scenario the kernel runs, how the run is paced
//! and where it writes, and what is published over ROS 2 and iceoryx2.
//!
//! Unknown keys are refused; every error names the file, the key and the value. Units are SI
//! and are part of each key's name; rates are in Hz of wall-clock time.

use std::fmt;
use std::path::{Path, PathBuf};

use millstone_kernel::{Coefficients, WorldConfig};
use serde::{Deserialize, Serialize};

/// Where in a file an error is, and a quoted value kept on one line (shared with the lab).
pub use millstone_msgs::text::{line_column, visible};

/// Why a configuration was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{}: cannot read: {source}", file.display())]
    Read { file: PathBuf, source: std::io::Error },
    /// TOML syntax, an unknown key, a wrong type, at this line and column (1-based).
    #[error("{}:{line}:{column}: {message}", file.display())]
    Parse { file: PathBuf, line: usize, column: usize, message: String },
    /// A value outside its domain.
    #[error("{}: {key} = {value}: expected {expected}", file.display())]
    Invalid { file: PathBuf, key: String, value: String, expected: String },
    /// A `--ros-args` rule or the environment (the message names the rule and the value).
    #[error("{0}")]
    RosArgs(String),
}

/// The whole file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeConfig {
    pub scenario: Scenario,
    #[serde(default)]
    pub run: Run,
    #[serde(default)]
    pub ros: Ros,
    #[serde(default)]
    pub dissipation: DissipationConfig,
    #[serde(default)]
    pub shm: Shm,
}

/// Coefficient set of Table 2.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CoefficientSet {
    /// Clean steel: e = 0.68, μ_s = 0.7, μ_r = 0.01.
    Standard,
    /// With the powder layer: e = 0.3, μ_s = 0.3, μ_r = 0.045.
    Calibrated,
}

impl CoefficientSet {
    pub fn coefficients(self) -> Coefficients {
        match self {
            CoefficientSet::Standard => Coefficients::STANDARD,
            CoefficientSet::Calibrated => Coefficients::CALIBRATED,
        }
    }
}

/// Most facets per semicircle of the paper's jar (`scenario.facets_per_semicircle`).
pub const MAX_FACETS: usize = 256;

/// What the kernel simulates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Ball diameter [m].
    pub ball_diameter_m: f64,
    /// Fraction of the jar volume the balls fill (Table 4's rule); or give `ball_count`.
    pub fill_ratio: Option<f64>,
    /// Number of balls; or give `fill_ratio`.
    pub ball_count: Option<usize>,
    pub coefficients: CoefficientSet,
    /// Initial rpm setpoint (the jar ramps up to it from rest).
    pub rpm: f64,
    /// Simulated time after which the statistics start anew [s] (0: never reset).
    #[serde(default)]
    pub settle_s: f64,
    /// Seed of the ball placement.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Time step [s].
    #[serde(default = "default_dt")]
    pub dt_s: f64,
    /// The jar's walls: `"analytic"` (the Emax stadium's exact walls, the default) or `"paper"`
    /// (the stadium faceted as the paper's Table 1 meshes its CAD jar, a triangle-mesh wall:
    /// `millstone_kernel::mesh::paper`, as the lab's `[jar] shape = "paper"`).
    #[serde(default, skip_serializing_if = "JarShape::is_analytic")]
    pub jar: JarShape,
    /// Facets per semicircle of the paper's jar (3..=256; default 12, Table 1's). Only with
    /// `jar = "paper"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub facets_per_semicircle: Option<usize>,
}

/// The jar's walls ([`Scenario::jar`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JarShape {
    /// The stadium's exact walls (two flat faces, a side of straight walls and half-cylinders).
    #[default]
    Analytic,
    /// The stadium faceted as the paper's Table 1: 12 facets per semicircle unless
    /// `facets_per_semicircle` says otherwise, each flat facet one contact.
    Paper,
}

impl JarShape {
    fn is_analytic(&self) -> bool {
        *self == JarShape::Analytic
    }
}

impl Scenario {
    /// Facets per semicircle of the paper's jar, `None` for the analytic jar.
    pub fn paper_facets(&self) -> Option<usize> {
        (self.jar == JarShape::Paper).then(|| self.facets_per_semicircle.unwrap_or(millstone_kernel::mesh::paper::FACETS))
    }
}

fn default_seed() -> u64 {
    1
}
fn default_dt() -> f64 {
    WorldConfig::default().dt
}

/// How the run is paced and where it writes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Run {
    /// Simulated time after which the bridge stops by itself [s] (0: run until stopped).
    pub duration_s: f64,
    /// Simulated time follows wall time (else free-running).
    pub realtime: bool,
    /// Directory under which each run writes its own `run-…` directory.
    pub out_dir: PathBuf,
}

impl Default for Run {
    fn default() -> Self {
        Run { duration_s: 0.0, realtime: false, out_dir: PathBuf::from("out/bridge") }
    }
}

/// ROS 2 side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ros {
    pub enabled: bool,
    /// The node's fully qualified name and the namespace of its topics (`/mill/jar_pose`).
    pub namespace: String,
    /// DDS domain, 0–232; unset: `ROS_DOMAIN_ID`, else 0 (as ROS 2).
    pub domain_id: Option<u16>,
    /// Publish simulated time on `/clock`: `true` always, `false` never; unset: unless
    /// another node already publishes it when the bridge starts (a second bridge on one
    /// graph leaves `/clock` to the first). See [`crate::ros`].
    pub publish_clock: Option<bool>,
    /// tf2 frame names.
    pub frames: Frames,
    pub rates_hz: Rates,
    /// QoS per topic (`[ros.qos.ball_states] reliability = "reliable"`), see [`QOS_TOPICS`].
    pub qos: std::collections::BTreeMap<String, QosKeys>,
    /// Topic remaps from `--ros-args -r from:=to` (not a TOML key).
    #[serde(skip)]
    pub remaps: Vec<(String, String)>,
}

impl Default for Ros {
    fn default() -> Self {
        Ros {
            enabled: true,
            namespace: "/mill".into(),
            domain_id: None,
            publish_clock: None,
            frames: Frames::default(),
            rates_hz: Rates::default(),
            qos: Default::default(),
            remaps: Vec::new(),
        }
    }
}

/// The tf2 frames: `world` → `orbit_centre` (static) → `jar` (moves on the orbit, does not
/// turn). The kernel's coordinates are the `world` frame. Every frame the bridge names is
/// `<prefix>/<frame>` (see [`Frames::prefixed`]), so that bridges sharing `/tf` keep theirs apart.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Frames {
    /// Put before each frame name with a `/` (`m2` gives `m2/jar`); `""`: none. Unset: the
    /// node's namespace without its leading slash (`/m2/mill` gives `m2`; the default node
    /// `/mill` is in `/`, so none), as tf prefixes are set in ROS 2 multi-robot set-ups.
    pub prefix: Option<String>,
    /// The kernel's coordinates: ball positions (`balls`, `ball_states`) are in this frame.
    pub world: String,
    /// The orbit's centre (fixed in `world`): `jar_pose` is in this frame.
    pub orbit_centre: String,
    /// The jar's centre, axes parallel to `world`: the jar outline marker is in this frame.
    pub jar: String,
}

impl Default for Frames {
    fn default() -> Self {
        Frames { prefix: None, world: "world".into(), orbit_centre: "orbit_centre".into(), jar: "jar".into() }
    }
}

impl Frames {
    /// The frame names as published by the node `node` (fully qualified): each with the
    /// prefix, and no prefix of its own.
    pub fn prefixed(&self, node: &str) -> Frames {
        let prefix = match &self.prefix {
            Some(p) => p.clone(),
            None => crate::rosargs::split_fqn(node).0.trim_matches('/').to_string(),
        };
        let with = |f: &str| if prefix.is_empty() { f.to_string() } else { format!("{prefix}/{f}") };
        Frames { prefix: Some(String::new()), world: with(&self.world), orbit_centre: with(&self.orbit_centre), jar: with(&self.jar) }
    }
}

/// DDS reliability of a topic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QosReliability {
    Reliable,
    BestEffort,
}

/// DDS durability of a topic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QosDurability {
    Volatile,
    TransientLocal,
}

/// One topic's QoS in the file: every key optional, the topic's default for the rest.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QosKeys {
    pub reliability: Option<QosReliability>,
    pub durability: Option<QosDurability>,
    /// Keep-last depth, 1 to 10 000.
    pub depth: Option<u32>,
}

/// A topic's QoS (keep last `depth`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Qos {
    pub reliability: QosReliability,
    pub durability: QosDurability,
    pub depth: u32,
}

/// The topics whose QoS `[ros.qos.<topic>]` sets, with their defaults: ROS's default profile
/// (reliable, volatile, keep last 10), ROS's sensor-data profile for `ball_states` (best
/// effort, volatile, keep last 5), latched (reliable, transient local, keep last 1) for
/// `tf_static` and `rpm_setpoint`, keep last 100 for `tf`. `cmd_rpm` is the subscription.
pub const QOS_TOPICS: [(&str, Qos); 11] = {
    use QosDurability::*;
    use QosReliability::*;
    const DEFAULT: Qos = Qos { reliability: Reliable, durability: Volatile, depth: 10 };
    const LATCHED: Qos = Qos { reliability: Reliable, durability: TransientLocal, depth: 1 };
    [
        ("clock", DEFAULT),
        ("tf", Qos { depth: 100, ..DEFAULT }),
        ("tf_static", LATCHED),
        ("jar_pose", DEFAULT),
        ("joint_states", DEFAULT),
        ("rpm_setpoint", LATCHED),
        ("balls", DEFAULT),
        ("ball_states", Qos { reliability: BestEffort, durability: Volatile, depth: 5 }),
        ("dissipation", DEFAULT),
        ("diagnostics", DEFAULT),
        ("cmd_rpm", DEFAULT),
    ]
};

/// Wall-clock publishing rates [Hz]; 0 turns a topic off.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Rates {
    pub clock: f64,
    pub jar_pose: f64,
    pub balls: f64,
    pub ball_states: f64,
    pub dissipation: f64,
    /// `/tf` (orbit_centre → jar); `/tf_static` is sent once, latched.
    pub tf: f64,
    /// `joint_states` (sensor_msgs/JointState of the orbit joint).
    pub joint_states: f64,
    /// `/diagnostics` (real-time factor, lag, ...).
    pub diagnostics: f64,
}

impl Default for Rates {
    fn default() -> Self {
        Rates {
            clock: 50.0,
            jar_pose: 30.0,
            balls: 10.0,
            ball_states: 5.0,
            dissipation: 5.0,
            tf: 30.0,
            joint_states: 30.0,
            diagnostics: 1.0,
        }
    }
}

/// The rolling dissipation window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DissipationConfig {
    /// Window length in simulated time [s].
    pub window_s: f64,
    /// The window slides by window_s / samples_per_window.
    pub samples_per_window: u32,
}

impl Default for DissipationConfig {
    fn default() -> Self {
        DissipationConfig { window_s: 0.1, samples_per_window: 10 }
    }
}

/// Shared memory (iceoryx2) side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Shm {
    pub enabled: bool,
    /// Prefix of the service names (`<prefix>/ball_frame`, …); default `millstone` + the ROS
    /// namespace, e.g. `millstone/mill`.
    pub service_prefix: Option<String>,
    /// Publish the full ball state every this many steps.
    pub ball_frame_every_steps: u64,
}

impl Default for Shm {
    fn default() -> Self {
        Shm { enabled: true, service_prefix: None, ball_frame_every_steps: 1000 }
    }
}

impl BridgeConfig {
    /// Reads and checks a configuration file.
    pub fn load(path: &Path) -> Result<(BridgeConfig, String), ConfigError> {
        let bytes = std::fs::read(path).map_err(|source| ConfigError::Read { file: path.into(), source })?;
        let text = text_of(&bytes, path)?.to_string();
        let cfg = BridgeConfig::parse(&text, path)?;
        Ok((cfg, text))
    }

    /// Parses and checks configuration text; `file` is the name errors carry.
    pub fn parse(text: &str, file: &Path) -> Result<BridgeConfig, ConfigError> {
        let cfg: BridgeConfig = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map(|s| line_column(text, s.start)).unwrap_or((1, 1));
            // On one line: the library's lines joined, the control characters of a quoted value
            // (`"calib\rated"`) escaped.
            let message = visible(&e.message().lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; "));
            ConfigError::Parse { file: file.into(), line, column, message }
        })?;
        cfg.validate(file)?;
        Ok(cfg)
    }

    fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        let bad = |key: &str, value: &dyn fmt::Display, expected: &str| ConfigError::Invalid {
            file: file.into(),
            key: key.into(),
            value: value.to_string(),
            expected: expected.into(),
        };
        let s = &self.scenario;
        let max_rpm = WorldConfig::default().max_rpm;
        if !(s.ball_diameter_m.is_finite() && s.ball_diameter_m > 0.0 && s.ball_diameter_m < 0.04) {
            return Err(bad(
                "scenario.ball_diameter_m",
                &s.ball_diameter_m,
                "a diameter in metres, > 0 and < 0.04 (the jar is 40 mm wide)",
            ));
        }
        match (s.fill_ratio, s.ball_count) {
            (Some(_), Some(_)) => {
                return Err(bad(
                    "scenario.fill_ratio",
                    &"(set, with ball_count)",
                    "either fill_ratio or ball_count, not both",
                ));
            }
            (None, None) => return Err(bad("scenario.fill_ratio", &"(missing)", "fill_ratio or ball_count")),
            (Some(f), None) if !(f.is_finite() && f > 0.0 && f < 0.74) => {
                return Err(bad("scenario.fill_ratio", &f, "a fraction of the jar volume in (0, 0.74)"));
            }
            (None, Some(n)) if n == 0 || n > millstone_msgs::shm::BALL_CAPACITY => {
                return Err(bad("scenario.ball_count", &n, "1 to 1024 balls (the bridge's world capacity)"));
            }
            _ => {}
        }
        if !(s.rpm.is_finite() && (0.0..=max_rpm).contains(&s.rpm)) {
            return Err(bad("scenario.rpm", &s.rpm, "a number in [0, 2000]"));
        }
        if !(s.settle_s.is_finite() && s.settle_s >= 0.0) {
            return Err(bad("scenario.settle_s", &s.settle_s, "seconds >= 0"));
        }
        if !(s.dt_s.is_finite() && s.dt_s > 0.0 && s.dt_s < 1e-4) {
            return Err(bad("scenario.dt_s", &s.dt_s, "seconds in (0, 1e-4)"));
        }
        match (s.jar, s.facets_per_semicircle) {
            (JarShape::Analytic, Some(n)) => {
                return Err(bad("scenario.facets_per_semicircle", &n, "only with jar = \"paper\" (the analytic jar has no facets)"));
            }
            (JarShape::Paper, Some(n)) if !(3..=MAX_FACETS).contains(&n) => {
                return Err(bad("scenario.facets_per_semicircle", &n, "in 3..=256 (Table 1's criteria give 12; the band they leave open is 12-24)"));
            }
            _ => {}
        }
        let r = &self.run;
        if !(r.duration_s.is_finite() && r.duration_s >= 0.0) {
            return Err(bad("run.duration_s", &r.duration_s, "seconds >= 0 (0: until stopped)"));
        }
        let ros = &self.ros;
        if ros_client_name(&ros.namespace).is_none() {
            return Err(bad(
                "ros.namespace",
                &format!("{:?}", ros.namespace),
                "an absolute ROS name like \"/mill\" (letters, digits, _; no trailing /)",
            ));
        }
        if let Some(d) = ros.domain_id
            && d > 232
        {
            return Err(bad("ros.domain_id", &d, "a DDS domain id in 0..=232"));
        }
        for (key, f) in [
            ("ros.frames.world", &ros.frames.world),
            ("ros.frames.orbit_centre", &ros.frames.orbit_centre),
            ("ros.frames.jar", &ros.frames.jar),
        ] {
            if f.is_empty() || f.starts_with('/') || f.chars().any(|c| c.is_whitespace()) {
                return Err(bad(key, &format!("{f:?}"), "a tf2 frame name like \"jar\" (no leading /, no spaces)"));
            }
        }
        if let Some(p) = &ros.frames.prefix
            && (p.starts_with('/') || p.ends_with('/') || p.contains("//") || p.chars().any(|c| c.is_whitespace()))
        {
            return Err(bad(
                "ros.frames.prefix",
                &format!("{p:?}"),
                "a tf2 frame prefix like \"m2\" (no leading or trailing /, no spaces; \"\" for none)",
            ));
        }
        let fr = &ros.frames;
        if fr.world == fr.orbit_centre || fr.world == fr.jar || fr.orbit_centre == fr.jar {
            let given = format!("world {:?}, orbit_centre {:?}, jar {:?}", fr.world, fr.orbit_centre, fr.jar);
            return Err(bad("ros.frames", &given, "three different frame names"));
        }
        let r = &ros.rates_hz;
        for (key, v) in [
            ("ros.rates_hz.clock", r.clock),
            ("ros.rates_hz.jar_pose", r.jar_pose),
            ("ros.rates_hz.balls", r.balls),
            ("ros.rates_hz.ball_states", r.ball_states),
            ("ros.rates_hz.dissipation", r.dissipation),
            ("ros.rates_hz.tf", r.tf),
            ("ros.rates_hz.joint_states", r.joint_states),
            ("ros.rates_hz.diagnostics", r.diagnostics),
        ] {
            if !(v.is_finite() && (0.0..=1000.0).contains(&v)) {
                return Err(bad(key, &v, "a rate in Hz in [0, 1000] (0: off)"));
            }
        }
        for (topic, k) in &ros.qos {
            if !QOS_TOPICS.iter().any(|(t, _)| t == topic) {
                let known: Vec<&str> = QOS_TOPICS.iter().map(|(t, _)| *t).collect();
                return Err(bad(&format!("ros.qos.{topic}"), &"(a table)", &format!("one of the topics {}", known.join(", "))));
            }
            if let Some(d) = k.depth
                && !(1..=10_000).contains(&d)
            {
                return Err(bad(&format!("ros.qos.{topic}.depth"), &d, "a keep-last depth in 1..=10000"));
            }
        }
        let d = &self.dissipation;
        if !(d.window_s.is_finite() && d.window_s > 0.0) {
            return Err(bad("dissipation.window_s", &d.window_s, "seconds > 0"));
        }
        if !(1..=1000).contains(&d.samples_per_window) {
            return Err(bad("dissipation.samples_per_window", &d.samples_per_window, "1 to 1000"));
        }
        if d.window_s / (d.samples_per_window as f64) < s.dt_s {
            return Err(bad("dissipation.window_s", &d.window_s, "at least samples_per_window time steps"));
        }
        if self.shm.ball_frame_every_steps == 0 {
            return Err(bad("shm.ball_frame_every_steps", &0, "a number of steps >= 1"));
        }
        if let Some(p) = &self.shm.service_prefix
            && (p.is_empty() || p.starts_with('/') || p.ends_with('/') || p.contains("//"))
        {
            return Err(bad("shm.service_prefix", &format!("{p:?}"), "a service name prefix like \"millstone/mill\""));
        }
        Ok(())
    }

    /// The QoS of one of [`QOS_TOPICS`]: its default, with what `[ros.qos.<topic>]` sets.
    pub fn qos(&self, topic: &str) -> Qos {
        let base = QOS_TOPICS.iter().find(|(t, _)| *t == topic).map(|(_, q)| *q).expect("a known topic");
        match self.ros.qos.get(topic) {
            None => base,
            Some(k) => Qos {
                reliability: k.reliability.unwrap_or(base.reliability),
                durability: k.durability.unwrap_or(base.durability),
                depth: k.depth.unwrap_or(base.depth),
            },
        }
    }

    /// Steps between two samples of the dissipation window.
    pub fn sample_every_steps(&self) -> u64 {
        let d = &self.dissipation;
        ((d.window_s / d.samples_per_window as f64 / self.scenario.dt_s).round() as u64).max(1)
    }

    /// The iceoryx2 service-name prefix.
    pub fn service_prefix(&self) -> String {
        match &self.shm.service_prefix {
            Some(p) => p.clone(),
            None => format!("millstone{}", self.ros.namespace),
        }
    }

    /// Applies `--ros-args`: the node's name and namespace, topic remaps, and parameters
    /// (`rpm` sets the initial setpoint; the read-only ones and unknown names are refused,
    /// naming the rule). Returns notes for the log (e.g. a `use_sim_time` that has no effect).
    pub fn apply_ros_args(&mut self, args: &crate::rosargs::RosArgs) -> Result<Vec<String>, ConfigError> {
        // An argument is quoted as given: its control characters (`-p $'\r'rpm:=600`) escaped.
        let err = |m: String| ConfigError::RosArgs(visible(&m));
        let fqn = args.node_name(&self.ros.namespace);
        if ros_client_name(&fqn).is_none() {
            return Err(err(format!("--ros-args: the node name {fqn:?} is not a valid ROS name")));
        }
        self.ros.namespace = fqn.clone();
        self.ros.remaps.extend(args.remaps.iter().cloned());
        let max_rpm = WorldConfig::default().max_rpm;
        let mut notes = Vec::new();
        for p in args.params_for(&fqn).map_err(|e| err(e.to_string()))? {
            match p.name.as_str() {
                "rpm" => match p.value.as_f64() {
                    Some(v) if v.is_finite() && (0.0..=max_rpm).contains(&v) => self.scenario.rpm = v,
                    _ => {
                        return Err(err(format!(
                            "{}: rpm = {}: expected a number in [0, {max_rpm}]",
                            p.origin, p.value
                        )));
                    }
                },
                "use_sim_time" => match p.value {
                    crate::rosargs::ParamValue::Bool(_) => notes.push(format!(
                        "{}: accepted; the bridge is the source of /clock, its own stamps are simulated time",
                        p.origin
                    )),
                    _ => return Err(err(format!("{}: use_sim_time = {}: expected true or false", p.origin, p.value))),
                },
                name if READ_ONLY_PARAMETERS.contains(&name) => {
                    return Err(err(format!(
                        "{}: parameter {name} is read-only (fixed for a run; it comes from the configuration file's [scenario])",
                        p.origin
                    )));
                }
                name => {
                    return Err(err(format!(
                        "{}: node {fqn} has no parameter {name:?} (it has: rpm, use_sim_time; read-only: {})",
                        p.origin,
                        READ_ONLY_PARAMETERS.join(", ")
                    )));
                }
            }
        }
        Ok(notes.iter().map(|n| visible(n)).collect())
    }

    /// FNV-1a hash of what determines the simulation (the scenario and the dissipation
    /// window), from their canonical JSON: equal hashes, same run for the same commands.
    pub fn scenario_hash(&self) -> u64 {
        let canon = serde_json::to_string(&(&self.scenario, &self.dissipation)).expect("plain data serialises");
        fnv1a(canon.as_bytes())
    }
}

/// The node's read-only parameters (what the scenario fixes for a run).
pub const READ_ONLY_PARAMETERS: [&str; 6] = ["scenario", "dt_s", "ball_count", "ball_diameter_m", "coefficients", "jar"];

/// (node namespace, node base name) of an absolute namespace like `/mill` or `/lab/mill`.
pub fn ros_client_name(namespace: &str) -> Option<(String, String)> {
    let rest = namespace.strip_prefix('/')?;
    if rest.is_empty() || rest.ends_with('/') {
        return None;
    }
    let ok_tok = |t: &str| {
        !t.is_empty()
            && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            && t.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && !t.contains("__")
    };
    if !rest.split('/').all(ok_tok) {
        return None;
    }
    let (parent, base) = match rest.rsplit_once('/') {
        Some((p, b)) => (format!("/{p}"), b.to_string()),
        None => ("/".to_string(), rest.to_string()),
    };
    Some((parent, base))
}

/// `bytes` of the configuration `file` as text, or where they stop being UTF-8.
pub fn text_of<'a>(bytes: &'a [u8], file: &Path) -> Result<&'a str, ConfigError> {
    utf8(bytes).map_err(|(line, column, message)| ConfigError::Parse { file: file.into(), line, column, message })
}

/// `bytes` as text, or where they stop being UTF-8: (line, column, message), 1-based.
pub fn utf8(bytes: &[u8]) -> Result<&str, (usize, usize, String)> {
    millstone_msgs::text::utf8(bytes).map_err(|e| (e.line, e.column, format!("not UTF-8 text (byte {:#04x} at offset {})", e.byte, e.offset)))
}

/// FNV-1a, 64 bit.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str =
        "[scenario]\nball_diameter_m = 0.01\nfill_ratio = 0.1\ncoefficients = \"calibrated\"\nrpm = 600\n";

    fn parse(text: &str) -> Result<BridgeConfig, ConfigError> {
        BridgeConfig::parse(text, Path::new("bridge.toml"))
    }

    #[test]
    fn minimal_file_takes_defaults() {
        let c = parse(MINIMAL).unwrap();
        assert_eq!(c.ros.namespace, "/mill");
        assert_eq!(c.scenario.dt_s, 9.5e-7);
        assert_eq!(c.service_prefix(), "millstone/mill");
        assert_eq!(c.sample_every_steps(), (0.01f64 / 9.5e-7).round() as u64);
    }

    #[test]
    fn unknown_key_names_file_and_key() {
        let e = parse(&format!("{MINIMAL}rpmm = 3\n")).unwrap_err().to_string();
        assert!(e.starts_with("bridge.toml:6:1: ") && !e.contains('\n'), "{e}");
        assert!(e.contains("rpmm"), "{e}");
        let e = parse(&format!("{MINIMAL}[ros]\nnamespce = \"/x\"\n")).unwrap_err().to_string();
        assert!(e.contains("namespce"), "{e}");
    }

    #[test]
    fn bad_values_name_key_and_value() {
        let e = parse(&MINIMAL.replace("rpm = 600", "rpm = 2500")).unwrap_err().to_string();
        assert_eq!(e, "bridge.toml: scenario.rpm = 2500: expected a number in [0, 2000]");
        let e = parse(&format!("{MINIMAL}[ros]\nnamespace = \"mill/\"\n")).unwrap_err().to_string();
        assert!(e.contains("ros.namespace = \"mill/\""), "{e}");
        let e =
            parse(&MINIMAL.replace("fill_ratio = 0.1", "fill_ratio = 0.1\nball_count = 3")).unwrap_err().to_string();
        assert!(e.contains("either fill_ratio or ball_count"), "{e}");
        let e = parse(&format!("{MINIMAL}[ros.rates_hz]\nballs = -1\n")).unwrap_err().to_string();
        assert!(e.contains("ros.rates_hz.balls = -1"), "{e}");
    }

    #[test]
    fn the_papers_jar_by_name_with_its_facets_or_a_clear_error() {
        let a = parse(MINIMAL).unwrap();
        assert_eq!((a.scenario.jar, a.scenario.paper_facets()), (JarShape::Analytic, None));
        let p = parse(&format!("{MINIMAL}jar = \"paper\"\n")).unwrap();
        assert_eq!(p.scenario.paper_facets(), Some(12));
        let p24 = parse(&format!("{MINIMAL}jar = \"paper\"\nfacets_per_semicircle = 24\n")).unwrap();
        assert_eq!(p24.scenario.paper_facets(), Some(24));
        // The jar is physics: it changes the scenario's hash (the analytic jar's is as before).
        assert_ne!(a.scenario_hash(), p.scenario_hash());
        assert_ne!(p.scenario_hash(), p24.scenario_hash());
        assert_eq!(a.scenario_hash(), parse(&format!("{MINIMAL}jar = \"analytic\"\n")).unwrap().scenario_hash());
        let e = parse(&format!("{MINIMAL}facets_per_semicircle = 24\n")).unwrap_err().to_string();
        assert_eq!(e, "bridge.toml: scenario.facets_per_semicircle = 24: expected only with jar = \"paper\" (the analytic jar has no facets)");
        let e = parse(&format!("{MINIMAL}jar = \"paper\"\nfacets_per_semicircle = 2\n")).unwrap_err().to_string();
        assert!(e.starts_with("bridge.toml: scenario.facets_per_semicircle = 2: expected in 3..=256"), "{e}");
        let e = parse(&format!("{MINIMAL}jar = \"cad\"\n")).unwrap_err().to_string();
        assert!(e.starts_with("bridge.toml:6:") && e.contains("cad") && e.contains("analytic") && e.contains("paper"), "{e}");
    }

    #[test]
    fn namespaces_split_into_node_names() {
        assert_eq!(ros_client_name("/mill"), Some(("/".into(), "mill".into())));
        assert_eq!(ros_client_name("/lab/mill_2"), Some(("/lab".into(), "mill_2".into())));
        assert_eq!(ros_client_name("mill"), None);
        assert_eq!(ros_client_name("/"), None);
        assert_eq!(ros_client_name("/2mill"), None);
    }

    #[test]
    fn scenario_hash_ignores_ros_settings_but_not_physics() {
        let a = parse(MINIMAL).unwrap();
        let b = parse(&format!("{MINIMAL}[ros]\ndomain_id = 7\n")).unwrap();
        assert_eq!(b.ros.domain_id, Some(7));
        assert_eq!(a.ros.domain_id, None);
        let c = parse(&MINIMAL.replace("seed", "x").replace("rpm = 600", "rpm = 601")).unwrap();
        assert_eq!(a.scenario_hash(), b.scenario_hash());
        assert_ne!(a.scenario_hash(), c.scenario_hash());
    }

    #[test]
    fn ros_args_rename_the_node_and_set_rpm_or_say_why_not() {
        use crate::rosargs::RosArgs;
        let args = |s: &str| RosArgs::parse(&s.split_whitespace().map(String::from).collect::<Vec<_>>()).unwrap();
        let mut c = parse(MINIMAL).unwrap();
        let notes = c.apply_ros_args(&args("-r __ns:=/left -p rpm:=900 -p use_sim_time:=true")).unwrap();
        assert_eq!((c.ros.namespace.as_str(), c.scenario.rpm), ("/left/mill", 900.0));
        assert_eq!(notes.len(), 1);
        for (a, want) in [
            ("-p rpm:=2500", "-p rpm:=2500: rpm = 2500: expected a number in [0, 2000]"),
            ("-p rpm:=fast", "expected a number"),
            ("-p dt_s:=1e-6", "-p dt_s:=1e-6: parameter dt_s is read-only"),
            ("-p rmp:=3", "has no parameter \"rmp\""),
        ] {
            let e = parse(MINIMAL).unwrap().apply_ros_args(&args(a)).unwrap_err().to_string();
            assert!(e.contains(want), "{a}: {e}");
        }
    }

    #[test]
    fn frames_are_named_and_distinct() {
        let c = parse(MINIMAL).unwrap();
        assert_eq!((c.ros.frames.world.as_str(), c.ros.frames.jar.as_str()), ("world", "jar"));
        let e = parse(&format!("{MINIMAL}[ros.frames]\njar = \"world\"\n")).unwrap_err().to_string();
        assert!(e.contains("ros.frames") && e.contains("three different"), "{e}");
        let e = parse(&format!("{MINIMAL}[ros.frames]\njar = \"/jar\"\n")).unwrap_err().to_string();
        assert!(e.contains("ros.frames.jar = \"/jar\""), "{e}");
    }

    #[test]
    fn frames_take_the_namespace_as_prefix_unless_told() {
        let c = parse(MINIMAL).unwrap();
        let f = c.ros.frames.prefixed("/mill");
        assert_eq!((f.world.as_str(), f.orbit_centre.as_str(), f.jar.as_str()), ("world", "orbit_centre", "jar"));
        assert_eq!(c.ros.frames.prefixed("/m2/mill").jar, "m2/jar");
        assert_eq!(c.ros.frames.prefixed("/lab/a/mill").world, "lab/a/world");
        let c = parse(&format!("{MINIMAL}[ros.frames]\nprefix = \"left\"\n")).unwrap();
        assert_eq!(c.ros.frames.prefixed("/m2/mill").jar, "left/jar");
        let c = parse(&format!("{MINIMAL}[ros.frames]\nprefix = \"\"\n")).unwrap();
        assert_eq!(c.ros.frames.prefixed("/m2/mill").jar, "jar");
        let e = parse(&format!("{MINIMAL}[ros.frames]\nprefix = \"/m2\"\n")).unwrap_err().to_string();
        assert!(e.contains("ros.frames.prefix = \"/m2\""), "{e}");
        assert_eq!(parse(MINIMAL).unwrap().ros.publish_clock, None);
        assert_eq!(parse(&format!("{MINIMAL}[ros]\npublish_clock = false\n")).unwrap().ros.publish_clock, Some(false));
    }

    #[test]
    fn qos_per_topic_with_defaults_and_clear_errors() {
        let c = parse(MINIMAL).unwrap();
        assert_eq!(c.qos("ball_states"), Qos { reliability: QosReliability::BestEffort, durability: QosDurability::Volatile, depth: 5 });
        assert_eq!(c.qos("tf_static").durability, QosDurability::TransientLocal);
        assert_eq!(c.qos("jar_pose").depth, 10);
        let c = parse(&format!("{MINIMAL}[ros.qos.ball_states]\nreliability = \"reliable\"\ndepth = 2\n")).unwrap();
        assert_eq!(c.qos("ball_states"), Qos { reliability: QosReliability::Reliable, durability: QosDurability::Volatile, depth: 2 });
        let e = parse(&format!("{MINIMAL}[ros.qos.jar_poses]\ndepth = 2\n")).unwrap_err().to_string();
        assert!(e.contains("ros.qos.jar_poses") && e.contains("jar_pose, joint_states"), "{e}");
        let e = parse(&format!("{MINIMAL}[ros.qos.clock]\ndepth = 0\n")).unwrap_err().to_string();
        assert!(e.contains("ros.qos.clock.depth = 0"), "{e}");
        let e = parse(&format!("{MINIMAL}[ros.qos.clock]\nreliability = \"sometimes\"\n")).unwrap_err().to_string();
        assert!(e.contains("sometimes") && e.contains("best_effort"), "{e}");
    }
}
