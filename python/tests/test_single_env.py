"""The single environment: gymnasium's own checker, registration, episode end, rendering."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ficl
from conftest import SHORT


def test_gymnasium_check_env_passes():
    env = ficl.DroneEnv(image_size=24, render_mode="rgb_array", difficulty="near", fidelity="LF2")
    check_env(env, skip_render_check=False)


def test_gymnasium_make_builds_it_after_import():
    env = gymnasium.make("ficl/Drone-v0", difficulty="mid", fidelity="LF1", image_size=(20, 28))
    obs, info = env.reset(seed=5)
    assert env.observation_space.contains(obs)
    assert obs["image"].shape == (20, 28, 3)
    assert info["task"] == env.unwrapped.task_id(("mid", "LF1")) == 1
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert isinstance(reward, float) and not terminated and not truncated


def test_episode_ends_then_reset_is_needed():
    env = ficl.make(difficulty="near", image_size=16, config=SHORT)
    env.reset(seed=1)
    action = np.zeros(5, np.float32)
    for t in range(1, 500):
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert truncated and not terminated  # hovering at the start never reaches the goal
    assert info["episode_length"] == info["time_limit"] == t
    assert not info["goal_reached"]
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(action)
    obs, _ = env.reset()
    assert np.all(obs["state"][3:] == 0)  # a new episode starts at rest, level


def test_same_seed_same_episodes_and_task_option():
    a = ficl.make(image_size=16, config=SHORT)
    b = ficl.make(image_size=16, config=SHORT)
    oa, _ = a.reset(seed=3, options={"task": "near/HF"})
    ob, info = b.reset(seed=3, options={"task": ("near", "HF")})
    assert info["task"] == 6
    np.testing.assert_array_equal(oa["state"], ob["state"])
    np.testing.assert_array_equal(oa["image"], ob["image"])
    oc, _ = b.reset(seed=4)
    assert not np.array_equal(oa["state"], oc["state"])


def test_render_returns_the_camera_image():
    env = ficl.make(image_size=16, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    frame = env.render()
    np.testing.assert_array_equal(frame, obs["image"])
    assert ficl.make(image_size=16).render() is None
