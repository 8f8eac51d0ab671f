#!/usr/bin/env bash
# The seeing task's staged student (README.md, "Near first, then far"): HF non-CL with its camera
# mounted 30° down, trained on near/HF for 100k decisions, then from that checkpoint on far/HF
# for 500k more, under the seeing study's evaluation settings.
# With NEAR_UNTIL=0.9 the near stage instead runs until a periodic evaluation (32 fresh near
# episodes) succeeds in ≥ 90% of them, for at most NEAR_STEPS decisions (default 100000), into
# explore-near-mount-until/ and explore-staged-mount-until/.
# Usage: [NEAR_UNTIL=R] [NEAR_STEPS=N] staged.sh SEED [OUT [MORE ficl train FLAGS, e.g. --set run.threads=1]].
set -euo pipefail
seed=${1:?usage: staged.sh SEED [OUT [FLAGS]]}
out=${2:-docs/results/2026-12-18-seeing}
shift $(($# < 2 ? $# : 2))
ficl=${FICL:-target/release/ficl}
near_steps=${NEAR_STEPS:-100000}
gate=()
if [ -n "${NEAR_UNTIL:-}" ]; then gate=(--set run.budget.eval_success="$NEAR_UNTIL"); fi
suffix=${NEAR_UNTIL:+-until}
common=(--config configs/seeing/hf-noncl.toml --set render.mount_pitch_deg=-30
  --set run.cost_regime=thesis --set run.eval_every=1000 --set run.eval_every_env_steps=25000
  --set run.eval_episodes=32 --set run.heldout_episodes=100 --seed "$seed" --no-progress "$@")
"$ficl" train "${common[@]}" --set 'curriculum.difficulties=["near"]' \
  --set run.budget.env_steps="$near_steps" "${gate[@]}" --out "$out/explore-near-mount$suffix"
near=$(ls -td "$out/explore-near-mount$suffix"/*__seed"$seed"__*/ | head -1)
"$ficl" train "${common[@]}" --set run.init_checkpoint="${near}checkpoints/last.ckpt" \
  --set run.budget.env_steps=500000 --out "$out/explore-staged-mount$suffix"
