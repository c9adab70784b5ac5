"""A real ROS 2 node (rclpy, Fast DDS) subscribed to every topic millstone-bridge publishes,
for the real-time bench (benches/realtime.rs). Each subscription uses the QoS the bridge's
README names for the topic (latched tf_static and rpm_setpoint, sensor-data ball_states,
transient-local rosout), so every one of them matches.

Prints "ready" once the node exists, then, once per line read on stdin ("count"), one JSON line
with the messages received per topic since the start. Ends when stdin closes.
"""

import argparse
import json
import sys
import threading

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Log, ParameterEvent
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

# Our interface package, built with colcon by tests/interop/setup.sh (source <cache>/env.sh).
from millstone_msgs.msg import BallStates, Dissipation


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ns", default="/mill")
    a = ap.parse_args()
    rclpy.init()
    node = Node("millstone_bench_listener")
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    rosout = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    topics = [
        (Clock, "/clock", 10),
        (TFMessage, "/tf", 100),
        (TFMessage, "/tf_static", latched),
        (PoseStamped, f"{a.ns}/jar_pose", 10),
        (JointState, f"{a.ns}/joint_states", 10),
        (Float64, f"{a.ns}/rpm_setpoint", latched),
        (MarkerArray, f"{a.ns}/balls", 10),
        (BallStates, f"{a.ns}/ball_states", qos_profile_sensor_data),
        (Dissipation, f"{a.ns}/dissipation", 10),
        (DiagnosticArray, "/diagnostics", 10),
        (Log, "/rosout", rosout),
        (ParameterEvent, "/parameter_events", 10),
    ]
    counts = {name: 0 for _, name, _ in topics}
    lock = threading.Lock()

    def counter(name):
        def on(_msg):
            with lock:
                counts[name] += 1
        return on

    for ty, name, qos in topics:
        node.create_subscription(ty, name, counter(name), qos)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    threading.Thread(target=ex.spin, daemon=True).start()
    print("ready", flush=True)
    for _line in sys.stdin:
        with lock:
            print(json.dumps(counts), flush=True)
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
