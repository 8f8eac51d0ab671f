"""The teacher parity cases: configs x events, and how to run ``ficl teacher replay`` on them.

``python python/tests/teacher_cases.py PATH/TO/ficl`` rewrites ``data/teacher_replay.json`` from
that binary's output (run it when a teacher's numbers change on purpose); ``test_teacher.py``
compares the Python binding with that file always, and with the binary itself when it finds one.
"""

import json
import os
import random
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
GOLDEN = HERE / "data" / "teacher_replay.json"

CURRICULUM = """
[curriculum]
difficulties = ["near", "mid", "far"]
fidelities = ["LF1", "LF2", "HF"]
"""

FIXED = "cost = { fixed = [0.007, 0.007, 0.007, 0.015, 0.015, 0.015, 0.035, 0.035, 0.035] }"

REPLAY_FICL = REPO / "configs" / "teacher" / "replay-ficl.toml"


def _replay_ficl() -> str:
    """configs/teacher/replay-ficl.toml, or outside a checkout (a wheel's tests) the copy the
    golden file holds."""
    if REPLAY_FICL.is_file():
        return REPLAY_FICL.read_text()
    return json.loads(GOLDEN.read_text())["replay-ficl.toml"]["config"]


CASES = {
    "replay-ficl.toml": _replay_ficl(),
    "window-tscl": CURRICULUM + "[teacher]\nkind = \"window\"\ncost_aware = false\n",
    "window-fixed-cost-eps": CURRICULUM
    + f"[teacher]\nkind = \"window\"\npolicy = \"epsilon_greedy\"\nepsilon = 0.2\nwindow = 4\n{FIXED}\n",
    "online-signed": CURRICULUM + "[teacher]\nkind = \"online\"\nsigned = true\nalpha = 0.3\n",
    "naive": CURRICULUM + "[teacher]\nkind = \"naive\"\nwindow = 3\ntemperature = 0.05\n",
    "sampling": CURRICULUM + "[teacher]\nkind = \"sampling\"\nwindow = 5\n",
    "uniform": CURRICULUM + "[teacher]\nkind = \"uniform\"\n",
    "fixed": CURRICULUM + "[teacher]\nkind = \"fixed\"\ntask = 4\n",
    "learning-progress": CURRICULUM
    + "[teacher]\nkind = \"learning_progress\"\nalpha = 1.0\ntemperature_scale = \"running\"\n"
    + "temperature = 0.1\nfloor = 0.1\nlp_fast = 0.4\nlp_slow = 0.1\n",
    "hf-tscl": '[curriculum]\ndifficulties = ["near", "mid", "far"]\nfidelities = ["HF"]\n'
    + "[teacher]\ncost_aware = false\nbeta = 2.0\n",
}


def events(n_tasks: int, count: int = 30, seed: int = 7) -> list:
    """A reproducible log: tasks drawn at random, returns rising per task, costs by fidelity."""
    rng = random.Random(seed)
    out, level = [], [0.0] * n_tasks
    for it in range(count):
        task = rng.randrange(n_tasks)
        level[task] += rng.uniform(-0.01, 0.03)
        cost = (0.007, 0.015, 0.035)[min(task * 3 // n_tasks, 2)] * rng.uniform(0.9, 1.1)
        out.append({"task": task, "iteration": it, "mean_return": round(level[task], 6), "cost": round(cost, 6)})
    return out


def n_tasks(config: str) -> int:
    return 3 if "hf-tscl" in config or 'fidelities = ["HF"]' in config else 9


def run_binary(binary: str, config: str, evs: list) -> list:
    """``ficl teacher replay`` on ``config`` and ``evs``: its JSON lines, parsed."""
    with tempfile.TemporaryDirectory() as d:
        cfg = Path(d) / "teacher.toml"
        cfg.write_text(config)
        ev = Path(d) / "events.jsonl"
        ev.write_text("".join(json.dumps(e) + "\n" for e in evs))
        out = subprocess.run(
            [binary, "teacher", "replay", "--config", str(cfg), "--events", str(ev)],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def find_binary():
    """The release ``ficl`` binary, if this checkout (or $CARGO_TARGET_DIR, or $FICL_BIN) has one."""
    candidates = [os.environ.get("FICL_BIN")]
    if os.environ.get("CARGO_TARGET_DIR"):
        candidates.append(str(Path(os.environ["CARGO_TARGET_DIR"]) / "release" / "ficl"))
    candidates.append(str(REPO / "target" / "release" / "ficl"))
    for c in candidates:
        if c and Path(c).is_file() and os.access(c, os.X_OK):
            return c
    return None


if __name__ == "__main__":
    binary = sys.argv[1]
    golden = {}
    for name, config in CASES.items():
        evs = events(n_tasks(config))
        golden[name] = {"config": config, "events": evs, "output": run_binary(binary, config, evs)}
    GOLDEN.write_text(json.dumps(golden) + "\n")
    print(f"wrote {GOLDEN} ({len(golden)} cases)")
