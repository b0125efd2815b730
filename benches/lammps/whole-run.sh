#!/usr/bin/env bash
# A whole default run, shaketray beside LAMMPS: the paper's default case (0.30, 0.25),
# W = 40 cm, seed 1, T = 200 s (2,000,000 steps), from the same placed state, one core each,
# one after the other.
#
#     bash benches/lammps/whole-run.sh          # about 2 min for shaketray, 8+ for LAMMPS
#
# Prints ns per particle-step of the whole run for both, from wall time and from CPU time
# (user + system): on a shared machine CPU time is the steadier figure. shaketray's figure
# is `shaketray run`'s whole process (placement, Phi sampling, CSV, PNG and checkpoints
# included); LAMMPS's is its "Loop time" and "CPU use" (setup excluded). Needs `lmp` with
# GRANULAR (Debian: apt-get install lammps) and GNU time (/usr/bin/time).
set -euo pipefail
cd "$(dirname "$0")/../.."
command -v lmp >/dev/null || { echo "error: lmp (LAMMPS) not found: apt-get install lammps" >&2; exit 1; }
[ -x /usr/bin/time ] || { echo "error: /usr/bin/time (GNU time) not found: apt-get install time" >&2; exit 1; }
cargo build --release --quiet -p shaketray-cli -p shaketray-kernel --example timing
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
n=2648
steps=2000000
/usr/bin/time -f '%e %U %S' -o "$work/ours.time" target/release/shaketray run --quiet \
    --out "$work/run" >/dev/null
read -r wall user sys <"$work/ours.time"
hash=$(python3 -c "import json; print(json.load(open('$work/run/summary.json'))['results']['state_hash'])")
python3 -c "print(f'shaketray: {$wall:.1f} s wall, {$user + $sys:.1f} s CPU: {$wall * 1e9 / ($n * $steps):.2f} ns wall, {($user + $sys) * 1e9 / ($n * $steps):.2f} ns CPU per particle-step (hash $hash)')"
target/release/examples/timing export 0.30 0.25 1 40 "$work/state.data" 2>/dev/null
(cd "$work" && lmp -in "$OLDPWD/tests/lammps/in.crosscheck" -var data state.data \
    -var nsteps "$steps" -var dumpevery "$steps" -var dumpfile dump.txt -var skin 0.5 \
    -log none -screen lmp.out >/dev/null)
loop=$(sed -nE 's/^Loop time of ([0-9.e+-]+) on 1 procs.*/\1/p' "$work/lmp.out")
cpu=$(sed -nE 's/^([0-9.]+)% CPU use.*/\1/p' "$work/lmp.out")
python3 -c "print(f'LAMMPS:    {$loop:.1f} s wall, {$loop * $cpu / 100:.1f} s CPU: {$loop * 1e9 / ($n * $steps):.2f} ns wall, {$loop * $cpu / 100 * 1e9 / ($n * $steps):.2f} ns CPU per particle-step')"
