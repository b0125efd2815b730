#!/usr/bin/env bash
# Side-by-side speed of shaketray and LAMMPS on the same state, same dt, same steps,
# one core each, in one run on this machine.
#
#     bash benches/lammps/compare.sh [STEPS] [W] [RHO_L RHO_S ...]
#     (defaults: 20000 steps, W = 40, the points (0.30, 0.25) and (0.30, 0.55))
#
# After the random starts, one more row starts from the settled state: the default case
# at t = 130 s (benches/fixtures/settled-0.30-0.25-t130.snap, made by the command in
# kernel/examples/timing.rs), where a parallel-stripe run spends most of its 200 s. SETTLED=0
# skips it.
#
# Needs LAMMPS's `lmp` on PATH with the GRANULAR package (Debian: apt-get install lammps);
# this script installs nothing. The state comes from shaketray's own placement (seed 1),
# written as a LAMMPS data file that both engines read, so both start from the same
# doubles. LAMMPS runs tests/lammps/in.crosscheck (the model of the cross-check) with its
# best skin, 0.5 cm; its "Loop time" (setup excluded) is compared with shaketray's
# stepping time (placement and loading excluded).
#
# shaketray runs twice: the portable build (x86-64 baseline, what `cargo build --release`
# gives) and one with RUSTFLAGS="-C target-cpu=native" (in target/native). The two must
# end in the same state hash, which the script checks: no CPU-specific path may change a
# result. Set NATIVE=0 to skip the native build. Each engine runs REPEAT times (default 5)
# per point, taking turns. Two ratios are printed: of the medians, and of the best runs
# (the least-disturbed run of each engine: on a shared machine other work only ever adds
# time). Every run's figure is listed under its point, so the spread is in view.
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${1:-20000}
w=${2:-40}
shift $(( $# > 2 ? 2 : $# )) || true
points=("$@")
[ ${#points[@]} -eq 0 ] && points=(0.30 0.25 0.30 0.55)
lammps_skin=${LAMMPS_SKIN:-0.5}

if ! command -v lmp >/dev/null 2>&1; then
    echo "error: lmp (LAMMPS) not found; install it with: apt-get install lammps" >&2
    exit 1
fi
native=${NATIVE:-1}
repeat=${REPEAT:-5}
cargo build --release --quiet -p shaketray-kernel --example timing
timing=target/release/examples/timing
if [ "$native" = 1 ]; then
    RUSTFLAGS="-C target-cpu=native" cargo build --release --quiet -p shaketray-kernel \
        --example timing --target-dir target/native
fi
timing_native=target/native/release/examples/timing
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

ns_of() { sed -E 's/.* ([0-9.]+) ns\/particle-step.*/\1/' <<<"$1"; }
hash_of() { sed -E 's/.*hash (0x[0-9a-f]+).*/\1/' <<<"$1"; }
printf '%-12s %6s %6s %10s %10s %10s %7s %7s %7s\n' "rho_L,rho_S" "N" "steps" "shaketray" "native" \
    "LAMMPS" "ratio" "native" "best"
median() { python3 -c "import statistics, sys; print(f'{statistics.median(map(float, sys.argv[1:])):.2f}')" "$@"; }
least() { python3 -c "import sys; print(f'{min(map(float, sys.argv[1:])):.2f}')" "$@"; }
# Time both engines on $work/state.data and print one row labelled $1.
compare_state() {
    local label=$1
    ours_all=() native_all=() lmp_all=()
    # The engines take turns, so that a slow spell of the machine falls on all of them.
    for ((r = 0; r < repeat; r++)); do
        ours=$("$timing" run "$work/state.data" "$steps")
        n=$(sed -E 's/^shaketray: ([0-9]+) particles.*/\1/' <<<"$ours")
        ours_all+=("$(ns_of "$ours")")
        if [ "$native" = 1 ]; then
            theirs=$("$timing_native" run "$work/state.data" "$steps")
            native_all+=("$(ns_of "$theirs")")
            if [ "$(hash_of "$ours")" != "$(hash_of "$theirs")" ]; then
                echo "error: target-cpu=native changed the result at $label:" \
                    "$(hash_of "$ours") vs $(hash_of "$theirs")" >&2
                exit 1
            fi
        fi
        (cd "$work" && lmp -in "$OLDPWD/tests/lammps/in.crosscheck" -var data state.data \
            -var nsteps "$steps" -var dumpevery "$steps" -var dumpfile dump.txt \
            -var skin "$lammps_skin" -log none -screen lmp.out >/dev/null)
        loop=$(sed -nE 's/^Loop time of ([0-9.e+-]+) on 1 procs.*/\1/p' "$work/lmp.out")
        lmp_all+=("$(python3 -c "print(f'{$loop * 1e9 / ($steps * $n):.2f}')")")
    done
    ours_ns=$(median "${ours_all[@]}")
    lmp_ns=$(median "${lmp_all[@]}")
    ratio=$(python3 -c "print(f'{$lmp_ns / $ours_ns:.2f}x')")
    best=$(python3 -c "print(f'{$(least "${lmp_all[@]}") / $(least "${ours_all[@]}"):.2f}x')")
    native_ns=- native_ratio=-
    if [ "$native" = 1 ]; then
        native_ns=$(median "${native_all[@]}")
        native_ratio=$(python3 -c "print(f'{$lmp_ns / $native_ns:.2f}x')")
    fi
    printf '%-12s %6s %6s %7s ns %7s ns %7s ns %7s %7s %7s\n' "$label" "$n" "$steps" "$ours_ns" \
        "$native_ns" "$lmp_ns" "$ratio" "$native_ratio" "$best"
    echo "    runs (ns): shaketray ${ours_all[*]}; native ${native_all[*]:--}; LAMMPS ${lmp_all[*]}"
}
for ((k = 0; k < ${#points[@]}; k += 2)); do
    rl=${points[k]} rs=${points[k+1]}
    "$timing" export "$rl" "$rs" 1 "$w" "$work/state.data" 2>/dev/null
    compare_state "$rl,$rs"
done
if [ "${SETTLED:-1}" = 1 ]; then
    "$timing" data benches/fixtures/settled-0.30-0.25-t130.snap "$work/state.data"
    compare_state "settled"
fi
echo "(ns per particle-step, medians of $repeat runs each, the engines taking turns; ratio ="
echo " LAMMPS time / shaketray time, of the medians; native = the same code built with"
echo " -C target-cpu=native, checked to end in the same state hash; best = the fastest"
echo " LAMMPS run / the fastest portable shaketray run; settled = the default case at"
echo " t = 130 s, the state a parallel-stripe run spends most of its time in)"
