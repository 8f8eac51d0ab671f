#!/usr/bin/env bash
# The GPU check, for a machine with an NVIDIA GPU and the CUDA toolkit (run it when one is
# lent; each step under its own time limit, 10 minutes at most in all): builds ficl with the
# `cuda` feature, runs `ficl bench agent --device cuda` at 64×64 (default network) and at
# 256×256 (default and IMPALA networks), and a short `ficl train` of the thesis-scale FICL
# config (configs/paper/ficl.toml) on the GPU. Every figure goes to $OUT (default
# gpu-check-out/) with `nvidia-smi`'s description of the card, so the docs can cite them.
#
#   bash scripts/gpu-check.sh            # OUT=gpu-check-out
#   OUT=/some/dir bash scripts/gpu-check.sh
set -euo pipefail
cd "$(dirname "$0")/.."
out="${OUT:-gpu-check-out}"
mkdir -p "$out"
log() { echo "gpu-check: $*" | tee -a "$out/gpu-check.log"; }

command -v nvidia-smi >/dev/null || { log "no nvidia-smi: not a CUDA machine"; exit 1; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$out/gpu.txt"
git rev-parse --short HEAD > "$out/commit.txt" 2>/dev/null || true

start=$(date +%s)
log "building with --features cuda"
timeout 240 cargo build --release -p ficl --features cuda 2>&1 | tail -3 | tee -a "$out/gpu-check.log"
ficl=target/release/ficl
log "build: $(( $(date +%s) - start )) s"

step() { # name, limit in seconds, command...
    local name=$1 limit=$2; shift 2
    local t=$(date +%s)
    if timeout "$limit" "$@" >"$out/$name.txt" 2>&1; then
        log "$name: ok in $(( $(date +%s) - t )) s"
    else
        log "$name: FAILED or over ${limit} s (see $out/$name.txt)"
    fi
}
step bench-agent-cuda-64 60 "$ficl" bench agent --device cuda --size 64 --skip-impala
step bench-agent-cuda-256 120 "$ficl" bench agent --device cuda --size 256 --reps 6
step bench-agent-flex-64 60 "$ficl" bench agent --device flex --size 64 --skip-impala
step train-paper-cuda 120 "$ficl" train --config configs/paper/ficl.toml --no-progress \
    --out "$out/runs" --set run.device=cuda --set run.budget.train_seconds=60 \
    --set run.eval_every=2 --set run.eval_episodes=4
log "total: $(( $(date +%s) - start )) s; figures in $out/"
