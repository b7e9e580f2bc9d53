#!/usr/bin/env bash
# `botlab run --foxglove` against the reference Foxglove client (issue 24): installs
# @foxglove/ws-protocol and ws from npm into a throw-away folder, starts the cockpit's
# playground (the Looper arena, no task) with --foxglove on port 8766 (this check's own),
# and runs check_live.mjs against it; then checks run.mcap of the Looper and of the
# drive-square replay with the `mcap` Python package (check_mcap.py).
#
# Usage: assets/foxglove/check_live.sh BOTLAB LOG OUT_DIR
set -euo pipefail
botlab="$(realpath "$1")"
log="$(realpath "$2")"
out="$(realpath -m "$3")"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
work="$(mktemp -d)"
pid=""
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$work"' EXIT
mkdir -p "$out"

# Pinned to the releases this was checked with.
npm install --silent --no-audit --no-fund --prefix "$work" @foxglove/ws-protocol@0.8.0 ws@8.18.3
cp "$here/check_live.mjs" "$work/"
"$botlab" run "$here/../../scenarios/playground.ron" --quiet --out "$out/live" --speed 1 --foxglove=127.0.0.1:8766 &
pid=$!
node "$work/check_live.mjs" ws://127.0.0.1:8766 "$out/live" "$pid"
wait "$pid" || true
pid=""

# run.mcap, read by the reference Python reader.
"$botlab" run "$here/../../scenarios/looper.ron" --quiet --out "$out/looper"
"$botlab" replay "$log" --quiet --out "$out/drive_square"
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet "mcap==1.6.0"
"$work/venv/bin/python" "$here/check_mcap.py" "$out/looper" "$out/drive_square"
