#!/usr/bin/env bash
# A real full disk: a fixed-cost smoke training (configs/smoke.toml's ficl, bit-
# identical runs) whose run directory is on a size-limited tmpfs that fills mid-run. It must stop
# with an error that says the disk is full, keep its last checkpoint and the CSV rows up to it,
# and, after the tmpfs is enlarged, `--resume` must finish with the same CSV logs as an
# uninterrupted run on an ordinary disk. Needs root (mount); CI's injected ENOSPC tests
# (crates/faults/tests/reliability.rs) cover the same write points without it.
#   bash scripts/disk-full.sh [SIZE]   # tmpfs size, default 420k
set -euo pipefail
cd "$(dirname "$0")/.."
[ "$(id -u)" = 0 ] || { echo "disk-full: needs root to mount a tmpfs" >&2; exit 1; }
size="${1:-420k}"
ficl=target/release/ficl
[ -x "$ficl" ] || cargo build --release -p ficl
work="$(mktemp -d)"
mnt="$work/small"
mkdir -p "$mnt" "$work/whole"
trap 'umount "$mnt" 2>/dev/null || true; rm -rf "$work"' EXIT
mount -t tmpfs -o size="$size" tmpfs "$mnt"

fixed='run.cost_regime={ sample_s_per_step = { LF1 = 0.001, LF2 = 0.002, HF = 0.005 }, update_s_per_step = 0.0001 }'
train() {
    "$ficl" train --no-progress --method ficl --seed 6 --config configs/smoke.toml \
        --set "$fixed" --set ppo.anneal_lr=false --set run.budget.iterations=12 "$@"
}
train --out "$work/whole" >/dev/null
set +e
train --out "$mnt" >"$work/full.out" 2>"$work/full.err"
rc=$?
set -e
dir="$(ls -d "$mnt"/*/ | head -1)"
echo "full disk: exit $rc; $(grep -m1 -i 'disk is full' "$work/full.err" || echo 'no disk-full message')"
[ "$rc" != 0 ] || { echo "disk-full: the run did not fill $size; pass a smaller size" >&2; exit 1; }
grep -qi 'disk is full' "$work/full.err" || { cat "$work/full.err" >&2; exit 1; }
ls "$dir/checkpoints/last.ckpt" >/dev/null
rows=$(( $(wc -l <"$dir/iterations.csv") - 1 ))
echo "kept: last.ckpt and $rows iteration rows; $(df -h "$mnt" | tail -1 | awk '{print $3 " of " $2 " used"}')"
mount -o remount,size=64m "$mnt"
"$ficl" train --no-progress --resume "$dir" >/dev/null
whole="$(ls -d "$work/whole"/*/ | head -1)"
for f in iterations.csv teacher.csv eval.csv; do
    cmp "$whole/$f" "$dir/$f" || { echo "disk-full: $f differs from the uninterrupted run" >&2; exit 1; }
done
echo "resumed after freeing space: iterations.csv, teacher.csv, eval.csv equal to the uninterrupted run"
