"""Bad input raises ordinary Python exceptions with clear messages, before anything is stepped.

``pytest.raises(ValueError)`` does not catch pyo3's ``PanicException`` (a ``BaseException``), so
each of these also fails if the Rust side panicked instead of checking.
"""

import numpy as np
import pytest

import ficl
from ficl import _ficl
from conftest import make_small


def test_wrong_action_shape_dtype_and_non_finite_values(small_vec):
    env = small_vec
    env.reset(seed=0)
    before, *_ = env.step(np.zeros((4, 5), np.float32))
    with pytest.raises(ValueError, match=r"actions must have shape \(4, 5\), got \(4, 4\)"):
        env.step(np.zeros((4, 4), np.float32))
    with pytest.raises(ValueError, match=r"got \(5,\)"):
        env.step(np.zeros(5, np.float32))
    with pytest.raises(TypeError, match="floating-point .* got dtype int64"):
        env.step(np.zeros((4, 5), np.int64))
    with pytest.raises(TypeError, match="got dtype object"):
        env.step([[None] * 5] * 4)
    bad = np.zeros((4, 5), np.float32)
    bad[2, 3] = np.nan
    with pytest.raises(ValueError, match=r"actions\[2, 3\] is not finite \(got NaN\); nothing was stepped"):
        env.step(bad)
    bad[2, 3] = np.inf
    with pytest.raises(ValueError, match="not finite"):
        env.step(bad)
    # float64 and lists of floats are fine (converted), and nothing was stepped by the failures.
    after, *_ = env.step(np.zeros((4, 5)))
    np.testing.assert_array_equal(before["state"], after["state"])
    env.step([[0.0] * 5] * 4)


def test_single_env_action_checks():
    env = ficl.make(image_size=16)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(5,\), got \(1, 5\)"):
        env.step(np.zeros((1, 5), np.float32))
    with pytest.raises(ValueError, match=r"actions\[0, 0\] is not finite"):
        env.step(np.array([np.nan, 0, 0, 0, 0], np.float32))


def test_unknown_difficulty_or_fidelity():
    with pytest.raises(ValueError, match=r"unknown difficulty 'nearby' \(expected one of near, mid, far\)"):
        ficl.make_vec(difficulty="nearby", num_envs=1, image_size=16)
    with pytest.raises(ValueError, match=r"unknown fidelity 'MF' \(expected one of LF1, LF2, HF\)"):
        ficl.make_vec(fidelity="MF", num_envs=1, image_size=16)
    env = make_small(num_envs=2)
    with pytest.raises(ValueError, match="task id 9 is out of range"):
        env.set_task(0, 9)
    with pytest.raises(ValueError, match=r"env_index 2 is out of range \(num_envs is 2\)"):
        env.set_task(2, 0)
    with pytest.raises(TypeError, match="a task must be"):
        env.set_task(0, 1.5)
    with pytest.raises(ValueError, match="'difficulty/fidelity'"):
        env.set_task(0, "near-HF")
    assert ficl.make_vec(fidelity="hf", num_envs=1, image_size=16).tasks.id("FAR/hf") == 8


def test_image_size_and_other_sizes_out_of_range():
    # Ranges are checked once, by the Rust core (its message names them); Python only makes sure
    # the value is an int that reaches it.
    for size in (0, 4097, (64, 0)):
        with pytest.raises(ValueError, match="image_size must be in 1..=4096 pixels per side"):
            ficl.make_vec(num_envs=1, image_size=size)
    with pytest.raises(ValueError, match=r"image_size must be a non-negative int \(got -3\)"):
        ficl.make_vec(num_envs=1, image_size=-3)
    for size in ("64", 64.0, (64,), True):
        with pytest.raises(TypeError, match="image_size must be an int or a"):
            ficl.make_vec(num_envs=1, image_size=size)
    with pytest.raises(ValueError, match=r"512 images of 2048×2048 take 6.0 GiB per batch"):
        ficl.make_vec(num_envs=512, image_size=2048)
    with pytest.raises(ValueError, match=r"num_envs must be in 1..=4096 \(got 0\)"):
        ficl.make_vec(num_envs=0, image_size=16)
    with pytest.raises(TypeError, match="seed must be an int or None"):
        make_small().reset(seed=[1, 2, 3, 4])
    with pytest.raises(ValueError, match="seed must be in"):
        make_small().reset(seed=-1)


def test_the_core_checks_on_its_own():
    core = _ficl.VecEnvCore(num_envs=2, height=8, width=8, task=0)
    with pytest.raises(ValueError, match="call reset"):
        core.step(np.zeros((2, 5), np.float32))
    core.reset()
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 5\)"):
        core.step(np.zeros((2, 6), np.float32))
    with pytest.raises(ValueError, match=r"actions\[1, 0\] is not finite"):
        core.step(np.array([[0] * 5, [np.nan] + [0] * 4], np.float32))
    with pytest.raises(TypeError):
        core.step(np.zeros((2, 5), np.float64))
    with pytest.raises(ValueError, match="image_size must be in 1..=4096"):
        _ficl.VecEnvCore(num_envs=1, height=0, width=8, task=0)
    with pytest.raises(ValueError, match="task id 9 is out of range"):
        _ficl.VecEnvCore(num_envs=1, height=8, width=8, task=9)
    with pytest.raises(ValueError, match="reset lists an environment twice"):
        core.reset(envs=[1, 1])


def test_config_typos_and_bad_values_name_the_field():
    with pytest.raises(ValueError, match="unknown field `fov`"):
        ficl.make_vec(num_envs=1, image_size=16, config={"render": {"fov": 50}})
    with pytest.raises(ValueError, match=r"render.fov_deg must be in \[10, 150\] \(got 500\)"):
        ficl.make_vec(num_envs=1, image_size=16, config={"render": {"fov_deg": 500}})
    with pytest.raises(ValueError, match="unknown field `dron`"):
        ficl.make_vec(num_envs=1, image_size=16, config="[dron]\n")
    with pytest.raises(ValueError, match="drone.dynamics.mass"):
        ficl.make_vec(num_envs=1, image_size=16, config={"drone": {"dynamics": {"mass": -1.0}}})
    with pytest.raises(TypeError, match="config must be TOML text or a dict"):
        ficl.make_vec(num_envs=1, image_size=16, config=3)


def test_unknown_reset_options(small_vec):
    with pytest.raises(ValueError, match=r"unknown reset options \['taks'\]"):
        small_vec.reset(options={"taks": 0})
    with pytest.raises(ValueError, match="one task per environment"):
        small_vec.reset(options={"tasks": [0, 1]})
    with pytest.raises(ValueError, match="reset_mask"):
        small_vec.reset(options={"reset_mask": np.zeros(4, np.bool_)})
