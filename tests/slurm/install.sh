#!/usr/bin/env bash
# Install the Debian packages needed for the one-node test cluster.
# Idempotent: exits at once when everything is already installed.
set -euo pipefail

# Packages we need (slurm-wlm pulls in slurmctld, slurmd, slurm-client).
PKGS=(slurm-wlm munge)
# Binaries start.sh relies on; if all are present we are done.
BINS=(munged munge unmunge slurmctld slurmd sbatch squeue sinfo scontrol scancel)

have_all() {
    local b p
    for b in "${BINS[@]}"; do
        command -v "$b" >/dev/null 2>&1 || return 1
    done
    for p in "${PKGS[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || return 1
    done
    return 0
}

if have_all; then
    echo "install.sh: slurm-wlm and munge already installed ($(slurmd -V 2>/dev/null), $(munged --version 2>/dev/null | head -n1))"
    exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
    echo "install.sh: error: need root to apt-get install ${PKGS[*]}" >&2
    exit 1
fi

export DEBIAN_FRONTEND=noninteractive
echo "install.sh: installing ${PKGS[*]} ..."
LOG="$(mktemp /tmp/slurm-install.XXXXXX.log)"
# The package postinst scripts try to start the system services through
# invoke-rc.d; without an init system that is refused (harmless). We never use
# the system services: start.sh runs private daemons instead.
if ! { apt-get update -qq &&
       apt-get install -y -qq -o Dpkg::Options::=--force-confdef -o Dpkg::Options::=--force-confold \
           "${PKGS[@]}"; } >"$LOG" 2>&1; then
    echo "install.sh: error: apt-get failed; last lines of $LOG:" >&2
    tail -n 30 "$LOG" >&2
    exit 1
fi
rm -f "$LOG"

if ! have_all; then
    echo "install.sh: error: packages installed but some binaries are missing:" >&2
    for b in "${BINS[@]}"; do command -v "$b" >/dev/null 2>&1 || echo "  missing: $b" >&2; done
    exit 1
fi
echo "install.sh: done ($(slurmd -V 2>/dev/null), $(munged --version 2>/dev/null | head -n1))"
