#!/usr/bin/env bash
# The long version of the crash-point tests: every write point of the test run, on
# both schedules, both as a SIGKILL and as a simulated power loss, each resumed and compared
# with an uninterrupted run (crates/faults/tests/reliability.rs says what is compared and the
# closed list of fields allowed to differ). CI runs the same tests on 32 of the points.
#   bash scripts/crash-points.sh   # every point: 236 faults (118 points x kill and power loss),
#                                  # 4 min 30 s on this 2-core machine (2026-12-17), 0 differences
set -euo pipefail
cd "$(dirname "$0")/.."
FICL_CRASH_POINTS=all cargo test --release -p ficl-faults --test reliability crash_points -- \
    --nocapture --test-threads 1
