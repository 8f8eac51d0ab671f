"""Event files from ficl's Rust writer, read back by the real ``tensorboard`` package.

Two of tensorboard's readers: the legacy ``EventAccumulator`` (scalars as ``simple_value``) and
the plugin ``EventAccumulator`` that the TensorBoard server uses (scalars migrated to tensors
with the scalar plugin's metadata), so the files show up in TensorBoard's Scalars tab.
"""

import math

import pytest

import ficl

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
