#!/usr/bin/env bash
# Issue 14's live LCM check: a subscriber using the reference LCM (check_live.py, with
# the classes lcm_env.sh generates) listens while `botlab replay LOG --lcm URL --speed 1`
# runs, and must receive SLAM_POSE at 9 Hz or more and a SLAM_MAP that decodes; then,
# during a replay with 3000 particles, a SLAM_PARTICLES that LCM reassembled from
# botlab's LC03 fragments.
#
# Usage: assets/lcmtypes/check_live.sh BOTLAB LOG OUT
#   BOTLAB  the botlab binary; LOG  the log to replay (in real time); OUT  its outputs.
# LCM_URL overrides the URL. The default is LCM's own group on a port of its own (7674,
# so a viewer on LCM's default port 7667 never sees it) with ttl=0, so the
# datagrams never leave this host (Linux loops multicast back to local subscribers over
# the interface of the group's route; a host with no route at all needs
# `ip route add 224.0.0.0/4 dev lo`). recv_buf_size is the subscriber's kernel receive
# buffer (LCM advises a large one for large messages); botlab accepts and ignores it.
set -euo pipefail

if [ "$#" -ne 3 ]; then
    echo "usage: $0 BOTLAB LOG OUT" >&2
    exit 2
fi
botlab="$1" log="$2" out="$3"
url="${LCM_URL:-udpm://239.255.76.67:7674?ttl=0&recv_buf_size=4194304}"

source "$(dirname "${BASH_SOURCE[0]}")/lcm_env.sh"

# listen MIN_HZ PARTICLES BOTLAB_ARGS...: runs botlab with BOTLAB_ARGS while
# check_live.py listens (PARTICLES empty: no particle-count check).
listen() {
    local min_hz="$1" particles="$2"
    shift 2
    rm -f "$work/ready" "$work/done"
    "$py" "$here/check_live.py" "$url" "$gen" "$work/ready" "$work/done" "$min_hz" $particles &
    local sub=$!
    # The subscriber is listening once it has made the ready file (LCM's self-test done).
    for _ in $(seq 300); do
        [ -f "$work/ready" ] && break
        kill -0 "$sub" 2>/dev/null || break
        sleep 0.1
    done
    if [ ! -f "$work/ready" ]; then
        echo "the LCM subscriber did not start" >&2
        kill "$sub" 2>/dev/null || true
        return 1
    fi
    local status=0
    "$botlab" "$@" --lcm="$url" || status=$?
    touch "$work/done"
    wait "$sub" || status=1
    return "$status"
}

status=0
echo "== real-time replay: SLAM_POSE at 9 Hz or more, SLAM_MAP decodes"
listen 9 "" replay "$log" --quiet --out "$out" --speed 1 || status=1
# 3000 particles are 144 kB: SLAM_PARTICLES goes as three LC03 fragments, which the
# reference LCM must put back together (as fast as possible: the rate is not checked).
echo "== fragmented messages: SLAM_PARTICLES of 3000 particles decodes"
listen 0 3000 replay "$log" --quiet --out "$out-fragments" --particles 3000 || status=1
exit "$status"
