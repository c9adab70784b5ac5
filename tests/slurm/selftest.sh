#!/usr/bin/env bash
# Self-test of the one-node Slurm harness: install, start a cluster in a temp
# dir, run a 4-task job array, check its output, stop the cluster.
# Exit 0 on success. Bounded in time; cleans up on any failure.
#
#   tests/slurm/selftest.sh
#
# Knobs: SLURM_HARNESS_JOB_TIMEOUT (seconds for the array, default 120),
#        SLURM_SELFTEST_KEEP=1 keeps the temp dir for inspection,
#        plus those of start.sh (ports, start timeout).
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
JOB_TIMEOUT="${SLURM_HARNESS_JOB_TIMEOUT:-120}"
T0=$SECONDS

log() { echo "selftest: [$(( SECONDS - T0 ))s] $*"; }

STATE=""
cleanup() {
    local rc=$?
    if [ -n "$STATE" ]; then
        "$HERE/stop.sh" "$STATE" || true
        if [ "$rc" -ne 0 ]; then
            for f in "$STATE"/log/*.log; do
                [ -s "$f" ] || continue
                echo "----- $f (last 30 lines) -----"
                tail -n 30 "$f"
            done
        fi
        if [ "${SLURM_SELFTEST_KEEP:-0}" = 1 ]; then
            echo "selftest: kept $STATE"
        else
            rm -rf "$STATE"
        fi
    fi
    if [ "$rc" -eq 0 ]; then
        log "PASS"
    else
        log "FAIL (exit $rc)"
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

fail() { echo "selftest: error: $*" >&2; exit 1; }

log "install"
timeout 300 "$HERE/install.sh"

# Short path: the munge socket lives inside and unix socket paths are short.
STATE="$(mktemp -d /tmp/slurm-selftest.XXXXXX)"
log "start cluster in $STATE"
env_line="$(timeout 120 "$HERE/start.sh" "$STATE")"
echo "$env_line"
eval "$env_line"
[ "${SLURM_CONF:-}" = "$STATE/slurm.conf" ] || fail "start.sh printed '$env_line'"
sinfo

OUT="$STATE/out"
mkdir -p "$OUT"
cat > "$STATE/array.sbatch" <<'EOF'
#!/bin/bash
#SBATCH --job-name=harness-selftest
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=00:05:00
set -euo pipefail
echo "$SLURM_ARRAY_TASK_ID" > "$OUT_DIR/task-$SLURM_ARRAY_TASK_ID.txt"
echo "task $SLURM_ARRAY_TASK_ID of job $SLURM_ARRAY_JOB_ID on $(hostname -s)"
EOF

log "submit 4-task job array"
jobid="$(cd "$OUT" && OUT_DIR="$OUT" timeout 30 sbatch --parsable --array=0-3 \
    --output="$OUT/slurm-%A_%a.out" "$STATE/array.sbatch")"
jobid="${jobid%%;*}"
[[ "$jobid" =~ ^[0-9]+$ ]] || fail "sbatch returned '$jobid'"
log "submitted job $jobid"

deadline=$(( SECONDS + JOB_TIMEOUT ))
while :; do
    left="$(timeout 10 squeue -h -j "$jobid" -o '%i %t' 2>/dev/null)" || fail "squeue failed"
    [ -z "$left" ] && break
    [ "$SECONDS" -lt "$deadline" ] || { echo "$left"; fail "job $jobid not done after ${JOB_TIMEOUT}s"; }
    sleep 1
done
log "job $jobid left the queue"

# Every task must have COMPLETED with exit code 0 (records kept: MinJobAge=600).
states="$(timeout 10 scontrol -o show job "$jobid" \
    | sed -E 's/.*ArrayTaskId=([0-9]+).*JobState=([A-Z_]+).* ExitCode=([0-9:]+).*/\1 \2 \3/' | sort -n)"
echo "$states"
[ "$(grep -c ' COMPLETED 0:0$' <<<"$states")" -eq 4 ] || fail "not all 4 tasks COMPLETED with exit 0"

for i in 0 1 2 3; do
    f="$OUT/task-$i.txt"
    [ -f "$f" ] || fail "missing $f"
    [ "$(cat "$f")" = "$i" ] || fail "$f contains '$(cat "$f")', expected '$i'"
    [ -f "$OUT/slurm-${jobid}_$i.out" ] || fail "missing stdout of task $i"
    cat "$OUT/slurm-${jobid}_$i.out"
done
log "all 4 task files present and correct"

log "stop cluster"
"$HERE/stop.sh" "$STATE"
[ ! -f "$STATE/pids" ] || fail "stop.sh left $STATE/pids"
