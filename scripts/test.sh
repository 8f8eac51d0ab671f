#!/usr/bin/env bash
# The project's test command (the README's, and what CI runs after scripts/setup.sh): the Rust
# workspace's tests; the Python package built into .venv and its pytest; the Slurm launcher
# against a one-node Slurm on localhost (skipped, saying why, without root); a check that the
# wgpu backend compiles.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --workspace --release
bash scripts/test-python.sh
bash scripts/slurm-smoke.sh --if-possible
cargo check --release -p ficl --features wgpu
