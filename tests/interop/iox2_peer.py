"""A Python iceoryx2 peer of millstone-bridge: reads ball frames (checks each against the state
hash the kernel computed, recomputed here from the frame's bits), jar states and dissipation
windows, and sends rpm requests. Writes what it saw as JSON.

  python iox2_peer.py --prefix millstone/mill --frames 5 --rpm 800 --rpm 2500 --rpm nan --out peer.json
"""

import argparse
import json
import math
import sys
import time

import iceoryx2 as iox2

from millstone_shm import BallFrame, DissipationWindow, JarState, RpmAck, RpmRequest, state_hash


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--rpm", action="append", default=[], help="rpm requests to send, in order (nan, inf allowed)")
    ap.add_argument("--after-frames", type=int, default=2, help="frames to read before the first request")
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()

    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    svc = lambda base: iox2.ServiceName.new(f"{a.prefix}/{base}")
    frames_sub = node.service_builder(svc("ball_frame")).publish_subscribe(BallFrame).open().subscriber_builder().create()
    jar_sub = node.service_builder(svc("jar_state")).publish_subscribe(JarState).open().subscriber_builder().create()
    diss_sub = node.service_builder(svc("dissipation")).publish_subscribe(DissipationWindow).open().subscriber_builder().create()
    client = node.service_builder(svc("rpm")).request_response(RpmRequest, RpmAck).open().client_builder().create()

    out = {"frames": [], "jar": [], "windows": [], "acks": []}
    requests = [float(x) for x in a.rpm]
    deadline = time.time() + a.timeout
    pending = None
    tag = 0
    while time.time() < deadline:
        s = frames_sub.receive()
        while s is not None:
            f = s.payload().contents
            mine = state_hash(f)
            out["frames"].append({
                "step": f.step, "count": f.count, "state_hash": f"{f.state_hash:#018x}",
                "recomputed_hash": f"{mine:#018x}", "time_s": f.time_s,
                "position0": list(f.position[0]), "velocity_last": list(f.velocity[f.count - 1]),
                "omega_setpoint_rad_s": f.jar_omega_setpoint_rad_s,
            })
            s = frames_sub.receive()
        s = jar_sub.receive()
        while s is not None:
            j = s.payload().contents
            out["jar"].append({"step": j.step, "omega_rad_s": j.omega_rad_s, "omega_setpoint_rad_s": j.omega_setpoint_rad_s,
                               "real_time_factor": j.real_time_factor, "position": list(j.position)})
            s = jar_sub.receive()
        s = diss_sub.receive()
        while s is not None:
            w = s.payload().contents
            out["windows"].append({n: getattr(w, n) for n, _ in DissipationWindow._fields_})
            s = diss_sub.receive()
        if pending is not None:
            r = pending.receive()
            if r is not None:
                ack = r.payload().contents
                out["acks"].append({"tag": ack.tag, "step": ack.step, "rpm": ack.rpm, "rpm_setpoint": ack.rpm_setpoint,
                                    "accepted": bool(ack.accepted), "reason": ack.reason_text()})
                pending = None
        if pending is None and requests and len(out["frames"]) >= a.after_frames:
            tag += 1
            pending = client.send_copy(RpmRequest(tag=tag, rpm=requests.pop(0)))
        if len(out["frames"]) >= a.frames and not requests and pending is None:
            break
        time.sleep(0.002)
    for x in out["acks"]:
        for k in ("rpm", "rpm_setpoint"):
            if not math.isfinite(x[k]):
                x[k] = str(x[k])
    json.dump(out, open(a.out, "w"), indent=1)
    ok = len(out["frames"]) >= a.frames and not requests and pending is None
    print(f"iox2_peer: {len(out['frames'])} frames, {len(out['acks'])} acks", file=sys.stderr)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
