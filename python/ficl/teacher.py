"""FICL's curriculum teachers from Python: :class:`Teacher` and :func:`replay`.

A teacher is built by ficl-core's ``build_teacher`` from the same ``[curriculum]`` and
``[teacher]`` tables as ``ficl train`` and ``ficl teacher replay`` (TOML text, a file, or a dict
with those two keys), so it gives the same numbers as the Rust teacher of a run on the same
events. It sees only task ids, iteration indices, mean returns and costs: drive it from any
training loop (``sample()`` → train on that task → ``observe(...)``), or from Syllabus with
:mod:`ficl.syllabus`.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Union

from ficl import _ficl
from ficl._tasks import TaskSpec, TaskTable


class Teacher:
    """A curriculum teacher (window/online/naive/sampling/uniform/fixed/gated; FICL when
    ``cost_aware``). ``seed`` seeds the RNG that :meth:`sample` draws with."""

    def __init__(self, core: _ficl.Teacher):
        self._core = core
        self.tasks = TaskTable(core.tasks(), core.target)

    @classmethod
    def from_toml(cls, text: str, seed: int = 0) -> "Teacher":
        """From TOML text with ``[curriculum]`` and ``[teacher]`` tables (others are ignored)."""
        if not isinstance(text, str):
            raise TypeError(f"from_toml takes TOML text (str), got {type(text).__name__}")
        return cls(_ficl.Teacher(toml=text, seed=seed))

    @classmethod
    def from_file(cls, path: Union[str, Path], seed: int = 0) -> "Teacher":
        """From a TOML file, e.g. ``configs/teacher/replay-ficl.toml`` or a run's config.toml."""
        return cls.from_toml(Path(path).read_text(), seed=seed)

    @classmethod
    def from_dict(cls, config: Mapping, seed: int = 0) -> "Teacher":
        """From a dict ``{"curriculum": {...}, "teacher": {...}}`` (same keys as the TOML)."""
        if not isinstance(config, Mapping):
            raise TypeError(f"from_dict takes a dict, got {type(config).__name__}")
        return cls(_ficl.Teacher(json=json.dumps(config), seed=seed))

    @property
    def kind(self) -> str:
        return self._core.kind

    @property
    def n_tasks(self) -> int:
        return self._core.n_tasks

    @property
    def target(self) -> int:
        """The curriculum's target task id."""
        return self._core.target

    def sample(self) -> int:
        """The task id of the next iteration, drawn from :meth:`probabilities`."""
        return self._core.sample()

    def observe(self, task: TaskSpec, iteration: int, mean_return: float, cost: float) -> None:
        """One iteration's result: task trained on, iteration index, mean episodic return, and
        its sampling cost in seconds per environment step (> 0). Raises ``ValueError`` on a task
        out of range or a non-finite number."""
        self._core.observe(self.tasks.id(task), int(iteration), float(mean_return), float(cost))

    def gate_task(self) -> int | None:
        """The task whose evaluated success a ``gated`` teacher moves on by (its current stage),
        or None for the other kinds: evaluate it periodically and pass the success rate to
        :meth:`observe_gate`."""
        return self._core.gate_task()

    def observe_gate(self, task: TaskSpec, success: float, decisions: int) -> None:
        """An evaluation of :meth:`gate_task`: its success rate in [0, 1] and the decisions
        (environment steps) trained so far. Raises ``ValueError`` on a task out of range or a
        rate outside [0, 1]; the other kinds ignore it."""
        self._core.observe_gate(self.tasks.id(task), float(success), int(decisions))

    def probabilities(self) -> list[float]:
        """The distribution the next :meth:`sample` draws from, by task id."""
        return self._core.probabilities()

    def q_values(self) -> list[float]:
        """The teacher's value per task (Q for the Q-value teachers)."""
        return self._core.q_values()

    def costs(self) -> list[float]:
        """The cost per task (seconds per step) the teacher currently assumes."""
        return self._core.costs()

    def __repr__(self) -> str:
        return f"ficl.Teacher(kind={self.kind!r}, n_tasks={self.n_tasks}, target={self.target})"


def replay(teacher: Teacher, events: Iterable[Mapping]) -> list[dict]:
    """Feeds ``events`` (dicts with ``task``, ``iteration``, ``mean_return``, ``cost``, as in
    ``ficl teacher replay``'s JSON lines) to ``teacher`` and returns, after each, what that
    command prints: ``{"iteration", "task", "q", "p", "costs"}``."""
    out = []
    for n, event in enumerate(events, start=1):
        keys = {"task", "iteration", "mean_return", "cost"}
        if set(event) != keys:
            raise ValueError(f"event {n} must have exactly the keys {sorted(keys)} (got {sorted(event)})")
        teacher.observe(event["task"], event["iteration"], event["mean_return"], event["cost"])
        out.append(
            {
                "iteration": event["iteration"],
                "task": event["task"],
                "q": teacher.q_values(),
                "p": teacher.probabilities(),
                "costs": teacher.costs(),
            }
        )
    return out
