"""Scenario presets by name: ``make_vec(scenario=...)``, ``gymnasium.make("ficl/DroneSeeing-v0")``,
``ficl.scenarios()``; the presets are compiled in, so only the last test reads the checkout."""

import tomllib

import gymnasium
import numpy as np
import pytest

import ficl
from conftest import REPO


def test_scenarios_lists_the_presets_with_what_they_are():
    s = ficl.scenarios()
    assert set(s) == {"thesis", "seeing"}
    assert "40 m up" in s["seeing"] and "decision interval 4" in s["seeing"]


def run_to_the_end(env, seed=0):
    """(steps, time_limit) of one episode with zero actions."""
    env.reset(seed=seed)
    for steps in range(1, 100_000):
        _, _, terminated, truncated, info = env.step(np.zeros(5, np.float32))
        if terminated or truncated:
            return steps, info["time_limit"]


def test_the_seeing_scenario_decides_every_4_physics_steps():
    seeing = ficl.make(scenario="seeing", image_size=8, difficulty="near")
    every_step = ficl.make(
        scenario="seeing", image_size=8, difficulty="near", config={"drone": {"decision_interval": 1}}
    )
    steps4, limit4 = run_to_the_end(seeing)
    steps1, limit1 = run_to_the_end(every_step)
    assert (steps4, steps1) == (limit4, limit1)
    # The same episode (one seed): Tmax in physics steps, counted in decisions of 4.
    assert limit4 == -(-limit1 // 4)
    # The told-target noise of ±150 m: far beyond the thesis task's ±30 m.
    thesis = ficl.make(scenario="thesis", image_size=8, difficulty="near")
    offsets = [abs(ficl.make(scenario="seeing", image_size=8, seed=s).reset(seed=s)[0]["state"][1]) for s in range(8)]
    thesis_offsets = [abs(thesis.reset(seed=s)[0]["state"][1]) for s in range(8)]
    assert max(offsets) > 40 and max(thesis_offsets) <= 35


def test_gymnasium_make_builds_the_seeing_task():
    env = gymnasium.make("ficl/DroneSeeing-v0", image_size=16)
    obs, _ = env.reset(seed=3)
    direct, _ = ficl.make(scenario="seeing", image_size=16).reset(seed=3)
    np.testing.assert_array_equal(obs["image"], direct["image"])
    np.testing.assert_array_equal(obs["state"], direct["state"])
    vec = gymnasium.make_vec("ficl/DroneSeeing-v0", num_envs=2, vectorization_mode="vector_entry_point", image_size=16)
    vobs, _ = vec.reset(seed=3)
    np.testing.assert_array_equal(vobs["image"][0], direct["image"])


def test_a_config_is_merged_over_the_scenario():
    base = ficl.make_vec(scenario="seeing", num_envs=1, image_size=16)
    level = ficl.make_vec(scenario="seeing", num_envs=1, image_size=16, config={"render": {"mount_pitch_deg": 0.0}})
    a, _ = base.reset(seed=1)
    b, _ = level.reset(seed=1)
    np.testing.assert_array_equal(a["state"], b["state"])
    assert not np.array_equal(a["image"], b["image"])


def test_a_bad_scenario_is_an_exception_naming_the_scenarios():
    with pytest.raises(ValueError, match=r'scenario must be one of thesis, seeing \(got "seing"\)'):
        ficl.make_vec(scenario="seing", num_envs=1, image_size=8)
    with pytest.raises(TypeError, match="scenario must be a name"):
        ficl.make_vec(scenario=3, num_envs=1, image_size=8)


@pytest.mark.skipif(not (REPO / "configs" / "scenario").is_dir(), reason="needs the repository's configs/")
def test_the_seeing_preset_is_the_files_of_configs_scenario():
    def merge(dst, over):
        for k, v in over.items():
            if isinstance(v, dict) and isinstance(dst.get(k), dict):
                merge(dst[k], v)
            else:
                dst[k] = v

    tables: dict = {}
    for name in ["student-env.toml", "seeing.toml", "mounted-camera.toml"]:
        merge(tables, tomllib.loads((REPO / "configs" / "scenario" / name).read_text()))
    from_files = ficl.make_vec(num_envs=2, image_size=16, config=tables)
    preset = ficl.make_vec(scenario="seeing", num_envs=2, image_size=16)
    a, _ = from_files.reset(seed=5)
    b, _ = preset.reset(seed=5)
    actions = np.random.default_rng(0).uniform(-1, 1, (20, 2, 5)).astype(np.float32)
    for act in actions:
        for k in ("image", "state"):
            np.testing.assert_array_equal(a[k], b[k])
        a, *_ = from_files.step(act)
        b, *_ = preset.step(act)
