"""An Eclipse Cyclone DDS peer (plain DDS, no ROS) of millstone-bridge: the ROS types declared
here as IDL structs with their DDS names (`geometry_msgs::msg::dds_::PoseStamped_`, topics
`rt/mill/...`). Receives jar_pose, balls (MarkerArray) and dissipation, sends an rpm command on
cmd/rpm and waits for the dissipation messages to show the new setpoint and speed. JSON out.
"""

import argparse
import json
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float32, float64, int32, sequence, uint8, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: float64


@dataclass
class ColorRGBA(IdlStruct, typename="std_msgs::msg::dds_::ColorRGBA_"):
    r: float32
    g: float32
    b: float32
    a: float32


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header
    pose: Pose


@dataclass
class CompressedImage(IdlStruct, typename="sensor_msgs::msg::dds_::CompressedImage_"):
    header: Header
    format: str
    data: sequence[uint8]


@dataclass
class UVCoordinate(IdlStruct, typename="visualization_msgs::msg::dds_::UVCoordinate_"):
    u: float32
    v: float32


@dataclass
class MeshFile(IdlStruct, typename="visualization_msgs::msg::dds_::MeshFile_"):
    filename: str
    data: sequence[uint8]


@dataclass
class Marker(IdlStruct, typename="visualization_msgs::msg::dds_::Marker_"):
    header: Header
    ns: str
    id: int32
    type: int32
    action: int32
    pose: Pose
    scale: Vector3
    color: ColorRGBA
    lifetime: Duration
    frame_locked: bool
    points: sequence[Point]
    colors: sequence[ColorRGBA]
    texture_resource: str
    texture: CompressedImage
    uv_coordinates: sequence[UVCoordinate]
    text: str
    mesh_resource: str
    mesh_file: MeshFile
    mesh_use_embedded_materials: bool


@dataclass
class MarkerArray(IdlStruct, typename="visualization_msgs::msg::dds_::MarkerArray_"):
    markers: sequence[Marker]


@dataclass
class Dissipation(IdlStruct, typename="millstone_msgs::msg::dds_::Dissipation_"):
    header: Header
    step_start: uint64
    step_end: uint64
    time_start: float64
    window: float64
    collisions_ball_ball: uint64
    collisions_ball_wall: uint64
    mean_e_n: float64
    mean_e_t: float64
    p_n: float64
    p_t: float64
    collision_frequency: float64
    drive_power: float64
    p_normal_damping: float64
    p_tangential_damping: float64
    p_sliding: float64
    p_rolling: float64
    p_cohesion: float64
    p_drag: float64
    p_dissipated: float64
    granular_temperature: float64
    rpm: float64
    rpm_setpoint: float64


DISSIPATION_FIELDS = [f for f in Dissipation.__annotations__ if f != "header"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ns", default="mill", help="ROS namespace without the leading /")
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--rpm", type=float, required=True, help="the command to send")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args()

    dp = DomainParticipant(a.domain)
    xcdr1 = Policy.DataRepresentation(use_cdrv0_representation=True)
    rq = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)), Policy.History.KeepLast(50), xcdr1)
    pose_r = DataReader(dp, Topic(dp, f"rt/{a.ns}/jar_pose", PoseStamped), qos=rq)
    balls_r = DataReader(dp, Topic(dp, f"rt/{a.ns}/balls", MarkerArray), qos=rq)
    diss_r = DataReader(dp, Topic(dp, f"rt/{a.ns}/dissipation", Dissipation), qos=rq)
    cmd_w = DataWriter(dp, Topic(dp, f"rt/{a.ns}/cmd/rpm", Float64),
                       qos=Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)), Policy.History.KeepLast(10), xcdr1))

    res = {"poses": [], "balls": [], "windows": [], "sent": None, "ok": False}
    end = time.time() + a.timeout
    sent_at = None
    followed = False
    while time.time() < end:
        for m in pose_r.take(N=100):
            res["poses"].append({"stamp_ns": m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                                 "x": m.pose.position.x, "y": m.pose.position.y, "z": m.pose.position.z})
        for m in balls_r.take(N=10):
            res["balls"].append({
                "stamp_ns": [k.header.stamp.sec * 1_000_000_000 + k.header.stamp.nanosec for k in m.markers],
                "markers": [{"ns": k.ns, "type": k.type, "n_points": len(k.points), "scale_x": k.scale.x,
                             "first_point": [k.points[0].x, k.points[0].y, k.points[0].z] if k.points else None}
                            for k in m.markers]})
        for m in diss_r.take(N=100):
            res["windows"].append({f: getattr(m, f) for f in DISSIPATION_FIELDS} | {"frame_id": m.header.frame_id})
        have = len(res["poses"]) >= 10 and len(res["balls"]) >= 2 and len(res["windows"]) >= 2
        matched = len(cmd_w.get_matched_subscriptions()) > 0
        if a.verbose and int(time.time() * 2) % 4 == 0:
            print("matched", matched, file=sys.stderr)
        if sent_at is None and have and matched:
            cmd_w.write(Float64(data=a.rpm))
            sent_at = time.time()
            res["sent"] = a.rpm
        if sent_at is not None and res["windows"]:
            w = res["windows"][-1]
            # The window reports speeds converted back from rad/s: equal to 1e-12, not bit for bit.
            if abs(w["rpm_setpoint"] - a.rpm) < 1e-9 * max(1.0, a.rpm) and abs(w["rpm"] - a.rpm) < 1e-6 * max(1.0, a.rpm):
                followed = True
                break
        if sent_at is not None and time.time() - sent_at > 3 and res["windows"] and abs(res["windows"][-1]["rpm_setpoint"] - a.rpm) > 1e-9 * max(1.0, a.rpm):
            cmd_w.write(Float64(data=a.rpm))  # reliable, but discovery may still have been under way
            sent_at = time.time()
        time.sleep(0.01)
        if int(time.time() * 2) % 4 == 0 and a.verbose:
            print(len(res["poses"]), len(res["balls"]), len(res["windows"]), file=sys.stderr)
    res["ok"] = followed
    json.dump(res, open(a.out, "w"), indent=1)
    print(f"cyclone_peer: ok={followed}, {len(res['poses'])} poses, {len(res['balls'])} marker arrays, "
          f"{len(res['windows'])} windows", file=sys.stderr)
    sys.exit(0 if followed else 1)


if __name__ == "__main__":
    main()
