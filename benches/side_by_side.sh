#!/usr/bin/env bash
# Side-by-side timing of ficl-agent's default network: burn (`ficl bench agent`) vs PyTorch
# (benches/torch_default_net.py, the same network op for op), in one session, on the CPU.
#
# Usage (from anywhere inside the repository):
#   PYTHON=/path/to/python benches/side_by_side.sh [--size 64] [--reps 12] [--threads 2]
#
#   PYTHON   interpreter with torch and numpy (default: python3). To get one:
#              python3 -m venv /tmp/torchvenv && /tmp/torchvenv/bin/pip install torch numpy
#            then PYTHON=/tmp/torchvenv/bin/python benches/side_by_side.sh
#   --size   image height and width (default 64, the default image size; configs/base.toml)
#   --reps   repetitions per timing, passed to both sides (default 12, as `ficl bench agent`)
#   --threads  torch.set_num_threads for PyTorch (default 2 = this machine's cores; burn's
#            flex backend uses every core it is given)
#   --train-iterations N  outer iterations of the end-to-end run (`ficl bench train` on
#            configs/hf-noncl.toml at decision interval 1, issue 24's reference workload: far/HF,
#            8 envs, 4 epochs x minibatch 64; default 8, ~10k decisions each; 0 skips it)
#   --from DIR  build and run nothing: print the table from burn.txt and torch.txt saved in DIR
#
# What it does:
#   1. cargo build --release -p ficl
#   2. target/release/ficl bench agent --size S --reps R --skip-impala   (burn figures)
#   3. $PYTHON benches/torch_default_net.py --size S --reps R --threads T (PyTorch figures)
#   4. prints a table of both and the ratio burn/torch for inference at batch 1 and 16, the PPO
#      training step at minibatch 64 and end-to-end learner throughput (torch/burn there, so
#      that > 1 always means burn is slower). Issue 7's goal: inference and training ratios
#      <= 1.5, also at run.num_envs (configs/base.toml; 8 at the time of writing), which
#      `ficl bench agent --batch N` times besides 1 and 16.
#
# Both programs measure the same things (see the docstring of torch_default_net.py and
# crates/agent/src/bench.rs): `act` on raw observations (normalise, u8->f32, forward, sample,
# log-prob) and a PPO update of 8 minibatches of 64 divided by 8. Timings on a shared machine
# are noisy: the script prints the load average before and after; rerun when it is high.
# The raw outputs are kept in $OUTDIR (default: a fresh mktemp -d directory).
set -euo pipefail

SIZE=64
REPS=12
THREADS=2
FROM=""
TRAIN_ITERATIONS=8
while [[ $# -gt 0 ]]; do
    case "$1" in
        --size) SIZE="$2"; shift 2 ;;
        --reps) REPS="$2"; shift 2 ;;
        --threads) THREADS="$2"; shift 2 ;;
        --from) FROM="$2"; shift 2 ;;
        --train-iterations) TRAIN_ITERATIONS="$2"; shift 2 ;;
        -h|--help) sed -n '2,/^set /{/^set /!p}' "$0"; exit 0 ;;
        *) echo "unknown argument: $1 (see --help)" >&2; exit 2 ;;
    esac
done

PYTHON="${PYTHON:-python3}"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
if [[ -n "$FROM" ]]; then OUTDIR="$FROM"; else OUTDIR="${OUTDIR:-$(mktemp -d)}"; fi
mkdir -p "$OUTDIR"

NUM_ENVS="$(sed -n 's/^num_envs *= *\([0-9]*\).*/\1/p' configs/base.toml | head -1)"
NUM_ENVS="${NUM_ENVS:-16}"
BATCHES="1,16"
[[ "$NUM_ENVS" != 1 && "$NUM_ENVS" != 16 ]] && BATCHES="1,$NUM_ENVS,16"

if [[ -z "$FROM" ]]; then
    if ! "$PYTHON" -c 'import torch, numpy' >/dev/null 2>&1; then
        cat >&2 <<EOF
error: '$PYTHON' cannot import torch and numpy. Install them in a virtual environment:
    python3 -m venv /tmp/torchvenv && /tmp/torchvenv/bin/pip install torch numpy
and rerun with PYTHON=/tmp/torchvenv/bin/python $0
EOF
        exit 1
    fi

    echo "== cargo build --release -p ficl"
    cargo build --release -p ficl

    echo "$(date -u '+%Y-%m-%d %H:%M UTC'); $(nproc) cores; load before: $(cut -d' ' -f1-3 /proc/loadavg)" \
        >"$OUTDIR/load.txt"
    echo "== $(cat "$OUTDIR/load.txt")"
    echo "== target/release/ficl bench agent --size $SIZE --reps $REPS --skip-impala"
    target/release/ficl bench agent --size "$SIZE" --reps "$REPS" --batch "$NUM_ENVS" --skip-impala | tee "$OUTDIR/burn.txt"
    echo "== $PYTHON benches/torch_default_net.py --size $SIZE --reps $REPS --threads $THREADS --batches $BATCHES"
    "$PYTHON" benches/torch_default_net.py --size "$SIZE" --reps "$REPS" --threads "$THREADS" \
        --batches "$BATCHES" | tee "$OUTDIR/torch.txt"
    if [[ "$TRAIN_ITERATIONS" != 0 ]]; then
        echo "== target/release/ficl bench train --config configs/hf-noncl.toml --set drone.decision_interval=1 --iterations $TRAIN_ITERATIONS"
        target/release/ficl bench train --config configs/hf-noncl.toml --set drone.decision_interval=1 \
            --iterations "$TRAIN_ITERATIONS" | tee "$OUTDIR/train.txt"
    fi
    echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)" >>"$OUTDIR/load.txt"
fi
LOAD="$(awk 'NR > 1 { printf "; " } { printf "%s", $0 }' "$OUTDIR/load.txt" 2>/dev/null || echo 'load not recorded')"
THREADS="$(sed -n 's/.* threads=\([0-9]*\).*/\1/p' "$OUTDIR/torch.txt" | head -1)"

# burn: the `default` row of the table: name MFLOP params infer_b1 [infer_bN] infer_b16 train_b64
# (outputs saved before the bN column existed have 6 fields).
B_BN=""
read -r -a B_ROW < <(grep -E '^default ' "$OUTDIR/burn.txt") || true
if [[ "${#B_ROW[@]}" -ge 7 ]]; then
    B_PARAMS="${B_ROW[2]}" B_B1="${B_ROW[3]}" B_BN="${B_ROW[4]}" B_B16="${B_ROW[5]}" B_TRAIN="${B_ROW[6]}"
else
    B_PARAMS="${B_ROW[2]:-}" B_B1="${B_ROW[3]:-}" B_B16="${B_ROW[4]:-}" B_TRAIN="${B_ROW[5]:-}"
fi
B_LEARN="$(sed -n 's/^learner: \([0-9.]*\) samples\/s$/\1/p' "$OUTDIR/burn.txt")"
tv() { sed -n "s/.*[ ]$1=\([0-9.]*\).*/\1/p" "$OUTDIR/torch.txt" | head -1; }
T_PARAMS="$(tv params)"
T_B1="$(tv infer_b1_ms)"
T_B16="$(tv infer_b16_ms)"
T_BN="$(tv "infer_b${NUM_ENVS}_ms")"
T_TRAIN="$(tv train_b64_ms)"
T_LEARN="$(tv learner_samples_per_s)"
for v in B_PARAMS B_B1 B_B16 B_TRAIN B_LEARN T_PARAMS T_B1 T_B16 T_TRAIN T_LEARN; do
    if [[ -z "${!v}" ]]; then
        echo "error: could not parse $v from the outputs in $OUTDIR" >&2
        exit 1
    fi
done
if [[ "$B_PARAMS" != "$T_PARAMS" ]]; then
    echo "warning: parameter counts differ (burn $B_PARAMS, torch $T_PARAMS): not the same network" >&2
fi

ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", a / b }'; }
f2() { awk -v a="$1" 'BEGIN { printf "%.2f", a }'; }
row() { printf '%-32s %10s %10s %8s %s\n' "$@"; }
echo
echo "== side by side: default network, ${SIZE}x${SIZE}, params burn $B_PARAMS / torch $T_PARAMS (torch threads $THREADS)"
echo "== $LOAD"
row "measurement" "burn" "torch" "ratio" ""
row "infer b1 (ms)" "$(f2 "$B_B1")" "$(f2 "$T_B1")" "$(ratio "$B_B1" "$T_B1")" "burn/torch"
if [[ "$BATCHES" == *",$NUM_ENVS,"* ]]; then
    if [[ -n "$B_BN" ]]; then
        row "infer b$NUM_ENVS = run.num_envs (ms)" "$(f2 "$B_BN")" "$(f2 "$T_BN")" "$(ratio "$B_BN" "$T_BN")" "burn/torch"
    else
        row "infer b$NUM_ENVS = run.num_envs (ms)" "n/a" "$(f2 "$T_BN")" "n/a" "(not in these burn outputs)"
    fi
fi
row "infer b16 (ms)" "$(f2 "$B_B16")" "$(f2 "$T_B16")" "$(ratio "$B_B16" "$T_B16")" "burn/torch"
row "train step b64 (ms)" "$(f2 "$B_TRAIN")" "$(f2 "$T_TRAIN")" "$(ratio "$B_TRAIN" "$T_TRAIN")" "burn/torch"
row "learner (samples/s)" "$B_LEARN" "$T_LEARN" "$(ratio "$T_LEARN" "$B_LEARN")" "torch/burn"
if [[ -s "$OUTDIR/train.txt" ]]; then
    E2E="$(sed -n 's/^end_to_end: \([0-9.]*\) decisions\/s$/\1/p' "$OUTDIR/train.txt")"
    UPD="$(sed -n 's/.*update: \([0-9.]*\) ms\/decision.*/\1/p' "$OUTDIR/train.txt")"
    SMP="$(sed -n 's/^sampling: \([0-9.]*\) ms\/decision.*/\1/p' "$OUTDIR/train.txt")"
    row "end to end k=1 (decisions/s)" "${E2E:-?}" "n/a" "" "ficl bench train (no torch twin)"
    row "  sampling / update (ms/dec.)" "${SMP:-?} / ${UPD:-?}" "" "" ""
fi
echo "(goal, issue 7: inference and train ratios <= 1.5; burn learner >= 600 samples/s; raw outputs in $OUTDIR)"
