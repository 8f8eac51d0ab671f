"""Task names and ids: the one place that turns what a user writes into a task id.

A task is a (difficulty, fidelity) pair of the environment's curriculum (by default every drone
difficulty level x every fidelity level: ``near``/``mid``/``far`` x ``LF1``/``LF2``/``HF``).
Ids are fidelity-major, ``id = fidelity_index * n_difficulties + difficulty_index``, as in the
Rust crates, so a teacher built from the same ``[curriculum]`` table speaks the same ids.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Union

import numpy as np

#: What a task may be given as: an id, a ``(difficulty, fidelity)`` pair, a
#: ``{"difficulty": ..., "fidelity": ...}`` dict, or a ``"difficulty/fidelity"`` string.
TaskSpec = Union[int, Sequence, Mapping, str]


def _lookup(name: object, names: list[str], what: str) -> int:
    if not isinstance(name, str):
        raise TypeError(f"{what} must be a level name (str), got {type(name).__name__} {name!r}")
    if name in names:
        return names.index(name)
    folded = [n for n in names if n.lower() == name.lower()]
    if len(folded) == 1:
        return names.index(folded[0])
    raise ValueError(f"unknown {what} {name!r} (expected one of {', '.join(names)})")


class TaskTable:
    """The tasks of one environment's curriculum, by id and by level names."""

    def __init__(self, rows: list[tuple[int, str, str]], target: int):
        self.rows = list(rows)
        self.target = target
        self.difficulties: list[str] = []
        self.fidelities: list[str] = []
        for _, d, f in self.rows:
            if d not in self.difficulties:
                self.difficulties.append(d)
            if f not in self.fidelities:
                self.fidelities.append(f)
        self._ids = {(d, f): i for i, d, f in self.rows}

    def __len__(self) -> int:
        return len(self.rows)

    def label(self, task: int) -> str:
        """``"difficulty/fidelity"`` of task ``task``."""
        _, d, f = self.rows[task]
        return f"{d}/{f}"

    def id(self, task: TaskSpec) -> int:
        """The id of ``task`` (see :data:`TaskSpec`); raises ``ValueError``/``TypeError``."""
        if isinstance(task, (bool, np.bool_)):
            raise TypeError(f"a task must be an id or (difficulty, fidelity) names, got {task!r}")
        if isinstance(task, (int, np.integer)):
            if not 0 <= int(task) < len(self.rows):
                raise ValueError(
                    f"task id {int(task)} is out of range (this environment has tasks "
                    f"0..{len(self.rows) - 1})"
                )
            return int(task)
        if isinstance(task, str):
            parts = task.split("/")
            if len(parts) != 2:
                raise ValueError(
                    f"a task string must be 'difficulty/fidelity', e.g. 'far/HF' (got {task!r})"
                )
            d, f = parts
        elif isinstance(task, Mapping):
            extra = set(task) - {"difficulty", "fidelity"}
            if extra or len(task) != 2:
                raise ValueError(
                    f"a task dict needs exactly the keys 'difficulty' and 'fidelity' (got {sorted(task)})"
                )
            d, f = task["difficulty"], task["fidelity"]
        elif isinstance(task, Sequence) and len(task) == 2:
            d, f = task
        else:
            raise TypeError(
                "a task must be an id, a (difficulty, fidelity) pair, a dict with those keys "
                f"or a 'difficulty/fidelity' string (got {task!r})"
            )
        di = _lookup(d, self.difficulties, "difficulty")
        fi = _lookup(f, self.fidelities, "fidelity")
        return self._ids[(self.difficulties[di], self.fidelities[fi])]
