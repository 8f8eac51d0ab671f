"""The drone scenario as gymnasium environments: :class:`DroneVectorEnv` and :class:`DroneEnv`.

Both wrap ``ficl._ficl.VecEnvCore``, N Rust environments with forest cameras stepped in parallel
with the GIL released. Observations are ``{"image": uint8 (H, W, 3), "state": float32 (8,)}``
(the state is eq. 4.1 of the thesis, relative position to the noisy goal, velocity, pitch, yaw,
unnormalised); actions are ``float32 (5,)`` in [-1, 1] (x, y, z thrust, pitch rate, yaw rate).
With ``drone.observations = ["rgb", "depth", "segmentation"]`` in the config, the dict also holds
``"depth"`` (float32 (H, W), metres along each pixel's ray to its first hit, :data:`DEPTH_FAR`
where nothing lies within the fidelity level's draw distance) and ``"segmentation"`` (uint8
(H, W), the classes of :data:`SEGMENTATION_CLASSES`), from the same rays as the image.

The vector environment resets a finished sub-environment inside the same ``step`` (gymnasium's
``SAME_STEP`` autoreset mode): the returned observation is the new episode's first, and the
finished episode's last one is in ``infos["final_obs"]`` (with ``infos["final_info"]`` holding its
return, length, time limit, goal flag and task). Every sub-environment can train on its own task:
``set_task(i, task)`` (from its next episode on) or ``reset(options={"task": ...})`` /
``reset(options={"tasks": [...]})``.

Seeds: environment ``i`` draws every random number of its episodes from ChaCha8 seeded with
``seed``, stream ``i``; ``reset(seed=s)`` re-seeds all of them the same way, so a seed fixes
every episode whatever the thread count. The single :class:`DroneEnv` is sub-environment 0 of
such a vector (so ``DroneEnv`` with seed ``s`` replays the episodes of ``make_vec(seed=s)``'s
first environment while both get the same actions and tasks).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any, Optional

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ficl import _ficl
from ficl._tasks import TaskSpec, TaskTable

STATE_LEN: int = _ficl.STATE_LEN
ACTION_LEN: int = _ficl.ACTION_LEN
DEPTH_FAR: float = _ficl.DEPTH_FAR
#: Segmentation class ids by name (sky, ground, trunk, canopy, worker, signal_panel, undergrowth).
SEGMENTATION_CLASSES: dict[str, int] = dict(_ficl.SEGMENTATION_CLASSES)


def _config_kwargs(config: Optional[object]) -> dict[str, str]:
    """``config`` (TOML text or a dict of ``drone``/``render``/``curriculum`` tables) as the
    core's keyword arguments."""
    if config is None:
        return {}
    if isinstance(config, str):
        return {"toml": config}
    if isinstance(config, Mapping):
        return {"json": json.dumps(config)}
    raise TypeError(f"config must be TOML text or a dict (got {type(config).__name__})")


def _image_hw(image_size: object) -> tuple[int, int]:
    if isinstance(image_size, (int, np.integer)) and not isinstance(image_size, (bool, np.bool_)):
        hw = (int(image_size), int(image_size))
    elif (
        isinstance(image_size, (tuple, list))
        and len(image_size) == 2
        and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in image_size)
    ):
        hw = (int(image_size[0]), int(image_size[1]))
    else:
        raise TypeError(f"image_size must be an int or a (height, width) pair (got {image_size!r})")
    for v in hw:
        _check_unsigned("image_size", v)
    return hw


def _check_unsigned(name: str, value: int) -> int:
    """That ``value`` fits the Rust side's unsigned integer, so that it reaches Rust's own range
    check (which names the allowed range) instead of failing PyO3's conversion."""
    if not 0 <= value < 2**64:
        raise ValueError(f"{name} must be a non-negative int (got {value})")
    return value


def _check_int(name: str, value: object, low: Optional[int] = None, high: Optional[int] = None) -> int:
    """``value`` as an int (``TypeError`` otherwise). ``low``/``high`` only for ranges that no
    Rust code checks; a range Rust checks is left to it, so its message is the only one."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int (got {value!r})")
    value = int(value)
    if low is None:
        return _check_unsigned(name, value)
    if value < low or (high is not None and value > high):
        bound = f"{low}..={high}" if high is not None else f">= {low}"
        raise ValueError(f"{name} must be in {bound} (got {value})")
    return value


def _check_seed(seed: object) -> Optional[int]:
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(
            f"seed must be an int or None (got {seed!r}); environment i's stream is derived "
            "from it, so one seed covers all of them"
        )
    if not 0 <= int(seed) < 2**64:
        raise ValueError(f"seed must be in 0..2**64-1 (got {seed})")
    return int(seed)


def check_actions(actions: object, num_envs: Optional[int]) -> np.ndarray:
    """``actions`` as a C-contiguous float32 ``(num_envs, 5)`` array (``num_envs=None``: one
    action of shape ``(5,)``, returned as ``(1, 5)``), or a clear exception: ``TypeError`` for a
    non-floating dtype, ``ValueError`` for a wrong shape. A NaN/inf is left to the Rust core,
    which refuses it before anything is stepped (``actions[env, component] is not finite``)."""
    a = np.asarray(actions)
    name = "action" if num_envs is None else "actions"
    if a.dtype.kind != "f":
        raise TypeError(f"{name} must be floating-point (float32) values, got dtype {a.dtype}")
    want = (ACTION_LEN,) if num_envs is None else (num_envs, ACTION_LEN)
    if a.shape != want:
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    return np.ascontiguousarray(a.reshape(-1, ACTION_LEN), dtype=np.float32)


def observation_space(height: int, width: int, outputs: tuple[str, ...] = ("image",)) -> spaces.Dict:
    """The observation space of one environment whose camera writes ``outputs``."""
    camera = {
        "image": spaces.Box(0, 255, (height, width, 3), np.uint8),
        "depth": spaces.Box(0.0, DEPTH_FAR, (height, width), np.float32),
        "segmentation": spaces.Box(0, max(SEGMENTATION_CLASSES.values()), (height, width), np.uint8),
    }
    return spaces.Dict(
        {**{k: camera[k] for k in outputs}, "state": spaces.Box(-np.inf, np.inf, (STATE_LEN,), np.float32)}
    )


def action_space() -> spaces.Box:
    """The action space of one environment."""
    return spaces.Box(-1.0, 1.0, (ACTION_LEN,), np.float32)


class DroneVectorEnv(VectorEnv):
    """``num_envs`` drone environments with cameras, stepped together in Rust.

    ``difficulty``/``fidelity`` (or ``task``) is every environment's first task; ``image_size`` is
    an int (square) or ``(height, width)``; ``threads`` = 0 uses one thread per core; ``config``
    is TOML text or a dict with optional ``drone``, ``render`` and ``curriculum`` tables (the
    ``[drone]``/``[render]``/``[curriculum]`` of a run config; ``image_size`` wins over
    ``drone.image``). ``scenario`` names an environment the project studies (:func:`scenarios`:
    ``"thesis"``, ``"seeing"``), compiled into the package with the project's student's
    decision interval of 4; ``config`` is then merged over it.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": ["rgb_array"]}

    def __init__(
        self,
        difficulty: str = "far",
        fidelity: str = "HF",
        num_envs: int = 8,
        image_size: Any = 64,
        seed: int = 0,
        threads: int = 0,
        config: Optional[object] = None,
        render_mode: Optional[str] = None,
        task: Optional[TaskSpec] = None,
        scenario: Optional[str] = None,
    ):
        self._core = _make_core(num_envs, image_size, seed, threads, config, scenario, autoreset=True)
        h, w = _attach(self, task if task is not None else (difficulty, fidelity), render_mode)
        self.num_envs = self._core.num_envs
        self.single_observation_space = observation_space(h, w, tuple(self._core.camera_outputs))
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = dict(self.metadata)
        self._images: Optional[np.ndarray] = None

    # Tasks -------------------------------------------------------------------------------

    def set_task(self, env_index: int, task: TaskSpec) -> None:
        """Sub-environment ``env_index`` starts episodes of ``task`` from its next reset on."""
        i = _check_int("env_index", env_index)
        self._core.set_task(i, self.tasks.id(task))

    def next_tasks(self) -> list[int]:
        """The task id each sub-environment's next episode will have."""
        return self._core.next_tasks()

    def task_id(self, task: TaskSpec) -> int:
        """The id of ``task`` in this environment's curriculum."""
        return self.tasks.id(task)

    # gymnasium API -----------------------------------------------------------------------

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Resets every sub-environment (or those of ``options["reset_mask"]``).

        ``options``: ``"task"`` (one task for every reset environment), ``"tasks"`` (one per
        sub-environment), ``"reset_mask"`` (bool array ``(num_envs,)``). ``infos["task"]`` is each
        sub-environment's current task id.
        """
        seed = _check_seed(seed)
        options = dict(options or {})
        unknown = set(options) - {"task", "tasks", "reset_mask"}
        if unknown:
            raise ValueError(
                f"unknown reset options {sorted(unknown)} (known: task, tasks, reset_mask)"
            )
        envs = None
        if "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
                raise ValueError(
                    f"options['reset_mask'] must be a bool array of shape ({self.num_envs},)"
                )
            envs = [int(i) for i in np.flatnonzero(mask)]
            if not envs:
                raise ValueError("options['reset_mask'] must select at least one environment")
        targets = envs if envs is not None else range(self.num_envs)
        if "task" in options and "tasks" in options:
            raise ValueError("give options['task'] or options['tasks'], not both")
        if "task" in options:
            task = self.tasks.id(options["task"])
            for i in targets:
                self._core.set_task(i, task)
        if "tasks" in options:
            tasks = list(options["tasks"])
            if len(tasks) != self.num_envs:
                raise ValueError(
                    f"options['tasks'] must list one task per environment ({self.num_envs}), "
                    f"got {len(tasks)}"
                )
            for i, t in enumerate([self.tasks.id(t) for t in tasks]):
                self._core.set_task(i, t)
        state, camera, task = self._core.reset(envs=envs, seed=seed)
        self._images = camera["image"]
        return {**camera, "state": state}, {"task": task}

    def step(self, actions):
        """Steps every sub-environment; see the module docs for ``final_obs``/``final_info``."""
        a = check_actions(actions, self.num_envs)
        state, camera, reward, terminated, truncated, task, finished = self._core.step(a)
        self._images = camera["image"]
        infos: dict[str, Any] = {"task": task}
        env, fstate, fcamera, ret, length, limit, reached, ftask = finished
        if len(env):
            n = self.num_envs
            mask = np.zeros(n, dtype=np.bool_)
            mask[env] = True
            final_obs = np.full(n, None, dtype=object)
            for j, i in enumerate(env):
                final_obs[i] = {**{k: v[j] for k, v in fcamera.items()}, "state": fstate[j]}

            def column(values, dtype):
                out = np.zeros(n, dtype=dtype)
                out[env] = values
                return out

            final_info = {
                "episode_return": column(ret, np.float64),
                "episode_length": column(length, np.int64),
                "time_limit": column(limit, np.int64),
                "goal_reached": column(reached, np.bool_),
                "task": column(ftask, np.int64),
            }
            for key in list(final_info):
                final_info[f"_{key}"] = mask
            infos.update(final_obs=final_obs, _final_obs=mask, final_info=final_info, _final_info=mask)
        return {**camera, "state": state}, reward, terminated, truncated, infos

    def render(self):
        """The current camera images, one per sub-environment (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array" or self._images is None:
            return None
        return tuple(self._images.copy())

    def close_extras(self, **kwargs):
        self._core = None


def scenarios() -> dict[str, str]:
    """The scenario presets by name, each with a line saying what it is (``make_vec(scenario=...)``)."""
    return dict(_ficl.SCENARIOS)


def _make_core(num_envs, image_size, seed, threads, config, scenario, autoreset):
    if scenario is not None and not isinstance(scenario, str):
        raise TypeError(f"scenario must be a name (one of {sorted(scenarios())}), got {scenario!r}")
    num_envs = _check_int("num_envs", num_envs)
    h, w = _image_hw(image_size)
    seed = _check_seed(seed)
    threads = _check_int("threads", threads, 0, 1024)
    return _ficl.VecEnvCore(
        num_envs=num_envs,
        height=h,
        width=w,
        task=0,
        seed=0 if seed is None else seed,
        threads=threads,
        autoreset=autoreset,
        scenario=scenario,
        **_config_kwargs(config),
    )


def _attach(env, first: TaskSpec, render_mode: Optional[str]) -> tuple[int, int]:
    """What both environments set up around their core: the task table, every
    sub-environment's first task, the render mode; returns the image (height, width)."""
    env.tasks = TaskTable(env._core.tasks(), env._core.target)
    task = env.tasks.id(first)
    for i in range(env._core.num_envs):
        env._core.set_task(i, task)
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode must be None or 'rgb_array' (got {render_mode!r})")
    env.render_mode = render_mode
    return env._core.image_shape


class DroneEnv(gymnasium.Env):
    """One drone environment with a camera (what ``gymnasium.make("ficl/Drone-v0")`` builds;
    ``"ficl/DroneSeeing-v0"`` is the same with ``scenario="seeing"``).

    The arguments are :class:`DroneVectorEnv`'s; it steps on the calling thread. Episodes end by
    reaching the goal (terminated) or at the episode's time limit Tmax (truncated); then call
    ``reset``. ``reset(options={"task": ...})`` changes the task.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        difficulty: str = "far",
        fidelity: str = "HF",
        image_size: Any = 64,
        seed: int = 0,
        config: Optional[object] = None,
        render_mode: Optional[str] = None,
        task: Optional[TaskSpec] = None,
        scenario: Optional[str] = None,
    ):
        self._core = _make_core(1, image_size, seed, 1, config, scenario, autoreset=False)
        h, w = _attach(self, task if task is not None else (difficulty, fidelity), render_mode)
        self.observation_space = observation_space(h, w, tuple(self._core.camera_outputs))
        self.action_space = action_space()
        self._running = False
        self._image: Optional[np.ndarray] = None

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        seed = _check_seed(seed)
        options = dict(options or {})
        unknown = set(options) - {"task"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)} (known: task)")
        if "task" in options:
            self._core.set_task(0, self.tasks.id(options["task"]))
        state, camera, task = self._core.reset(seed=seed)
        self._running = True
        self._image = camera["image"][0]
        return {**{k: v[0] for k, v in camera.items()}, "state": state[0]}, {"task": int(task[0])}

    def step(self, action):
        if not self._running:
            raise RuntimeError("the episode is over (or never started): call reset() first")
        a = check_actions(action, None)
        state, camera, reward, terminated, truncated, task, finished = self._core.step(a)
        info: dict[str, Any] = {"task": int(task[0])}
        if len(finished[0]):
            self._running = False
            _, _, _, ret, length, limit, reached, _ = finished
            info.update(
                episode_return=float(ret[0]),
                episode_length=int(length[0]),
                time_limit=int(limit[0]),
                goal_reached=bool(reached[0]),
            )
        self._image = camera["image"][0]
        obs = {**{k: v[0] for k, v in camera.items()}, "state": state[0]}
        return obs, float(reward[0]), bool(terminated[0]), bool(truncated[0]), info

    def task_id(self, task: TaskSpec) -> int:
        """The id of ``task`` in this environment's curriculum."""
        return self.tasks.id(task)

    def next_task(self) -> int:
        """The task id of the next episode (the one ``reset()`` without a task option starts)."""
        return self._core.next_tasks()[0]

    def render(self):
        """The current camera image (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array" or self._image is None:
            return None
        return self._image.copy()


def make_vec(
    difficulty: str = "far",
    fidelity: str = "HF",
    num_envs: int = 8,
    image_size: Any = 64,
    seed: int = 0,
    threads: int = 0,
    **kwargs: Any,
) -> DroneVectorEnv:
    """A :class:`DroneVectorEnv` (a ``gymnasium.vector.VectorEnv``); see its docs."""
    return DroneVectorEnv(
        difficulty=difficulty,
        fidelity=fidelity,
        num_envs=num_envs,
        image_size=image_size,
        seed=seed,
        threads=threads,
        **kwargs,
    )


def make(difficulty: str = "far", fidelity: str = "HF", image_size: Any = 64, **kwargs: Any) -> DroneEnv:
    """A single :class:`DroneEnv` (``gymnasium.make("ficl/Drone-v0", ...)`` adds gymnasium's
    checking wrappers around the same thing)."""
    return DroneEnv(difficulty=difficulty, fidelity=fidelity, image_size=image_size, **kwargs)
