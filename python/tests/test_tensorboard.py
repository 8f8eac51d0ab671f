"""Event files from ficl's Rust writer (and from ``ficl train``), read back by the real
``tensorboard`` package.

Two of tensorboard's readers: the legacy ``EventAccumulator`` (scalars as ``simple_value``) and
the plugin ``EventAccumulator`` that the TensorBoard server uses (scalars migrated to tensors
with the scalar plugin's metadata), so the files show up in TensorBoard's Scalars tab.
"""

import csv
import math
import subprocess

import pytest

import ficl
from conftest import REPO
from teacher_cases import find_binary

pytest.importorskip("tensorboard")
from tensorboard.backend.event_processing import event_accumulator, plugin_event_accumulator  # noqa: E402
from tensorboard.backend.event_processing.event_file_loader import EventFileLoader  # noqa: E402
from tensorboard.util import tensor_util  # noqa: E402

SERIES = {
    "charts/episodic_return": [(1000, 0.5), (2000, -0.25), (3000, 1e-7)],
    "losses/value_loss": [(1000, 0.0), (2000, 3.5e3)],
    "teacher/p_far/HF": [(2000, 1 / 9)],
}


def write(log_dir):
    with ficl.SummaryWriter(str(log_dir)) as w:
        for tag, points in SERIES.items():
            for step, value in points:
                w.add_scalar(tag, value, step, wall_time=1.7e9 + step)
        path = w.path
    return path


def test_files_are_named_and_framed_as_tensorboard_expects(tmp_path):
    path = write(tmp_path / "tb")
    assert path.parent == tmp_path / "tb"
    assert path.name.startswith("events.out.tfevents.")
    events = list(EventFileLoader(str(path)).Load())  # checks every record's CRCs
    assert events[0].file_version == "brain.Event:2"
    assert len(events) == 1 + sum(len(p) for p in SERIES.values())
    assert events[1].wall_time == 1.7e9 + 1000 and events[1].step == 1000


def test_legacy_accumulator_reads_every_scalar(tmp_path):
    write(tmp_path)
    acc = event_accumulator.EventAccumulator(str(tmp_path))
    acc.Reload()
    assert sorted(acc.Tags()["scalars"]) == sorted(SERIES)
    for tag, points in SERIES.items():
        got = [(e.step, e.value) for e in acc.Scalars(tag)]
        assert [s for s, _ in got] == [s for s, _ in points]
        for (_, v), (_, want) in zip(got, points):
            assert math.isclose(v, want, rel_tol=1e-7)  # stored as float32


def test_tensorboard_servers_reader_sees_scalar_plugin_data(tmp_path):
    write(tmp_path)
    acc = plugin_event_accumulator.EventAccumulator(str(tmp_path))
    acc.Reload()
    assert sorted(acc.Tags()["tensors"]) == sorted(SERIES)
    assert set(acc.PluginTagToContent("scalars")) == set(SERIES)
    values = [float(tensor_util.make_ndarray(e.tensor_proto)) for e in acc.Tensors("losses/value_loss")]
    assert values == [0.0, 3500.0]


def test_closed_writer_and_bad_tags_raise(tmp_path):
    w = ficl.SummaryWriter(str(tmp_path))
    with pytest.raises(ValueError, match="tag must not be empty"):
        w.add_scalar("", 1.0, 0)
    w.close()
    with pytest.raises(ValueError, match="closed"):
        w.add_scalar("a", 1.0, 0)
    w.close()  # closing twice is fine


CLEANRL_TAGS = [
    "charts/episodic_return",
    "charts/episodic_length",
    "charts/SPS",
    "charts/learning_rate",
    "losses/value_loss",
    "losses/policy_loss",
    "losses/entropy",
    "losses/old_approx_kl",
    "losses/approx_kl",
    "losses/clipfrac",
    "losses/explained_variance",
]


@pytest.mark.skipif(find_binary() is None, reason="no release ficl binary in this checkout")
def test_ficl_train_logs_cleanrl_names_on_the_env_step_axis(tmp_path):
    """`ficl train` (the smoke comparison's FICL method, 3 iterations) writes event files that
    tensorboard reads: CleanRL's charts and losses, the evaluation and the teacher, by env step."""
    subprocess.run(
        [find_binary(), "train", "--no-progress", "--method", "ficl", "--config",
         str(REPO / "configs" / "smoke.toml"), "--out", str(tmp_path)],
        check=True, capture_output=True,
    )
    (run_dir,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    acc = event_accumulator.EventAccumulator(str(run_dir))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    expected = set(CLEANRL_TAGS) | {"eval/mean_return", "eval/mean_frac_tmax"}
    expected |= {"losses/grad_norm", "charts/epochs", "charts/reward_std"}
    expected |= {f"teacher/{k}_{d}_{f}" for k in "pq" for d in ("near", "mid", "far") for f in ("LF1", "LF2", "HF")}
    assert expected <= tags, expected - tags
    with open(run_dir / "iterations.csv") as f:
        rows = list(csv.DictReader(f))
    sps = acc.Scalars("charts/SPS")
    assert [e.step for e in sps] == [int(r["cum_steps"]) for r in rows]
    for e, r in zip(sps, rows):
        assert math.isclose(e.value, float(r["steps_per_s"]), rel_tol=1e-6)
    with open(run_dir / "eval.csv") as f:
        evals = list(csv.DictReader(f))
    assert [e.step for e in acc.Scalars("eval/mean_return")] == [int(r["cum_steps"]) for r in evals]
