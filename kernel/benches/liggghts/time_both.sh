#!/usr/bin/env bash
# Times LIGGGHTS 3.8 (Debian package `liggghts`) and the millstone kernel on the same mill cases,
# interleaved, on this machine and in this session: the machines are shared and noisy, so each
# round runs every case in both codes back to back and the table gives medians over rounds.
#
#   bash kernel/benches/liggghts/time_both.sh [ROUNDS] [CASES]       (defaults: 3, "a b lc d")
#
# Cases (the set-up's README.md; the set-up is $LIGGGHTS_SETUP, default ../shared/liggghts-timing
# from the repository root): a 24 × 10 mm calibrated 600 rpm, b 191 × 5 mm calibrated 1698 rpm,
# lc 24 × 10 mm standard set 1200 rpm, d 96 × 10 mm calibrated 600 rpm.
# LIGGGHTS: the set-up's timing run (settle 0.1 s, 0.05 s driven warm-up, 100 000 steps timed,
# its own 'Loop time'). millstone: example profile_case on the driven state of benches/common
# (settled 0.2 s, ramped, 0.2 s driven), 100 000 steps, one core. Installs liggghts if missing.
set -euo pipefail
cd "$(dirname "$0")/../../.."
rounds="${1:-3}"
cases="${2:-a b lc d}"
setup="${LIGGGHTS_SETUP:-../shared/liggghts-timing}"
[ -f "$setup/timing.in" ] || { echo "time_both: no LIGGGHTS set-up at $setup (set LIGGGHTS_SETUP)" >&2; exit 2; }
if ! command -v liggghts >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq && apt-get install -y -qq liggghts
fi
cargo build --release -q -p millstone-kernel --features measure --example profile_case
bin=target/release/examples/profile_case
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cp "$setup"/* "$work"/
chmod +x "$work/cpustamp.sh"
args_of() {   # pack d e mu mur rpm skin binsz
    case "$1" in
        a)  echo "pack_24_10mm.in 0.01 0.3 0.3 0.045 600 0.0005 0.02" ;;
        b)  echo "pack_191_5mm.in 0.005 0.3 0.3 0.045 1698 0.0005 0.01" ;;
        lc) echo "pack_24_10mm.in 0.01 0.68 0.7 0.01 1200 0.0005 0.02" ;;
        d)  echo "pack_96_10mm.in 0.01 0.3 0.3 0.045 600 0.0005 0.02" ;;
        *)  echo "time_both: unknown case $1" >&2; exit 2 ;;
    esac
}
results="$work/results.txt"
for r in $(seq 1 "$rounds"); do
    for c in $cases; do
        read -r pack d e mu mur rpm skin binsz <<<"$(args_of "$c")"
        (cd "$work" && liggghts -in timing.in -log "t_$c.log" -var pack "$pack" -var d "$d" -var e "$e" \
            -var mu "$mu" -var mur "$mur" -var rpm "$rpm" -var skin "$skin" -var binsz "$binsz" -var nevery 1 \
            -var ndelay 0 -var mover var -var nsettle 105300 -var nwarm 52632 -var ntime 100000 -var stamp "t_$c.stamp" >/dev/null)
        lig=$(grep 'Loop time' "$work/t_$c.log" | tail -1 | awk '{printf "%.3f", $4 / $9 * 1e6}')
        ms=$("$bin" "$c" 100000 | sed -n 's/.*: \([0-9.]*\) µs\/step.*/\1/p')
        echo "$c $lig $ms" >> "$results"
        echo "round $r case $c: LIGGGHTS $lig µs/step, millstone $ms µs/step"
    done
done
echo
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "case   LIGGGHTS µs/step   millstone µs/step   ratio (median over $rounds rounds, interleaved)"
for c in $cases; do
    python3 - "$c" "$results" <<'PY'
import sys, statistics
c, path = sys.argv[1], sys.argv[2]
rows = [l.split() for l in open(path) if l.split()[0] == c]
lig = statistics.median(float(r[1]) for r in rows)
ms = statistics.median(float(r[2]) for r in rows)
print(f"{c:<6} {lig:>16.2f} {ms:>19.3f} {lig / ms:>9.1f}x")
PY
done
