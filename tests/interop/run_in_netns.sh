#!/usr/bin/env bash
# Runs a command inside the private network namespace this script was started in:
#   unshare -n bash tests/interop/run_in_netns.sh CMD [ARGS...]
# Brings up loopback with multicast (what DDS discovery needs) and refuses to run on a
# namespace that has any other interface, so no DDS participant ever sees the host network.
set -euo pipefail
if [[ $# -lt 1 ]]; then
    echo "usage: unshare -n $0 CMD [ARGS...]" >&2
    exit 2
fi
others=$(ip -o link show | awk -F': ' '{print $2}' | grep -v '^lo$' || true)
if [[ -n "$others" ]]; then
    echo "run_in_netns.sh: refusing to run: this network namespace has interfaces other than lo ($others);" >&2
    echo "start it as: unshare -n bash $0 ..." >&2
    exit 3
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo 2>/dev/null || true
exec "$@"
