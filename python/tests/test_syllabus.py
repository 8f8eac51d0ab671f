"""``ficl.syllabus``: episodes → teacher iterations, and (where syllabus-rl is installed, which
needs torch, so not in CI) the real Syllabus ``Curriculum`` interface."""

import time

import pytest

import ficl
from conftest import SHORT
from ficl.syllabus import HAVE_SYLLABUS, EpisodeBatcher

TEACHER = """
[curriculum]
difficulties = ["near", "far"]
fidelities = ["LF1", "HF"]
[teacher]
kind = "window"
window = 2
cost = { fixed = [1.0, 1.0, 4.0, 4.0] }
"""


def test_every_k_episodes_of_a_task_make_one_iteration():
    teacher = ficl.Teacher.from_toml(TEACHER)
    reference = ficl.Teacher.from_toml(TEACHER)
    b = EpisodeBatcher(teacher, episodes_per_update=2, cost=[0.01, 0.01, 0.04, 0.04])
    assert b.add(0, 1.0) is None
    assert b.add(3, 5.0) is None
    assert b.add(0, 2.0) == {"task": 0, "iteration": 0, "mean_return": 1.5, "cost": 0.01}
    assert b.add("far/HF", 7.0) == {"task": 3, "iteration": 1, "mean_return": 6.0, "cost": 0.04}
    reference.observe(0, 0, 1.5, 0.01)
    reference.observe(3, 1, 6.0, 0.04)
    assert teacher.q_values() == reference.q_values()
    assert teacher.probabilities() == reference.probabilities()


def test_batcher_checks_its_arguments():
    teacher = ficl.Teacher.from_toml(TEACHER)
    with pytest.raises(ValueError, match="episodes_per_update must be >= 1"):
        EpisodeBatcher(teacher, 0)
    with pytest.raises(ValueError, match="one entry per task"):
        EpisodeBatcher(teacher, 1, cost=[1.0])
    assert EpisodeBatcher(teacher, 1).add(2, 0.5)["cost"] == 1.0


@pytest.mark.skipif(not HAVE_SYLLABUS, reason="syllabus-rl is not installed (needs torch)")
def test_a_syllabus_curriculum_driven_by_a_ficl_teacher():
    from syllabus.core import Curriculum
    from syllabus.task_space import DiscreteTaskSpace

    from ficl.syllabus import FiclCurriculum

    teacher = ficl.Teacher.from_toml(TEACHER, seed=2)
    cur = FiclCurriculum(teacher, episodes_per_update=1)
    assert isinstance(cur, Curriculum) and isinstance(cur.task_space, DiscreteTaskSpace)
    assert cur.num_tasks == 4
    tasks = cur.sample(k=5)
    assert len(tasks) == 5 and all(t in range(4) for t in tasks)
    for it, task in enumerate([0, 0, 1, 1, 0]):
        cur.update_on_episode(episode_return=0.1 * it * (task + 1), length=10, task=task, progress=0.0)
    assert cur.batcher.iteration == 5
    assert cur._sample_distribution() == teacher.probabilities()
    assert teacher.probabilities() != [0.25] * 4  # the teacher learnt something


@pytest.mark.skipif(not HAVE_SYLLABUS, reason="syllabus-rl is not installed (needs torch)")
def test_syllabus_sync_wrappers_drive_the_drone_with_a_ficl_teacher():
    """Syllabus' own machinery end to end: its curriculum sync wrapper around FiclCurriculum,
    its environment sync wrapper around the drone; the teacher picks every episode's task."""
    from syllabus.core import GymnasiumSyncWrapper, make_multiprocessing_curriculum

    from ficl.syllabus import DroneTaskWrapper, FiclCurriculum

    teacher = ficl.Teacher.from_toml(TEACHER, seed=5)
    cur = FiclCurriculum(teacher, episodes_per_update=1)
    sync = make_multiprocessing_curriculum(cur)
    env = ficl.make(image_size=16, config={**SHORT, "curriculum": {"difficulties": ["near", "far"], "fidelities": ["LF1", "HF"]}})
    env = GymnasiumSyncWrapper(DroneTaskWrapper(env), cur.task_space, sync.components)
    seen = []
    try:
        for _ in range(6):
            _, info = env.reset()
            seen.append(info["task"])
            done = False
            while not done:
                _, _, term, trunc, _ = env.step(env.action_space.sample())
                done = term or trunc
        for _ in range(100):  # the curriculum's update thread catches up
            if cur.batcher.iteration >= 5:
                break
            time.sleep(0.05)
    finally:
        sync.stop()
    assert all(t in range(4) for t in seen)
    assert cur.batcher.iteration >= 5
    assert teacher.q_values() != [0.0] * 4
