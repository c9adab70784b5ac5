"""ctypes mirrors of millstone-msgs' shared-memory payloads (msgs/src/shm.rs), field for field,
with the same iceoryx2 type names, and the kernel's state hash recomputed from a ball frame."""

import ctypes

BALL_CAPACITY = 1024
REASON_CAPACITY = 128

Vec3 = ctypes.c_double * 3


class JarState(ctypes.Structure):
    _fields_ = [
        ("step", ctypes.c_uint64),
        ("ball_count", ctypes.c_uint64),
        ("time_s", ctypes.c_double),
        ("dt_s", ctypes.c_double),
        ("position", Vec3),
        ("velocity", Vec3),
        ("phase_rad", ctypes.c_double),
        ("omega_rad_s", ctypes.c_double),
        ("omega_setpoint_rad_s", ctypes.c_double),
        ("wall_time_s", ctypes.c_double),
        ("real_time_factor", ctypes.c_double),
        ("lag_s", ctypes.c_double),
    ]

    @staticmethod
    def type_name():
        return "millstone::JarState.v1"


class BallFrame(ctypes.Structure):
    _fields_ = [
        ("step", ctypes.c_uint64),
        ("count", ctypes.c_uint64),
        ("state_hash", ctypes.c_uint64),
        ("time_s", ctypes.c_double),
        ("jar_phase_rad", ctypes.c_double),
        ("jar_omega_rad_s", ctypes.c_double),
        ("jar_omega_setpoint_rad_s", ctypes.c_double),
        ("jar_position", Vec3),
        ("radius", ctypes.c_double * BALL_CAPACITY),
        ("position", Vec3 * BALL_CAPACITY),
        ("velocity", Vec3 * BALL_CAPACITY),
        ("angular_velocity", Vec3 * BALL_CAPACITY),
    ]

    @staticmethod
    def type_name():
        return "millstone::BallFrame1024.v1"


class DissipationWindow(ctypes.Structure):
    _fields_ = [(n, ctypes.c_uint64) for n in ("step_start", "step_end", "collisions_ball_ball", "collisions_ball_wall")] + [
        (n, ctypes.c_double)
        for n in (
            "time_start_s", "time_end_s", "mean_e_n_j", "mean_e_t_j", "p_n_w", "p_t_w",
            "collision_frequency_hz", "drive_power_w", "p_normal_damping_w", "p_tangential_damping_w",
            "p_sliding_w", "p_rolling_w", "p_cohesion_w", "p_drag_w", "p_dissipated_w",
            "granular_temperature_m2_s2", "rpm", "rpm_setpoint",
        )
    ]

    @staticmethod
    def type_name():
        return "millstone::DissipationWindow.v1"


class RpmRequest(ctypes.Structure):
    _fields_ = [("tag", ctypes.c_uint64), ("rpm", ctypes.c_double)]

    @staticmethod
    def type_name():
        return "millstone::RpmRequest.v1"


class RpmAck(ctypes.Structure):
    _fields_ = [
        ("tag", ctypes.c_uint64),
        ("step", ctypes.c_uint64),
        ("rpm", ctypes.c_double),
        ("rpm_setpoint", ctypes.c_double),
        ("accepted", ctypes.c_uint32),
        ("reason_len", ctypes.c_uint32),
        ("reason", ctypes.c_uint8 * REASON_CAPACITY),
    ]

    @staticmethod
    def type_name():
        return "millstone::RpmAck.v1"

    def reason_text(self):
        return bytes(self.reason[: self.reason_len]).decode("utf-8", "replace")


assert ctypes.sizeof(JarState) == 128
assert ctypes.sizeof(BallFrame) == 80 + BALL_CAPACITY * 80
assert ctypes.sizeof(DissipationWindow) == 176
assert ctypes.sizeof(RpmAck) == 168

_MASK = (1 << 64) - 1


def _fnv_bytes(h, data):
    for b in data:
        h ^= b
        h = (h * 0x100000001B3) & _MASK
    return h


def state_hash(frame):
    """FNV-1a over the raw bits, in the kernel's order (World::state_hash), computed here."""
    import struct

    parts = [struct.pack("<Q", frame.step)]
    parts.append(struct.pack("<4d", frame.time_s, frame.jar_phase_rad, frame.jar_omega_rad_s, frame.jar_omega_setpoint_rad_s))
    parts.append(struct.pack("<Q", frame.count))
    for i in range(frame.count):
        p, v, w = frame.position[i], frame.velocity[i], frame.angular_velocity[i]
        parts.append(struct.pack("<10d", p[0], p[1], p[2], v[0], v[1], v[2], w[0], w[1], w[2], frame.radius[i]))
    return _fnv_bytes(0xCBF29CE484222325, b"".join(parts))
