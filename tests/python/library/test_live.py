"""The Jupyter live plot (qddhand.live, docs/notebooks.md) reads the hand's rows beside a
recording: every row the recording keeps reaches the plot, and the recording loses none
(seq counts +1 per row, docs/state.md). Its speed is a benchmark (qddhand bench --only live),
not a test."""

import numpy as np
import pytest

import qddhand as qh
from qddhand.live import LivePlot, parse_signal

pytest.importorskip("bqplot")


def _busy(hand):
    hand.left.cartesian_impedance([0.0, 0.07], 300.0, 2.0)
    hand.right.follow(qh.paths.circle((0.0, 0.06), 0.02, 0.0, 6.0, 3.0), 300.0, 2.0)


def _contiguous(seq):
    return bool(np.all(np.diff(seq) == 1))


def test_live_plot_receives_every_row_the_recording_keeps():
    """Attached before the recording: both read the same rows, so the plot's count, its
    newest seq and its window's values are the recording's (exactly: the same arrays)."""
    with qh.Hand.simulated() as hand:
        _busy(hand)
        live = LivePlot(hand, ["left.x", "right.force[1]"], window=0.5, fps=60)
        with hand.record() as rec:
            for _ in range(20):   # many short runs: many takes, fed to both
                hand.run(0.037)
        live.close()
        d = rec.data
        n = len(d["t"])
        assert n == int(round(20 * 0.037 / hand.period))  # one row per period, none lost
        assert live.rows == n and live.seq_gaps == 0
        for side in ("left", "right"):
            assert _contiguous(d[f"{side}.seq"])
            assert live.last_seq[side] == int(d[f"{side}.seq"][-1])
        t, y = live.data("left.x")
        assert np.array_equal(t, d["t"][-len(t):])
        assert np.array_equal(y.T, d["left.x"][-len(t):])
        assert len(t) == int(round(0.5 / hand.period)) + 1  # the window
        assert live.frames >= 1


def test_recording_started_while_the_plot_runs_gets_only_its_own_rows():
    """A recording that starts while the plot reads gets rows from its start on, contiguous,
    and the plot keeps receiving all rows (before, during and after it)."""
    with qh.Hand.simulated() as hand:
        _busy(hand)
        with LivePlot(hand, ["left.x"], window=1.0) as live:
            hand.run(0.3)
            with hand.record() as rec:
                hand.run(0.4)
            hand.run(0.1)
        d = rec.data
        assert len(d["t"]) == int(round(0.4 / hand.period))
        assert _contiguous(d["left.seq"])
        assert live.rows == int(round(0.8 / hand.period)) and live.seq_gaps == 0
        assert d["t"][0] >= 0.3 - 1e-9  # none of the rows before its start


def test_streamed_recording_beside_the_plot_loses_no_row(tmp_path):
    """Streamed to disk (flushes every 0.05 s of hand time) while the plot takes rows in
    between: the file has every period's row, contiguous."""
    pytest.importorskip("pyarrow")
    path = tmp_path / "live.parquet"
    with qh.Hand.simulated() as hand:
        _busy(hand)
        live = LivePlot(hand, ["left.x", "left.mode"], window=0.2, fps=60)
        with hand.record(path, flush_every=0.05):
            hand.run(0.5)
        live.close()
    d = qh.load_recording(path).data
    assert len(d["t"]) == int(round(0.5 / hand.period)) == live.rows
    assert _contiguous(d["left.seq"]) and _contiguous(d["right.seq"])


def test_live_plot_over_serial_sees_every_telemetry_row():
    """The virtual hand over serial: the plot and the recording read the same telemetry rows.
    Telemetry keeps arriving between statements, so the rows are counted from the
    recording's start (its attach hands the plot the rows before it) to its end."""
    from qddhand.virtual import VirtualHand

    with VirtualHand() as vh, vh.connect() as hand:
        hand.left.joint_impedance(hand.left.state.theta, 0.5, 0.01)
        live = LivePlot(hand, ["left.theta", "right.i_q[0]"], window=0.5)
        with hand.record() as rec:
            before = live.rows
            hand.run(0.3)
        during = live.rows - before
        live.close()
        assert len(rec.data["t"]) > 0.25 / hand.period  # telemetry at the impedance rate
        assert during == len(rec.data["t"]) and live.seq_gaps == 0
        assert _contiguous(rec.data["left.seq"])


def test_bad_arguments_name_what_was_expected():
    with qh.Hand.simulated() as hand:
        with pytest.raises(ValueError, match="signals"):
            LivePlot(hand, ["left.nope"])
        with pytest.raises(ValueError, match="signals"):
            LivePlot(hand, ["x"])
        with pytest.raises(ValueError, match="scalar"):
            LivePlot(hand, ["left.mode[1]"])
        with pytest.raises(ValueError, match="window"):
            LivePlot(hand, ["left.x"], window=0.0)
        with pytest.raises(ValueError, match="fps"):
            LivePlot(hand, ["left.x"], fps=1000)
        with pytest.raises(TypeError, match="hand"):
            LivePlot("hand", ["left.x"])
        with pytest.raises(ValueError, match="serial"):
            parse_signal("left.x_true", "serial")  # truth columns exist in simulators only
        assert hand._rows.consumers == []  # a refused plot attached nothing


def test_a_single_row_draws():
    """The first frame may hold one row (over serial one may arrive alone)."""
    with qh.Hand.simulated() as hand:
        live = LivePlot(hand, ["left.x", "left.mode"], fps=60)
        hand.step()
        live.draw()
        hand.step()
        live.close()
        assert live.rows == 2 and live.seq_gaps == 0


def test_live_plot_in_the_mujoco_world():
    """The MuJoCo backend's rows (its columns of the schema) reach the plot as the recording's."""
    from qddhand.world import ball

    with qh.Hand.simulated(world="mujoco", objects=[ball(0.02).at(0.0, 0.09)]) as hand:
        hand.left.cartesian_impedance(hand.left.state.x, 200.0, 2.0)
        live = qh.live.LivePlot(hand, ["left.contact_force", "left.x[1]"], window=0.1)
        with hand.record() as rec:
            hand.run(0.2)
        live.close()
        assert live.rows == len(rec.data["t"]) == int(round(0.2 / hand.period))
        assert live.seq_gaps == 0 and _contiguous(rec.data["left.seq"])


def test_plot_closed_while_the_recording_goes_on():
    """The plot lets go mid-recording: the recording keeps every row to its end."""
    with qh.Hand.simulated() as hand:
        _busy(hand)
        with hand.record() as rec:
            live = LivePlot(hand, ["left.x"], window=0.2)
            hand.run(0.2)
            live.close()
            hand.run(0.3)
        assert len(rec.data["t"]) == int(round(0.5 / hand.period))
        assert _contiguous(rec.data["left.seq"])
        assert live.rows == int(round(0.2 / hand.period)) and hand._rows.consumers == []


def test_the_lazy_submodules_are_themselves() -> None:
    """qh.live, qh.notebook and qh.world load on first use, each as itself."""
    import subprocess
    import sys

    code = ("import qddhand as qh; print(qh.live.__name__, qh.notebook.__name__, qh.world.__name__, "
            "hasattr(qh.live, 'LivePlot'), hasattr(qh.notebook, 'open_hand'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["qddhand.library.live", "qddhand.tools.notebook", "qddhand.world", "True", "True"]
