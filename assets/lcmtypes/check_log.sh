#!/usr/bin/env bash
# Proves that the LCM definitions in assets/lcmtypes/ decode a real log: installs the
# reference LCM and generates Python classes (lcm_env.sh), and runs check_log.py on the
# log given.
#
# Usage: assets/lcmtypes/check_log.sh LOG [LOG...]
# Needs python3 with venv and access to PyPI. Exits non-zero if any event of a known
# channel fails to decode (e.g. a fingerprint differs from the recorded one).
set -euo pipefail

if [ "$#" -lt 1 ]; then
    echo "usage: $0 LOG [LOG...]" >&2
    exit 2
fi

source "$(dirname "${BASH_SOURCE[0]}")/lcm_env.sh"

status=0
for log in "$@"; do
    echo "== $log"
    "$py" "$here/check_log.py" "$log" "$gen" || status=1
done
exit "$status"
