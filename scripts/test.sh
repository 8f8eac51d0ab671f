#!/usr/bin/env bash
# Runs every test: the Rust workspace, then the Python package, built from this checkout into
# .venv (made by scripts/setup.sh) and tested with pytest. The release `ficl` binary that the
# cargo tests build is what the Python teacher-parity test runs `ficl teacher replay` with.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/python ] || { echo "test: no .venv; run scripts/setup.sh first" >&2; exit 1; }

cargo test --workspace --release

export PATH="$PWD/.venv/bin:$PATH"
# No build isolation: maturin comes from .venv, and cargo reuses target/ from the tests above.
pip install --quiet --disable-pip-version-check --no-build-isolation --no-deps --force-reinstall ./python
pip check --disable-pip-version-check
pytest python/tests
