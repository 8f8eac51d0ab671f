"""The vector environment: spaces, SAME_STEP autoreset, per-environment tasks, determinism."""

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import ficl
from conftest import make_small, random_actions


def test_spaces_shapes_and_dtypes(small_vec):
    env = small_vec
    assert isinstance(env, gymnasium.vector.VectorEnv)
    assert env.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert env.single_observation_space["image"] == gymnasium.spaces.Box(0, 255, (16, 16, 3), np.uint8)
    assert env.single_observation_space["state"].shape == (8,)
    assert env.single_observation_space["state"].dtype == np.float32
    assert env.single_action_space == gymnasium.spaces.Box(-1, 1, (5,), np.float32)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert obs["image"].dtype == np.uint8 and obs["image"].shape == (4, 16, 16, 3)
    assert obs["state"].dtype == np.float32 and obs["state"].shape == (4, 8)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
    assert reward.shape == (4,) and reward.dtype == np.float32
    assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_
    assert info["task"].tolist() == [6] * 4  # near/HF: fidelity-major ids, 2 * 3 + 0


def test_make_vec_defaults_match_the_issue():
    env = ficl.make_vec(num_envs=2)
    obs, info = env.reset()
    assert obs["image"].shape == (2, 64, 64, 3)
    assert info["task"].tolist() == [8, 8]  # far/HF, the target
    assert env.tasks.target == 8


def test_same_step_autoreset_returns_the_final_observation():
    env = make_small(num_envs=3)
    obs, _ = env.reset(seed=1)
    actions = np.full((3, 5), 0.3, np.float32)  # moving: each step changes the state
    seen = 0
    for _ in range(100):
        prev = obs
        obs, reward, terminated, truncated, info = env.step(actions)
        done = terminated | truncated
        if not done.any():
            assert "final_obs" not in info
            continue
        np.testing.assert_array_equal(info["_final_obs"], done)
        fi = info["final_info"]
        for i in np.flatnonzero(done):
            seen += 1
            final = info["final_obs"][i]
            assert set(final) == {"image", "state"}
            # The final observation continues the old episode; the returned one starts afresh.
            assert not np.array_equal(final["state"], prev["state"][i])
            assert np.all(obs["state"][i][3:] == 0)
            assert fi["episode_length"][i] == fi["time_limit"][i]
            assert fi["task"][i] == 6 and not fi["goal_reached"][i]
            assert np.isfinite(fi["episode_return"][i])
        for i in np.flatnonzero(~done):
            assert info["final_obs"][i] is None
        if seen >= 6:
            break
    assert seen >= 6


def test_per_environment_tasks_at_reset_and_by_set_task():
    env = make_small(num_envs=4)
    _, info = env.reset(seed=0, options={"tasks": [0, "mid/LF2", ("far", "HF"), {"difficulty": "near", "fidelity": "LF2"}]})
    assert info["task"].tolist() == [0, 4, 8, 3]
    _, info = env.reset(options={"task": "far/LF1"})
    assert info["task"].tolist() == [2, 2, 2, 2]
    env.reset(options={"task": "near/LF1"})  # near: short episodes
    env.set_task(1, "near/HF")
    assert env.next_tasks() == [0, 6, 0, 0]
    actions = np.zeros((4, 5), np.float32)
    for _ in range(100):
        _, _, terminated, truncated, info = env.step(actions)
        done = terminated | truncated
        if done[1]:
            assert info["final_info"]["task"][1] == 0  # the old episode kept its task
            break
    assert info["task"].tolist() == [0, 6, 0, 0]


def test_reset_mask_resets_only_the_chosen_environments():
    env = make_small(num_envs=3)
    env.reset(seed=0)
    obs, _, _, _, _ = env.step(np.full((3, 5), 0.5, np.float32))
    new, info = env.reset(options={"reset_mask": np.array([False, True, False]), "task": 7})
    assert info["task"].tolist() == [6, 7, 6]
    np.testing.assert_array_equal(new["state"][[0, 2]], obs["state"][[0, 2]])
    assert np.all(new["state"][1][3:] == 0)


def rollout(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs["state"].copy(), obs["image"].copy()]
    for a in actions:
        obs, r, te, tr, info = env.step(a)
        out += [obs["state"], obs["image"], r, te, tr]
        if "final_obs" in info:
            out.append(info["final_info"]["episode_return"])
    return out


def test_a_seed_fixes_everything_whatever_the_threads():
    actions = random_actions(4, 40, seed=2)
    a = rollout(make_small(threads=1, seed=9), actions, seed=5)
    b = rollout(make_small(threads=2), actions, seed=5)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    c = rollout(make_small(), actions, seed=6)
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))


def test_constructor_seed_is_the_first_resets_seed():
    a = make_small(seed=11)
    b = make_small(seed=0)
    oa, _ = a.reset()
    ob, _ = b.reset(seed=11)
    np.testing.assert_array_equal(oa["state"], ob["state"])


def test_single_env_replays_sub_environment_zero():
    vec = make_small(num_envs=3, seed=4)
    one = ficl.make(image_size=16, difficulty="near", seed=4, config={"drone": {"episode": {"time_limit_factor": 0.3}}})
    ov, _ = vec.reset()
    o1, _ = one.reset()
    np.testing.assert_array_equal(ov["state"][0], o1["state"])
    for a in random_actions(3, 10, seed=1):
        ov, rv, *_ = vec.step(a)
        o1, r1, *_ = one.step(a[0])
        np.testing.assert_array_equal(ov["image"][0], o1["image"])
        assert rv[0] == np.float32(r1)


def test_observations_are_fresh_arrays_every_step(small_vec):
    env = small_vec
    first, _ = env.reset(seed=0)
    kept = {k: v.copy() for k, v in first.items()}
    second, *_ = env.step(np.full((4, 5), 0.3, np.float32))
    third, *_ = env.step(np.full((4, 5), 0.3, np.float32))
    for k in ("image", "state"):
        np.testing.assert_array_equal(first[k], kept[k])
        assert not np.shares_memory(second[k], third[k])
        assert second[k].flags.writeable and second[k].flags.owndata or second[k].base is not None
    assert not np.array_equal(second["state"], third["state"])


def test_make_vec_through_gymnasium_registry():
    env = gymnasium.make_vec("ficl/Drone-v0", num_envs=2, vectorization_mode="vector_entry_point", image_size=16)
    obs, _ = env.reset(seed=0)
    assert obs["image"].shape == (2, 16, 16, 3)


def test_config_tables_change_the_scenario():
    env = ficl.make_vec(
        num_envs=1,
        image_size=16,
        config='[curriculum]\ndifficulties = ["far"]\nfidelities = ["LF1", "HF"]\n',
    )
    assert [r[1:] for r in env.tasks.rows] == [("far", "LF1"), ("far", "HF")]
    _, info = env.reset(options={"task": "far/LF1"})
    assert info["task"].tolist() == [0]
    with pytest.raises(ValueError, match="unknown difficulty 'near'"):
        env.set_task(0, "near/HF")


def test_a_1000_step_random_rollout():
    env = ficl.make_vec(difficulty="near", fidelity="HF", num_envs=4, image_size=64)
    env.reset(seed=0)
    env.action_space.seed(0)
    episodes = 0
    for _ in range(1000):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        episodes += int((terminated | truncated).sum())
        assert np.isfinite(reward).all()
    assert episodes > 0


def test_stepping_releases_the_gil():
    """While one thread is inside a long step, another keeps running Python code."""
    import threading
    import time

    env = ficl.make_vec(num_envs=1, threads=1, image_size=512, fidelity="HF")
    env.reset(seed=0)
    action = np.zeros((1, 5), np.float32)
    timing = {}

    def stepper():
        for _ in range(3):
            start = time.perf_counter()
            env.step(action)
            timing.setdefault("step", []).append(time.perf_counter() - start)

    t = threading.Thread(target=stepper)
    last, gap = time.perf_counter(), 0.0
    t.start()
    while t.is_alive():
        now = time.perf_counter()
        gap, last = max(gap, now - last), now
    t.join()
    # Holding the GIL would stall this loop for a whole step at least once.
    assert gap < 0.5 * min(timing["step"]), (gap, timing["step"])
