"""Shared fixtures of the ficl package's tests: small, fast environments.

Images are 16x16 and episodes short (a small time-limit factor), so that autoreset and task
switches happen within a few dozen steps; the rendering code is the same at every size.
"""

from pathlib import Path

import numpy as np
import pytest

import ficl

REPO = Path(__file__).resolve().parents[2]

#: Tmax = ceil(factor * start distance in m): about 14 steps for "near" at this factor.
SHORT = {"drone": {"episode": {"time_limit_factor": 0.3}}}


def make_small(num_envs=4, seed=0, threads=0, **kwargs):
    kwargs.setdefault("config", SHORT)
    kwargs.setdefault("image_size", 16)
    kwargs.setdefault("difficulty", "near")
    return ficl.make_vec(num_envs=num_envs, seed=seed, threads=threads, **kwargs)


def random_actions(num_envs, steps, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (steps, num_envs, ficl.ACTION_LEN)).astype(np.float32)


@pytest.fixture
def small_vec():
    env = make_small()
    yield env
    env.close()
