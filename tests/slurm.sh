#!/usr/bin/env bash
# Sweeps on a real Slurm, the way a user runs them (docs/cluster.md): a one-node cluster
# (munged, slurmctld, slurmd as root, every file in a temporary folder, free ports) runs
# the committed docs/slurm-sweep.sh as a 2-task job array, parameterised only through
# environment variables and sbatch options:
#   1. the array's merged results are byte-identical to the same grid run without Slurm;
#   2. `scancel --signal=TERM` mid-point (what --signal=TERM@120 does before a time limit):
#      every point in flight saves a checkpoint, the script requeues its task, and the
#      requeued task resumes those points (its log says so) and ends byte-identical;
#   2b. the same signal to the one task that runs under the array's own job ID: it
#      requeues itself alone, and the other task runs through, never stopped;
#   3. docs/cluster.md's GNU parallel lines (shared folder; shard folders and `merge`), on
#      this host as the one "ssh login" (':').
# The daemons are stopped on exit, also on failure, by the PIDs this script started.
# Needs root (or passwordless sudo, then the cluster part runs under it); installs
# slurm-wlm, munge and parallel when missing.
#
#     bash tests/slurm.sh
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
START=$(date +%s)

fail() { echo "slurm: FAIL: $*" >&2; exit 1; }
note() { printf 'slurm: [%3ds] %s\n' "$(($(date +%s) - START))" "$*"; }

if [ -z "${SHAKETRAY_BIN:-}" ]; then
    cargo build --release -p shaketray-cli
    export SHAKETRAY_BIN=$ROOT/target/release/shaketray
fi
if [ "$(id -u)" != 0 ]; then
    sudo -n true 2>/dev/null || fail "the daemons run as root: run as root or with passwordless sudo"
    exec sudo -n --preserve-env=SHAKETRAY_BIN,PATH bash "$0" "$@"
fi

missing=""
command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v sbatch >/dev/null \
    || missing="$missing slurm-wlm"
command -v munged >/dev/null || missing="$missing munge"
command -v parallel >/dev/null || missing="$missing parallel"
if [ -n "$missing" ]; then
    note "installing$missing"
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >/dev/null; } \
        || fail "cannot install Debian packages:$missing"
fi

T=$(mktemp -d /tmp/shaketray-slurm.XXXXXX)
PIDS=()
cleanup() {
    local rc=$?
    set +e
    if [ -n "${SLURM_CONF:-}" ] && [ -e "$T/run/slurmctld.up" ]; then
        # Jobs first: their steps outlive slurmd.
        scancel --full --quiet $(squeue -h -o %A 2>/dev/null | sort -u) 2>/dev/null
        for _ in $(seq 50); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.2; done
    fi
    # slurmd, slurmctld, munged: newest first.
    for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
        kill -TERM "${PIDS[i]}" 2>/dev/null
        for _ in $(seq 50); do kill -0 "${PIDS[i]}" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "${PIDS[i]}" 2>/dev/null
        wait "${PIDS[i]}" 2>/dev/null
    done
    if [ "$rc" != 0 ]; then
        echo "slurm: logs of the failed run:" >&2
        for f in "$T"/log/* "$T"/logs/*; do
            [ -f "$f" ] && { echo "--- $f" >&2; tail -n 30 "$f" >&2; }
        done
    fi
    rm -rf "$T"
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# --- the cluster -----------------------------------------------------------------------
mkdir -p "$T"/{munge,run,state,spool,log,logs}
chmod 755 "$T" "$T/run"      # munged wants a socket folder everyone can reach
chmod 700 "$T/munge"
if command -v mungekey >/dev/null; then
    mungekey -c -k "$T/munge/munge.key"
else
    dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 status=none
fi
chmod 400 "$T/munge/munge.key"
munged -F --key-file="$T/munge/munge.key" --socket="$T/run/munge.socket" \
    --pid-file="$T/run/munged.pid" --log-file="$T/log/munged.log" \
    --seed-file="$T/munge/munged.seed" >"$T/log/munged.out" 2>&1 &
PIDS+=($!)
for _ in $(seq 50); do [ -S "$T/run/munge.socket" ] && break; sleep 0.1; done
[ -S "$T/run/munge.socket" ] || fail "munged did not start"

read -r CTLD_PORT SLURMD_PORT < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
HOST=$(hostname -s)
cat >"$T/slurm.conf" <<EOF
ClusterName=shaketray-test
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$T/run/munge.socket
CredType=cred/munge
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/run/slurmctld.pid
SlurmdPidFile=$T/run/slurmd.pid
SlurmctldLogFile=$T/log/slurmctld.log
SlurmdLogFile=$T/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
SlurmdParameters=config_overrides
MpiDefault=none
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
MinJobAge=600
NodeName=shaketray-node NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=shaketray-node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$T/slurm.conf
slurmctld -D -f "$SLURM_CONF" >"$T/log/slurmctld.out" 2>&1 &
PIDS+=($!)
touch "$T/run/slurmctld.up"
slurmd -D -f "$SLURM_CONF" -N shaketray-node >"$T/log/slurmd.out" 2>&1 &
PIDS+=($!)
for _ in $(seq 150); do
    [ "$(sinfo -h -o %T 2>/dev/null)" = idle ] && break
    sleep 0.2
done
[ "$(sinfo -h -o %T 2>/dev/null)" = idle ] || fail "the node did not come up idle: $(sinfo 2>&1)"
note "cluster up: slurm $(sinfo -V | cut -d' ' -f2), node shaketray-node idle with 2 CPUs, ports $CTLD_PORT/$SLURMD_PORT"

# --- helpers ---------------------------------------------------------------------------
BIN=$SHAKETRAY_BIN
# Submit docs/slurm-sweep.sh as 2 tasks of 1 CPU; the sweep's flags in $1, its folder $2.
submit() {
    SWEEP_ARGS=$1 SWEEP_DIR=$2 sbatch --parsable --array=1-2 --cpus-per-task=1 \
        --output="$T/logs/$3-%A-%a.out" "$ROOT/docs/slurm-sweep.sh"
}
# Wait until no task of array $1 is pending or running (a requeued task, held back by
# Slurm's begin time of 2 minutes after a requeue, is released at once); at most $2 s.
wait_array() {
    local t0=$(date +%s)
    while [ -n "$(squeue -h -j "$1" 2>/dev/null)" ]; do
        for id in $(squeue -h -j "$1" -t PD -o '%i %r' | awk '$2 == "BeginTime" {print $1}'); do
            scontrol update JobId="$id" StartTime=now
        done
        [ $(($(date +%s) - t0)) -lt "$2" ] || fail "array $1 still running after $2 s: $(squeue -j "$1")"
        sleep 0.2
    done
}
# Every task of array $1 COMPLETED with exit code 0.
all_completed() {
    [ "$(scontrol -o show job "$1" | grep -c 'JobState=COMPLETED .*ExitCode=0:0')" = 2 ] \
        || fail "array $1 did not complete: $(scontrol -o show job "$1" \
            | grep -o 'JobId=[0-9]* \|ArrayTaskId=[0-9]*\|JobState=[A-Z]*\|ExitCode=[0-9:]*' | paste -sd' ')"
}
# The point files, results.csv and sweep.json of $1 and $2 are byte-identical, and $2
# holds no checkpoint.
same_results() {
    diff -r "$1/points" "$2/points" >/dev/null || fail "$2/points differ from $1/points"
    cmp -s "$1/results.csv" "$2/results.csv" || fail "$2/results.csv differs from $1's"
    cmp -s "$1/sweep.json" "$2/sweep.json" || fail "$2/sweep.json differs from $1's"
    [ ! -e "$2/checkpoints" ] || fail "$2 holds checkpoints: $(ls -R "$2/checkpoints")"
}

# Short points for the plain array and GNU parallel; long ones (about 2 s of CPU each) to
# stop mid-point, with a periodic checkpoint every 2 s of simulated time so that the test
# sees when both tasks are inside a point.
QUICK="--w 10 --cells 10 --t-end 3 --vary rho_l=0.1,0.2,0.3 --vary rho_s=0.2,0.35"
LONG="--w 12 --cells 12 --t-end 30 --vary rho_l=0.2,0.3 --vary rho_s=0.2,0.3"

note "local reference sweeps, no Slurm: $BIN sweep $QUICK / $LONG --jobs 2"
# shellcheck disable=SC2086
"$BIN" sweep $QUICK --out "$T/local-quick" --jobs 2 --quiet >/dev/null
# shellcheck disable=SC2086
"$BIN" sweep $LONG --out "$T/local-long" --jobs 2 --quiet >/dev/null

# --- 1. a job array into one shared folder ---------------------------------------------
t=$(date +%s)
J=$(submit "$QUICK" "$T/array" quick)
note "array $J: SWEEP_ARGS='$QUICK' SWEEP_DIR=$T/array sbatch --array=1-2 --cpus-per-task=1 docs/slurm-sweep.sh"
wait_array "$J" 120
all_completed "$J"
# shellcheck disable=SC2086
again=$("$BIN" sweep $QUICK --out "$T/array" --quiet)
case $again in *"ran 0 points, skipped 6 already finished; 6 of 6 grid points"*) ;; *) fail "rerun after the array: $again" ;; esac
same_results "$T/local-quick" "$T/array"
note "array $J: both tasks COMPLETED in $(($(date +%s) - t)) s; the merged folder is byte-identical to the local sweep"

# --- 2. SIGTERM mid-point, requeue, resume ---------------------------------------------
t=$(date +%s)
J=$(submit "$LONG --checkpoint-every-steps 20000" "$T/cut" cut)
note "array $J: the long grid, to be stopped mid-point"
t0=$(date +%s)
until [ "$(find "$T/cut/checkpoints" -name checkpoint.bin 2>/dev/null | wc -l)" -ge 2 ]; do
    [ $(($(date +%s) - t0)) -lt 120 ] || fail "the two tasks never were inside a point together"
    sleep 0.05
done
scancel --signal=TERM "$J"
note "array $J: scancel --signal=TERM while both tasks were inside a point"
wait_array "$J" 180
all_completed "$J"
same_results "$T/local-long" "$T/cut"
stops=0
resumes=0
for log in "$T"/logs/cut-"$J"-*.out; do
    grep -q "^stopped: SIGTERM: [12] points\? in flight saved" "$log" || fail "$log: no stop:$(cat "$log")"
    grep -q "^requeueing task" "$log" || fail "$log: not requeued:$(cat "$log")"
    # Each point the stop names at t = X resumes from its checkpoint at that same t = X.
    for at in $(grep "^stopped:" "$log" | grep -o 'rho_l=[0-9.]*_rho_s=[0-9.]* at t = [0-9.]* s' \
        | sed 's/ at t = /@/; s/ s$//'); do
        key=${at%@*}
        grep -q "^resuming $key from its checkpoint at t = ${at#*@} s (step " "$log" \
            || fail "$log: $key stopped at t = ${at#*@} s but did not resume there:$(cat "$log")"
        stops=$((stops + 1))
    done
    resumes=$((resumes + $(grep -c "^resuming " "$log")))
done
[ "$stops" -ge 2 ] && [ "$resumes" = "$stops" ] || fail "$stops points stopped, $resumes resumed"
restarts=$(scontrol -o show job "$J" | grep -o 'Restarts=[0-9]*' | paste -sd' ')
[ "$restarts" = "Restarts=1 Restarts=1" ] || fail "array $J: each task should have been requeued once: $restarts"
note "array $J: both tasks requeued themselves once; the $stops points in flight resumed from the checkpoints SIGTERM saved; done in $(($(date +%s) - t)) s, byte-identical to the uninterrupted sweep"
echo "--- the log of task 1:"
sed 's/^/    /' "$T/logs/cut-$J-1.out"

# --- 2b. stop only the task that runs under the array's own job ID -------------------------
# One task of an array has the array's ID as its SLURM_JOB_ID, and requeueing that ID
# requeues every task of the array. Stopping just that task must requeue it alone: the
# other task finishes undisturbed, never stopped and never restarted.
t=$(date +%s)
J=$(submit "$LONG --checkpoint-every-steps 20000" "$T/one" one)
t0=$(date +%s)
until [ "$(find "$T/one/checkpoints" -name checkpoint.bin 2>/dev/null | wc -l)" -ge 2 ]; do
    [ $(($(date +%s) - t0)) -lt 120 ] || fail "array $J: the two tasks never were inside a point together"
    sleep 0.05
done
own=$(scontrol -o show job "$J" | grep "^JobId=$J " | grep -o 'ArrayTaskId=[0-9]*' | cut -d= -f2)
case $own in 1 | 2) ;; *) fail "array $J: no task runs as job $J: $(scontrol -o show job "$J")" ;; esac
other=$((3 - own))
scancel --signal=TERM "${J}_${own}"
note "array $J: task $own runs as job $J itself; scancel --signal=TERM ${J}_${own} only"
wait_array "$J" 180
all_completed "$J"
same_results "$T/local-long" "$T/one"
grep -q "^requeueing task $own" "$T/logs/one-$J-$own.out" \
    || fail "array $J: task $own did not requeue itself:$(cat "$T/logs/one-$J-$own.out")"
if grep -q "^stopped:\|^requeueing\|^resuming" "$T/logs/one-$J-$other.out"; then
    fail "array $J: task $other was stopped with task $own:$(cat "$T/logs/one-$J-$other.out")"
fi
restarts() { scontrol -o show job "$J" | grep "ArrayTaskId=$1 " | grep -o 'Restarts=[0-9]*'; }
[ "$(restarts "$own") $(restarts "$other")" = "Restarts=1 Restarts=0" ] \
    || fail "array $J: task $own should restart once and task $other never: $(restarts "$own"), $(restarts "$other")"
note "array $J: task $own requeued itself alone; task $other ran through; done in $(($(date +%s) - t)) s, byte-identical"

# --- 3. GNU parallel, docs/cluster.md's lines with this host as the one login -----------
t=$(date +%s)
echo ":" >"$T/hosts.txt"
cd "$T"
# shellcheck disable=SC2086
parallel --sshloginfile hosts.txt --jobs 1 \
    "$BIN" sweep $QUICK --out "$T/parallel-shared" --jobs 2 --shard {}/2 --quiet ::: 1 2 >/dev/null
same_results "$T/local-quick" "$T/parallel-shared"
# shellcheck disable=SC2086
parallel --sshloginfile hosts.txt --jobs 1 --return quick-shard{} --cleanup \
    "$BIN" sweep $QUICK --out quick-shard{} --jobs 2 --shard {}/2 --quiet ::: 1 2 >/dev/null
"$BIN" merge --out quick quick-shard1 quick-shard2 >/dev/null
same_results "$T/local-quick" "$T/quick"
cd "$ROOT"
note "GNU parallel $(parallel --version | head -n1 | awk '{print $3}'): the shared folder, and two shard folders merged, both byte-identical, in $(($(date +%s) - t)) s"

note "all Slurm and GNU parallel checks passed in $(($(date +%s) - START)) s"
