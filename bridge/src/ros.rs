//! The ROS 2 side of the bridge (ros2-client over RustDDS), on its own thread.
//!
//! The kernel thread hands it small [`RosOut`] items through a bounded channel (never
//! blocking: when the ROS side falls behind, the kernel drops the item and counts it); this
//! thread takes them every [`HANDOFF_POLL`] (so a hand-off never wakes it: no system call on
//! the kernel thread), turns them into messages and publishes them, so serialising and sending
//! never costs the kernel a step. Commands (`cmd/rpm`, the `rpm` parameter) go the other way as
//! [`Command`]s, applied by the kernel at its next tick boundary.
//!
//! Names, as rclcpp resolves them (see [`crate::rosargs`]): the node is the configured
//! namespace (`/mill`), changed by `--ros-args -r __ns:=… -r __node:=…`; its own topics are
//! private (`~/jar_pose` = `/mill/jar_pose`); `/clock`, `/tf`, `/tf_static`, `/diagnostics`
//! and `/rosout` are absolute, as tf2, sim-time nodes and the diagnostic aggregator expect,
//! so a namespace does not move them. `-r from:=to` remaps any topic but `/rosout`
//! (`-r /tf:=tf` puts tf in the node's namespace). Bridges that share `/tf` keep their
//! frames apart by a prefix ([`crate::config::Frames::prefixed`]); `/clock` is published
//! as `[ros] publish_clock` says (see [`ClockState`]).
//!
//! | topic | type |
//! | --- | --- |
//! | `/clock` | rosgraph_msgs/Clock (simulated time) |
//! | `/tf_static`, `/tf` | tf2_msgs/TFMessage: world → orbit_centre (latched), orbit_centre → jar |
//! | `~/jar_pose` | geometry_msgs/PoseStamped (frame world) |
//! | `~/joint_states` | sensor_msgs/JointState: the orbit joint (angle, Ω, drive torque) |
//! | `~/rpm_setpoint` | std_msgs/Float64, latched: the setpoint after each applied command |
//! | `~/balls` | visualization_msgs/MarkerArray: jar outline (frame jar), balls (frame world) |
//! | `~/ball_states` | millstone_msgs/BallStates |
//! | `~/dissipation` | millstone_msgs/Dissipation (each window once) |
//! | `/diagnostics` | diagnostic_msgs/DiagnosticArray: real-time factor, lag, step, … |
//! | `/rosout` | rcl_interfaces/Log: refused commands, lag warnings, other `/clock` publishers |
//! | `~/cmd/rpm` (subscribed) | std_msgs/Float64 |

use std::collections::BTreeMap;
use std::pin::pin;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use futures::StreamExt;
use millstone_msgs::ros::{
    BallStates, Clock, ColorRGBA, DiagnosticArray, DiagnosticStatus, Dissipation, Float64, Header, JointState,
    KeyValue, Marker, MarkerArray, Point, Pose, PoseStamped, Quaternion, RosType, TFMessage, Transform,
    TransformStamped, Vector3, sim_time,
};
use millstone_msgs::shm::DissipationWindow;
use ros2_client::log::LogLevel;
use ros2_client::parameters::{NumericRange, ParameterDescriptor, ParameterType};
use ros2_client::qos::{Durability, History};
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, Node, NodeLoggingHandle, NodeName, NodeOptions, ParameterValue,
    Publisher, QosProfile, RosoutRaw,
};
use serde::Serialize;

use crate::cmdlog::Source;
use crate::config::{BridgeConfig, READ_ONLY_PARAMETERS, ros_client_name};
use crate::rosargs::{logger_name, remapped, split_fqn};

/// What the kernel thread asks the ROS thread to publish.
pub enum RosOut {
    Clock {
        time_s: f64,
    },
    JarPose {
        time_s: f64,
        position: [f64; 3],
    },
    /// orbit_centre → jar on `tf` (`jar` is the jar's position relative to the orbit centre).
    Tf {
        time_s: f64,
        jar: [f64; 3],
    },
    /// world → orbit_centre on `tf_static` (sent once, latched).
    TfStatic {
        orbit_centre: [f64; 3],
    },
    /// The orbit joint: phase [rad], Ω [rad/s], mean drive torque about the orbit centre
    /// since the previous message [N m].
    Joint {
        time_s: f64,
        angle_rad: f64,
        omega_rad_s: f64,
        torque_n_m: f64,
    },
    Balls(Box<BallSnapshot>),
    BallStates(Box<BallSnapshot>),
    Dissipation(DissipationWindow),
    /// A command was applied (or the run started): publish the setpoint on `rpm_setpoint`,
    /// and, unless it came by parameter, mirror it in the `rpm` parameter so that
    /// `ros2 param get` tells the truth.
    Setpoint {
        rpm: f64,
        from_parameter: bool,
    },
    Diagnostics(Box<Health>),
    /// A line for `/rosout` (and the kernel thread has already printed it).
    Log {
        level: Level,
        text: String,
    },
}

/// `/rosout` levels the bridge uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Info,
    Warn,
    Error,
}

/// How the run is doing, for `/diagnostics`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Health {
    pub step: u64,
    pub time_s: f64,
    pub wall_s: f64,
    pub balls: usize,
    pub realtime: bool,
    pub real_time_factor: f64,
    pub real_time_factor_last_second: f64,
    pub lag_s: f64,
    pub max_lag_s: f64,
    pub lag_growth_s_per_s: f64,
    /// Behind real time by more than [`crate::pace::WARN_LAG_S`].
    pub behind: bool,
    pub ledger_residual_j: f64,
    pub ledger_jar_work_j: f64,
    pub commands_applied: u64,
    /// Refused by the kernel's check (topic, iceoryx2); the parameter refusals are added on
    /// the ROS side.
    pub commands_refused: u64,
    pub items_dropped: u64,
    pub rpm: f64,
    pub rpm_setpoint: f64,
}

/// The balls at one step (copied out of the kernel).
pub struct BallSnapshot {
    pub step: u64,
    pub time_s: f64,
    pub jar_position: [f64; 3],
    pub radius: Vec<f64>,
    pub position: Vec<[f64; 3]>,
    pub velocity: Vec<[f64; 3]>,
    pub angular_velocity: Vec<[f64; 3]>,
}

/// An rpm command on its way to the kernel.
pub struct Command {
    pub rpm: f64,
    pub source: Source,
    /// For request–response sources: where the verdict goes.
    pub reply: Option<mpsc::Sender<Result<u64, String>>>,
}

/// Counters of the ROS side.
#[derive(Default, Debug, Serialize)]
pub struct RosStats {
    pub published: AtomicU64,
    pub publish_errors: AtomicU64,
    pub commands_received: AtomicU64,
    pub parameter_sets_refused: AtomicU64,
}

/// The `rpm` parameter's check, the same rule the kernel applies: finite, in [0, max].
pub fn check_rpm(rpm: f64, max_rpm: f64) -> Result<f64, String> {
    if !rpm.is_finite() {
        return Err(format!("rpm {rpm} is not a finite number"));
    }
    if !(0.0..=max_rpm).contains(&rpm) {
        return Err(format!("rpm {rpm} is outside the allowed range [0, {max_rpm}]"));
    }
    Ok(rpm)
}

/// The `rpm` parameter's value. Its descriptor is typed DOUBLE, so the parameter store has
/// already turned an INTEGER set into a double and refused other types.
fn param_rpm(value: &ParameterValue) -> Result<f64, String> {
    match value {
        ParameterValue::Double(d) => Ok(*d),
        other => Err(format!("rpm must be a number, got {}", param_text(other))),
    }
}

/// A parameter value as a user writes it (`900.0`, `"fast"`, `[1, 2]`, `not set`), not as Rust
/// debug text.
pub fn param_text(v: &ParameterValue) -> String {
    fn list<T>(v: &[T], f: impl Fn(&T) -> String) -> String {
        format!("[{}]", v.iter().map(f).collect::<Vec<_>>().join(", "))
    }
    match v {
        ParameterValue::NotSet => "not set".into(),
        ParameterValue::Boolean(b) => b.to_string(),
        ParameterValue::Integer(i) => i.to_string(),
        ParameterValue::Double(d) => format!("{d:?}"),
        ParameterValue::String(s) => format!("{s:?}"),
        ParameterValue::ByteArray(b) => list(b, |x| x.to_string()),
        ParameterValue::BooleanArray(b) => list(b, |x| x.to_string()),
        ParameterValue::IntegerArray(b) => list(b, |x| x.to_string()),
        ParameterValue::DoubleArray(b) => list(b, |x| format!("{x:?}")),
        ParameterValue::StringArray(b) => list(b, |x| format!("{x:?}")),
    }
}

/// A topic's QoS from the configuration ([`crate::config::QOS_TOPICS`] and `[ros.qos]`).
fn profile(q: crate::config::Qos) -> QosProfile {
    use crate::config::{QosDurability, QosReliability};
    let p = QosProfile::publisher_default().history(History::KeepLast { depth: q.depth as usize });
    let p = match q.reliability {
        QosReliability::Reliable => p,
        QosReliability::BestEffort => p.reliability_best_effort(),
    };
    match q.durability {
        QosDurability::Volatile => p.durability(Durability::Volatile),
        QosDurability::TransientLocal => p.durability(Durability::TransientLocal),
    }
}

/// Creates topics by their ROS names, resolved for the node and remapped; remembers which
/// remap rules were used, so that a rule that matches nothing can be reported.
struct Topics<'a> {
    fqn: String,
    remaps: &'a [(String, String)],
    used: Vec<bool>,
    names: Vec<String>,
}

impl<'a> Topics<'a> {
    fn new(fqn: &str, remaps: &'a [(String, String)]) -> Topics<'a> {
        Topics { fqn: fqn.to_string(), remaps, used: vec![false; remaps.len()], names: Vec::new() }
    }

    fn topic<T: RosType>(
        &mut self,
        node: &mut Node,
        name: &str,
        qos: &QosProfile,
    ) -> Result<ros2_client::dds::rustdds::Topic, String> {
        let (full, rule) = remapped(name, &self.fqn, self.remaps);
        if let Some(i) = rule {
            self.used[i] = true;
        }
        let (ns, base) = split_fqn(&full);
        let n = Name::new(&ns, &base).map_err(|e| format!("topic name {full}: {e:?}"))?;
        self.names.push(full.clone());
        node.create_topic(&n, MessageTypeName::new(T::PACKAGE, T::NAME), qos).map_err(|e| format!("topic {full}: {e:?}"))
    }

    /// The rules that remapped nothing, each with why.
    fn unused_remaps(&self) -> Vec<String> {
        let rosout = |from: &str| crate::rosargs::resolve(from, &self.fqn) == "/rosout";
        self.remaps
            .iter()
            .zip(&self.used)
            .filter(|(_, u)| !**u)
            .map(|((f, t), _)| {
                if rosout(f) {
                    format!("{f}:={t}: /rosout is written by ros2-client itself and is not remapped")
                } else {
                    format!("{f}:={t}: matches none of the node's topics (nothing remapped)")
                }
            })
            .collect()
    }
}

/// How often the ROS thread takes the kernel's hand-offs [wall s]: a fifth of the period of the
/// fastest default rate (`/clock`, 50 Hz), so an item waits at most 4 ms for its message.
const HANDOFF_POLL: Duration = Duration::from_millis(4);

/// How long a bridge with `publish_clock` unset listens for another node's `/clock`
/// before it publishes its own [wall s]. DDS discovery on one host takes a fraction of it.
pub const CLOCK_DISCOVERY: Duration = Duration::from_secs(2);
/// How often a bridge that publishes `/clock` looks for other publishers of it [wall s].
const CLOCK_WATCH: Duration = Duration::from_secs(1);
/// Watches a writer waits to be named by its node's announcement before it is reported
/// as "one of" its participant's nodes.
const CLOCK_UNSURE: u32 = 3;

/// `/clock` as `[ros] publish_clock` says: `true` publishes from the start, `false` never;
/// unset, the bridge listens for [`CLOCK_DISCOVERY`] and publishes only if no other node
/// does (the clock messages of that time are not sent). A bridge that publishes warns
/// (stderr and `/rosout`) whenever the set of other nodes publishing its clock topic
/// changes and is not empty: nodes with `use_sim_time` would see two clocks.
enum ClockState {
    Deciding { until: Instant },
    /// Decided not to publish (another node does), its name not yet announced: the message that
    /// says so waits for it until `say_by` (a loaded machine announces late), then names the
    /// participant.
    Leaving { say_by: Instant },
    On { publisher: Publisher<Clock>, next_watch: Instant, others: Vec<String>, unsure: u32 },
    Off,
}

impl ClockState {
    /// Publishing from now on (or, if the writer cannot be made, not, saying why).
    fn on(node: &mut Node, pubs: &Pubs, cfg: &BridgeConfig) -> ClockState {
        match node.create_publisher::<Clock>(&pubs.clock_topic, Some(profile(cfg.qos("clock")))) {
            Ok(publisher) => ClockState::On { publisher, next_watch: Instant::now(), others: Vec::new(), unsure: 0 },
            Err(e) => {
                eprintln!("millstone-bridge: cannot publish {}: {e:?}", pubs.clock_name);
                ClockState::Off
            }
        }
    }
}

struct Pubs {
    /// The clock topic (remapped), for the publisher created once [`ClockState`] decides.
    clock_topic: ros2_client::dds::rustdds::Topic,
    clock_name: String,
    tf: Publisher<TFMessage>,
    tf_static: Publisher<TFMessage>,
    jar_pose: Publisher<PoseStamped>,
    joint_states: Publisher<JointState>,
    rpm_setpoint: Publisher<Float64>,
    balls: Publisher<MarkerArray>,
    ball_states: Publisher<BallStates>,
    dissipation: Publisher<Dissipation>,
    diagnostics: Publisher<DiagnosticArray>,
}

/// The read-only parameters and their values.
fn read_only_values(cfg: &BridgeConfig, balls: usize, scenario: &str) -> Vec<(&'static str, ParameterValue)> {
    let s = &cfg.scenario;
    let values = [
        ParameterValue::String(scenario.to_string()),
        ParameterValue::Double(s.dt_s),
        ParameterValue::Integer(balls as i64),
        ParameterValue::Double(s.ball_diameter_m),
        ParameterValue::String(format!("{:?}", s.coefficients).to_lowercase()),
        ParameterValue::String(match s.paper_facets() {
            None => "analytic".to_string(),
            Some(n) => format!("paper, {n} facets per semicircle"),
        }),
    ];
    READ_ONLY_PARAMETERS.into_iter().zip(values).collect()
}

/// Where the ROS thread's own log lines go once the node exists (the parameter validator
/// runs inside the node and is made before it).
type SharedLogger = Arc<Mutex<Option<NodeLoggingHandle>>>;

/// A line on `/rosout`, under the node's logger name as rclcpp names it (`m2.mill` for `/m2/mill`).
pub fn rosout(log: &impl RosoutRaw, logger: &str, level: Level, text: &str) {
    let lvl = match level {
        Level::Info => LogLevel::Info,
        Level::Warn => LogLevel::Warn,
        Level::Error => LogLevel::Error,
    };
    log.rosout_raw(ros2_client::builtin_interfaces::Time::now(), lvl, logger, text, file!(), "millstone", line!());
}

/// The node's options: parameters (`rpm` writable, checked like a kernel command; the
/// read-only ones refused), `/rosout` on.
fn node_options(
    cfg: &BridgeConfig,
    read_only: Vec<(&'static str, ParameterValue)>,
    commands: mpsc::Sender<Command>,
    stats: Arc<RosStats>,
    armed: Arc<AtomicBool>,
    logger: SharedLogger,
) -> NodeOptions {
    let max_rpm = millstone_kernel::WorldConfig::default().max_rpm;
    let node_name = cfg.ros.namespace.clone();
    let logger_as = logger_name(&node_name);
    let st = stats.clone();
    let describe = |name: &str, description: &str, read_only: bool, range: NumericRange| ParameterDescriptor {
        name: name.into(),
        param_type: ParameterType::NotSet, // the current value's type is reported
        description: description.into(),
        additional_constraints: String::new(),
        read_only,
        dynamic_typing: false,
        range,
    };
    let mut options = NodeOptions::new()
        .enable_rosout(true)
        .declare_parameter("rpm", ParameterValue::Double(cfg.scenario.rpm))
        .describe_parameter(ParameterDescriptor {
            // Always DOUBLE: an INTEGER set is stored (and reported) as the double.
            param_type: ParameterType::Double,
            additional_constraints: "integers are taken as doubles; applied at the kernel's next 64-step tick \
                                     through its ramp; NaN, infinite and out-of-range values are refused"
                .into(),
            ..describe(
                "rpm",
                "setpoint of the jar's orbital speed [rpm]; mirrors commands that came by cmd/rpm or shared memory",
                false,
                NumericRange::FloatingPointRange { from_value: 0.0, to_value: max_rpm, step: 0.0 },
            )
        });
    let what = |name: &str| match name {
        "scenario" => "name of the scenario (the configuration file's stem)",
        "dt_s" => "the kernel's time step [s]",
        "ball_count" => "number of balls",
        "ball_diameter_m" => "ball diameter [m]",
        "jar" => "the jar's walls: analytic (the stadium's exact walls) or paper (faceted as the paper's Table 1)",
        _ => "coefficient set of Table 2 (standard or calibrated)",
    };
    for (name, value) in &read_only {
        options = options
            .declare_parameter(name, value.clone())
            .describe_parameter(describe(name, what(name), true, NumericRange::NotSpecified));
    }
    options
        // So that the validator names what this node has when a client sets another name
        // (it refuses them all). `rpm` keeps its type by its descriptor; the read-only
        // parameters are refused by the parameter store (their descriptors).
        .allow_undeclared_parameters(true)
        .parameter_validator(Box::new(move |name, value| {
            let r = if name == "rpm" {
                param_rpm(value).and_then(|v| check_rpm(v, max_rpm)).map(|_| ())
            } else if name == "use_sim_time" || READ_ONLY_PARAMETERS.contains(&name) {
                Ok(())
            } else {
                Err(format!(
                    "{node_name} has no parameter '{name}' (it has: rpm, use_sim_time; read-only: {})",
                    READ_ONLY_PARAMETERS.join(", ")
                ))
            };
            if let Err(e) = &r {
                st.parameter_sets_refused.fetch_add(1, Ordering::Relaxed);
                let text = format!("refused parameter {name} = {}: {e}", param_text(value));
                eprintln!("millstone-bridge: {text}");
                if let Some(l) = logger.lock().unwrap().as_ref() {
                    rosout(l, &logger_as, Level::Warn, &text);
                }
            }
            r
        }))
        .parameter_set_action(Box::new(move |name, value| {
            if name == "rpm" && armed.load(Ordering::SeqCst) {
                let rpm = param_rpm(value)?;
                stats.commands_received.fetch_add(1, Ordering::Relaxed);
                commands
                    .send(Command { rpm, source: Source::RosParam, reply: None })
                    .map_err(|_| "the kernel has stopped".to_string())?;
            }
            Ok(())
        }))
}

/// The participant, the node and its publishers, and the `cmd/rpm` subscription.
struct RosNode {
    ctx: Context,
    node: Node,
    pubs: Pubs,
    cmd: ros2_client::Subscription<Float64>,
    /// Off while the ROS thread itself mirrors a setpoint into the `rpm` parameter.
    armed: Arc<AtomicBool>,
    unused_remaps: Vec<String>,
}

fn open_node(
    cfg: &BridgeConfig,
    balls: usize,
    scenario: &str,
    commands: &mpsc::Sender<Command>,
    stats: &Arc<RosStats>,
    logger: &SharedLogger,
) -> Result<RosNode, String> {
    let ros = &cfg.ros;
    let domain = ros.domain_id.unwrap_or(0);
    let (parent, base) = ros_client_name(&ros.namespace).ok_or("bad namespace")?;
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain))
        .map_err(|e| format!("DDS participant on domain {domain}: {e:?}"))?;
    let armed = Arc::new(AtomicBool::new(false));
    let options = node_options(
        cfg,
        read_only_values(cfg, balls, scenario),
        commands.clone(),
        stats.clone(),
        armed.clone(),
        logger.clone(),
    );
    let nn = NodeName::new(&parent, &base).map_err(|e| format!("node name {parent}/{base}: {e:?}"))?;
    let mut node = ctx.new_node(nn, options).map_err(|e| format!("ROS node {}: {e}", ros.namespace))?;
    let q = |topic: &str| profile(cfg.qos(topic));
    let mut t = Topics::new(&ros.namespace, &ros.remaps);
    let mk = |e: ros2_client::CreateError| format!("publisher: {e:?}");
    macro_rules! publisher {
        ($ty:ty, $name:literal, $key:literal) => {{
            let topic = t.topic::<$ty>(&mut node, $name, &q($key))?;
            node.create_publisher::<$ty>(&topic, Some(q($key))).map_err(mk)?
        }};
    }
    let clock_topic = t.topic::<Clock>(&mut node, "/clock", &q("clock"))?;
    let pubs = Pubs {
        clock_topic,
        clock_name: t.names.last().cloned().unwrap_or_default(),
        tf: publisher!(TFMessage, "/tf", "tf"),
        tf_static: publisher!(TFMessage, "/tf_static", "tf_static"),
        jar_pose: publisher!(PoseStamped, "~/jar_pose", "jar_pose"),
        joint_states: publisher!(JointState, "~/joint_states", "joint_states"),
        rpm_setpoint: publisher!(Float64, "~/rpm_setpoint", "rpm_setpoint"),
        balls: publisher!(MarkerArray, "~/balls", "balls"),
        ball_states: publisher!(BallStates, "~/ball_states", "ball_states"),
        dissipation: publisher!(Dissipation, "~/dissipation", "dissipation"),
        diagnostics: publisher!(DiagnosticArray, "/diagnostics", "diagnostics"),
    };
    let cmd_topic = t.topic::<Float64>(&mut node, "~/cmd/rpm", &q("cmd_rpm"))?;
    let cmd = node
        .create_subscription::<Float64>(&cmd_topic, Some(q("cmd_rpm")))
        .map_err(|e| format!("subscription cmd/rpm: {e:?}"))?;
    Ok(RosNode { ctx, node, pubs, cmd, armed, unused_remaps: t.unused_remaps() })
}

/// The nodes of other participants that publish the ROS topic `topic`, by name, and whether
/// each was named for sure: from `ros_discovery_info`, the node that announced the writer, or
/// the one node of its participant; until the announcement comes (it may follow the writer's
/// discovery by a moment), "one of" the nodes of its participant, or its GUID prefix.
fn other_publishers(ctx: &Context, nodes: &ParticipantNodes, topic: &str) -> (Vec<String>, bool) {
    use ros2_client::dds::rustdds::RTPSEntity;
    let dds_name = format!("rt/{}", topic.trim_start_matches('/'));
    let nodes = nodes.lock().unwrap();
    let participant = ctx.domain_participant();
    // RustDDS lists this participant's own writers among the discovered ones.
    let me = guid_prefix(participant.guid());
    let mut sure = true;
    let mut names: Vec<String> = participant
        .discovered_writers()
        .iter()
        .filter(|w| w.publication_topic_data.topic_name == dds_name)
        .filter(|w| guid_prefix(w.writer_proxy.remote_writer_guid) != me)
        .map(|w| {
            let guid = w.writer_proxy.remote_writer_guid;
            let prefix = guid_prefix(guid);
            let gid = ros2_client::gid::Gid::from(guid);
            let of_participant = nodes.get(&prefix).map(Vec::as_slice).unwrap_or_default();
            if let Some((owner, _)) = of_participant.iter().find(|(_, w)| w.contains(&gid)) {
                return owner.clone();
            }
            if let [(only, _)] = of_participant {
                return only.clone(); // a participant of one node (as the bridge's)
            }
            sure = false;
            if of_participant.is_empty() {
                format!("a node of participant {}", prefix.iter().map(|b| format!("{b:02x}")).collect::<String>())
            } else {
                format!("one of {}", of_participant.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", "))
            }
        })
        .collect();
    names.sort();
    names.dedup();
    (names, sure)
}

/// The nodes each participant announced on `ros_discovery_info` (name, writer GIDs), by the
/// participant's GUID prefix.
type ParticipantNodes = Arc<Mutex<BTreeMap<[u8; 12], Vec<(String, Vec<ros2_client::gid::Gid>)>>>>;

/// The participant part (GUID prefix, 12 bytes) of a DDS GUID.
fn guid_prefix(guid: ros2_client::dds::rustdds::GUID) -> [u8; 12] {
    let b = guid.to_bytes();
    std::array::from_fn(|i| b[i])
}

/// Keeps [`ParticipantNodes`] up to date from the node's discovery events.
async fn track_participants(events: async_channel::Receiver<ros2_client::dds::NodeEvent>, nodes: ParticipantNodes) {
    while let Ok(e) = events.recv().await {
        if let ros2_client::dds::NodeEvent::ParticipantEntities(p) = e {
            let prefix = guid_prefix(ros2_client::dds::rustdds::GUID::from(p.gid()));
            let names = p.nodes().iter().map(|n| (n.fully_qualified_name(), n.writers().to_vec())).collect();
            nodes.lock().unwrap().insert(prefix, names);
        }
    }
}

/// Forwards `cmd/rpm` messages to the kernel until it stops.
async fn command_intake(sub: ros2_client::Subscription<Float64>, tx: mpsc::Sender<Command>, stats: Arc<RosStats>) {
    let mut stream = pin!(sub.async_stream());
    while let Some(r) = stream.next().await {
        match r {
            Ok((msg, _info)) => {
                stats.commands_received.fetch_add(1, Ordering::Relaxed);
                if tx.send(Command { rpm: msg.data, source: Source::RosTopic, reply: None }).is_err() {
                    break;
                }
            }
            Err(e) => eprintln!("millstone-bridge: cmd/rpm: {e:?}"),
        }
    }
}

/// What the ROS thread was started with.
pub struct RosSetup {
    pub cfg: BridgeConfig,
    /// Ball count (a read-only parameter; the kernel knows it only once the world is built).
    pub balls: usize,
    /// The scenario's name (the configuration file's stem), a read-only parameter.
    pub scenario: String,
}

/// Nice value of the ROS thread and of the threads it starts (RustDDS's, smol's): on a core
/// shared with the kernel thread (nice 0), the scheduler gives them about a tenth of it
/// (weights 110 : 1024), more than they use (about 1 % of a core for the reference charge at
/// the default rates), so they wait for the kernel rather than it for them.
pub const ROS_NICE: i32 = 10;

/// Lowers this thread's priority to [`ROS_NICE`] (threads it starts inherit it). Raising a nice
/// value needs no privilege; if it fails anyway, the bridge says so and runs on.
fn yield_to_the_kernel() {
    // SAFETY: gettid and setpriority take and return plain integers.
    let r = unsafe { libc::setpriority(libc::PRIO_PROCESS, libc::gettid() as libc::id_t, ROS_NICE) };
    if r != 0 {
        eprintln!("millstone-bridge: cannot lower the ROS thread's priority: {}", std::io::Error::last_os_error());
    }
}

/// Runs the ROS side until `out` is closed. Reports node creation on `ready` first.
pub fn run(
    setup: RosSetup,
    out: async_channel::Receiver<RosOut>,
    commands: mpsc::Sender<Command>,
    stats: Arc<RosStats>,
    ready: mpsc::Sender<Result<String, String>>,
) {
    yield_to_the_kernel();
    let logger: SharedLogger = Arc::new(Mutex::new(None));
    let ros = match open_node(&setup.cfg, setup.balls, &setup.scenario, &commands, &stats, &logger) {
        Ok(x) => x,
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    let RosNode { ctx, mut node, pubs, cmd, armed, unused_remaps } = ros;
    let logger_as = logger_name(&setup.cfg.ros.namespace);
    *logger.lock().unwrap() = Some(node.logging_handle());
    armed.store(true, Ordering::SeqCst);
    for r in unused_remaps {
        let text = format!("--ros-args -r {r}");
        eprintln!("millstone-bridge: {text}");
        rosout(&node, &logger_as, Level::Warn, &text);
    }
    let _ = ready.send(Ok(node.fully_qualified_name()));

    let ex = smol::LocalExecutor::new();
    match node.spinner() {
        Ok(s) => ex.spawn(s.spin()).detach(),
        Err(e) => eprintln!("millstone-bridge: ROS spinner: {e:?} (parameter services unavailable)"),
    }
    let participants = ParticipantNodes::default();
    if let Some(events) = node.status_receiver() {
        ex.spawn(track_participants(events, participants.clone())).detach();
    }
    ex.spawn(command_intake(cmd, commands.clone(), stats.clone())).detach();
    let clock = match setup.cfg.ros.publish_clock {
        Some(false) => ClockState::Off,
        Some(true) => ClockState::on(&mut node, &pubs, &setup.cfg),
        None => ClockState::Deciding { until: Instant::now() + CLOCK_DISCOVERY },
    };
    let mut out_ctx = Publishing {
        cfg: &setup.cfg,
        frames: setup.cfg.ros.frames.prefixed(&setup.cfg.ros.namespace), // idempotent
        logger: logger_as,
        pubs: &pubs,
        stats: &stats,
        armed: &armed,
        ctx: &ctx,
        participants: &participants,
        clock,
    };
    smol::block_on(ex.run(async {
        // Polled, never awaited: a receiver blocked on the channel would make each of the
        // kernel's hand-offs wake this thread (a futex call, and on a busy machine this thread
        // taking the kernel's core), so the kernel thread only ever pushes into the queue.
        loop {
            loop {
                match out.try_recv() {
                    Ok(item) => out_ctx.publish(&mut node, item),
                    Err(async_channel::TryRecvError::Empty) => break,
                    Err(async_channel::TryRecvError::Closed) => return,
                }
            }
            smol::Timer::after(HANDOFF_POLL).await;
        }
    }));
    node.stop_spinner();
}

/// Turns [`RosOut`] items into messages.
struct Publishing<'a> {
    cfg: &'a BridgeConfig,
    /// The frame names with their prefix.
    frames: crate::config::Frames,
    /// The node's logger name on `/rosout`.
    logger: String,
    pubs: &'a Pubs,
    stats: &'a RosStats,
    armed: &'a AtomicBool,
    ctx: &'a Context,
    participants: &'a ParticipantNodes,
    clock: ClockState,
}

impl Publishing<'_> {
    fn say(&self, node: &Node, level: Level, text: &str) {
        eprintln!("millstone-bridge: {text}");
        rosout(node, &self.logger, level, text);
    }

    /// One clock message, as [`ClockState`] says (deciding, watching for other publishers);
    /// `None` when it is not published.
    fn clock(&mut self, node: &mut Node, time_s: f64) -> Option<bool> {
        let now = Instant::now();
        let topic = &self.pubs.clock_name;
        if let ClockState::Deciding { until } = self.clock {
            let (others, named) = other_publishers(self.ctx, self.participants, topic);
            // Decided at once when another publisher is seen and named, else at `until`.
            if !others.is_empty() && (named || now >= until) {
                self.clock = ClockState::Leaving { say_by: if named { now } else { now + CLOCK_WATCH * CLOCK_UNSURE } };
            } else if others.is_empty() && now >= until {
                self.clock = ClockState::on(node, self.pubs, self.cfg);
            }
        }
        if let ClockState::Leaving { say_by } = self.clock {
            let (others, named) = other_publishers(self.ctx, self.participants, topic);
            if named || now >= say_by {
                self.clock = ClockState::Off;
                self.say(
                    node,
                    Level::Info,
                    &format!(
                        "{topic} is published by {}: this bridge leaves it to them ([ros] publish_clock unset; \
                         set it to true to publish as well)",
                        if others.is_empty() { "another node, gone since".to_string() } else { others.join(", ") }
                    ),
                );
            }
        }
        let warn = match &mut self.clock {
            ClockState::On { next_watch, others, unsure, .. } if now >= *next_watch => {
                *next_watch = now + CLOCK_WATCH;
                let (seen, named) = other_publishers(self.ctx, self.participants, topic);
                // A writer not named yet is given CLOCK_UNSURE watches for its announcement.
                *unsure = if named { 0 } else { *unsure + 1 };
                if named || *unsure > CLOCK_UNSURE {
                    let changed = seen != *others;
                    *others = seen;
                    (changed && !others.is_empty()).then(|| others.join(", "))
                } else {
                    None
                }
            }
            _ => None,
        };
        if let Some(names) = warn {
            self.say(
                node,
                Level::Warn,
                &format!(
                    "another node publishes {topic} too ({names}): nodes with use_sim_time see two clocks; set \
                     [ros] publish_clock = false on all bridges but one, or give each its own with -r /clock:=clock"
                ),
            );
        }
        match &self.clock {
            ClockState::On { publisher, .. } => Some(publisher.publish(Clock { clock: sim_time(time_s) }).is_ok()),
            _ => None,
        }
    }

    fn publish(&mut self, node: &mut Node, item: RosOut) {
        let ok = match item {
            RosOut::Clock { time_s } => match self.clock(node, time_s) {
                Some(ok) => ok,
                None => return, // not published (see ClockState)
            },
            item => self.publish_other(node, item),
        };
        let counter = if ok { &self.stats.published } else { &self.stats.publish_errors };
        counter.fetch_add(1, Ordering::Relaxed);
    }

    fn publish_other(&self, node: &Node, item: RosOut) -> bool {
        let (p, f) = (self.pubs, &self.frames);
        match item {
            RosOut::Clock { .. } => unreachable!("published by Publishing::clock"),
            RosOut::JarPose { time_s, position } => p
                .jar_pose
                .publish(PoseStamped {
                    header: header(time_s, &f.world),
                    pose: Pose { position: point(&position), orientation: Quaternion::default() },
                })
                .is_ok(),
            RosOut::Tf { time_s, jar } => p.tf.publish(tf(time_s, &f.orbit_centre, &f.jar, jar)).is_ok(),
            RosOut::TfStatic { orbit_centre } => {
                p.tf_static.publish(tf(0.0, &f.world, &f.orbit_centre, orbit_centre)).is_ok()
            }
            RosOut::Joint { time_s, angle_rad, omega_rad_s, torque_n_m } => p
                .joint_states
                .publish(JointState {
                    header: header(time_s, &f.orbit_centre),
                    name: vec!["orbit".into()],
                    position: vec![angle_rad],
                    velocity: vec![omega_rad_s],
                    effort: vec![torque_n_m],
                })
                .is_ok(),
            RosOut::Balls(s) => p.balls.publish(marker_array(&s, f)).is_ok(),
            RosOut::BallStates(s) => p.ball_states.publish(ball_states(&s, &f.world)).is_ok(),
            RosOut::Dissipation(w) => p.dissipation.publish(Dissipation::from_window(&w, &f.world)).is_ok(),
            RosOut::Setpoint { rpm, from_parameter } => {
                if !from_parameter {
                    // Not a new command: the set action must not send it back to the kernel.
                    self.armed.store(false, Ordering::SeqCst);
                    let r = node.set_parameter("rpm", ParameterValue::Double(rpm));
                    self.armed.store(true, Ordering::SeqCst);
                    if let Err(e) = r {
                        eprintln!("millstone-bridge: mirroring rpm {rpm} in the parameter: {e}");
                    }
                }
                p.rpm_setpoint.publish(Float64 { data: rpm }).is_ok()
            }
            RosOut::Diagnostics(h) => {
                let refused_params = self.stats.parameter_sets_refused.load(Ordering::Relaxed);
                p.diagnostics.publish(diagnostics(&h, refused_params, &self.cfg.ros.namespace)).is_ok()
            }
            RosOut::Log { level, text } => {
                rosout(node, &self.logger, level, &text);
                true
            }
        }
    }
}

fn point(a: &[f64; 3]) -> Point {
    Point { x: a[0], y: a[1], z: a[2] }
}

fn tf(time_s: f64, parent: &str, child: &str, t: [f64; 3]) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: header(time_s, parent),
            child_frame_id: child.into(),
            transform: Transform {
                translation: Vector3 { x: t[0], y: t[1], z: t[2] },
                // The jar translates on its orbit without turning.
                rotation: Quaternion::default(),
            },
        }],
    }
}

/// `/diagnostics`: one status for the node, WARN while it is behind real time.
fn diagnostics(h: &Health, refused_params: u64, node: &str) -> DiagnosticArray {
    let (level, message) = if h.behind {
        (
            DiagnosticStatus::WARN,
            format!(
                "behind real time: lag {:.3} s, real-time factor {:.3} (last second {:.3})",
                h.lag_s, h.real_time_factor, h.real_time_factor_last_second
            ),
        )
    } else if h.realtime {
        (DiagnosticStatus::OK, format!("holding real time (lag {:.3} s)", h.lag_s))
    } else {
        (DiagnosticStatus::OK, format!("free-running at real-time factor {:.3}", h.real_time_factor))
    };
    let kv = |k: &str, v: String| KeyValue { key: k.into(), value: v };
    let values = vec![
        kv("real_time_factor", format!("{}", h.real_time_factor)),
        kv("real_time_factor_last_second", format!("{}", h.real_time_factor_last_second)),
        kv("lag_s", format!("{}", h.lag_s)),
        kv("max_lag_s", format!("{}", h.max_lag_s)),
        kv("lag_growth_s_per_s", format!("{}", h.lag_growth_s_per_s)),
        kv("realtime", format!("{}", h.realtime)),
        kv("step", format!("{}", h.step)),
        kv("time_s", format!("{}", h.time_s)),
        kv("wall_s", format!("{}", h.wall_s)),
        kv("balls", format!("{}", h.balls)),
        kv("ledger_residual_j", format!("{}", h.ledger_residual_j)),
        kv(
            "ledger_residual_relative",
            format!("{}", if h.ledger_jar_work_j.abs() > 0.0 { h.ledger_residual_j / h.ledger_jar_work_j } else { 0.0 }),
        ),
        kv("rpm", format!("{}", h.rpm)),
        kv("rpm_setpoint", format!("{}", h.rpm_setpoint)),
        kv("commands_applied", format!("{}", h.commands_applied)),
        kv("commands_refused", format!("{}", h.commands_refused + refused_params)),
        kv("ros_items_dropped", format!("{}", h.items_dropped)),
    ];
    DiagnosticArray {
        header: Header { stamp: ros2_client::builtin_interfaces::Time::now(), frame_id: String::new() },
        status: vec![DiagnosticStatus {
            level,
            name: format!("millstone-bridge: {node}"),
            message,
            hardware_id: node.to_string(),
            values,
        }],
    }
}

fn header(time_s: f64, frame: &str) -> Header {
    Header { stamp: sim_time(time_s), frame_id: frame.into() }
}

fn ball_states(s: &BallSnapshot, frame: &str) -> BallStates {
    let v3 = |a: &[f64; 3]| Vector3 { x: a[0], y: a[1], z: a[2] };
    BallStates {
        header: header(s.time_s, frame),
        step: s.step,
        radius: s.radius.clone(),
        position: s.position.iter().map(|a| Point { x: a[0], y: a[1], z: a[2] }).collect(),
        velocity: s.velocity.iter().map(v3).collect(),
        angular_velocity: s.angular_velocity.iter().map(v3).collect(),
    }
}

/// The jar's outline (both flat faces, a LINE_LIST in the `jar` frame, following tf) and the
/// balls (one SPHERE_LIST in the `world` frame, scale = ball diameter).
fn marker_array(s: &BallSnapshot, f: &crate::config::Frames) -> MarkerArray {
    let jar = millstone_kernel::Stadium::EMAX_125ML;
    let mut outline = Marker::new(header(s.time_s, &f.jar), "jar", 0, Marker::LINE_LIST);
    outline.frame_locked = true;
    outline.scale = Vector3 { x: 0.0005, y: 0.0, z: 0.0 };
    outline.color = ColorRGBA { r: 0.6, g: 0.6, b: 0.7, a: 1.0 };
    let (half, r) = (0.5 * jar.straight_length_m, jar.end_radius_m);
    let mut ring = Vec::new();
    ring.push((-half, -r));
    ring.push((half, -r));
    for k in 0..=16 {
        let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / 16.0;
        ring.push((half + r * a.cos(), r * a.sin()));
    }
    ring.push((-half, r));
    for k in 0..=16 {
        let a = std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / 16.0;
        ring.push((-half + r * a.cos(), r * a.sin()));
    }
    for z in [-0.5 * jar.depth_m, 0.5 * jar.depth_m] {
        for w in ring.windows(2) {
            outline.points.push(Point { x: w[0].0, y: w[0].1, z });
            outline.points.push(Point { x: w[1].0, y: w[1].1, z });
        }
    }
    let mut balls = Marker::new(header(s.time_s, &f.world), "balls", 1, Marker::SPHERE_LIST);
    let d = 2.0 * s.radius.first().copied().unwrap_or(0.005);
    balls.scale = Vector3 { x: d, y: d, z: d };
    balls.color = ColorRGBA { r: 0.75, g: 0.75, b: 0.78, a: 1.0 };
    balls.points = s.position.iter().map(|a| Point { x: a[0], y: a[1], z: a[2] }).collect();
    MarkerArray { markers: vec![outline, balls] }
}
