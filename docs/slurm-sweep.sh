#!/bin/bash
# Fig. 2 (136 points, from under a minute to ~8 min each on one core) as 16 array tasks of 8 cores.
#SBATCH --job-name=shaketray-fig2
#SBATCH --array=1-16
#SBATCH --cpus-per-task=8
#SBATCH --time=04:00:00
#SBATCH --output=logs/fig2-%A-%a.out
#SBATCH --requeue
set -euo pipefail
OUT=${SWEEP_DIR:-$HOME/shaketray/fig2}
srun shaketray sweep --grid fig2 --out "$OUT" \
    --jobs "$SLURM_CPUS_PER_TASK" \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --quiet
