"""A real ROS 2 node (rclpy) beside a millstone-bridge and its millstone-controller.

Joins the domain of ROS_DOMAIN_ID (as every ROS 2 node does) and records, until --stop-file
exists (or --timeout), every /rosout line (logger name, level, text, in arrival order), every
command on <bridge>/cmd/rpm, and the nodes of the graph. Writes everything to --out (JSON).
"""

import argparse
import json
import os
import sys
import time

import rclpy
from rcl_interfaces.msg import Log
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bridge", default="/mill")
    ap.add_argument("--stop-file", required=True)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    rclpy.init()
    node = Node("millstone_controller_probe")
    res = {"domain_id": int(os.environ.get("ROS_DOMAIN_ID", "0")), "rosout": [], "commands": [], "nodes": []}
    rosout_qos = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                            reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(
        Log, "/rosout", lambda m: res["rosout"].append({"name": m.name, "level": int(m.level), "msg": m.msg}),
        rosout_qos)
    # Transient local: the controller keeps its last commands for a reader that matches late
    # (discovery can take longer than the controller's first window).
    cmd_qos = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(Float64, f"{a.bridge}/cmd/rpm", lambda m: res["commands"].append(m.data), cmd_qos)
    end = time.time() + a.timeout
    nodes = set()
    while time.time() < end and not os.path.exists(a.stop_file):
        rclpy.spin_once(node, timeout_sec=0.05)
        nodes |= {f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces()}
    res["nodes"] = sorted(nodes)
    res["stopped_by_file"] = os.path.exists(a.stop_file)
    json.dump(res, open(a.out, "w"), indent=1)
    print(f"controller_peer: {len(res['rosout'])} rosout lines, {len(res['commands'])} commands, "
          f"nodes {res['nodes']}", file=sys.stderr)
    node.destroy_node()
    rclpy.shutdown()
    sys.exit(0 if res["stopped_by_file"] else 1)


if __name__ == "__main__":
    main()
