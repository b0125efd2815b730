#!/usr/bin/env bash
# Regenerate tests/fixtures/lammps_crosscheck.csv with LAMMPS (see README.md).
#
# Needs: lmp (Debian/Ubuntu: `apt-get install lammps`, GRANULAR package, tested
# with LAMMPS 29 Sep 2021 - Update 2), python3 with numpy (`pip install numpy`).
# This script installs nothing.
#
# Usage: tests/lammps/make_fixture.sh [WORKDIR]
#   WORKDIR keeps the intermediate files (data file, dump, logs); default: a
#   temporary directory that is deleted at the end.
#   SKIP_REFERENCE=1 skips the ~40 s numpy reference run (its table is then
#   not quoted in the fixture header).
set -euo pipefail
export PYTHONDONTWRITEBYTECODE=1   # keep tests/lammps free of __pycache__

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="$root/tests/fixtures/lammps_crosscheck.csv"
steps="0 500 1000 2000 3000"
nsteps=3000

if ! command -v lmp >/dev/null 2>&1; then
    echo "error: lmp (LAMMPS) not found; install it e.g. with: apt-get install lammps" >&2
    exit 1
fi
python3 -c 'import numpy' 2>/dev/null || {
    echo "error: python3 numpy missing (pip install numpy)" >&2; exit 1; }

if [ $# -ge 1 ]; then
    work="$1"; mkdir -p "$work"
else
    work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
fi

echo "== initial state"
python3 "$here/make_state.py" --out "$work/state.data"

echo "== two-body validation of the LAMMPS setup"
python3 "$here/twobody.py" "$work/twobody"

echo "== LAMMPS run ($nsteps steps)"
start=$(date +%s.%N)
lmp -in "$here/in.crosscheck" -screen none -log "$work/log.lammps" \
    -var data "$work/state.data" -var dumpfile "$work/dump.crosscheck" \
    -var nsteps "$nsteps" -var dumpevery 500
end=$(date +%s.%N)
head -1 "$work/log.lammps"
grep '^Loop time' "$work/log.lammps"
echo "lmp wall time: $(echo "$end - $start" | bc) s"

compare=()
if [ "${SKIP_REFERENCE:-0}" != 1 ]; then
    echo "== LAMMPS vs reference.py"
    python3 "$here/reference.py" "$work/state.data" "$work/dump.crosscheck" | tee "$work/compare.txt"
    compare=(--compare "$work/compare.txt")
fi

echo "== fixture"
python3 "$here/dump_to_csv.py" "$work/state.data" "$work/dump.crosscheck" \
    "$work/log.lammps" "$out" $steps "${compare[@]}"
