//! The ROS 2 side of the bridge (ros2-client over RustDDS), on its own thread.
//!
//! The kernel thread hands it small [`RosOut`] items through a bounded channel (never
//! blocking: when the ROS side falls behind, the kernel drops the item and counts it); this
//! thread turns them into messages and publishes them. Commands (`cmd/rpm`, the `rpm`
//! parameter) go the other way as [`Command`]s, applied by the kernel at its next step
//! boundary.
//!
//! Topics (namespace `/mill` by default): `/clock` (rosgraph_msgs/Clock), `jar_pose`
//! (geometry_msgs/PoseStamped), `balls` (visualization_msgs/MarkerArray: the jar outline and a
//! SPHERE_LIST of the balls), `ball_states` (millstone_msgs/BallStates), `dissipation`
//! (millstone_msgs/Dissipation); subscribed: `cmd/rpm` (std_msgs/Float64). The node itself is
//! named by the namespace (`/mill`), so `ros2 param set /mill rpm 900` reaches it.

use std::pin::pin;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, mpsc};

use futures::StreamExt;
use millstone_msgs::ros::{
    BallStates, Clock, ColorRGBA, Dissipation, Float64, Header, Marker, MarkerArray, Point, Pose, PoseStamped,
    Quaternion, RosType, Vector3, sim_time,
};
use millstone_msgs::shm::DissipationWindow;
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, Publisher, QosProfile,
};
use serde::Serialize;

use crate::cmdlog::Source;
use crate::config::{BridgeConfig, ros_client_name};

/// What the kernel thread asks the ROS thread to publish.
pub enum RosOut {
    Clock {
        time_s: f64,
    },
    JarPose {
        time_s: f64,
        position: [f64; 3],
    },
    Balls(Box<BallSnapshot>),
    BallStates(Box<BallSnapshot>),
    Dissipation(DissipationWindow),
    /// A command from another source (topic, iceoryx2) was applied: mirror it in the `rpm`
    /// parameter so that `ros2 param get` tells the truth.
    Setpoint {
        rpm: f64,
    },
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

fn param_rpm(value: &ParameterValue) -> Result<f64, String> {
    match value {
        ParameterValue::Double(d) => Ok(*d),
        ParameterValue::Integer(i) => Ok(*i as f64),
        other => Err(format!("rpm must be a number (integer or double), got {other:?}")),
    }
}

fn qos_default() -> QosProfile {
    // ROS 2's default profile: reliable, volatile, keep last 10.
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 })
}

fn topic_of<T: RosType>(
    node: &mut Node,
    ns: &str,
    name: &str,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, String> {
    let (ns, base) = match name.rsplit_once('/') {
        Some((sub, base)) => (format!("{}/{sub}", ns.trim_end_matches('/')), base.to_string()),
        None => (ns.to_string(), name.to_string()),
    };
    let n = Name::new(&ns, &base).map_err(|e| format!("topic name {ns}/{base}: {e:?}"))?;
    node.create_topic(&n, MessageTypeName::new(T::PACKAGE, T::NAME), qos)
        .map_err(|e| format!("topic {ns}/{base}: {e:?}"))
}

struct Pubs {
    clock: Publisher<Clock>,
    jar_pose: Publisher<PoseStamped>,
    balls: Publisher<MarkerArray>,
    ball_states: Publisher<BallStates>,
    dissipation: Publisher<Dissipation>,
}

/// Runs the ROS side until `out` is closed. Reports node creation on `ready` first.
pub fn run(
    cfg: BridgeConfig,
    out: async_channel::Receiver<RosOut>,
    commands: mpsc::Sender<Command>,
    stats: Arc<RosStats>,
    ready: mpsc::Sender<Result<String, String>>,
) {
    let setup = || -> Result<(Node, Pubs, ros2_client::Subscription<Float64>, Arc<AtomicBool>), String> {
        let ros = &cfg.ros;
        let (parent, base) = ros_client_name(&ros.namespace).ok_or("bad namespace")?;
        let ctx = Context::with_options(ContextOptions::new().domain_id(ros.domain_id))
            .map_err(|e| format!("DDS participant on domain {}: {e:?}", ros.domain_id))?;
        let max_rpm = millstone_kernel::WorldConfig::default().max_rpm;
        let armed = Arc::new(AtomicBool::new(false));
        let (armed2, tx, st, st2) = (armed.clone(), commands.clone(), stats.clone(), stats.clone());
        let node_name = ros.namespace.clone();
        let options = NodeOptions::new()
            .enable_rosout(true)
            .declare_parameter("rpm", ParameterValue::Double(cfg.scenario.rpm))
            // Dynamic typing, so that `ros2 param set /mill rpm 900` (an integer) is taken;
            // the validator still refuses every other name and every non-number.
            .allow_undeclared_parameters(true)
            .parameter_validator(Box::new(move |name, value| {
                let r = if name == "rpm" {
                    param_rpm(value).and_then(|v| check_rpm(v, max_rpm)).map(|_| ())
                } else {
                    Err(format!("{node_name} has no parameter '{name}' (it has: rpm, use_sim_time)"))
                };
                if r.is_err() {
                    st.parameter_sets_refused.fetch_add(1, Ordering::Relaxed);
                }
                r
            }))
            .parameter_set_action(Box::new(move |name, value| {
                if name == "rpm" && armed2.load(Ordering::SeqCst) {
                    let rpm = param_rpm(value)?;
                    st2.commands_received.fetch_add(1, Ordering::Relaxed);
                    tx.send(Command { rpm, source: Source::RosParam, reply: None })
                        .map_err(|_| "the kernel has stopped".to_string())?;
                }
                Ok(())
            }));
        let nn = NodeName::new(&parent, &base).map_err(|e| format!("node name {parent}/{base}: {e:?}"))?;
        let mut node = ctx.new_node(nn, options).map_err(|e| format!("ROS node {}: {e}", ros.namespace))?;
        let q = qos_default();
        let ns = ros.namespace.as_str();
        let mk = |e: ros2_client::CreateError| format!("publisher: {e:?}");
        let t_clock = topic_of::<Clock>(&mut node, "/", "clock", &q)?;
        let t_pose = topic_of::<PoseStamped>(&mut node, ns, "jar_pose", &q)?;
        let t_balls = topic_of::<MarkerArray>(&mut node, ns, "balls", &q)?;
        let t_states = topic_of::<BallStates>(&mut node, ns, "ball_states", &q)?;
        let t_diss = topic_of::<Dissipation>(&mut node, ns, "dissipation", &q)?;
        let t_cmd = topic_of::<Float64>(&mut node, ns, "cmd/rpm", &q)?;
        let pubs = Pubs {
            clock: node.create_publisher(&t_clock, None).map_err(mk)?,
            jar_pose: node.create_publisher(&t_pose, None).map_err(mk)?,
            balls: node.create_publisher(&t_balls, None).map_err(mk)?,
            ball_states: node.create_publisher(&t_states, None).map_err(mk)?,
            dissipation: node.create_publisher(&t_diss, None).map_err(mk)?,
        };
        let sub = node
            .create_subscription::<Float64>(&t_cmd, Some(q.clone()))
            .map_err(|e| format!("subscription cmd/rpm: {e:?}"))?;
        Ok((node, pubs, sub, armed))
    };
    let (mut node, pubs, sub, armed) = match setup() {
        Ok(x) => x,
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    armed.store(true, Ordering::SeqCst);
    let _ = ready.send(Ok(node.fully_qualified_name()));

    let ex = smol::LocalExecutor::new();
    match node.spinner() {
        Ok(s) => ex.spawn(s.spin()).detach(),
        Err(e) => eprintln!("millstone-bridge: ROS spinner: {e:?} (parameter services unavailable)"),
    }
    let tx = commands.clone();
    let st = stats.clone();
    ex.spawn(async move {
        let mut stream = pin!(sub.async_stream());
        while let Some(r) = stream.next().await {
            match r {
                Ok((msg, _info)) => {
                    st.commands_received.fetch_add(1, Ordering::Relaxed);
                    if tx.send(Command { rpm: msg.data, source: Source::RosTopic, reply: None }).is_err() {
                        break;
                    }
                }
                Err(e) => eprintln!("millstone-bridge: cmd/rpm: {e:?}"),
            }
        }
    })
    .detach();

    let frame = cfg.ros.frame_id.clone();
    smol::block_on(ex.run(async {
        while let Ok(item) = out.recv().await {
            let ok = match item {
                RosOut::Clock { time_s } => pubs.clock.publish(Clock { clock: sim_time(time_s) }).is_ok(),
                RosOut::JarPose { time_s, position } => pubs
                    .jar_pose
                    .publish(PoseStamped {
                        header: header(time_s, &frame),
                        pose: Pose {
                            position: Point { x: position[0], y: position[1], z: position[2] },
                            orientation: Quaternion::default(),
                        },
                    })
                    .is_ok(),
                RosOut::Balls(s) => pubs.balls.publish(marker_array(&s, &frame, &cfg)).is_ok(),
                RosOut::BallStates(s) => pubs.ball_states.publish(ball_states(&s, &frame)).is_ok(),
                RosOut::Dissipation(w) => pubs.dissipation.publish(Dissipation::from_window(&w, &frame)).is_ok(),
                RosOut::Setpoint { rpm } => {
                    // Not a new command: the set action must not send it back to the kernel.
                    armed.store(false, Ordering::SeqCst);
                    let r = node.set_parameter("rpm", ParameterValue::Double(rpm));
                    armed.store(true, Ordering::SeqCst);
                    if let Err(e) = r {
                        eprintln!("millstone-bridge: mirroring rpm {rpm} in the parameter: {e}");
                    }
                    continue;
                }
            };
            if ok {
                stats.published.fetch_add(1, Ordering::Relaxed);
            } else {
                stats.publish_errors.fetch_add(1, Ordering::Relaxed);
            }
        }
    }));
    node.stop_spinner();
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

/// The jar's outline (both flat faces, a LINE_LIST in the jar's frame) and the balls (one
/// SPHERE_LIST, scale = ball diameter), so RViz shows the mill with fixed frame `frame_id`.
fn marker_array(s: &BallSnapshot, frame: &str, _cfg: &BridgeConfig) -> MarkerArray {
    let h = header(s.time_s, frame);
    let jar = millstone_kernel::Stadium::EMAX_125ML;
    let mut outline = Marker::new(h.clone(), "jar", 0, Marker::LINE_LIST);
    outline.pose.position = Point { x: s.jar_position[0], y: s.jar_position[1], z: s.jar_position[2] };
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
    let mut balls = Marker::new(h, "balls", 1, Marker::SPHERE_LIST);
    let d = 2.0 * s.radius.first().copied().unwrap_or(0.005);
    balls.scale = Vector3 { x: d, y: d, z: d };
    balls.color = ColorRGBA { r: 0.75, g: 0.75, b: 0.78, a: 1.0 };
    balls.points = s.position.iter().map(|a| Point { x: a[0], y: a[1], z: a[2] }).collect();
    MarkerArray { markers: vec![outline, balls] }
}
