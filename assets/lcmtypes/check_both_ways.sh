#!/usr/bin/env bash
# `botlab run --lcm` both ways against the reference LCM (issue 22): installs it and
# generates Python classes from assets/lcmtypes/ (2021, lcm_env.sh) and from
# assets/lcmtypes/mbot2024/ (package mbot_lcm_msgs), then runs check_both_ways.py.
#
# Usage: assets/lcmtypes/check_both_ways.sh BOTLAB OUT_DIR [PORT]
# PORT defaults to 7677 (this check's own; never LCM's default 7667).
set -euo pipefail
botlab="$(realpath "$1")"
out="$(realpath -m "$2")"
port="${3:-7677}"
source "$(dirname "${BASH_SOURCE[0]}")/lcm_env.sh"
gen2024="$work/gen2024"
mkdir -p "$gen2024" "$out"
"$work/venv/bin/lcm-gen" -p --ppath "$gen2024" "$here"/mbot2024/*.lcm
# On scenarios/playground.ron (the Looper arena, no task) and the Dungeon.
PYTHONPATH="$here" "$py" "$here/check_both_ways.py" "$botlab" "$here/../../scenarios/playground.ron" \
    "$here/../../scenarios/dungeon_explorer.ron" "$out" "$gen2024" "$gen" "$port"
