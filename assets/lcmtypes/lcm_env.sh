# Sourced by check_log.sh and check_live.sh: installs the reference LCM (the `lcm` PyPI
# package, which ships lcm-gen) into a throw-away venv and generates Python classes from
# assets/lcmtypes/*.lcm. Needs python3 with venv and access to PyPI.
# Sets: here (this folder), work (temporary, removed on exit), py (the venv's python),
# gen (lcm-gen's --ppath, holding the package botlab_lcm).

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# Pinned to the release this was checked with (1.5.3 ships lcm-gen as a console script);
# set LCM_PIP_SPEC=lcm to try the newest.
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet "${LCM_PIP_SPEC:-lcm==1.5.3}"
py="$work/venv/bin/python"
gen="$work/gen"
mkdir -p "$gen"
# The types are package-less, as in the course; --package-prefix puts the generated
# modules in a package botlab_lcm, which lcm-gen's Python output needs for nested types
# (the package is not part of the fingerprint).
"$work/venv/bin/lcm-gen" -p --package-prefix botlab_lcm --ppath "$gen" "$here"/*.lcm
