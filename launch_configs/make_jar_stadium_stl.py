#!/usr/bin/env python3
"""Write an ASCII STL (units: metres) of a closed "stadium prism" milling jar.

Cross-section (x-y plane): rectangle of length L along x with two semicircular
ends of radius r (total length L + 2r, width 2r).  Extruded along z from -H/2 to
+H/2: the frame of millstone's analytic `Stadium` (kernel/src/jar.rs), centre at
the origin.  (The LIGGGHTS timing set-up's make_jar_stl.py, which this is copied
from, extrudes from 0 to H; --z0 0 gives its file.)

Defaults: L = 31.08 mm, r = 20 mm, H = 50 mm  ->  V = (pi r^2 + 2 r L) H = 125 ml.

Triangulation
  * side wall: one quad (2 triangles) per perimeter edge, spanning z = 0..H
    (2 straight edges + 2*NSEG arc edges)
  * end caps (z = 0 and z = H): each semicircle is a fan around its own centre
    (+-L/2, 0); the rectangle is split into 4 triangles that share the two
    semicircle centres, so the cap mesh is conforming (no T-junctions).
  * all facet normals point INTO the jar (towards the interior); vertex order
    is counter-clockwise when seen from the interior, i.e. normal =
    (v1-v0) x (v2-v0) points inward.  LIGGGHTS mesh/surface walls are two-sided,
    so orientation does not change contact detection, but it is consistent.

Usage: python3 make_jar_stadium_stl.py [out.stl] [--nseg 64] [--z0 -0.025]
       python3 make_jar_stadium_stl.py out.stl --max-angle-rad 0.2618 [--max-deviation-m D]

With --max-angle-rad (and optionally --max-deviation-m) the segments per semicircle are the
fewest that keep the angle between neighbouring facets' normals (pi / nseg) at most the
maximum angle and the chord's sagitta r (1 - cos(pi / 2 nseg)) at most the deviation: the two
criteria of the paper's Table 1 (EDEM's mesh import): --nseg 12 is the jar of
`[jar] shape = "paper"` (15 deg = pi/12, of which Table 1's 0.261 rad is the three-decimal cut;
--max-angle-rad 0.261 gives 13), to 12 significant digits. The shipped
launch_configs/jar_paper_12.stl is that jar bit for bit, written by
    millstone jar-stl launch_configs/reference_paper.toml launch_configs/jar_paper_12.stl

The shipped launch_configs/jar_stadium_64.stl is
    python3 launch_configs/make_jar_stadium_stl.py launch_configs/jar_stadium_64.stl
and kernel/tests/all/mesh_stadium.rs checks it against millstone_kernel::mesh::stadium(64).
"""
import math
import sys
import argparse


def stadium_perimeter(L, r, nseg):
    """Counter-clockwise (seen from +z) perimeter polygon, list of (x, y)."""
    a = 0.5 * L
    pts = []
    # right semicircle, centre (+a, 0), angle -90 .. +90 deg
    for k in range(nseg + 1):
        th = -0.5 * math.pi + math.pi * k / nseg
        pts.append((a + r * math.cos(th), r * math.sin(th)))
    # left semicircle, centre (-a, 0), angle +90 .. +270 deg
    for k in range(nseg + 1):
        th = 0.5 * math.pi + math.pi * k / nseg
        pts.append((-a + r * math.cos(th), r * math.sin(th)))
    # closing edges: right-top (a, r) -> left-top (-a, r) and
    # left-bottom (-a, -r) -> right-bottom (a, -r) are the straight walls
    return pts


def cap_triangles_ccw(L, r, nseg):
    """Triangles of the stadium disc, CCW seen from +z, as lists of (x, y)."""
    a = 0.5 * L
    tris = []
    cR = (a, 0.0)
    cL = (-a, 0.0)
    # right semicircle fan
    for k in range(nseg):
        t0 = -0.5 * math.pi + math.pi * k / nseg
        t1 = -0.5 * math.pi + math.pi * (k + 1) / nseg
        tris.append((cR, (a + r * math.cos(t0), r * math.sin(t0)),
                     (a + r * math.cos(t1), r * math.sin(t1))))
    # left semicircle fan
    for k in range(nseg):
        t0 = 0.5 * math.pi + math.pi * k / nseg
        t1 = 0.5 * math.pi + math.pi * (k + 1) / nseg
        tris.append((cL, (-a + r * math.cos(t0), r * math.sin(t0)),
                     (-a + r * math.cos(t1), r * math.sin(t1))))
    # rectangle [-a,a]x[-r,r] with mid-edge vertices cL, cR  (4 triangles)
    A = (-a, -r); B = (a, -r); C = (a, r); D = (-a, r)
    tris.append((A, B, cR))
    tris.append((A, cR, cL))
    tris.append((cL, cR, C))
    tris.append((cL, C, D))
    return tris


def normal(v0, v1, v2):
    ux, uy, uz = (v1[i] - v0[i] for i in range(3))
    wx, wy, wz = (v2[i] - v0[i] for i in range(3))
    n = (uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx)
    ln = math.sqrt(sum(c * c for c in n))
    return tuple(c / ln for c in n), 0.5 * ln


def build(L, r, H, nseg, z0):
    tris = []
    # --- bottom cap z = 0: inward normal is +z -> CCW seen from +z
    for (p0, p1, p2) in cap_triangles_ccw(L, r, nseg):
        tris.append(((p0[0], p0[1], z0), (p1[0], p1[1], z0), (p2[0], p2[1], z0)))
    # --- top cap z = H: inward normal is -z -> reverse order
    for (p0, p1, p2) in cap_triangles_ccw(L, r, nseg):
        tris.append(((p0[0], p0[1], z0 + H), (p2[0], p2[1], z0 + H), (p1[0], p1[1], z0 + H)))
    # --- side wall: for a CCW perimeter edge P->Q, the inward normal is
    #     z_hat x (Q-P) (points to the left of the edge = interior)
    per = stadium_perimeter(L, r, nseg)
    n = len(per)
    for i in range(n):
        P = per[i]
        Q = per[(i + 1) % n]
        P0 = (P[0], P[1], z0); Q0 = (Q[0], Q[1], z0)
        P1 = (P[0], P[1], z0 + H);   Q1 = (Q[0], Q[1], z0 + H)
        # triangles (P0, P1, Q0) and (Q0, P1, Q1):
        # (P1-P0) x (Q0-P0) = H z_hat x (Q-P)  -> inward
        tris.append((P0, P1, Q0))
        tris.append((Q0, P1, Q1))
    return tris


def check(tris, L, r, H, z0):
    """Sanity checks: inward normals, closed surface volume, edge manifoldness."""
    # signed volume with inward normals is negative of the usual outward formula
    vol = 0.0
    area = 0.0
    min_angle = 180.0
    for (v0, v1, v2) in tris:
        vol += (v0[0] * (v1[1] * v2[2] - v1[2] * v2[1])
                - v0[1] * (v1[0] * v2[2] - v1[2] * v2[0])
                + v0[2] * (v1[0] * v2[1] - v1[1] * v2[0])) / 6.0
        nrm, ar = normal(v0, v1, v2)
        area += ar
        for (a, b, c) in ((v0, v1, v2), (v1, v2, v0), (v2, v0, v1)):
            u = [b[i] - a[i] for i in range(3)]
            w = [c[i] - a[i] for i in range(3)]
            cu = sum(u[i] * w[i] for i in range(3)) / (
                math.sqrt(sum(x * x for x in u)) * math.sqrt(sum(x * x for x in w)))
            min_angle = min(min_angle, math.degrees(math.acos(max(-1.0, min(1.0, cu)))))
        # inward check: the normal must point towards the jar axis segment
        cx = sum(v[0] for v in (v0, v1, v2)) / 3
        cy = sum(v[1] for v in (v0, v1, v2)) / 3
        cz = sum(v[2] for v in (v0, v1, v2)) / 3
        a = 0.5 * L
        # nearest point on the interior "spine" (segment x in [-a,a], y=0, z=H/2)
        sx = max(-a, min(a, cx))
        d = (sx - cx, 0.0 - cy, z0 + 0.5 * H - cz)
        if sum(nrm[i] * d[i] for i in range(3)) <= 0.0:
            raise RuntimeError("outward-pointing facet at %s" % ((cx, cy, cz),))
    # edge manifoldness: every undirected edge used exactly twice, once per direction
    from collections import Counter
    key = lambda p: tuple(round(c, 12) for c in p)
    directed = Counter()
    for (v0, v1, v2) in tris:
        for (a, b) in ((v0, v1), (v1, v2), (v2, v0)):
            directed[(key(a), key(b))] += 1
    bad = 0
    for (a, b), c in directed.items():
        if c != 1 or directed.get((b, a), 0) != 1:
            bad += 1
    vol_exact = (math.pi * r * r + 2 * r * L) * H
    return -vol, vol_exact, area, min_angle, bad


def write_stl(fname, tris, name="jar"):
    with open(fname, "w") as f:
        f.write("solid %s\n" % name)
        for (v0, v1, v2) in tris:
            nrm, _ = normal(v0, v1, v2)
            f.write("  facet normal %.9e %.9e %.9e\n" % nrm)
            f.write("    outer loop\n")
            for v in (v0, v1, v2):
                f.write("      vertex %.12e %.12e %.12e\n" % v)
            f.write("    endloop\n")
            f.write("  endfacet\n")
        f.write("endsolid %s\n" % name)


def segments_for(r, max_angle_rad, max_deviation_m=None):
    """Fewest segments per semicircle meeting both criteria (lab/src/mesh.rs facets_for_criteria)."""
    for n in range(2, 4097):
        if math.pi / n <= max_angle_rad and (max_deviation_m is None
                                            or r * (1.0 - math.cos(math.pi / (2 * n))) <= max_deviation_m):
            return n
    return 4096


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out", nargs="?", default="jar_stadium_64.stl")
    ap.add_argument("--L", type=float, default=31.08e-3)
    ap.add_argument("--r", type=float, default=20e-3)
    ap.add_argument("--H", type=float, default=50e-3)
    ap.add_argument("--nseg", type=int, default=64)
    ap.add_argument("--z0", type=float, default=None, help="z of the back face (default -H/2)")
    ap.add_argument("--max-angle-rad", type=float, default=None,
                    help="choose nseg by the largest angle between neighbouring facets")
    ap.add_argument("--max-deviation-m", type=float, default=None,
                    help="with --max-angle-rad: also bound the chord's sagitta")
    args = ap.parse_args()
    if args.max_angle_rad is not None:
        args.nseg = segments_for(args.r, args.max_angle_rad, args.max_deviation_m)
        print("criteria: max angle %.6g rad, max deviation %s m -> %d segments per semicircle"
              % (args.max_angle_rad, args.max_deviation_m, args.nseg))
    z0 = -0.5 * args.H if args.z0 is None else args.z0
    tris = build(args.L, args.r, args.H, args.nseg, z0)
    vol, vol_exact, area, min_angle, bad = check(tris, args.L, args.r, args.H, z0)
    write_stl(args.out, tris)
    print("wrote %s: %d triangles" % (args.out, len(tris)))
    print("  enclosed volume (mesh)  = %.4f ml" % (vol * 1e6))
    print("  exact stadium volume    = %.4f ml  (pi r^2 + 2 r L) H" % (vol_exact * 1e6))
    print("  surface area            = %.4f cm^2" % (area * 1e4))
    print("  smallest triangle angle = %.3f deg" % min_angle)
    print("  non-manifold/misoriented edges = %d" % bad)
    if bad:
        sys.exit(1)


if __name__ == "__main__":
    main()
