"""A real ROS 2 node (rclpy, Fast DDS) that checks the ROS conventions of millstone-bridge.

Records, for --duration seconds once the bridge's topics are there: tf and tf_static (tf2_msgs,
built with colcon from its message definition), jar_pose, joint_states, rpm_setpoint (latched),
/diagnostics and /rosout (only the bridge node's lines); the types advertised on the clock
topic; describe_parameters for rpm and the read-only parameters, and the answer to setting one
of them. With --bad-rpm it also sends that value on cmd/rpm (the bridge must refuse it and say
so on /rosout). It composes world -> jar from tf_static and tf for every tf stamp (what a tf2
buffer's lookup does for a chain without rotation). Writes everything to --out (JSON).
"""

import argparse
import json
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Log, Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, SetParameters
from rclpy.node import Node
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, QoSPolicyKind, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from tf2_msgs.msg import TFMessage

# Our interface package, built with colcon by setup.sh.
from millstone_msgs.msg import BallStates


def ns_of(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--node", default="/mill", help="the bridge's node (fully qualified)")
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--bad-rpm", type=float)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    node_fqn = a.node
    ns = node_fqn.rsplit("/", 1)[0] or ""
    base = node_fqn.rsplit("/", 1)[1]
    rclpy.init()
    node = Node("millstone_conventions_probe")
    res = {"tf": [], "tf_static": [], "poses": [], "joints": [], "setpoints": [], "diagnostics": [], "rosout": [],
           "errors": []}
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    # /rosout is transient local (rcl and ros2-client alike): a late joiner still gets the
    # latest lines that have not outlived their 10 s lifespan.
    rosout_qos = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                            reliability=ReliabilityPolicy.RELIABLE)

    def on_tf(m, key):
        for t in m.transforms:
            tr = t.transform.translation
            q = t.transform.rotation
            res[key].append({"stamp_ns": ns_of(t.header.stamp), "parent": t.header.frame_id,
                             "child": t.child_frame_id, "t": [tr.x, tr.y, tr.z], "q": [q.x, q.y, q.z, q.w]})

    def on_pose(m):
        p = m.pose.position
        res["poses"].append({"stamp_ns": ns_of(m.header.stamp), "frame_id": m.header.frame_id, "p": [p.x, p.y, p.z]})

    def on_joint(m):
        res["joints"].append({"stamp_ns": ns_of(m.header.stamp), "frame_id": m.header.frame_id, "name": list(m.name),
                              "position": list(m.position), "velocity": list(m.velocity), "effort": list(m.effort)})

    def on_diag(m):
        for s in m.status:
            res["diagnostics"].append({"level": int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level),
                                       "name": s.name, "message": s.message, "hardware_id": s.hardware_id,
                                       "values": {kv.key: kv.value for kv in s.values}, "t": time.time()})

    def on_log(m):
        if m.name == base:
            res["rosout"].append({"level": int(m.level), "msg": m.msg, "name": m.name})

    node.create_subscription(TFMessage, f"{ns}/tf", lambda m: on_tf(m, "tf"), 100)
    node.create_subscription(TFMessage, f"{ns}/tf_static", lambda m: on_tf(m, "tf_static"), latched)
    node.create_subscription(PoseStamped, f"{node_fqn}/jar_pose", on_pose, 100)
    node.create_subscription(JointState, f"{node_fqn}/joint_states", on_joint, 100)
    node.create_subscription(Float64, f"{node_fqn}/rpm_setpoint", lambda m: res["setpoints"].append(m.data), latched)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    node.create_subscription(Log, "/rosout", on_log, rosout_qos)
    # QoS: ball_states is best effort (sensor data). A reliable reader is incompatible: it gets
    # nothing and an incompatible-QoS event naming RELIABILITY; a sensor-data reader gets data.
    res["ball_states_sensor"], res["ball_states_reliable"], res["incompatible"] = 0, 0, []

    def on_incompatible(e):
        res["incompatible"].append({"total_count": e.total_count,
                                    "last_policy_kind": QoSPolicyKind(e.last_policy_kind).name})

    def count(key):
        def f(_m):
            res[key] += 1
        return f

    node.create_subscription(BallStates, f"{node_fqn}/ball_states", count("ball_states_sensor"), qos_profile_sensor_data)
    node.create_subscription(BallStates, f"{node_fqn}/ball_states", count("ball_states_reliable"),
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
                             event_callbacks=SubscriptionEventCallbacks(incompatible_qos=on_incompatible))
    cmd = node.create_publisher(Float64, f"{node_fqn}/cmd/rpm", 10)
    describe = node.create_client(DescribeParameters, f"{node_fqn}/describe_parameters")
    setp = node.create_client(SetParameters, f"{node_fqn}/set_parameters")

    def spin_for(seconds):
        end = time.time() + seconds
        while time.time() < end:
            rclpy.spin_once(node, timeout_sec=0.01)

    def call(client, req):
        if not client.wait_for_service(timeout_sec=20.0):
            raise RuntimeError(f"service {client.srv_name} not available")
        fut = client.call_async(req)
        rclpy.spin_until_future_complete(node, fut, timeout_sec=20.0)
        if not fut.done():
            raise RuntimeError(f"no answer from {client.srv_name}")
        return fut.result()

    ok = True
    try:
        end = time.time() + 40
        while time.time() < end and not (res["tf"] and res["tf_static"] and res["joints"] and res["diagnostics"]):
            spin_for(0.1)
        if a.bad_rpm is not None:
            while cmd.get_subscription_count() == 0 and time.time() < end:
                spin_for(0.05)
            cmd.publish(Float64(data=a.bad_rpm))
        spin_for(a.duration)
        names = ["rpm", "dt_s", "ball_count", "scenario", "coefficients", "ball_diameter_m", "jar"]
        r = call(describe, DescribeParameters.Request(names=names))
        res["describe"] = [{"name": d.name, "type": d.type, "description": d.description,
                            "additional_constraints": d.additional_constraints, "read_only": d.read_only,
                            "floating_point_range": [[x.from_value, x.to_value, x.step] for x in d.floating_point_range]}
                           for d in r.descriptors]
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1e-6)
        r = call(setp, SetParameters.Request(parameters=[Parameter(name="dt_s", value=v)]))
        res["set_dt"] = {"successful": r.results[0].successful, "reason": r.results[0].reason}
        spin_for(1.0)
        res["graph"] = {t: ty for t, ty in node.get_topic_names_and_types()}
        clock = f"{ns}/clock"
        res["clock_endpoints"] = [{"node": f"{i.node_namespace.rstrip('/')}/{i.node_name}", "type": i.topic_type,
                                   "kind": kind}
                                  for kind, infos in (("pub", node.get_publishers_info_by_topic(clock)),
                                                      ("sub", node.get_subscriptions_info_by_topic(clock)))
                                  for i in infos]
        statics = {(t["parent"], t["child"]): t["t"] for t in res["tf_static"]}
        composed = []
        for t in res["tf"]:
            for (parent, child), s in statics.items():
                if child == t["parent"]:
                    composed.append({"stamp_ns": t["stamp_ns"], "parent": parent, "child": t["child"],
                                     "t": [s[i] + t["t"][i] for i in range(3)]})
        res["world_to_jar"] = composed
    except Exception as e:  # noqa: BLE001 - reported in the JSON
        res["errors"].append(repr(e))
        ok = False
    res["ok"] = ok
    json.dump(res, open(a.out, "w"), indent=1)
    print(f"conventions_peer: ok={ok}, {len(res['tf'])} tf, {len(res['joints'])} joints, "
          f"{len(res['diagnostics'])} diagnostics, {len(res['rosout'])} rosout", file=sys.stderr)
    node.destroy_node()
    rclpy.shutdown()
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
