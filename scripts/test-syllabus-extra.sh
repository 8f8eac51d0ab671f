#!/usr/bin/env bash
# Installs the package's `[syllabus]` extra into a fresh virtual environment (its own, in a
# temporary folder) and runs the Syllabus tests there: `import syllabus.core` must work, which
# it does only if the extra brings matplotlib and scipy (syllabus-rl imports both at run time
# without declaring them). Not part of .ci/run: it downloads torch and ray (several GB, many
# minutes). Run it by hand after changing the extras: `bash scripts/test-syllabus-extra.sh`.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="$(mktemp -d)/venv"
trap 'rm -rf "$(dirname "$venv")"' EXIT
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check "./python[syllabus,test]"
"$venv/bin/python" -c "import syllabus.core, ficl.syllabus; assert ficl.syllabus.HAVE_SYLLABUS"
"$venv/bin/pytest" -q python/tests/test_syllabus.py
