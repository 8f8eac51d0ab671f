#!/usr/bin/env bash
# Runs the smoke comparison as a Slurm job array on a throwaway single-node cluster on this
# machine, and checks the merged report: what `ficl compare --launcher slurm` does on a real
# cluster, end to end. Installs Debian's slurm-wlm and munge if missing (needs root and apt),
# starts munged, slurmctld and slurmd bound to 127.0.0.1 with a minimal slurm.conf written to a
# temporary folder, submits `configs/smoke.toml` (6 tasks), waits for the array and the report
# job, checks that the report covers every method with both seeds, and stops the daemons it
# started. Needs a release build of `ficl`: it reuses target/release/ficl when no source is newer
# (as after `cargo test --workspace --release`, whose feature set differs from `-p ficl`'s and
# would otherwise mean a second build), else builds one. Takes a few minutes.
#
#   bash scripts/slurm-smoke.sh            # leaves nothing running; prints the report's path
#   bash scripts/slurm-smoke.sh --if-possible   # (CI) skip, saying why, without root or apt
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
if [ "${1:-}" = "--if-possible" ]; then
    why=""
    [ "$(id -u)" = 0 ] || why="not root (munged, slurmctld and slurmd need it)"
    command -v slurmctld >/dev/null || command -v apt-get >/dev/null || why="no slurm-wlm and no apt-get to install it"
    if [ -n "$why" ]; then echo "slurm-smoke: skipped: $why"; exit 0; fi
fi

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi
ficl="$root/target/release/ficl"
if [ ! -x "$ficl" ] || [ -n "$(find crates Cargo.toml Cargo.lock -newer "$ficl" -print -quit)" ]; then
    cargo build --release -p ficl
fi

work=$(mktemp -d /tmp/ficl-slurm.XXXXXX)
chmod 755 "$work"
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    [ -f "$work/munged.pid" ] && kill "$(cat "$work/munged.pid")" 2>/dev/null || true
    sleep 1
}
trap cleanup EXIT

# munge: its own key (mode 0400, owned by the munge user) and socket in the work folder.
mkdir -p "$work/munge"
chown munge:munge "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chown munge:munge "$work/munge/munge.key"
chmod 0400 "$work/munge/munge.key"
mkdir -p /run/munge && chown munge:munge /run/munge
if pgrep -x munged >/dev/null; then
    echo "slurm-smoke: using the munged that is already running"
else
    runuser -u munge -- munged --force --key-file="$work/munge/munge.key" \
        --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" \
        --seed-file="$work/munge/seed"
    cp "$work/munge/munged.pid" "$work/munged.pid"
fi

# slurm.conf: one node (this machine, as slurmd -C sees it), no cgroups, no accounting.
node_line=$(slurmd -C | head -1)
cpus=$(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<<"$node_line")
mem=$(sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' <<<"$node_line")
mkdir -p "$work/spool/ctld" "$work/spool/d" "$work/log"
export SLURM_CONF="$work/slurm.conf"
cat >"$SLURM_CONF" <<CONF
ClusterName=ficl-smoke
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
CryptoType=crypto/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmctldPort=6817
SlurmdPort=6818
StateSaveLocation=$work/spool/ctld
SlurmdSpoolDir=$work/spool/d
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=smoke Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
export MUNGE_SOCKET=/run/munge/munge.socket.2
slurmctld -D -c -f "$SLURM_CONF" >"$work/log/slurmctld.out" 2>&1 &
pids+=($!)
sleep 2
slurmd -D -f "$SLURM_CONF" >"$work/log/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 60); do
    state=$(sinfo -h -N -o %t 2>/dev/null | head -1 || true)
    [ "$state" = "idle" ] && break
    sleep 1
done
[ "$state" = "idle" ] || { echo "slurm-smoke: the node did not come up (state '$state')" >&2; tail -20 "$work/log/"*.log >&2; exit 1; }

start=$(date +%s)
out="$work/out"
"$ficl" compare --config configs/smoke.toml --launcher slurm --out "$out" \
    --slurm-cpus 1 --slurm-mem 2G --slurm-time 00:10:00 | tee "$work/submit.txt"
report_job=$(sed -n 's/.*report job \([0-9]*\).*/\1/p' "$work/submit.txt")
[ -n "$report_job" ] || { echo "slurm-smoke: no report job id in the submit output" >&2; exit 1; }
for _ in $(seq 600); do
    [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
    sleep 1
done
[ -z "$(squeue -h -o %i)" ] || { echo "slurm-smoke: jobs still queued after 10 minutes" >&2; squeue >&2; exit 1; }

report="$out/smoke/report.md"
[ -f "$report" ] || { echo "slurm-smoke: no report at $report" >&2; cat "$out/smoke/slurm/logs/"* >&2; exit 1; }
for m in ficl hf-tscl hf-noncl; do
    grep -q "^| $m | 2 |" "$report" || { echo "slurm-smoke: $m does not have 2 seeds in $report" >&2; exit 1; }
done
if grep -q "## Completeness" "$report"; then
    echo "slurm-smoke: some cells did not finish:" >&2; sed -n '/## Completeness/,/^## Head/p' "$report" >&2; exit 1
fi
echo "slurm-smoke: ok — 6 array tasks and the report job finished in $(( $(date +%s) - start )) s; report: $report"

# Cancelled mid-run and resubmitted: longer runs, the whole array cancelled as soon as
# one cell has a checkpoint, then the same command again; every cell must finish exactly once.
start=$(date +%s)
out2="$work/out2"
long=(--config configs/smoke.toml --launcher slurm --out "$out2" --slurm-cpus 1 --slurm-mem 2G
      --slurm-time 00:10:00 --set run.budget.iterations=30)
"$ficl" compare "${long[@]}" >"$work/submit2.txt"
for _ in $(seq 600); do
    ls "$out2"/smoke/runs/*/checkpoints/last.ckpt >/dev/null 2>&1 && break
    sleep 0.2
done
scancel --quiet "$(sed -n 's/.*array job \([0-9]*\).*/\1/p' "$work/submit2.txt")"
sleep 2
cut=$(ls -d "$out2"/smoke/runs/*/ 2>/dev/null | wc -l)
"$ficl" compare "${long[@]}" >"$work/resubmit.txt"
for _ in $(seq 600); do
    [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
    sleep 1
done
report2="$out2/smoke/report.md"
for m in ficl hf-tscl hf-noncl; do
    for seed in 1 2; do
        n=$(ls -d "$out2/smoke/runs/${m}__smoke__seed${seed}__"*/ 2>/dev/null | wc -l)
        [ "$n" = 1 ] || { echo "slurm-smoke: after cancel and resubmit, $m seed $seed has $n run directories" >&2; exit 1; }
    done
    grep -q "^| $m | 2 |" "$report2" || { echo "slurm-smoke: $m does not have 2 seeds in $report2" >&2; exit 1; }
done
if grep -q "## Completeness" "$report2"; then
    echo "slurm-smoke: after resubmitting, some cells did not finish:" >&2; sed -n '/## Completeness/,/^## Head/p' "$report2" >&2; exit 1
fi
echo "slurm-smoke: ok — the array cancelled with $cut run directories started, resubmitted: every cell finished once ($(( $(date +%s) - start )) s)"
