#!/usr/bin/env bash
# Instructions per step of each stage of the step (callgrind; load-independent), for the bench
# cases' driven states, on the SIMD path MILLSTONE_SIMD names (default: the CPU's best).
#
# Usage: tools/stage-callgrind/run.sh [CASES] [STEPS] [mesh]   (CASES e.g. "a b c"; STEPS 1000)
# Prints one row per stage: instructions per step. Needs valgrind (apt-get install valgrind).
set -euo pipefail
cd "$(dirname "$0")/../.."
cases=${1:-"a b c"}
steps=${2:-1000}
mesh=${3:-}
cargo build --release -q -p millstone-kernel --features measure --example stage_callgrind
bin=target/release/examples/stage_callgrind
out=$(mktemp -d)
# One run without valgrind first: the driven states are made and cached in /tmp.
for c in $cases; do "$bin" "$c" 1 step $mesh 2>/dev/null; done
stages="step drift jar rebuild narrow-phase ball-ball-laws wall-tests wall-laws kick ledger-pass counters grid"
printf "%-16s" "stage"; for c in $cases; do printf "%12s" "($c)"; done; echo
for s in $stages; do
    printf "%-16s" "$s"
    for c in $cases; do
        valgrind --tool=callgrind --collect-atstart=no --callgrind-out-file="$out/$c-$s" "$bin" "$c" "$steps" "$s" $mesh >/dev/null 2>&1
        total=$(awk '/^totals:/ {print $2}' "$out/$c-$s")
        printf "%12.0f" "$(echo "${total:-0} / $steps" | bc -l)"
    done
    echo
done
rm -rf "$out"
