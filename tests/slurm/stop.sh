#!/usr/bin/env bash
# Stop the cluster that tests/slurm/start.sh STATE_DIR started.
#
#   tests/slurm/stop.sh STATE_DIR
#
# Only the PIDs recorded in STATE_DIR/pids are signalled, and each only if it
# still is the same daemon (its name matches and its command line mentions
# STATE_DIR), so a recycled PID is never hit. Jobs still known to this
# cluster are cancelled first (through its own slurmctld) so their
# slurmstepd processes go away too. Safe to run when nothing is running.
set -euo pipefail

log() { echo "stop.sh: $*" >&2; }
die() { echo "stop.sh: error: $*" >&2; exit 1; }

[ $# -eq 1 ] || die "usage: $0 STATE_DIR"
[ -d "$1" ] || { log "no state dir $1, nothing to stop"; exit 0; }
STATE="$(cd "$1" && pwd -P)"
PIDS="$STATE/pids"
CONF="$STATE/slurm.conf"
[ -f "$PIDS" ] || { log "no $PIDS, nothing to stop"; exit 0; }

# 0 if PID is alive (not a zombie) and is daemon NAME started for STATE.
ours() {
    local name="$1" pid="$2" comm st
    [ -r "/proc/$pid/comm" ] || return 1
    comm="$(cat "/proc/$pid/comm" 2>/dev/null)" || return 1
    [ "$comm" = "$name" ] || return 1
    st="$(awk '{print $3}' "/proc/$pid/stat" 2>/dev/null)" || return 1
    [ "$st" != "Z" ] || return 1
    tr '\0' ' ' < "/proc/$pid/cmdline" 2>/dev/null | grep -qF -- "$STATE" || return 1
}

pid_of() { awk -v n="$1" '$1 == n {print $2}' "$PIDS"; }

# Cancel whatever jobs this cluster still has, while slurmctld is up.
ctld="$(pid_of slurmctld)"
if [ -n "$ctld" ] && ours slurmctld "$ctld" && [ -f "$CONF" ]; then
    jobs="$(SLURM_CONF="$CONF" timeout 10 squeue -h -o '%A' 2>/dev/null | sort -u | tr '\n' ' ' || true)"
    if [ -n "${jobs// /}" ]; then
        log "cancelling jobs: $jobs"
        # shellcheck disable=SC2086
        SLURM_CONF="$CONF" timeout 10 scancel $jobs 2>/dev/null || true
        for _ in $(seq 1 20); do
            left="$(SLURM_CONF="$CONF" timeout 5 squeue -h -t running,completing -o '%A' 2>/dev/null || true)"
            [ -z "$left" ] && break
            sleep 0.5
        done
    fi
fi

# Stop in dependency order: slurmd, slurmctld, munged.
for name in slurmd slurmctld munged; do
    pid="$(pid_of "$name")"
    [ -n "$pid" ] || continue
    if ! ours "$name" "$pid"; then
        log "$name (pid $pid) is not running"
        continue
    fi
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 1 50); do
        ours "$name" "$pid" || break
        sleep 0.2
    done
    if ours "$name" "$pid"; then
        log "$name (pid $pid) ignored SIGTERM for 10s, sending SIGKILL"
        kill -KILL "$pid" 2>/dev/null || true
        sleep 0.2
    fi
    log "stopped $name (pid $pid)"
done

rm -f "$PIDS" "$STATE/env"
