#!/usr/bin/env bash
# Installs what the build and the tests need beyond the Rust toolchain and gcc: a Python virtual
# environment in .venv with the pinned tools of the Python package (maturin to build it;
# gymnasium, numpy, pytest and tensorboard to test it; python/requirements-test.txt). Every Rust
# dependency is a crate fetched by cargo. Safe to run again: an existing .venv is brought up to
# the pins, not rebuilt.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo >/dev/null || { echo "setup: cargo not found; install Rust (rustup) first" >&2; exit 1; }

apt_install() {
    command -v apt-get >/dev/null || { echo "setup: $* missing and no apt-get to install it" >&2; exit 1; }
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
}
command -v python3 >/dev/null || apt_install python3
# Debian splits venv and ensurepip into python3-venv.
python3 -c "import venv, ensurepip" 2>/dev/null || apt_install python3-venv

[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r python/requirements-test.txt
