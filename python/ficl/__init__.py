"""FICL from Python: a fast camera drone environment and cost-aware curriculum teachers.

- :func:`make_vec` — N drone environments with forest cameras as a ``gymnasium.vector.VectorEnv``
  (rendered and stepped in Rust, in parallel, with the GIL released); :func:`make` or
  ``gymnasium.make("ficl/Drone-v0", ...)`` for one. Tasks are (difficulty, fidelity) pairs
  (``near``/``mid``/``far`` x ``LF1``/``LF2``/``HF``) settable per sub-environment.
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
]

ENV_ID = "ficl/Drone-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="ficl.envs:DroneEnv",
        vector_entry_point="ficl.envs:DroneVectorEnv",
    )
