"""A FICL teacher as a Syllabus curriculum (PyPI ``syllabus-rl``), over a ``Discrete`` task space.

Syllabus reports finished episodes (``update_on_episode(return, length, task, ...)``) and asks
for tasks (``sample(k)``); a FICL teacher learns from *iterations*: one task, the mean return of
its episodes, the cost per environment step. :class:`EpisodeBatcher` is that translation:
every ``episodes_per_update`` episodes of one task make one iteration, reported to the teacher
with the iteration's index (the slope's x-axis) and the task's cost. Costs come from
``cost`` (a callable ``task -> seconds per step``, or a sequence indexed by task), default 1 s
for every task (then a cost-aware teacher behaves like plain TSCL unless its config fixes a cost
table: ``cost = { fixed = [...] }`` in ``[teacher]``).

:class:`FiclCurriculum` and :class:`DroneTaskWrapper` (Syllabus' task interface for
:class:`ficl.DroneEnv`, so Syllabus' sync wrappers can hand it tasks) need ``syllabus-rl`` (which
needs torch); :class:`EpisodeBatcher` does not, so the translation is tested without it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Optional, Union

from ficl.teacher import Teacher

Cost = Union[None, Callable[[int], float], Sequence[float]]


class EpisodeBatcher:
    """Groups episodes per task into teacher iterations (see the module docs)."""

    def __init__(self, teacher: Teacher, episodes_per_update: int = 8, cost: Cost = None):
        if isinstance(episodes_per_update, bool) or not isinstance(episodes_per_update, int):
            raise TypeError(f"episodes_per_update must be an int (got {episodes_per_update!r})")
        if episodes_per_update < 1:
            raise ValueError(f"episodes_per_update must be >= 1 (got {episodes_per_update})")
        if cost is not None and not callable(cost):
            table = [float(c) for c in cost]
            if len(table) != teacher.n_tasks:
                raise ValueError(
                    f"cost must have one entry per task ({teacher.n_tasks}), got {len(table)}"
                )
            cost = table.__getitem__
        self.teacher = teacher
        self.episodes_per_update = episodes_per_update
        self._cost = cost if cost is not None else (lambda task: 1.0)
        self._returns: dict[int, list[float]] = {}
        self.iteration = 0

    def add(self, task: int, episode_return: float) -> Optional[dict]:
        """Records one episode; returns the outcome given to the teacher when it completed an
        iteration (``{"task", "iteration", "mean_return", "cost"}``), else ``None``."""
        task = self.teacher.tasks.id(task)
        buf = self._returns.setdefault(task, [])
        buf.append(float(episode_return))
        if len(buf) < self.episodes_per_update:
            return None
        outcome = {
            "task": task,
            "iteration": self.iteration,
            "mean_return": sum(buf) / len(buf),
            "cost": float(self._cost(task)),
        }
        self.teacher.observe(**outcome)
        buf.clear()
        self.iteration += 1
        return outcome


try:
    from syllabus.core import Curriculum as _Curriculum
    from syllabus.core import TaskWrapper as _TaskWrapper
    from syllabus.task_space import DiscreteTaskSpace

    HAVE_SYLLABUS = True
except ImportError:  # syllabus-rl is optional (it needs torch and ray).
    HAVE_SYLLABUS = False
    _Curriculum = object  # type: ignore[assignment,misc]
    _TaskWrapper = object  # type: ignore[assignment,misc]


class FiclCurriculum(_Curriculum):  # type: ignore[misc,valid-type]
    """A Syllabus ``Curriculum`` whose task distribution is a FICL :class:`~ficl.Teacher`'s.

    ``task_space`` defaults to ``DiscreteTaskSpace(teacher.n_tasks)`` (task ``i`` is the
    teacher's id ``i``; for the drone, ``ficl.make_vec``'s ids). Other keyword arguments go to
    Syllabus' ``Curriculum``.
    """

    def __init__(
        self,
        teacher: Teacher,
        task_space: Any = None,
        episodes_per_update: int = 8,
        cost: Cost = None,
        **kwargs: Any,
    ):
        if not HAVE_SYLLABUS:
            raise ImportError("ficl.syllabus.FiclCurriculum needs syllabus-rl: pip install syllabus-rl")
        if task_space is None:
            task_space = DiscreteTaskSpace(teacher.n_tasks)
        if task_space.num_tasks != teacher.n_tasks:
            raise ValueError(
                f"the task space has {task_space.num_tasks} tasks, the teacher {teacher.n_tasks}"
            )
        super().__init__(task_space, **kwargs)
        self.teacher = teacher
        self.batcher = EpisodeBatcher(teacher, episodes_per_update, cost)

    @property
    def requires_step_updates(self) -> bool:
        return False

    def _sample_distribution(self) -> list[float]:
        return self.teacher.probabilities()

    def sample(self, k: int = 1) -> list:
        """``k`` tasks drawn by the teacher (its own seeded RNG, so a seed fixes them)."""
        if self._should_use_startup_sampling():
            return self._startup_sample(k)
        # Syllabus passes tasks around encoded; a Discrete space encodes task i as i.
        return [self.teacher.sample() for _ in range(k)]

    def update_on_episode(self, episode_return, length, task, progress, env_id=None) -> None:
        super().update_on_episode(episode_return, length, task, progress, env_id)
        self.batcher.add(int(task), episode_return)


class DroneTaskWrapper(_TaskWrapper):  # type: ignore[misc,valid-type]
    """Syllabus' ``TaskWrapper`` for a :class:`ficl.DroneEnv`: ``change_task(i)`` makes the next
    episode one of task id ``i`` (Syllabus' sync wrappers call it through ``reset(new_task=i)``)."""

    def __init__(self, env):
        if not HAVE_SYLLABUS:
            raise ImportError("ficl.syllabus.DroneTaskWrapper needs syllabus-rl: pip install syllabus-rl")
        super().__init__(env)
        self.task = env.unwrapped.next_task()

    def change_task(self, new_task):
        self.task = int(new_task)

    def reset(self, new_task=None, **kwargs):
        if new_task is not None:
            self.change_task(new_task)
        options = dict(kwargs.pop("options", None) or {})
        options["task"] = self.task
        obs, info = self.env.reset(options=options, **kwargs)
        info["task_completion"] = 0.0
        return obs, info
