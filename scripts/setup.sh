#!/usr/bin/env bash
# Installs what the build needs beyond the Rust toolchain and gcc. Currently nothing: every
# dependency is a pure-Rust crate fetched by cargo. Kept so the README's commands stay stable when
# a system package becomes necessary.
set -euo pipefail
command -v cargo >/dev/null || { echo "setup: cargo not found; install Rust (rustup) first" >&2; exit 1; }
