"""``ficl.sb3``: SB3's VecEnv conventions over the Rust vector (with or without SB3 installed)."""

import numpy as np

import ficl.sb3
from conftest import SHORT


def make(**kw):
    return ficl.sb3.make_vec(num_envs=3, image_size=16, difficulty="near", config=SHORT, **kw)


def test_reset_step_dones_terminal_observation_and_episode_info():
    env = make()
    assert env.num_envs == 3
    assert env.observation_space["image"].shape == (16, 16, 3)
    env.seed(4)
    obs = env.reset()
    assert obs["image"].shape == (3, 16, 16, 3) and obs["state"].shape == (3, 8)
    finished = 0
    for _ in range(60):
        obs, rewards, dones, infos = env.step(np.full((3, 5), 0.2, np.float32))
        assert rewards.dtype == np.float32 and dones.dtype == np.bool_ and len(infos) == 3
        for i, info in enumerate(infos):
            assert info["task"] == 6
            if dones[i]:
                finished += 1
                term = info["terminal_observation"]
                assert term["state"].shape == (8,) and term["image"].shape == (16, 16, 3)
                assert np.all(obs["state"][i][3:] == 0)  # already the next episode
                assert info["TimeLimit.truncated"] is True
                assert info["episode"]["l"] > 0 and np.isfinite(info["episode"]["r"])
            else:
                assert "terminal_observation" not in info and "episode" not in info
    assert finished >= 3


def test_seed_then_reset_replays_and_tasks_change_through_env_method():
    a, b = make(), make()
    a.seed(9)
    b.seed(9)
    np.testing.assert_array_equal(a.reset()["state"], b.reset()["state"])
    a.env_method("set_task", "near/LF1", indices=[1])
    assert a.venv.next_tasks() == [6, 0, 6]
    a.set_task(0, 3)
    obs = a.reset()
    assert [info["task"] for info in a.reset_infos] == [3, 0, 6]
    assert a.get_attr("num_envs") == [3, 3, 3]
    assert a.env_is_wrapped(object) == [False] * 3


def test_set_options_task_applies_at_the_next_reset():
    env = make()
    env.set_options({"task": "far/LF2"})
    env.reset()
    assert [info["task"] for info in env.reset_infos] == [5, 5, 5]
