"""FICL from Python: a fast camera drone environment and cost-aware curriculum teachers.

- :func:`make_vec` — N drone environments with forest cameras as a ``gymnasium.vector.VectorEnv``
  (rendered and stepped in Rust, in parallel, with the GIL released); :func:`make` or
  ``gymnasium.make("ficl/Drone-v0", ...)`` for one. Tasks are (difficulty, fidelity) pairs
  (``near``/``mid``/``far`` x ``LF1``/``LF2``/``HF``) settable per sub-environment.
  ``scenario="seeing"`` (or ``gymnasium.make("ficl/DroneSeeing-v0")``) is the seeing task the
  project studies; :func:`scenarios` lists the presets. ``drone.observations`` adds depth and
  segmentation to the camera's image.
- :class:`Teacher` — FICL's (and TSCL's) curriculum teachers, built from the same TOML tables as
  the ``ficl`` command line; :mod:`ficl.syllabus` makes one a Syllabus curriculum.
- :mod:`ficl.sb3` — the same vector as a Stable-Baselines3 ``VecEnv`` (no ``DummyVecEnv``).
- :class:`SummaryWriter` — TensorBoard event files, written by the same Rust code as
  ``ficl train``'s.
- ``python -m ficl.bench`` — steps per second per fidelity level.

>>> import ficl
>>> env = ficl.make_vec(difficulty="near", fidelity="HF", num_envs=4, image_size=64)
>>> obs, info = env.reset(seed=0)
>>> obs["image"].shape, obs["state"].shape
((4, 64, 64, 3), (4, 8))
"""

import gymnasium

from ficl._ficl import SummaryWriter, __version__
from ficl._tasks import TaskSpec, TaskTable
from ficl.envs import (
    ACTION_LEN,
    DEPTH_FAR,
    SEGMENTATION_CLASSES,
    STATE_LEN,
    DroneEnv,
    DroneVectorEnv,
    make,
    make_vec,
    scenarios,
)
from ficl.teacher import Teacher, replay

__all__ = [
    "ACTION_LEN",
    "DEPTH_FAR",
    "SEGMENTATION_CLASSES",
    "STATE_LEN",
    "DroneEnv",
    "DroneVectorEnv",
    "SummaryWriter",
    "TaskSpec",
    "TaskTable",
    "Teacher",
    "__version__",
    "make",
    "make_vec",
    "replay",
    "scenarios",
]

ENV_ID = "ficl/Drone-v0"
#: The seeing task (``scenario="seeing"``) as a registered environment.
SEEING_ENV_ID = "ficl/DroneSeeing-v0"

for _id, _kwargs in [(ENV_ID, {}), (SEEING_ENV_ID, {"scenario": "seeing"})]:
    if _id not in gymnasium.registry:
        gymnasium.register(
            id=_id,
            entry_point="ficl.envs:DroneEnv",
            vector_entry_point="ficl.envs:DroneVectorEnv",
            kwargs=_kwargs,
        )
