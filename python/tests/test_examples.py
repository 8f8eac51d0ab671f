"""The Python examples of ``examples/python/`` run (they need the checkout; the SB3 one also SB3
and torch, which CI keeps out: it is skipped, saying so, where they are missing)."""

import importlib.util
import subprocess
import sys

import pytest

from conftest import REPO

EXAMPLES = REPO / "examples" / "python"
needs_checkout = pytest.mark.skipif(not EXAMPLES.is_dir(), reason="needs the repository's examples/python/")


@needs_checkout
def test_the_seeing_depth_example_writes_rgb_depth_and_segmentation_pngs(tmp_path):
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "seeing_depth.py"), "--out", str(tmp_path), "--steps", "20", "--every", "10", "--image-size", "32"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    pngs = sorted(tmp_path.glob("*.png"))
    assert [p.name for p in pngs] == [f"env{i}-step{s:04d}.png" for i in range(2) for s in (0, 10, 20)]
    for p in pngs:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        assert (width, height) == (3 * 32 + 4, 32)  # RGB | depth | segmentation
    assert "classes seen: sky, ground" in out


@needs_checkout
def test_the_sb3_example_trains_a_few_steps():
    for module in ("stable_baselines3", "torch"):
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"{module} is not installed (CI keeps torch out); the SB3 example needs it")
    subprocess.run(
        [sys.executable, str(EXAMPLES / "sb3_ppo.py"), "--timesteps", "256", "--num-envs", "2", "--image-size", "16", "--n-steps", "64", "--batch-size", "64"],
        check=True,
        timeout=600,
    )
