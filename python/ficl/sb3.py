"""The drone vector as a Stable-Baselines3 ``VecEnv``: SB3 gets the batched Rust stepping
without ``DummyVecEnv``'s per-environment Python loop.

SB3's conventions, over :class:`ficl.DroneVectorEnv`: ``step_wait`` returns
``(obs, rewards, dones, infos)`` with ``dones = terminated | truncated`` and one info dict per
environment; a finished environment's info has ``terminal_observation`` (its last observation;
the returned one is already the next episode's first), ``TimeLimit.truncated`` (the time limit
ended it and the goal was not reached) and ``episode`` (``{"r", "l", "t"}``, as SB3's ``Monitor``
writes it, so ``rollout/ep_rew_mean`` is logged without wrapping). ``seed(s)`` + ``reset()``
re-seeds; ``env_method("set_task", task, indices=[i])``, :meth:`SB3VecEnv.set_task` or
``set_options({"task": task})`` + ``reset()`` change tasks.

Importing this module does not need SB3: without it the class has a stand-in base with the same
attributes (so the conventions are testable anywhere); SB3's algorithms need SB3 installed.
"""

from __future__ import annotations

import time
from typing import Any, Optional, Sequence

import numpy as np

from ficl.envs import DroneVectorEnv

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv as _Base

    HAVE_SB3 = True
except ImportError:  # SB3 is optional: the class still works, as a plain object.
    HAVE_SB3 = False

    class _Base:  # type: ignore[no-redef]
        """What SB3's ``VecEnv.__init__`` sets up, for use without SB3."""

        def __init__(self, num_envs, observation_space, action_space):
            self.num_envs = num_envs
            self.observation_space = observation_space
            self.action_space = action_space
            self.reset_infos = [{} for _ in range(num_envs)]
            self._seeds = [None] * num_envs
            self._options = [{} for _ in range(num_envs)]
            self.render_mode = self.get_attr("render_mode")[0]
            self.metadata = {"render_modes": []}

        def seed(self, seed: Optional[int] = None):
            if seed is None:
                return [None] * self.num_envs
            self._seeds = [seed + i for i in range(self.num_envs)]
            return self._seeds

        def set_options(self, options=None):
            if options is None:
                options = {}
            if isinstance(options, dict):
                self._options = [dict(options) for _ in range(self.num_envs)]
            else:
                self._options = [dict(o) for o in options]

        def step(self, actions):
            self.step_async(actions)
            return self.step_wait()


class SB3VecEnv(_Base):
    """A Stable-Baselines3 ``VecEnv`` of drone environments; arguments as
    :func:`ficl.make_vec`."""

    def __init__(self, **kwargs: Any):
        self.venv = DroneVectorEnv(**kwargs)
        self._actions: Optional[np.ndarray] = None
        self._episode_start = np.zeros(self.venv.num_envs)
        super().__init__(
            self.venv.num_envs,
            self.venv.single_observation_space,
            self.venv.single_action_space,
        )

    # Tasks are the one thing SB3 does not know about.
    def set_task(self, env_index: int, task) -> None:
        """Environment ``env_index`` starts episodes of ``task`` from its next reset on."""
        self.venv.set_task(env_index, task)

    def reset(self):
        # SB3's seed(s) asks for seeds s, s+1, …: our environments derive their streams from one.
        seed = self._seeds[0]
        for i, options in enumerate(self._options):
            unknown = set(options) - {"task"}
            if unknown:
                raise ValueError(f"unknown reset options {sorted(unknown)} (known: task)")
            if "task" in options:
                self.venv.set_task(i, options["task"])
        obs, info = self.venv.reset(seed=seed)
        self._seeds = [None] * self.num_envs
        self._options = [{} for _ in range(self.num_envs)]
        self.reset_infos = [{"task": int(t)} for t in info["task"]]
        self._episode_start[:] = time.perf_counter()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, vinfo = self.venv.step(actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{"task": int(t)} for t in vinfo["task"]]
        if "final_obs" in vinfo:
            now = time.perf_counter()
            fi = vinfo["final_info"]
            for i in np.flatnonzero(vinfo["_final_obs"]):
                infos[i]["terminal_observation"] = vinfo["final_obs"][i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                infos[i]["episode"] = {
                    "r": float(fi["episode_return"][i]),
                    "l": int(fi["episode_length"][i]),
                    "t": round(now - self._episode_start[i], 6),
                }
                infos[i]["goal_reached"] = bool(fi["goal_reached"][i])
                self._episode_start[i] = now
        return obs, rewards.astype(np.float32, copy=False), dones, infos

    def close(self) -> None:
        self.venv.close()

    def _indices(self, indices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, (int, np.integer)):
            return [int(indices)]
        return list(indices)

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.venv, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(f"cannot set {attr_name!r}: the environments are one Rust vector")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        if method_name == "set_task":
            # SB3 calls a method on each environment: the task is the argument, the
            # environments are the indices.
            return [self.set_task(i, *method_args, **method_kwargs) for i in self._indices(indices)]
        method = getattr(self.venv, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[Optional[np.ndarray]]:
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs


def make_vec(**kwargs: Any) -> SB3VecEnv:
    """An SB3 ``VecEnv`` over :func:`ficl.make_vec`'s vector (same arguments)."""
    return SB3VecEnv(**kwargs)
