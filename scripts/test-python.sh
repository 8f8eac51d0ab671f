#!/usr/bin/env bash
# Tests the Python package: built from this checkout into .venv (made by scripts/setup.sh) and
# tested with pytest. Run it after `cargo test --workspace --release`: the release `ficl` binary
# those tests build is what the teacher-parity and TensorBoard tests run.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/python ] || { echo "test: no .venv; run scripts/setup.sh first" >&2; exit 1; }

export PATH="$PWD/.venv/bin:$PATH"
# No build isolation: maturin comes from .venv, and cargo reuses target/ from the cargo tests.
pip install --quiet --disable-pip-version-check --no-build-isolation --no-deps --force-reinstall ./python
pip check --disable-pip-version-check
pytest python/tests
