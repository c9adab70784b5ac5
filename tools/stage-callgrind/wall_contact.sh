#!/usr/bin/env bash
# Instructions per open ball–wall contact (wall tests + wall laws; callgrind, load-independent)
# of the analytic wall and both bench meshes (the 64-segment stadium and the paper's 12-facet
# jar), for the bench cases' driven states, on the SIMD path MILLSTONE_SIMD names (default: the
# CPU's best that valgrind runs: avx2 under valgrind 3.19).
#
# Usage: tools/stage-callgrind/wall_contact.sh [CASES] [STEPS]   (CASES e.g. "a b"; STEPS 20000)
# Prints one row per wall and case: open wall contacts per step, wall tests and wall laws per
# step, and both per open wall contact. Needs valgrind (apt-get install valgrind).
set -euo pipefail
cd "$(dirname "$0")/../.."
cases=${1:-"a b"}
steps=${2:-20000}
cargo build --release -q -p millstone-kernel --features measure --example stage_callgrind --example mesh_profile
cg=target/release/examples/stage_callgrind
count=target/release/examples/mesh_profile
out=$(mktemp -d)
printf "%-10s %-4s %10s %12s %12s %10s %10s %10s\n" wall case "contacts" "tests/step" "laws/step" "tests/c" "laws/c" "total/c"
for wall in analytic stadium64 paper; do
    if [ "$wall" = analytic ]; then kind=analytic; mesh=stadium64; arg=""; else kind=mesh; mesh=$wall; arg=mesh; fi
    for c in $cases; do
        # Open wall contacts summed over the same steps from the same cached driven state (this
        # run also makes and caches the state, so that valgrind does not).
        contacts=$(MILLSTONE_BENCH_MESH=$mesh "$count" "$c" "$steps" 1 "$kind" | awk '{for (i = 1; i <= NF; i++) if ($i == "open") print $(i - 1)}')
        for s in wall-tests wall-laws; do
            MILLSTONE_BENCH_MESH=$mesh valgrind --tool=callgrind --collect-atstart=no --callgrind-out-file="$out/$wall-$c-$s" "$cg" "$c" "$steps" "$s" $arg >/dev/null 2>&1
        done
        tests=$(awk '/^totals:/ {print $2}' "$out/$wall-$c-wall-tests")
        laws=$(awk '/^totals:/ {print $2}' "$out/$wall-$c-wall-laws")
        awk -v w="$wall" -v c="$c" -v n="$steps" -v k="$contacts" -v t="$tests" -v l="$laws" \
            'BEGIN { printf "%-10s %-4s %10.2f %12.0f %12.0f %10.0f %10.0f %10.0f\n", w, c, k / n, t / n, l / n, t / k, l / k, (t + l) / k }'
    done
done
rm -rf "$out"
