#!/usr/bin/env bash
# The paper's phase diagrams at its own protocol (W = 40 cm, T = 200 s, one seed a point),
# and seed replicates at the Fig. 1 states and the corners of the paper's regions.
#
#     bash scripts/paper-sweeps.sh            # into docs/data/, resumable
#     SHAKETRAY=path/to/shaketray JOBS=2 OUT_ROOT=/scratch bash scripts/paper-sweeps.sh
#     OUT_ROOT=/scratch bash scripts/paper-sweeps.sh publish   # copy finished points here
#
# Hours of CPU time (docs/reproduction.md gives the measured wall time per figure). Every
# finished point is kept in <folder>/points/ the moment it ends and skipped on a rerun, so
# the script can be stopped at any time and run again to continue (SIGTERM, as a batch
# scheduler sends it, also saves the points in flight: docs/cluster.md). Each grid runs as
# four interleaved shards (indices 0, 2, 1, 3 mod 4), the two figures taking turns, so a
# partial run already covers both maps at a quarter, then half, of the resolution. The
# seed replicates run after the first quarter of both maps: they say how far a single
# seed can be trusted, before the maps are refined.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT_ROOT=${OUT_ROOT:-docs/data}
JOBS=${JOBS:-$(nproc)}
if [[ -z ${SHAKETRAY:-} ]]; then
    cargo build --release -p shaketray-cli
    SHAKETRAY=target/release/shaketray
fi

# `publish`: copy the finished points of sweeps run elsewhere (OUT_ROOT) into docs/data/
# (sweep.json, points/, results.csv; no timing or checkpoint files) and redraw the maps
# and the replicates' seed scatter in docs/img/.
if [[ ${1:-} == publish ]]; then
    for name in fig2-w40-t200 fig3-w40-t200 replicates-w40-t200; do
        [[ -f $OUT_ROOT/$name/sweep.json ]] || continue
        rm -rf "docs/data/$name"
        "$SHAKETRAY" merge --out "docs/data/$name" "$OUT_ROOT/$name"
        rm -rf "docs/data/$name/timing" "docs/data/$name/checkpoints"
    done
    [[ -d docs/data/fig2-w40-t200 ]] && "$SHAKETRAY" plot map docs/data/fig2-w40-t200 \
        --regions --format png --out docs/img/fig2-w40-t200
    [[ -d docs/data/fig3-w40-t200 ]] && "$SHAKETRAY" plot map docs/data/fig3-w40-t200 \
        --format png --out docs/img/fig3-w40-t200
    [[ -d docs/data/replicates-w40-t200 ]] && "$SHAKETRAY" plot replicates \
        docs/data/replicates-w40-t200 --format png --out docs/img/replicates-w40-t200
    exit 0
fi

shard() { # K, NAME, then sweep arguments
    local k=$1 name=$2
    shift 2
    echo "== $name: shard $k/4 ($(date -u +%FT%TZ))"
    "$SHAKETRAY" sweep "$@" --w 40 --t-end 200 --jobs "$JOBS" --shard "$k/4" \
        --out "$OUT_ROOT/$name"
}

# The two figures take turns shard by shard, so that both maps fill in together: first a
# quarter of each, then the seed replicates (below), then the other three quarters.
shard 1 fig2-w40-t200 --grid fig2
shard 1 fig3-w40-t200 --grid fig3

# Four seeds at the Fig. 1 states and at the corners of the regions of MODEL.md section 7:
# (a) rho_L <= 0.1 or rho_S <= 0.1; (b) rho_L >= 0.15, rho_S >= 0.45; (c) rho_L + rho_S
# <= 0.55, 0.15 <= rho_L <= 0.40, 0.15 <= rho_S <= 0.35; (d) 0.55 <= rho_L + rho_S <= 0.85,
# 0.20 <= rho_S <= 0.40.
corners=(
    0.10,0.65 0.30,0.55 0.30,0.25 0.40,0.40            # Fig. 1 (a)-(d)
    0.05,0.05 0.10,0.75 0.75,0.10 0.10,0.10            # (a)
    0.15,0.45 0.15,0.70 0.40,0.45                      # (b)
    0.15,0.15 0.15,0.35 0.40,0.15 0.20,0.35            # (c)
    0.35,0.20 0.65,0.20 0.15,0.40 0.45,0.40            # (d)
)
points=()
for c in "${corners[@]}"; do
    for r in 1 2 3 4; do
        points+=(--point "rho_l=${c%,*},rho_s=${c#*,},replicate=$r")
    done
done
echo "== replicates-w40-t200 ($(date -u +%FT%TZ))"
"$SHAKETRAY" sweep "${points[@]}" --w 40 --t-end 200 --jobs "$JOBS" \
    --out "$OUT_ROOT/replicates-w40-t200"

for k in 3 2 4; do
    shard "$k" fig2-w40-t200 --grid fig2
    shard "$k" fig3-w40-t200 --grid fig3
done
echo "== done ($(date -u +%FT%TZ))"
