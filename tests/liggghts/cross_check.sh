#!/usr/bin/env bash
# Cross-code check: LIGGGHTS 3.8 (Debian package `liggghts`) and millstone on the four driven
# mill cases of shared/liggghts-timing, several seeds each, the same window after the jar
# starts; prints every quantity side by side with its combined uncertainty and z
# (tests/liggghts/cross_check.py).
#
#   bash tests/liggghts/cross_check.sh [options]
#     --seeds N          seeds per case and code (default 3)
#     --cases "a b lc d" cases (default all four)
#     --preset NAME      millstone's [model] conventions (default liggghts; paper for the paper's)
#     --wall analytic|mesh   millstone's jar wall: the analytic stadium (default) or a triangle
#                        mesh ([jar] mesh_file; needs a millstone with mesh walls wired in)
#     --mesh FILE        the mesh for --wall mesh, in millstone's jar frame (default: LIGGGHTS'
#                        own jar.stl of the set-up, translated by −depth/2 in z; see below)
#     --mesh-angle DEG   [jar] mesh_smooth_angle_deg (default 0.256, LIGGGHTS' coplanarity: each
#                        facet of the curved wall its own contact, as LIGGGHTS counts them)
#     --mesh-history H   [jar] mesh_history, carry|reset (default carry: with the coplanar
#                        patches a contact keeps its history across the coplanar triangles of a
#                        facet and starts a new one on the next facet, as LIGGGHTS'
#                        fix_contact_history_mesh_I.h copies history to a coplanar neighbour)
#     --mesh-edges E     [jar] mesh_edges, nearest|liggghts (default liggghts: an edge or vertex
#                        contact counts when LIGGGHTS marks it active on its triangle,
#                        surface_mesh_I.h; nearest: the nearest points only)
#     --reuse-liggghts DIR  take the LIGGGHTS runs from an earlier work folder DIR (its set-up
#                        files and physics.in must be byte-identical to these, checked; the
#                        LIGGGHTS side depends on neither millstone's wall nor its preset)
#     --window "T0 T1"   the measured window, seconds after the jar starts (default "0.1 0.5")
#     --settle S         settling with the jar at rest (default 0.1, as the set-up)
#     --jobs J           runs at a time (default 2)
#     --out DIR          results (default tests/liggghts/results/<preset>-<wall>)
#
# Cases (shared/liggghts-timing/README.md): a 24 × 10 mm calibrated 600 rpm, b 191 × 5 mm
# calibrated 1698 rpm, lc 24 × 10 mm standard set (e 0.68, μ 0.7, μ_r 0.01) 1200 rpm,
# d 96 × 10 mm calibrated 600 rpm. E = 2.05 GPa, ν = 0.235, ρ = 7700, dt = 9.5e-7 s, gravity −y.
# LIGGGHTS: physics.in (524-triangle jar.stl moved by fix move/mesh; the lattice of the set-up,
# each seed a different small initial velocity pattern); millstone: `millstone run` of a
# generated scenario (its own seeded fill), the jar at full speed within a few steps
# (ramp 1e7 rad/s²). Both sampled every 1053 steps (1.0 ms).
#
# The mesh's placement. LIGGGHTS' jar.stl has its flat faces at z = 0 and z = depth (and the
# balls of its lattice between them); millstone's jar frame is centred, faces at z = ±depth/2
# (docs/mesh.md; a mesh off by depth/2 is refused). Gravity is −y and the orbit is in x–y, so a
# translation along z changes nothing physical: with --wall mesh the script writes the
# set-up's jar.stl translated by −depth/2 in z (work/jar_centred.stl) and gives it to millstone,
# so both codes run the very same 524 triangles, each in its own frame. It also checks that
# these are the shipped launch_configs/jar_stadium_64.stl's (which is
# `make_jar_stadium_stl.py` with the default z0 = −depth/2; `--z0 0` gives jar.stl byte for byte).
set -euo pipefail
cd "$(dirname "$0")/../.."
root="$(pwd)"
seeds=3; cases="a b lc d"; preset=liggghts; wall=analytic; mesh=""
mesh_angle=0.256; mesh_history=carry; mesh_edges=liggghts; reuse=""
window="0.1 0.5"; settle=0.1; jobs=2; out=""
while [ $# -gt 0 ]; do
    case "$1" in
        --seeds) seeds="$2"; shift 2 ;;
        --cases) cases="$2"; shift 2 ;;
        --preset) preset="$2"; shift 2 ;;
        --wall) wall="$2"; shift 2 ;;
        --mesh) mesh="$(realpath "$2")"; shift 2 ;;
        --mesh-angle) mesh_angle="$2"; shift 2 ;;
        --mesh-history) mesh_history="$2"; shift 2 ;;
        --mesh-edges) mesh_edges="$2"; shift 2 ;;
        --reuse-liggghts) reuse="$(realpath "$2")"; shift 2 ;;
        --window) window="$2"; shift 2 ;;
        --settle) settle="$2"; shift 2 ;;
        --jobs) jobs="$2"; shift 2 ;;
        --out) out="$2"; shift 2 ;;
        *) echo "cross_check: unknown option $1 (see the header of $0)" >&2; exit 2 ;;
    esac
done
case "$wall" in analytic|mesh) ;; *) echo "cross_check: --wall $wall: expected analytic or mesh" >&2; exit 2 ;; esac
read -r t0 t1 <<<"$window"
out="${out:-tests/liggghts/results/$preset-$wall}"
setup="${LIGGGHTS_SETUP:-../shared/liggghts-timing}"
[ -f "$setup/mill_common.in" ] || { echo "cross_check: no LIGGGHTS set-up at $setup (set LIGGGHTS_SETUP)" >&2; exit 2; }
if ! command -v liggghts >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq && apt-get install -y -qq liggghts
fi
cargo build --release -q -p millstone-lab
bin="$root/target/release/millstone"
work="${CROSS_CHECK_WORK:-$(mktemp -d)}"
mkdir -p "$work" "$out"
cp "$setup"/* "$work"/
cp tests/liggghts/physics.in "$work"/
if [ "$wall" = mesh ] && [ -z "$mesh" ]; then
    mesh="$work/jar_centred.stl"
    python3 - "$work/jar.stl" "$mesh" "$root/launch_configs/jar_stadium_64.stl" <<'PY'
import sys
src, dst, shipped = sys.argv[1:4]
depth = 0.050
def tris(path):
    out, cur = [], []
    for l in open(path):
        f = l.split()
        if f and f[0] == "vertex":
            cur.append(tuple(float(x) for x in f[1:4]))
            if len(cur) == 3:
                out.append(tuple(cur)); cur = []
    return out
with open(src) as f, open(dst, "w") as g:
    for l in f:
        f_ = l.split()
        if f_ and f_[0] == "vertex":
            x, y, z = (float(v) for v in f_[1:4])
            l = "      vertex %.12e %.12e %.12e\n" % (x, y, z - 0.5 * depth)
        g.write(l)
a, b = tris(dst), tris(shipped)
key = lambda t: tuple(round(c, 12) for v in t for c in v)
same = len(a) == len(b) and sorted(map(key, a)) == sorted(map(key, b))
zs = [v[2] for t in a for v in t]
print(f"cross_check: mesh {dst}: {len(a)} triangles, z in [{min(zs):.4g}, {max(zs):.4g}]; "
      f"{'the same triangles as' if same else 'DIFFERENT from'} {shipped}")
PY
fi
if [ -n "$reuse" ]; then
    for f in "$setup"/* tests/liggghts/physics.in; do
        cmp -s "$f" "$reuse/$(basename "$f")" || { echo "cross_check: --reuse-liggghts $reuse: $(basename "$f") differs from $f" >&2; exit 2; }
    done
fi
dt=9.5e-7
nsample=1053
nsettle=$(python3 -c "print(round($settle / $dt))")
ndrive=$(python3 -c "import math; print(math.ceil($t1 / $dt / $nsample) * $nsample + $nsample)")
drive_s=$(python3 -c "print($ndrive * $dt)")

args_of() {   # n pack d e mu mur rpm skin binsz
    case "$1" in
        a)  echo "24 pack_24_10mm.in 0.01 0.3 0.3 0.045 600 0.0005 0.02" ;;
        b)  echo "191 pack_191_5mm.in 0.005 0.3 0.3 0.045 1698 0.0005 0.01" ;;
        lc) echo "24 pack_24_10mm.in 0.01 0.68 0.7 0.01 1200 0.0005 0.02" ;;
        d)  echo "96 pack_96_10mm.in 0.01 0.3 0.3 0.045 600 0.0005 0.02" ;;
        *)  echo "cross_check: unknown case $1" >&2; exit 2 ;;
    esac
}

# One run: "code case seed".
one() {
    local code="$1" c="$2" s="$3"
    read -r n pack d e mu mur rpm skin binsz <<<"$(args_of "$c")"
    local tag="${c}_s${s}"
    if [ "$code" = liggghts ] && [ -n "$reuse" ]; then
        for f in "lig_$tag.log" "lig_$tag.out" "pair_$tag.dump" "wall_$tag.dump"; do
            cp "$reuse/$f" "$work/$f" || { echo "cross_check: --reuse-liggghts: no $reuse/$f" >&2; return 1; }
        done
        echo "reused $code $c seed $s from $reuse"
        return 0
    elif [ "$code" = liggghts ]; then
        (cd "$work" && liggghts -in physics.in -log "lig_$tag.log" -var pack "$pack" -var d "$d" -var e "$e" \
            -var mu "$mu" -var mur "$mur" -var rpm "$rpm" -var skin "$skin" -var binsz "$binsz" -var seed "$((s + 1))" \
            -var jitter 0.005 -var nsettle "$nsettle" -var ndrive "$ndrive" -var nsample "$nsample" -var tag "$tag" \
            > "lig_$tag.out" 2>&1) || { echo "LIGGGHTS failed: $work/lig_$tag.log" >&2; return 1; }
    else
        local scen="$work/ms_$tag.toml" mesh_line=""
        [ "$wall" = mesh ] && mesh_line="mesh_file = \"$mesh\"
mesh_smooth_angle_deg = $mesh_angle
mesh_history = \"$mesh_history\"
mesh_edges = \"$mesh_edges\""
        cat > "$scen" <<EOF
name = "cross_$tag"
[jar]
straight_length_m = 0.03108
end_radius_m = 0.020
depth_m = 0.050
amplitude_m = 0.017
ramp_rad_s2 = 1.0e7
$mesh_line
[balls]
diameter_m = $d
count = $n
[material]
density_kg_m3 = 7700.0
youngs_modulus_pa = 2.05e9
poisson_ratio = 0.235
[wall]
youngs_modulus_pa = 2.05e9
poisson_ratio = 0.235
[coefficients]
restitution = $e
sliding_friction = $mu
rolling_friction = $mur
[model]
conventions = "$preset"
[run]
rpm = $rpm
settle_s = $settle
drive_s = $drive_s
dt_s = $dt
seed = $((s + 1))
[output]
dir = "$work/ms_$tag"
series_every_s = $(python3 -c "print($nsample * $dt)")
grid_every_steps = 1000
plots = false
EOF
        "$bin" run "$scen" > "$work/ms_$tag.out" 2>&1 || { echo "millstone failed: $work/ms_$tag.out" >&2; return 1; }
    fi
    echo "done $code $c seed $s"
}
export -f one args_of
export work nsettle ndrive nsample settle drive_s dt preset wall mesh mesh_angle mesh_history mesh_edges reuse bin

# The version before anything is written into the results folder (its own files would count as
# changes of the worktree).
version="$(git rev-parse --short HEAD)$(git diff --quiet HEAD || echo '+changes')"
start=$(date +%s)
for c in $cases; do for s in $(seq 1 "$seeds"); do for code in liggghts millstone; do echo "$code $c $s"; done; done; done \
    | xargs -P "$jobs" -L 1 bash -c 'one "$0" "$1" "$2"' || true
elapsed=$(( $(date +%s) - start ))
# A case is analysed when every run of it finished; a failed case is named with the first
# error of its runs (e.g. a ball touching more mesh patches than it has wall slots).
ok_cases=""; failed=""
for c in $cases; do
    bad=""
    for s in $(seq 1 "$seeds"); do
        tag="${c}_s${s}"
        if [ ! -s "$work/ms_$tag/series.csv" ] || grep -q "^millstone: error" "$work/ms_$tag.out" 2>/dev/null; then
            bad="millstone seed $s: $(grep -m1 -o "error: .*" "$work/ms_$tag.out" 2>/dev/null || echo 'no series.csv')"; break
        fi
        [ -s "$work/wall_$tag.dump" ] || { bad="LIGGGHTS seed $s: no wall_$tag.dump"; break; }
    done
    if [ -z "$bad" ]; then ok_cases="$ok_cases $c"; else failed="$failed$c ($bad); "; fi
done

{
    echo "# cross_check: preset $preset, wall $wall, $seeds seeds, window $t0–$t1 s after the jar starts, settle $settle s"
    mesh_args=""
    [ "$wall" = mesh ] && mesh_args=" --mesh-angle $mesh_angle --mesh-history $mesh_history --mesh-edges $mesh_edges"
    echo "# command: bash tests/liggghts/cross_check.sh --seeds $seeds --cases \"$cases\" --preset $preset --wall $wall$mesh_args --window \"$window\"${reuse:+ --reuse-liggghts $reuse}"
    if [ "$wall" = mesh ]; then echo "# mesh: $mesh (mesh_smooth_angle_deg $mesh_angle, mesh_history $mesh_history, mesh_edges $mesh_edges)"; fi
    if [ -n "$reuse" ]; then echo "# LIGGGHTS runs reused from $reuse (inputs byte-identical, checked)"; fi
    if [ -n "$failed" ]; then echo "# not analysed, a run failed: $failed"; fi
    echo "# machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); $elapsed s wall for all runs ($jobs at a time)"
    echo "# millstone $version; $( (cd "$work" && liggghts -h 2>/dev/null || true) | grep -m1 -o 'LIGGGHTS-PUBLIC [0-9.]*')"
} > "$out/header.txt"
[ -n "$ok_cases" ] && python3 tests/liggghts/cross_check.py --work "$work" --cases "${ok_cases# }" --seeds "$seeds" --t0 "$t0" --t1 "$t1" \
    --nsettle "$nsettle" --dt "$dt" --out "$out" --header "$out/header.txt"
echo "raw runs kept in $work"
if [ -n "$failed" ]; then echo "cross_check: failed: $failed" >&2; exit 1; fi
