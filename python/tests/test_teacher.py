"""Teachers from Python give ``ficl teacher replay``'s numbers on the same events.

Always against ``data/teacher_replay.json`` (captured from the release binary by
``teacher_cases.py``), and against the binary itself when this checkout has one (CI builds it
before the Python tests run). Equality is exact: both are the same Rust teacher.
"""

import json

import pytest

import ficl
from teacher_cases import CASES, GOLDEN, events, find_binary, n_tasks, run_binary


def python_replay(config: str, evs: list) -> list:
    return ficl.replay(ficl.Teacher.from_toml(config), evs)


def golden():
    return json.loads(GOLDEN.read_text())


@pytest.mark.parametrize("name", sorted(CASES))
def test_replay_matches_the_captured_cli_output(name):
    case = golden()[name]
    assert case["config"] == CASES[name], "the case changed: rerun teacher_cases.py"
    got = python_replay(case["config"], case["events"])
    assert got == case["output"]


@pytest.mark.skipif(find_binary() is None, reason="no release ficl binary in this checkout")
@pytest.mark.parametrize("name", sorted(CASES))
def test_replay_matches_the_cli_binary(name):
    config = CASES[name]
    evs = events(n_tasks(config), count=80, seed=11)
    assert python_replay(config, evs) == run_binary(find_binary(), config, evs)


def test_from_dict_equals_from_toml():
    d = {
        "curriculum": {"difficulties": ["near", "mid", "far"], "fidelities": ["LF1", "LF2", "HF"]},
        "teacher": {"kind": "window", "window": 4, "cost": {"fixed": [1, 1, 1, 2, 2, 2, 5, 5, 5]}},
    }
    toml = CASES["replay-ficl.toml"].replace("window = 10", "window = 4").replace(
        "cost = { smoothing = 0.1 }", "cost = { fixed = [1, 1, 1, 2, 2, 2, 5, 5, 5] }"
    )
    evs = events(9)
    assert ficl.replay(ficl.Teacher.from_dict(d), evs) == python_replay(toml, evs)


def test_sample_is_seeded_and_follows_the_distribution():
    t = ficl.Teacher.from_toml(CASES["fixed"], seed=1)
    assert t.kind == "fixed" and t.n_tasks == 9 and t.target == 8
    assert {t.sample() for _ in range(20)} == {4}
    a = ficl.Teacher.from_toml(CASES["uniform"], seed=3)
    b = ficl.Teacher.from_toml(CASES["uniform"], seed=3)
    assert [a.sample() for _ in range(50)] == [b.sample() for _ in range(50)]
    assert len({a.sample() for _ in range(200)}) == 9
    assert a.probabilities() == [1 / 9] * 9


def test_observe_takes_task_names_and_rejects_bad_outcomes():
    t = ficl.Teacher.from_toml(CASES["replay-ficl.toml"])
    t.observe("far/HF", 0, 0.1, 0.03)
    t.observe(("near", "LF1"), 1, 0.2, 0.01)
    with pytest.raises(ValueError, match="task id 9 is out of range"):
        t.observe(9, 2, 0.0, 0.01)
    with pytest.raises(ValueError, match="mean_return must be finite"):
        t.observe(0, 2, float("nan"), 0.01)
    with pytest.raises(ValueError, match="cost must be finite and > 0"):
        t.observe(0, 2, 0.0, 0.0)
    with pytest.raises(ValueError, match="unknown fidelity 'XF'"):
        t.observe("near/XF", 2, 0.0, 0.01)


def test_bad_configs_name_the_field():
    with pytest.raises(ValueError, match=r"config field teacher.alpha must be in \(0, 1\] \(got 1.5\)"):
        ficl.Teacher.from_toml(CASES["uniform"] + "alpha = 1.5\n")
    with pytest.raises(ValueError, match="unknown field `alpah`"):
        ficl.Teacher.from_dict({"curriculum": {"difficulties": ["a"], "fidelities": ["b"]}, "teacher": {"alpah": 1}})
    with pytest.raises(ValueError, match="missing field `teacher`"):
        ficl.Teacher.from_toml(CURRICULUM_ONLY)


def test_a_gated_teacher_moves_along_its_chain_on_evaluated_success():
    toml = (
        '[curriculum]\ndifficulties = ["near", "mid", "far"]\nfidelities = ["LF1", "LF2", "HF"]\n'
        '[teacher]\nkind = "gated"\nstages = [0, 6, 8]\ngate_success = 0.8\ngate_window = 2\n'
        "stage_cap = 100000\n"
    )
    t = ficl.Teacher.from_toml(toml)
    assert t.kind == "gated" and t.gate_task() == 0 and t.sample() == 0
    t.observe_gate("near/LF1", 0.7, 1000)
    t.observe_gate("near/LF1", 0.9, 2000)  # (0.7 + 0.9) / 2 = 0.8
    assert t.gate_task() == 6 and t.probabilities()[6] == 1.0
    t.observe_gate("near/HF", 0.0, 102000)  # 100k decisions in the stage: the cap
    assert t.gate_task() == 8
    with pytest.raises(ValueError, match="success must be a rate"):
        t.observe_gate(8, 1.5, 0)
    assert ficl.Teacher.from_toml(CASES["uniform"]).gate_task() is None
    with pytest.raises(ValueError, match="teacher.stages must list"):
        ficl.Teacher.from_toml(toml.replace("stages = [0, 6, 8]\n", ""))


CURRICULUM_ONLY = '[curriculum]\ndifficulties = ["a"]\nfidelities = ["b"]\n'
