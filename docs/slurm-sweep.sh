#!/bin/bash
# Fig. 2 (136 points, from under a minute to ~8 min each on one core) as 16 array tasks of 8 cores.
#SBATCH --job-name=shaketray-fig2
#SBATCH --array=1-16
#SBATCH --cpus-per-task=8
#SBATCH --time=04:00:00
#SBATCH --signal=TERM@120
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=logs/fig2-%A-%a.out
#
# --signal: shaketray gets SIGTERM 2 minutes before the time limit: each point in flight
# saves a checkpoint and the sweep exits with 143. This script then requeues its task, which
# skips the finished points and continues the others from their checkpoints. --requeue:
# pre-emption and node failures requeue the task too. --open-mode=append: a requeued task
# adds to its log instead of replacing it.
#
# Another grid, folder or binary without editing this file (tests/slurm.sh does this):
#   SWEEP_ARGS='--vary rho_l=0.1:0.3:0.1 --vary rho_s=0.1,0.3 --t-end 50' \
#   SWEEP_DIR=/scratch/mine SHAKETRAY_BIN=/opt/shaketray/bin/shaketray \
#   sbatch --array=1-2 --cpus-per-task=4 docs/slurm-sweep.sh
set -euo pipefail
OUT=${SWEEP_DIR:-$HOME/shaketray/fig2}
read -r -a SWEEP <<< "${SWEEP_ARGS:---grid fig2}"
# scancel (and the time limit itself, if the early signal did not stop the sweep) signals
# this script too: then the task is not requeued.
cancelled=
trap 'cancelled=1' TERM
rc=0
srun --cpus-per-task="$SLURM_CPUS_PER_TASK" "${SHAKETRAY_BIN:-shaketray}" sweep "${SWEEP[@]}" \
    --out "$OUT" --jobs "$SLURM_CPUS_PER_TASK" \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --quiet || rc=$?
if [ "$rc" -eq 143 ] && [ -z "$cancelled" ]; then
    echo "requeueing task $SLURM_ARRAY_TASK_ID: its points continue from their checkpoints"
    # This task only: one task's SLURM_JOB_ID is the array's own ID, and requeueing that ID
    # requeues every task of the array, killing the others mid-point.
    scontrol requeue "${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"
fi
exit "$rc"
