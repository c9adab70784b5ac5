#!/usr/bin/env python3
"""Drop tests made by an independent code (not millstone's kernel): a 10 mm ball dropped onto a
plate, the impacts integrated in time with Thornton's (1997) elastic-perfectly plastic contact
model, recorded like a camera.

Thornton, C. (1997). Coefficient of restitution for collinear collisions of elastic-perfectly
plastic spheres. J. Appl. Mech. 64, 383-386:

  loading, elastic:   F = 4/3 E* sqrt(R) a^(3/2)                 until a = a_y
  loading, plastic:   F = F_y + pi p_y R (a - a_y)                 a_y = R (pi p_y / (2 E*))^2
  unloading from F*:  F = 4/3 E* sqrt(R_p) (a - a_p)^(3/2)         (Hertz with a flatter radius)
                      R_p = 4 E* / (3 F*) ((2 F* + F_y) / (2 pi p_y))^(3/2)
                      a_p = a* - (3 F* / (4 E* sqrt(R_p)))^(2/3)

The restitution falls with impact speed, e ~ v^(-1/4) well above the yield speed: a
`restitution_velocity` effect, but plastic, not the viscoelastic law millstone's candidate uses.

Flights are exact parabolas (gravity only); each contact is integrated with classical RK4 at
1e-8 s (about 20 000 steps per contact) and ends when the overlap returns to the permanent
deformation a_p; every impact starts from a fresh surface. The script prints the restitution
of the model at a few speeds, from the integration and from Thornton's closed form, as a check
of the integration.

Writes experiment.toml (with the restitution a lab would calibrate by the paper's Eq. (19) from
a 10 cm drop) and measured.csv, next to this script, (1 ms frames, 0.2 mm Gaussian tracking noise, 2 % of frames
dropped, seed 2026). Pure Python 3, no dependencies.
"""
import math
import os
import random
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

G = 9.81
R = 0.005                       # ball radius [m]
RHO = 7700.0                    # [kg/m^3]
E_BALL = E_WALL = 2.05e9        # the paper's lowered Young's modulus [Pa]
NU = 0.235
E_EFF = 1.0 / ((1 - NU ** 2) / E_BALL + (1 - NU ** 2) / E_WALL)
M = RHO * 4.0 / 3.0 * math.pi * R ** 3
P_Y = 1.8e7                     # limiting contact pressure of the powder layer [Pa]

K = 4.0 / 3.0 * E_EFF * math.sqrt(R)
A_Y = R * (math.pi * P_Y / (2 * E_EFF)) ** 2
F_Y = K * A_Y ** 1.5
V_Y = math.sqrt(2.0 * (0.4 * K * A_Y ** 2.5) / M)  # impact speed at which yield begins


def thornton_closed_form(v):
    if v <= V_Y:
        return 1.0
    x = V_Y / v
    return math.sqrt(6 * math.sqrt(3) / 5) * math.sqrt(1 - x * x / 6) * (x / (x + 2 * math.sqrt(6 / 5 - x * x / 5))) ** 0.25


def contact(v_in, h=1e-8):
    """Integrates one impact at speed v_in > 0; returns (rebound speed, duration, trace).

    The trace samples (t, overlap) every 1e-6 s so the camera sees the contact."""
    a, u, t = 0.0, v_in, 0.0      # overlap, its rate (> 0 approaching)
    f_max, a_max, unloading = 0.0, 0.0, None
    trace = []

    def force(a, u):
        nonlocal f_max, a_max, unloading
        if unloading is None:
            if a <= A_Y:
                return K * max(a, 0.0) ** 1.5
            return F_Y + math.pi * P_Y * R * (a - A_Y)
        rp, ap = unloading
        return 4.0 / 3.0 * E_EFF * math.sqrt(rp) * max(a - ap, 0.0) ** 1.5

    next_sample = 0.0
    while True:
        if t >= next_sample:
            trace.append((t, a))
            next_sample += 1e-6
        f = force(a, u)
        # RK4 on (a, u) with u' = -F/m; the branch is fixed within a step.
        k1a, k1u = u, -f / M
        k2a, k2u = u + 0.5 * h * k1u, -force(a + 0.5 * h * k1a, 0) / M
        k3a, k3u = u + 0.5 * h * k2u, -force(a + 0.5 * h * k2a, 0) / M
        k4a, k4u = u + h * k3u, -force(a + h * k3a, 0) / M
        a_new = a + h / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
        u_new = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u)
        t += h
        if unloading is None and u_new <= 0.0:
            # Maximum compression: switch to the unloading branch.
            f_max, a_max = force(a_new, 0), a_new
            if a_max > A_Y:
                rp = 4 * E_EFF / (3 * f_max) * ((2 * f_max + F_Y) / (2 * math.pi * P_Y)) ** 1.5
                ap = a_max - (3 * f_max / (4 * E_EFF * math.sqrt(rp))) ** (2.0 / 3.0)
            else:
                rp, ap = R, 0.0
            unloading = (rp, ap)
        if unloading is not None and a_new <= unloading[1]:
            # Back at the permanent deformation: contact ends (interpolate the exit).
            s = (a - unloading[1]) / max(a - a_new, 1e-300)
            return -(u + s * (u_new - u)), t - h + s * h, trace
        a, u = a_new, u_new
        if t > 1e-2:
            return 0.0, t, trace


def trajectory(z0, duration, dt_frame):
    """Height of the ball centre at the frame times of one drop from rest at z0."""
    events = []   # (t_start, kind, data)
    t, z, v = 0.0, z0, 0.0
    while t < duration:
        # Flight until z = R (falling): z + v s - g s^2 / 2 = R.
        disc = v * v + 2 * G * (z - R)
        s = (v + math.sqrt(max(disc, 0.0))) / G
        events.append((t, "flight", (z, v, s)))
        t += s
        v_in = -(v - G * s)
        if v_in < 2e-3:
            events.append((t, "rest", None))
            break
        v_out, tc, trace = contact(v_in)
        events.append((t, "contact", (trace, tc)))
        t += tc
        z, v = R, v_out
        if v_out < 2e-3:
            events.append((t, "rest", None))
            break
    n = int(duration / dt_frame + 1e-9)
    out = []
    k = 0
    for i in range(n + 1):
        tf = i * dt_frame
        while k + 1 < len(events) and events[k + 1][0] <= tf:
            k += 1
        t0, kind, data = events[k]
        if kind == "flight":
            z, v, s = data
            u = min(tf - t0, s)
            out.append((tf, z + v * u - 0.5 * G * u * u))
        elif kind == "contact":
            trace, tc = data
            j = min(int((tf - t0) / 1e-6), len(trace) - 1)
            out.append((tf, R - trace[j][1]))
        else:
            out.append((tf, R))
    return out


def eq19(h):
    """e = sqrt(h_bounce / h_drop) of one drop from height h (the lab's calibration)."""
    v_in = math.sqrt(2 * G * h)
    v_out, _, _ = contact(v_in)
    return math.sqrt((v_out ** 2 / (2 * G)) / h)


def main():
    print(f"m = {M:.6e} kg, E* = {E_EFF:.6e} Pa, p_y = {P_Y:.3e} Pa, yield speed {V_Y:.4f} m/s")
    for v in (0.1, 0.3, 1.0, 2.0, 3.0):
        e, tc, _ = contact(v)
        print(f"v = {v:4.1f} m/s: e = {e / v:.5f} (integration), {thornton_closed_form(v):.5f} (Thornton's closed form), contact {tc * 1e6:.1f} us")
    e_lab = eq19(0.10)
    print(f"Eq. (19) restitution from a 10 cm drop: {e_lab:.4f}")
    heights = [0.05, 0.10, 0.15, 0.20, 0.25, 0.30]
    duration = 0.7
    rng = random.Random(2026)
    with open(os.path.join(HERE, "measured.csv"), "w") as f:
        f.write("run,t_s,x_m,y_m,z_m\n")
        for k, h in enumerate(heights):
            for i, (t, z) in enumerate(trajectory(R + h, duration, 1e-3)):
                if i > 0 and rng.random() < 0.02:
                    continue
                f.write(f"{k + 1},{t:.4f},{rng.gauss(0, 2e-4):.7f},{rng.gauss(0, 2e-4):.7f},{z + rng.gauss(0, 2e-4):.7f}\n")
    with open(os.path.join(HERE, "experiment.toml"), "w") as f:
        f.write('name = "Thornton elastic-plastic drops (independent Python integrator)"\n')
        f.write('rig = "plate"\ngravity_m_s2 = [0.0, 0.0, -9.81]\n\n')
        f.write(f"[ball]\ndiameter_m = {2 * R}\ndensity_kg_m3 = {RHO}\nyoungs_modulus_pa = {E_BALL}\npoisson_ratio = {NU}\n\n")
        f.write(f"[wall]\nyoungs_modulus_pa = {E_WALL}\npoisson_ratio = {NU}\n\n")
        f.write(f"[model]\nrestitution = {e_lab:.4f}\nsliding_friction = 0.3\nrolling_friction = 0.045\n")
        for k, h in enumerate(heights):
            f.write(f"\n[[run]]\nid = {k + 1}\nposition_m = [0.0, 0.0, {R + h:.4f}]\nvelocity_m_s = [0.0, 0.0, 0.0]\n")
            f.write(f"angular_velocity_rad_s = [0.0, 0.0, 0.0]\nduration_s = {duration}\n")
    print("wrote experiment.toml and measured.csv")


if __name__ == "__main__":
    sys.exit(main())
