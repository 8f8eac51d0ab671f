"""Type stubs of the extension module ``ficl._ficl`` (crates/py, PyO3).

Hand-written from the ``#[pymethods]`` of crates/py/src/{env,teacher,tensorboard}.rs; keep them
in step when a signature there changes (``python/tests/test_stubs.py`` checks that every name
and parameter here exists in the built module and the other way round).
"""

from os import PathLike
from pathlib import Path
from types import TracebackType

import numpy as np
import numpy.typing as npt

STATE_LEN: int
ACTION_LEN: int
MAX_IMAGE_SIZE: int
MAX_ENVS: int
DEPTH_FAR: float
SEGMENTATION_CLASSES: dict[str, int]
SCENARIOS: dict[str, str]
__version__: str

# "image" (n, h, w, 3) uint8; "depth" (n, h, w) float32 and "segmentation" (n, h, w) uint8 when
# the config's drone.observations names them (VecEnvCore.camera_outputs).
Camera = dict[str, npt.NDArray[np.generic]]

Observation = tuple[
    npt.NDArray[np.float32],  # state (n, STATE_LEN)
    Camera,  # camera
    npt.NDArray[np.int64],  # task (n,)
]

Finished = tuple[
    npt.NDArray[np.int64],  # env (k,)
    npt.NDArray[np.float32],  # final_state (k, STATE_LEN)
    Camera,  # final_camera (k, ...)
    npt.NDArray[np.float64],  # return (k,)
    npt.NDArray[np.int64],  # length (k,)
    npt.NDArray[np.int64],  # time_limit (k,)
    npt.NDArray[np.bool_],  # goal_reached (k,)
    npt.NDArray[np.int64],  # task (k,)
]

class VecEnvCore:
    """N drone environments with forest cameras on ficl-core's VecEnv."""

    def __init__(
        self,
        *,
        num_envs: int,
        height: int,
        width: int,
        task: int,
        seed: int = 0,
        threads: int = 0,
        autoreset: bool = True,
        toml: str | None = None,
        json: str | None = None,
        scenario: str | None = None,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def image_shape(self) -> tuple[int, int]: ...
    @property
    def camera_outputs(self) -> list[str]: ...
    @property
    def target(self) -> int: ...
    def tasks(self) -> list[tuple[int, str, str]]: ...
    def next_tasks(self) -> list[int]: ...
    def set_task(self, env: int, task: int) -> None: ...
    def reset(self, envs: list[int] | None = None, seed: int | None = None) -> Observation: ...
    def step(
        self, actions: npt.NDArray[np.float32]
    ) -> tuple[
        npt.NDArray[np.float32],  # state
        Camera,  # camera
        npt.NDArray[np.float32],  # reward
        npt.NDArray[np.bool_],  # terminated
        npt.NDArray[np.bool_],  # truncated
        npt.NDArray[np.int64],  # task
        Finished,
    ]: ...

class Teacher:
    """A curriculum teacher over the tasks of a curriculum (fidelity-major task ids)."""

    def __init__(self, *, toml: str | None = None, json: str | None = None, seed: int = 0) -> None: ...
    @property
    def kind(self) -> str: ...
    @property
    def n_tasks(self) -> int: ...
    @property
    def target(self) -> int: ...
    def tasks(self) -> list[tuple[int, str, str]]: ...
    def sample(self) -> int: ...
    def observe(self, task: int, iteration: int, mean_return: float, cost: float) -> None: ...
    def gate_task(self) -> int | None: ...
    def observe_gate(self, task: int, success: float, decisions: int) -> None: ...
    def probabilities(self) -> list[float]: ...
    def q_values(self) -> list[float]: ...
    def costs(self) -> list[float]: ...

class SummaryWriter:
    """Writes one TensorBoard event file into ``log_dir`` (created if missing)."""

    def __init__(self, log_dir: str | PathLike[str]) -> None: ...
    @property
    def path(self) -> Path: ...
    def add_scalar(self, tag: str, value: float, step: int, wall_time: float | None = None) -> None: ...
    def flush(self) -> None: ...
    def close(self) -> None: ...
    def __enter__(self) -> SummaryWriter: ...
    def __exit__(
        self,
        _ty: type[BaseException] | None,
        _value: BaseException | None,
        _tb: TracebackType | None,
    ) -> bool: ...
