#!/usr/bin/env python3
"""The analysis of tests/liggghts/cross_check.sh: LIGGGHTS and millstone side by side.

For every case, code and seed it takes the samples (every 1053 steps) in the window
t0 < t <= t1 after the jar starts and splits them into NB time blocks. A quantity's value is the
mean over all blocks of all seeds; its standard error the spread of those block means over
√(seeds × blocks) (the blocks are 50 ms or longer, several collision times and jar periods, so
they are taken as independent; the across-seed standard error is printed beside it as a
check). Two codes are compared by z = (m − l) / √(se_m² + se_l²).

Quantities (the names of millstone's results.json):
  drive.mean_power_w        millstone: the series' power per row (jar work / row time);
                            LIGGGHTS: −F_mesh · v_jar at the sample (fix mesh/surface/stress)
  kinetic.mean_lab_j        Σ ½ m |v|²            (LIGGGHTS: thermo ke)
  kinetic.mean_jar_frame_j  Σ ½ m |v − v_jar|²   (LIGGGHTS: ke − P·v_jar + ½ M |v_jar|²)
  kinetic.mean_rotational_j Σ ½ I |ω|²            (LIGGGHTS: compute erotate/sphere)
  contacts.mean_ball_ball   open ball–ball contacts (LIGGGHTS: rows of pair/gran/local)
  contacts.mean_ball_wall   open ball–wall contacts (LIGGGHTS: rows of wall/gran/local, one
                            per ball–triangle contact)
  contacts.mean_balls_on_wall  balls with at least one wall contact (distinct ids)
"""
import argparse
import csv
import json
import math
import os
import statistics

QUANTITIES = [
    ("drive.mean_power_w", "W"),
    ("kinetic.mean_lab_j", "J"),
    ("kinetic.mean_jar_frame_j", "J"),
    ("kinetic.mean_rotational_j", "J"),
    ("contacts.mean_ball_ball", ""),
    ("contacts.mean_ball_wall", ""),
    ("contacts.mean_balls_on_wall", ""),
]
NAMES = {"a": "a: 24 × 10 mm, calibrated, 600 rpm", "b": "b: 191 × 5 mm, calibrated, 1698 rpm",
         "lc": "lc: 24 × 10 mm, standard set, 1200 rpm", "d": "d: 96 × 10 mm, calibrated, 600 rpm"}


def liggghts_samples(work, tag, nsettle, dt):
    """{time after the jar starts: {quantity: value}} from the log's last thermo block and the dumps."""
    rows = {}
    lines = open(os.path.join(work, f"lig_{tag}.log")).read().splitlines()
    start = max(i for i, l in enumerate(lines) if l.split()[:2] == ["Step", "KinEng"] and "kjar" in l)
    for l in lines[start + 1:]:
        f = l.split()
        if not f or not f[0].isdigit():
            break
        step, ke, rke, kjar, pw = int(f[0]), *map(float, f[1:5])
        rows[step] = {"drive.mean_power_w": pw, "kinetic.mean_lab_j": ke, "kinetic.mean_jar_frame_j": kjar,
                      "kinetic.mean_rotational_j": rke}
    for kind, fn in [("pair", lambda ids: {"contacts.mean_ball_ball": len(ids)}),
                     ("wall", lambda ids: {"contacts.mean_ball_wall": len(ids), "contacts.mean_balls_on_wall": len(set(ids))})]:
        for step, entries in dump_blocks(os.path.join(work, f"{kind}_{tag}.dump")):
            if step in rows:
                rows[step].update(fn(entries))
    return {(s - nsettle) * dt: v for s, v in rows.items() if len(v) == len(QUANTITIES)}


def dump_blocks(path):
    """(timestep, [first column of each entry]) for every block of a LIGGGHTS local dump."""
    with open(path) as f:
        lines = f.read().splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("ITEM: TIMESTEP"):
            step = int(lines[i + 1])
            n = int(lines[i + 3])
            body = lines[i + 9:i + 9 + n]
            yield step, [l.split()[-1] for l in body]
            i += 9 + n
        else:
            i += 1


def millstone_samples(work, tag):
    """{time after the jar starts: {quantity: value}} from millstone's series.csv."""
    out = {}
    with open(os.path.join(work, f"ms_{tag}", "series.csv")) as f:
        for r in csv.DictReader(f):
            if r["phase"] != "drive":
                continue
            out[float(r["drive_time_s"])] = {
                "drive.mean_power_w": float(r["drive_power_w"]),
                "kinetic.mean_lab_j": float(r["kinetic_lab_j"]),
                "kinetic.mean_jar_frame_j": float(r["kinetic_jar_frame_j"]),
                "kinetic.mean_rotational_j": float(r["kinetic_rotational_j"]),
                "contacts.mean_ball_ball": float(r["open_ball_ball"]),
                "contacts.mean_ball_wall": float(r["open_ball_wall"]),
                "contacts.mean_balls_on_wall": float(r["balls_on_wall"]),
            }
    return out


def blocks(samples, t0, t1, nb):
    """Block means of each quantity over nb equal blocks of the window."""
    ts = sorted(t for t in samples if t0 < t <= t1 + 1e-9)
    if len(ts) < 2 * nb:
        raise SystemExit(f"only {len(ts)} samples in the window {t0}-{t1} s")
    out = {q: [] for q, _ in QUANTITIES}
    for b in range(nb):
        part = ts[b * len(ts) // nb:(b + 1) * len(ts) // nb]
        for q, _ in QUANTITIES:
            out[q].append(sum(samples[t][q] for t in part) / len(part))
    return out


def stat(per_seed):
    """(mean, s.e. over seeds and blocks, s.e. over seeds) of per-seed block-mean lists."""
    allb = [x for s in per_seed for x in s]
    m = sum(allb) / len(allb)
    se = statistics.stdev(allb) / math.sqrt(len(allb)) if len(allb) > 1 else float("nan")
    means = [sum(s) / len(s) for s in per_seed]
    se_seed = statistics.stdev(means) / math.sqrt(len(means)) if len(means) > 1 else float("nan")
    return m, se, se_seed


def fmt(x):
    return f"{x:.4g}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--work", required=True)
    ap.add_argument("--cases", default="a b lc d")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--t0", type=float, default=0.1)
    ap.add_argument("--t1", type=float, default=0.5)
    ap.add_argument("--blocks", type=int, default=8)
    ap.add_argument("--nsettle", type=int, required=True)
    ap.add_argument("--dt", type=float, default=9.5e-7)
    ap.add_argument("--out", required=True)
    ap.add_argument("--header", default=None)
    a = ap.parse_args()
    result = {"window_s": [a.t0, a.t1], "blocks_per_seed": a.blocks, "seeds": a.seeds, "cases": {}}
    header = open(a.header).read() if a.header else ""
    md = [header.rstrip(), "",
          "| case | quantity | LIGGGHTS | millstone | millstone − LIGGGHTS | z |",
          "| --- | --- | --- | --- | --- | --- |"]
    for c in a.cases.split():
        per = {"liggghts": [], "millstone": []}
        for s in range(1, a.seeds + 1):
            tag = f"{c}_s{s}"
            per["liggghts"].append(blocks(liggghts_samples(a.work, tag, a.nsettle, a.dt), a.t0, a.t1, a.blocks))
            per["millstone"].append(blocks(millstone_samples(a.work, tag), a.t0, a.t1, a.blocks))
        rc = {}
        for q, unit in QUANTITIES:
            l, le, ls = stat([b[q] for b in per["liggghts"]])
            m, me, ms = stat([b[q] for b in per["millstone"]])
            comb = math.sqrt(le * le + me * me)
            z = (m - l) / comb if comb > 0 else float("nan")
            rel = (m - l) / l if l != 0 else float("nan")
            rc[q] = {"liggghts": l, "liggghts_se": le, "liggghts_se_seeds": ls, "millstone": m, "millstone_se": me,
                     "millstone_se_seeds": ms, "difference": m - l, "relative": rel, "combined_se": comb, "z": z}
            u = f" {unit}" if unit else ""
            flag = " **" if abs(z) > 2 else ""
            md.append(f"| {c} | {q} | {fmt(l)} ± {fmt(le)}{u} | {fmt(m)} ± {fmt(me)}{u} | "
                      f"{100 * rel:+.1f} % ± {100 * comb / abs(l):.1f} % | {z:+.1f}{flag} |")
        result["cases"][c] = {"name": NAMES.get(c, c), "quantities": rc}
    md += ["", "± is one standard error (block means of all seeds); z beyond ±2 in bold marks (**)."]
    text = "\n".join(md) + "\n"
    print(text)
    with open(os.path.join(a.out, "table.md"), "w") as f:
        f.write(text)
    with open(os.path.join(a.out, "cross_check.json"), "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
