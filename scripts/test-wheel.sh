#!/usr/bin/env bash
# Builds the Python package as a wheel (`maturin build --release`: abi3, one wheel for every
# CPython >= 3.10, tagged manylinux_2_XX by the glibc of the build machine) and tests it as a user
# without Rust would: installed into a fresh virtual environment with no cargo or rustc on PATH,
# running the package's tests from a copy outside the checkout (the tests that need the checkout
# — configs/, examples/, the `ficl` binary — skip themselves there). Run after scripts/setup.sh;
# `--keep DIR` leaves the wheel in DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/maturin ] || { echo "test-wheel: no .venv with maturin; run scripts/setup.sh first" >&2; exit 1; }
keep=""
if [ "${1:-}" = "--keep" ]; then keep="$2"; fi

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
(cd python && ../.venv/bin/maturin build --release --quiet --out "$work/dist")
wheel="$(ls "$work"/dist/ficl-*.whl)"
echo "test-wheel: built $(basename "$wheel")"
case "$(basename "$wheel")" in
    *-cp310-abi3-manylinux_*_x86_64.whl) ;;
    *) echo "test-wheel: expected an abi3 manylinux wheel, got $(basename "$wheel")" >&2; exit 1 ;;
esac
[ -n "$keep" ] && mkdir -p "$keep" && cp "$wheel" "$keep/"

# A PATH without the Rust toolchain: if anything tried to compile, it would fail here.
clean_path="$work/venv/bin:/usr/local/bin:/usr/bin:/bin"
python3 -m venv "$work/venv"
env PATH="$clean_path" bash -c '! command -v cargo && ! command -v rustc' >/dev/null \
    || { echo "test-wheel: cargo is still on the clean PATH" >&2; exit 1; }
grep -v '^maturin==' python/requirements-test.txt > "$work/requirements.txt"
env PATH="$clean_path" pip install --quiet --disable-pip-version-check --only-binary :all: \
    -r "$work/requirements.txt" "$wheel"
cp -r python/tests "$work/tests"
cd "$work"
env -u CARGO_TARGET_DIR -u FICL_BIN PATH="$clean_path" python -c \
    'import ficl, pathlib; p = pathlib.Path(ficl.__file__).resolve(); assert "site-packages" in p.parts, p; print("test-wheel: ficl", ficl.__version__, "from", p.parent)'
env PATH="$clean_path" python - <<'PY'
import gymnasium, numpy as np, ficl
env = gymnasium.make("ficl/DroneSeeing-v0", config={"drone": {"observations": ["rgb", "depth", "segmentation"]}})
obs, _ = env.reset(seed=0)
for _ in range(5):
    obs, *_ = env.step(env.action_space.sample())
shapes = {k: (v.shape, str(v.dtype)) for k, v in obs.items()}
assert set(shapes) == {"image", "depth", "segmentation", "state"}, shapes
classes = {n for n, c in ficl.SEGMENTATION_CLASSES.items() if (obs["segmentation"] == c).any()}
print("test-wheel: ficl/DroneSeeing-v0 stepped with", shapes, "classes", sorted(classes))
PY
env -u CARGO_TARGET_DIR -u FICL_BIN PATH="$clean_path" python -m pytest -q -rs -p no:cacheprovider tests
