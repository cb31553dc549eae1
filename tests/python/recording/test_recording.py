"""Recordings on disk (docs/recordings.md): the same file format from every backend, streamed
while the hand runs so memory stays bounded, read back to the very arrays that were recorded,
with a sequence column that shows every lost sample."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

import qddhand as qh
from qddhand import recfile
from qddhand.hand import SCHEMA

from _backends import BACKENDS, START, open_hand  # the three backends, opened alike


@pytest.fixture(params=BACKENDS)
def hand(request):
    h, close = open_hand(request.param)
    try:
        yield h
    finally:
        close()


def _move(hand) -> None:
    """Something worth recording: a joint step on the left, a Cartesian hold on the right."""
    hand.left.joint_impedance(START + [0.2, -0.1], stiffness=0.5, damping=0.01)
    hand.right.cartesian_impedance(hand.right.state.x + [0.0, 0.005], stiffness=100, damping=1)


def _assert_same(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for k in a:
        assert a[k].shape == b[k].shape, k
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)  # exact; NaN equals NaN


def _contiguous(seq: np.ndarray) -> None:
    d = np.diff(seq)
    assert (d == 1).all(), f"lost or repeated samples at rows {np.flatnonzero(d != 1)[:5]}"


def test_save_load_round_trip_is_exact(hand, tmp_path):
    _move(hand)
    with hand.record() as rec:
        hand.run(0.15)
        hand.left.joint_impedance(START, stiffness=[0.4, 0.3], damping=0.01)
        with pytest.raises(qh.CommandRefusedError):  # refused: not what the finger did
            hand.right.cartesian_impedance([1.0, 1.0], stiffness=100, damping=1)
        hand.run(0.15)
    path = rec.save(tmp_path / "run.parquet")
    back = qh.load_recording(path)
    _assert_same(rec.data, back.data)
    # The gains commanded during the recording travel with it, refused commands not.
    assert [c["command"] for c in back.commands] == ["joint_impedance"]
    c = back.commands[0]
    assert c["finger"] == "left" and c["stiffness"] == [0.4, 0.3] and c["damping"] == [0.01, 0.01]
    assert rec.data["t"][0] <= c["t"] <= rec.data["t"][-1] + 0.01
    assert back.commands == rec.commands
    meta = back.metadata
    assert meta["backend"] == hand.kind and meta["format"] == recfile.FORMAT
    assert meta["qddhand_version"] == qh.__version__
    assert meta["protocol_version"] == qh.core.PROTOCOL_VERSION
    assert qh.HandConfig.from_dict(meta["hand"]).to_dict() == hand.config.to_dict()
    assert meta["units"]["left.x[0]"] == "m" and meta["units"]["t"] == "s"


def test_streamed_recording_matches_the_in_memory_one_and_loses_no_row(hand, tmp_path):
    """Streaming takes rows out of the recorders in chunks while the hand runs; the file must
    hold every row once, in order: each finger's seq counts up by exactly one."""
    _move(hand)
    path = tmp_path / "stream.parquet"
    with hand.record(path, flush_every=0.05) as rec:  # many chunks in a short run
        hand.run(0.3)
        hand.right.idle()
        hand.run(0.3)
    data = rec.data  # read back from the file
    n = len(data["t"])
    # One row per period (600 at 1 kHz); over serial the last frames may still be in flight.
    assert n >= (300 if hand.kind == "serial" else 600)
    for side in ("left", "right"):
        _contiguous(data[f"{side}.seq"])
    assert (np.diff(data["t"]) > 0).all()
    want = {"t"} | {f"{s}.{c}" for s in ("left", "right") for c in qh.Recording.columns(hand.kind)}
    assert want <= set(data)
    # The file's rows are what the firmware reported: the joint setpoint in effect.
    np.testing.assert_allclose(data["left.theta_desired"][-1], START + [0.2, -0.1], atol=1e-6)
    _assert_same(qh.load_recording(path).data, data)
    # The file's footer holds the commands given while it streamed.
    assert [(c["finger"], c["command"]) for c in rec.metadata["commands"]] == [("right", "idle")]
    assert (data["right.mode"][-10:] == 0).all()


def test_to_pandas_has_flat_columns_with_units(tmp_path):
    import pandas as pd

    with qh.Hand.simulated(gravity=False) as hand, hand.record() as rec:
        hand.run(0.1)
    df = rec.to_pandas()
    assert isinstance(df, pd.DataFrame)
    cols = qh.Recording.columns("internal")
    width = {c["name"]: c["width"] for c in SCHEMA}
    assert df.shape == (len(rec.data["t"]), 1 + 2 * sum(width[c] for c in cols))
    assert {"t", "left.x[0]", "left.x[1]", "right.mode", "left.seq"} <= set(df.columns)
    np.testing.assert_array_equal(df["left.x[1]"].to_numpy(), rec.data["left.x"][:, 1])
    units = df.attrs["units"]
    assert units["left.x[0]"] == "m" and units["left.tau_joint[1]"] == "N m"
    assert units["right.temperature_true[0]"] == "degC" and units["left.mode"] == ""
    assert df.attrs["metadata"]["backend"] == "internal"
    # pandas reads the file itself, too (the format's point).
    rec.save(tmp_path / "r.parquet")
    direct = pd.read_parquet(tmp_path / "r.parquet")
    np.testing.assert_array_equal(direct["left.x[0]"].to_numpy(), rec.data["left.x"][:, 0])


def test_file_metadata_is_plain_json_and_units_sit_on_the_fields(tmp_path):
    import pyarrow.parquet as pq

    with qh.Hand.simulated() as hand, hand.record(tmp_path / "m.parquet"):
        hand.run(0.05)
    schema = pq.read_schema(tmp_path / "m.parquet")
    meta = json.loads(schema.metadata[b"qddhand"])
    assert meta["hand"]["control"]["impedance_rate"] == hand.config.control.impedance_rate
    field = schema.field("left.force[0]")
    assert field.metadata[b"unit"] == b"N" and field.metadata[b"frame"] == b"finger"
    assert str(schema.field("left.x[0]").type) == "float"  # the report's float32, exactly
    assert str(schema.field("left.x_true[0]").type) == "double"


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS")


def test_streaming_keeps_memory_bounded(tmp_path):
    """Ten simulated minutes at 1 kHz, both fingers, streamed to disk: what the recording adds
    to RSS, extrapolated to an hour (what it added in ten minutes plus its growth rate after
    the first minute for fifty more), stays under 100 MB. In memory the same ten minutes
    would hold ~620 MB (62 MB per simulated minute, docs/recordings.md)."""
    minutes = 10
    path = tmp_path / "long.parquet"
    with qh.Hand.simulated(gravity=False) as hand:
        _move(hand)
        with hand.record(tmp_path / "warm.parquet"):  # pyarrow's first use, not the recording's
            hand.run(1.0)
        rss_before = _rss_mb()
        with hand.record(path) as rec:
            hand.run(60.0)
            rss1 = _rss_mb()
            hand.run(60.0 * (minutes - 1))
            rss_end = _rss_mb()
    rate = (rss_end - rss1) / (minutes - 1)  # MB per simulated minute
    per_hour = (rss_end - rss_before) + rate * (60 - minutes)
    assert per_hour < 100.0, (f"added {rss_end - rss_before:.1f} MB in {minutes} min, growing "
                              f"{rate:.2f} MB/min: {per_hour:.0f} MB per hour")
    import pyarrow.parquet as pq

    seq = pq.read_table(path, columns=["left.seq", "right.seq"])
    for side in ("left", "right"):
        s = seq.column(f"{side}.seq").to_numpy()
        assert len(s) == minutes * 60 * 1000
        _contiguous(s)
    assert rec.path == os.fspath(path)


def test_bad_paths_and_arguments_raise_clear_errors(tmp_path):
    with qh.Hand.simulated() as hand:
        with pytest.raises(ValueError, match="path: folder"):
            hand.record(tmp_path / "no" / "such" / "dir.parquet")
        with pytest.raises(ValueError, match="path: .* is a folder"):
            hand.record(tmp_path)
        with pytest.raises(TypeError, match="path"):
            hand.record(42)
        with pytest.raises(ValueError, match="flush_every"):
            hand.record(tmp_path / "x.parquet", flush_every=0)
        with hand.record():
            with pytest.raises(RuntimeError, match="already in progress"):
                with hand.record():
                    pass
    with pytest.raises(FileNotFoundError, match="path: no recording"):
        qh.load_recording(tmp_path / "missing.parquet")
    (tmp_path / "junk.parquet").write_bytes(b"not parquet at all")
    with pytest.raises(ValueError, match="not a Parquet recording"):
        qh.load_recording(tmp_path / "junk.parquet")
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"a": [1.0]}), tmp_path / "other.parquet")
    with pytest.raises(ValueError, match="without qddhand metadata"):
        qh.load_recording(tmp_path / "other.parquet")


def test_missing_pyarrow_names_the_extra(monkeypatch, tmp_path):
    import builtins

    real = builtins.__import__

    def no_arrow(name, *args, **kwargs):
        if name.startswith("pyarrow"):
            raise ImportError("no pyarrow")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_arrow)
    with qh.Hand.simulated() as hand:
        with pytest.raises(ImportError, match=r"qddhand\[record\]"):
            hand.record(tmp_path / "x.parquet")
