#!/usr/bin/env bash
# The files of `shaketray run --dump` and `export --lammps-data`, read by the real readers
# of the field, and a state passed shaketray -> LAMMPS -> shaketray:
#
#   - OVITO (the `ovito` package from PyPI) opens the LAMMPS dump, the extended XYZ file,
#     the exported data file and the .pvd collection; ASE (`ase.io.read`) reads the XYZ;
#     every .vtp parses (Python's XML parser) and carries the run's point count;
#     particle counts, positions, radii, velocities and frame counts must match the run's.
#   - LAMMPS (`lmp`, Debian's lammps) runs 100 steps of tests/lammps/in.crosscheck from a
#     state that `shaketray export` wrote; shaketray runs the same 100 steps from the same
#     file, and must agree with LAMMPS within the cross-check's tolerance; then
#     `shaketray run --from-lammps` starts from LAMMPS's dump, at its step.
#
# Called by tests/run-all.sh. Installs what it needs and fails loudly when it cannot:
# lammps with apt-get if `lmp` is missing; the Python readers into a venv kept outside the
# checkout (900 MB, mostly OVITO's Qt runtime), made once and reused:
#   SHAKETRAY_READERS_VENV (default ~/.cache/shaketray/venv-readers).
set -euo pipefail
cd "$(dirname "$0")/../.."
export PYTHONDONTWRITEBYTECODE=1
start=$(date +%s.%N)

need() { echo "readers: $*" >&2; exit 1; }

if ! command -v lmp >/dev/null; then
    echo "readers: installing lammps (Debian) for lmp"
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq lammps >/dev/null; } \
        || need "cannot install the Debian package lammps (lmp)"
fi

venv="${SHAKETRAY_READERS_VENV:-$HOME/.cache/shaketray/venv-readers}"
ready="$venv/.shaketray-readers-ready"
if [ -f "$ready" ] && "$venv/bin/python" -c 'import ovito, ase, numpy' 2>/dev/null; then
    echo "readers: venv $venv (cached: $(cat "$ready"))"
else
    echo "readers: making the venv $venv (pip install ovito ase numpy; about 900 MB, once)"
    python=$(command -v python3) || need "python3 is needed for the venv"
    rm -rf "$venv"
    mkdir -p "$(dirname "$venv")"
    "$python" -m venv "$venv" || need "python3 -m venv failed (Debian: apt-get install python3-venv)"
    "$venv/bin/python" -m pip install -q --disable-pip-version-check ovito ase numpy \
        || need "pip install ovito ase numpy failed"
    "$venv/bin/python" -c 'import ovito, ase, numpy; print("ovito", ovito.version_string, "ase", ase.__version__, "numpy", numpy.__version__, end="")' >"$ready.tmp"
    echo ", made $(date -u +%Y-%m-%dT%H:%M:%SZ)" >>"$ready.tmp"
    mv "$ready.tmp" "$ready"
    echo "readers: venv $venv made: $(cat "$ready")"
fi
py="$venv/bin/python"

cargo build --release -q -p shaketray-cli
bin="$PWD/target/release/shaketray"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

echo "--- a run with every dump: W = 10 cm, 2 s, a frame every 0.25 s"
"$bin" run --w 10 --cells 10 --t-end 2 --seed 4 --snapshots 0,1,2 \
    --dump lammps,xyz,vtk --dump-every 0.25 --quiet --json --out "$work/run" >"$work/run.json"
"$bin" export --w 10 --seed 4 --lammps-data "$work/start.data" >/dev/null
"$py" tests/readers/check.py "$work/run" "$work/run.json" "$work/start.data"

echo "--- shaketray -> LAMMPS (100 steps of tests/lammps/in.crosscheck) -> shaketray"
x="$work/exchange"
mkdir -p "$x"
# The cross-check's system: W = 10 cm, 38 L + 255 S (area fraction 0.80), here placed by
# shaketray (seed 7), at rest at t = 0 as in.crosscheck's drive assumes.
"$bin" export --w 10 --n-l 38 --n-s 255 --seed 7 --lammps-data "$x/state.data"
lmp -in tests/lammps/in.crosscheck -screen none -log "$x/log.lammps" \
    -var data "$x/state.data" -var nsteps 100 -var dumpevery 100 -var dumpfile "$x/lammps.dump" \
    || need "lmp failed; its log: $(tail -5 "$x/log.lammps")"
echo "$(head -1 "$x/log.lammps"): $(grep '^Loop time' "$x/log.lammps")"
"$bin" run --from-lammps "$x/state.data" --t-end 0.01 --cells 10 --sample-every 0.01 \
    --dump lammps --dump-every 0.01 --quiet --out "$x/ours" >/dev/null
"$bin" run --from-lammps "$x/lammps.dump" --t-end 0.02 --cells 10 --sample-every 0.01 \
    --dump lammps --dump-every 0.01 --quiet --out "$x/back" >/dev/null
"$py" tests/readers/exchange.py "$x"

echo "readers: every check passed in $(printf '%.1f' "$(echo "$(date +%s.%N) - $start" | bc)") s"
