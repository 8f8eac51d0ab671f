"""Fuzzed arguments of the package's entry points, with hypothesis: every call either
works or raises an ordinary Python exception (``Exception``); a Rust panic surfaces as pyo3's
``PanicException``, a ``BaseException``, which these tests do not catch, so it fails them. What
comes back from a call that works is finite.
"""

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st

import ficl
from conftest import SHORT, make_small

FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

names = st.one_of(
    st.sampled_from(["near", "mid", "far", "LF1", "LF2", "HF", ""]),
    st.text(max_size=8),
    st.integers(-3, 12),
    st.none(),
    st.floats(allow_nan=True),
)
small_int = st.one_of(st.integers(-3, 4), st.sampled_from([4097, 2**63, -(2**63)]))
odd = st.one_of(st.floats(allow_nan=True), st.text(max_size=4), st.none(), st.lists(st.integers(), max_size=3))


@FAST
@given(difficulty=names, fidelity=names, num_envs=st.one_of(small_int, odd), image_size=st.one_of(st.integers(-2, 24), odd, st.tuples(st.integers(-2, 20), st.integers(-2, 20))), seed=st.one_of(st.integers(-2, 2**64), odd))
def test_make_vec_builds_or_raises(difficulty, fidelity, num_envs, image_size, seed):
    try:
        env = ficl.make_vec(difficulty=difficulty, fidelity=fidelity, num_envs=num_envs,
                            image_size=image_size, seed=seed, config=SHORT)
    except Exception:
        return
    try:
        obs, _ = env.reset(seed=0)
        assert np.isfinite(obs["state"]).all()
    finally:
        env.close()


@FAST
@given(actions=st.lists(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=0, max_size=6), min_size=0, max_size=4))
def test_step_takes_any_actions_or_raises(actions):
    env = make_small(num_envs=3)
    try:
        env.reset(seed=0)
        try:
            obs, reward, terminated, truncated, _ = env.step(np.array(actions, dtype=np.float64) if actions else actions)
        except Exception:
            return
        assert np.isfinite(obs["state"]).all() and np.isfinite(reward).all()
    finally:
        env.close()


@FAST
@given(env_index=st.one_of(small_int, odd), task=st.one_of(small_int, names, odd))
def test_set_task_sets_or_raises(env_index, task):
    env = make_small(num_envs=2)
    try:
        try:
            env.set_task(env_index, task)
        except Exception:
            return
        env.reset(seed=0)
    finally:
        env.close()


TEACHER = """
[curriculum]
difficulties = ["near", "far"]
fidelities = ["LF1", "HF"]
[teacher]
kind = "window"
cost_aware = true
"""


@FAST
@given(events=st.lists(st.tuples(st.one_of(small_int, names), st.one_of(small_int, odd),
                                  st.one_of(st.floats(allow_nan=True, allow_infinity=True), odd),
                                  st.one_of(st.floats(allow_nan=True, allow_infinity=True), odd)), max_size=8))
def test_teacher_observes_or_raises_and_stays_finite(events):
    teacher = ficl.Teacher.from_toml(TEACHER)
    for task, iteration, mean_return, cost in events:
        try:
            teacher.observe(task, iteration, mean_return, cost)
        except Exception:
            continue
    assert all(np.isfinite(teacher.probabilities())) and all(np.isfinite(teacher.q_values()))
    assert 0 <= teacher.sample() < teacher.n_tasks
