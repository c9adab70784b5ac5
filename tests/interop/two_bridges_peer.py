"""A real ROS 2 node (rclpy) beside two millstone-bridges in two namespaces of one domain.

For each namespace given (--ns /left --ns /right) it records <ns>/clock, <ns>/mill/jar_pose and
<ns>/tf, and it records the root /clock too (where nothing should arrive), plus which nodes
publish each of those topics. Writes everything to --out (JSON).
"""

import argparse
import json
import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage


def ns_of(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ns", action="append", required=True)
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    rclpy.init()
    node = Node("millstone_two_bridges_probe")
    res = {"clock": {}, "poses": {}, "tf": {}, "root_clock": [], "publishers": {}}
    for ns in a.ns:
        res["clock"][ns], res["poses"][ns], res["tf"][ns] = [], [], []
        node.create_subscription(Clock, f"{ns}/clock", lambda m, ns=ns: res["clock"][ns].append(ns_of(m.clock)), 100)
        node.create_subscription(
            PoseStamped, f"{ns}/mill/jar_pose",
            lambda m, ns=ns: res["poses"][ns].append({"stamp_ns": ns_of(m.header.stamp), "x": m.pose.position.x,
                                                       "y": m.pose.position.y, "z": m.pose.position.z}), 100)
        node.create_subscription(
            TFMessage, f"{ns}/tf",
            lambda m, ns=ns: res["tf"][ns].extend(ns_of(t.header.stamp) for t in m.transforms), 100)
    node.create_subscription(Clock, "/clock", lambda m: res["root_clock"].append(ns_of(m.clock)), 100)

    def spin_for(seconds):
        end = time.time() + seconds
        while time.time() < end:
            rclpy.spin_once(node, timeout_sec=0.01)

    end = time.time() + 40
    while time.time() < end and not all(res["poses"][ns] and res["clock"][ns] for ns in a.ns):
        spin_for(0.1)
    spin_for(a.duration)
    topics = ["/clock"] + [f"{ns}/{t}" for ns in a.ns for t in ("clock", "mill/jar_pose", "tf")]
    for t in topics:
        res["publishers"][t] = [f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                                for i in node.get_publishers_info_by_topic(t)]
    res["nodes"] = [f"{n_ns.rstrip('/')}/{n}" for n, n_ns in node.get_node_names_and_namespaces()]
    json.dump(res, open(a.out, "w"), indent=1)
    print("two_bridges_peer: " + ", ".join(f"{ns}: {len(res['clock'][ns])} clock, {len(res['poses'][ns])} poses"
                                           for ns in a.ns), file=sys.stderr)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
