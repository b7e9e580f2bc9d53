#!/usr/bin/env bash
# Proves that the LCM definitions in assets/lcmtypes/ decode a real log: installs the
# `lcm` PyPI package (which ships lcm-gen) into a throw-away venv, generates Python
# classes from assets/lcmtypes/*.lcm, and runs check_log.py on the log given.
#
# Usage: assets/lcmtypes/check_log.sh LOG [LOG...]
# Needs python3 with venv and access to PyPI. Exits non-zero if any event of a known
# channel fails to decode (e.g. a fingerprint differs from the recorded one).
set -euo pipefail

if [ "$#" -lt 1 ]; then
    echo "usage: $0 LOG [LOG...]" >&2
    exit 2
fi

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# Pinned to the release this was checked with (1.5.3 ships lcm-gen as a console script);
# set LCM_PIP_SPEC=lcm to try the newest.
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet "${LCM_PIP_SPEC:-lcm==1.5.3}"
mkdir -p "$work/gen"
# The types are package-less, as in the course; --package-prefix puts the generated
# modules in a package botlab_lcm, which lcm-gen's Python output needs for nested types
# (the package is not part of the fingerprint).
"$work/venv/bin/lcm-gen" -p --package-prefix botlab_lcm --ppath "$work/gen" "$here"/*.lcm

status=0
for log in "$@"; do
    echo "== $log"
    "$work/venv/bin/python" "$here/check_log.py" "$log" "$work/gen" || status=1
done
exit "$status"
