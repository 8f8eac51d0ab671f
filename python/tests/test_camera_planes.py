"""Depth and segmentation beside the RGB image (``drone.observations``): spaces, values, the
final observation, the single env's checker and the SB3 vector."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ficl
import ficl.sb3
from conftest import make_small

PLANES = {
    "drone": {
        "episode": {"time_limit_factor": 0.3},
        "observations": ["rgb", "depth", "segmentation"],
    }
}


def test_the_class_table_and_the_far_value_are_exported():
    assert ficl.SEGMENTATION_CLASSES == {
        "sky": 0,
        "ground": 1,
        "trunk": 2,
        "canopy": 3,
        "worker": 4,
        "signal_panel": 5,
        "undergrowth": 6,
    }
    assert ficl.DEPTH_FAR == 1000.0


def test_planes_are_in_the_space_and_agree_with_each_other_and_the_rgb_frame():
    env = make_small(num_envs=3, config=PLANES)
    plain = make_small(num_envs=3)
    space = env.single_observation_space
    assert set(space) == {"image", "depth", "segmentation", "state"}
    assert space["depth"].shape == (16, 16) and space["depth"].dtype == np.float32
    assert space["segmentation"].shape == (16, 16) and space["segmentation"].dtype == np.uint8
    assert set(plain.single_observation_space) == {"image", "state"}
    obs, _ = env.reset(seed=2)
    ref, _ = plain.reset(seed=2)
    assert env.observation_space.contains(obs)
    np.testing.assert_array_equal(obs["image"], ref["image"])
    depth, seg = obs["depth"], obs["segmentation"]
    assert depth.shape == (3, 16, 16) and seg.shape == (3, 16, 16)
    assert set(np.unique(seg)) <= set(ficl.SEGMENTATION_CLASSES.values())
    sky = seg == ficl.SEGMENTATION_CLASSES["sky"]
    assert sky.any() and (seg == ficl.SEGMENTATION_CLASSES["ground"]).any()
    # Nothing within reach exactly where the class says sky; everything else is nearer.
    np.testing.assert_array_equal(depth == ficl.DEPTH_FAR, sky)
    assert (depth[~sky] > 0).all() and (depth[~sky] < ficl.DEPTH_FAR).all()
    actions = np.full((3, 5), 0.3, np.float32)
    finals = 0
    for _ in range(60):
        obs, _, terminated, truncated, info = env.step(actions)
        ref, *_ = plain.step(actions)
        np.testing.assert_array_equal(obs["image"], ref["image"])
        assert env.observation_space.contains(obs)
        for i in np.flatnonzero(terminated | truncated):
            final = info["final_obs"][i]
            assert set(final) == {"image", "depth", "segmentation", "state"}
            assert env.single_observation_space.contains(final)
            finals += 1
    assert finals >= 3


def test_the_single_env_passes_gymnasiums_checker_with_planes():
    env = ficl.make(difficulty="near", image_size=16, config=PLANES)
    check_env(env, skip_render_check=False)
    obs, _ = env.reset(seed=0)
    assert obs["depth"].shape == (16, 16) and obs["segmentation"].dtype == np.uint8


def test_the_sb3_vector_carries_the_planes_into_terminal_observations():
    env = ficl.sb3.make_vec(num_envs=2, image_size=16, difficulty="near", config=PLANES)
    assert env.observation_space["depth"].shape == (16, 16)
    obs = env.reset()
    assert obs["depth"].shape == (2, 16, 16) and obs["segmentation"].shape == (2, 16, 16)
    seen = 0
    for _ in range(40):
        obs, _, dones, infos = env.step(np.full((2, 5), 0.2, np.float32))
        for i in np.flatnonzero(dones):
            term = infos[i]["terminal_observation"]
            assert term["depth"].shape == (16, 16) and term["segmentation"].shape == (16, 16)
            seen += 1
    assert seen >= 2


def test_sb3s_own_checker_accepts_the_planes():
    pytest.importorskip("stable_baselines3", reason="SB3 is not installed (CI keeps torch out)")
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    sb3_check_env(ficl.make(difficulty="near", image_size=16, config=PLANES), warn=True)


@pytest.mark.parametrize(
    "observations, message",
    [
        (["depth"], 'drone.observations must include "rgb"'),
        (["rgb", "depth", "depth"], "names Depth twice"),
        (["rgb", "normals"], "normals"),
    ],
)
def test_bad_observations_are_a_value_error_naming_the_field(observations, message):
    with pytest.raises(ValueError, match=message):
        ficl.make_vec(num_envs=1, image_size=8, config={"drone": {"observations": observations}})
