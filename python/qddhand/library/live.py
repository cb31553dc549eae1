"""A live plot of a running hand in Jupyter (docs/notebooks.md): selected schema signals
(docs/state.md) over the last ``window`` seconds, redrawn up to ``fps`` times a second.

    import qddhand as qh
    from qddhand.live import LivePlot

    hand = qh.Hand.simulated()
    live = LivePlot(hand, signals=["left.x", "left.force"], window=2.0)
    live                      # the widget, in a notebook cell
    with hand.record("run.parquet"):
        hand.run(10.0)        # the plot follows; the recording loses no row

It reads the hand's rows, not ``finger.state``: it is a consumer of the hand's
:class:`~qddhand.hand.RowBus`, like a :class:`~qddhand.Recording`, so it sees every row the
recording writes (1 kHz), and a recording running beside it loses none. It redraws between
chunks of ``hand.run()`` (which it asks to be at most half a frame of hand time), so in a
simulation it follows hand time and on real fingers wall time.

Drawing is bqplot (``pip install 'qddhand[notebook]'``): a frame sends the decimated arrays
(at most ``max_points`` per line, min/max envelope so a fast oscillation keeps its extent)
as binary buffers and the browser draws and scales them. Measured here (``qddhand bench``,
and the comparison in docs/notebooks.md), it costs the kernel 0.3 ms a frame against 2.6-6
ms for matplotlib blitting into an image, 47 ms for ipympl's redraw and 1.7 ms for plotly's
FigureWidget (which needs anywidget too); the time it takes is time the hand's loop waits.
"""

from __future__ import annotations

import math
import re
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..api import schema

__all__ = ["LivePlot", "parse_signal"]

_SIGNAL = re.compile(r"^(left|right)\.([a-z_0-9]+)(?:\[([01])\])?$")


def parse_signal(name: Any, backend: str) -> Tuple[str, Optional[int], str]:
    """``"left.x"`` -> ("left.x", None, "m"); ``"right.force[1]"`` -> ("right.force", 1, "N").
    ValueError names the signal and what this backend records (docs/state.md)."""
    if not isinstance(name, str):
        raise TypeError(f"signals: expected names such as 'left.x', got {name!r}")
    m = _SIGNAL.match(name)
    cols = {c["name"]: c for c in schema.SCHEMA}
    if m is None or m.group(2) not in schema.columns(backend):
        raise ValueError(f"signals: {name!r} is not '<left|right>.<column>[i]' with a column "
                         f"the {backend} backend records ({', '.join(schema.columns(backend))})")
    col = cols[m.group(2)]
    index = None if m.group(3) is None else int(m.group(3))
    if index is not None and col["width"] == 1:
        raise ValueError(f"signals: {name!r}: {m.group(2)} is a scalar column, it has no [i]")
    return f"{m.group(1)}.{m.group(2)}", index, col["unit"]


def _envelope(t: np.ndarray, y: np.ndarray, max_points: int) -> Tuple[np.ndarray, np.ndarray]:
    """At most ``max_points`` points per line: each bucket's min and max (NaN ignored), so a
    line keeps its extent however many rows fall on one pixel."""
    n = len(t)
    if n <= max_points:
        return t, y
    buckets = max_points // 2
    idx = np.linspace(0, n, buckets, endpoint=False).astype(np.intp)
    lo, hi = np.fmin.reduceat(y, idx, axis=-1), np.fmax.reduceat(y, idx, axis=-1)
    ty = np.repeat(t[idx], 2)
    yy = np.empty(y.shape[:-1] + (2 * buckets,))
    yy[..., 0::2], yy[..., 1::2] = lo, hi
    return ty, yy


class LivePlot:
    """Selected signals of a running hand, live in Jupyter (see the module's docstring).

    ``signals``: schema names with a side, ``"left.x"`` (both components) or
    ``"left.x[1]"`` (one); one panel each, y in the column's unit, x in seconds before the
    newest row. ``window`` (s, 0.1-60) of history, redrawn at most ``fps`` (1-60) times a
    second. Attaching starts the backend's recorder if nothing records yet; :meth:`close`
    (or ``with``) lets go. ``rows``, ``seq_gaps``, ``frames`` and :meth:`stats` say what it
    received and drew.
    """

    def __init__(self, hand: Any, signals: Sequence[str] = ("left.x",), window: float = 2.0,
                 fps: float = 30.0, *, max_points: int = 1000, display: bool = True):
        from ..api.hand import Hand

        if not isinstance(hand, Hand):
            raise TypeError(f"hand: expected a qddhand.Hand, got {type(hand).__name__}")
        if isinstance(signals, str):
            signals = [signals]
        self.signals = [parse_signal(s, hand.kind) for s in signals]
        if not self.signals:
            raise ValueError("signals: expected at least one signal name, got none")
        for name, value, lo, hi in (("window", window, 0.1, 60.0), ("fps", fps, 1.0, 60.0)):
            if type(value) not in (int, float) or not lo <= value <= hi:
                raise ValueError(f"{name}: expected {lo:g} to {hi:g}, got {value!r}")
        if type(max_points) is not int or max_points < 10:
            raise ValueError(f"max_points: expected an integer >= 10, got {max_points!r}")
        self.window, self.fps, self.max_points = float(window), float(fps), max_points
        self._hand = hand
        self._capacity = int(math.ceil(self.window / hand.period)) + 1
        self._t = np.empty(0)
        self._y: Dict[str, np.ndarray] = {}
        self.rows = 0  #: rows received since attaching
        self.seq_gaps = 0  #: rows missing between received rows (seq not +1), both sides
        self.last_seq: Dict[str, int] = {}  #: the newest row's seq per side
        self.frames = 0  #: frames drawn
        self._draw_s = 0.0
        self._first_frame: Optional[float] = None
        self._last_frame = -math.inf
        self._view = _BqplotView(self) if display else None
        self._attached = False
        self.start()

    # -- the RowBus consumer protocol (hand.py) -------------------------------------------
    @property
    def chunk(self) -> float:
        """run() chunks of at most half a frame, so real time redraws at ``fps``."""
        return 0.5 / self.fps

    def _wants(self, t: float) -> bool:
        return time.monotonic() - self._last_frame >= 1.0 / self.fps

    def _feed(self, rows: Dict[str, np.ndarray]) -> None:
        n = len(rows.get("t", ()))
        if n:
            self._append(rows, n)
        if self._wants(0.0):
            self.draw()

    def _append(self, rows: Dict[str, np.ndarray], n: int) -> None:
        for side in ("left", "right"):
            seq = rows.get(f"{side}.seq")
            if seq is None:
                continue
            seq = np.asarray(seq, dtype=np.int64).ravel()
            prev = self.last_seq.get(side)
            joined = seq if prev is None else np.r_[prev, seq]
            self.seq_gaps += int(np.sum(np.abs(np.diff(joined) - 1)))
            self.last_seq[side] = int(seq[-1])
        keep = self._capacity
        self._t = np.concatenate([self._t, rows["t"]])[-keep:]
        for name, _, _ in self.signals:
            new = np.asarray(rows[name], dtype=float)
            new = new.reshape(n, -1).T  # (components, n)
            old = self._y.get(name)
            joined = new if old is None else np.concatenate([old, new], axis=1)
            self._y[name] = joined[:, -keep:]
        self.rows += n

    # -- what a user calls ---------------------------------------------------------------
    def start(self) -> "LivePlot":
        """Attaches to the hand's rows (done by the constructor; again after :meth:`close`)."""
        if not self._attached:
            self._hand._rows.attach(self)
            self._attached = True
        return self

    def close(self) -> None:
        """Takes the last rows, draws them and lets go of the hand's rows."""
        if self._attached:
            self._attached = False
            self._hand._rows.detach(self)
            self.draw()

    def __enter__(self) -> "LivePlot":
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def data(self, signal: str) -> Tuple[np.ndarray, np.ndarray]:
        """The window's rows of one signal: t (s, hand time) and (components, n) values."""
        name, index, _ = parse_signal(signal, self._hand.kind)
        y = self._y.get(name, np.empty((1, 0)))
        return self._t.copy(), (y if index is None else y[index:index + 1]).copy()

    def draw(self) -> None:
        """One frame now (the hand's run() calls it at ``fps``)."""
        t0 = time.monotonic()
        if self._view is not None and len(self._t) >= 2:  # bqplot squeezes a single row away
            self._view.draw()
        now = time.monotonic()
        self._draw_s += now - t0
        self.frames += 1
        if self._first_frame is None:
            self._first_frame = now
        self._last_frame = now
        if self._view is not None:
            self._view.status(self.stats())

    def stats(self) -> Dict[str, float]:
        """rows, seq_gaps, frames, fps (frames per wall second since the first) and
        draw_ms (the kernel's mean time per frame)."""
        span = (self._last_frame - self._first_frame) if self._first_frame is not None else 0.0
        return {"rows": self.rows, "seq_gaps": self.seq_gaps, "frames": self.frames,
                "fps": (self.frames - 1) / span if span > 0 else 0.0,
                "draw_ms": 1e3 * self._draw_s / max(self.frames, 1)}

    def snapshot(self) -> Any:
        """The window as a matplotlib Figure (for a static page or a file; no pyplot)."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7.0, 1.8 * len(self.signals)), layout="constrained")
        axes = fig.subplots(len(self.signals), 1, sharex=True, squeeze=False)[:, 0]
        t = self._t - (self._t[-1] if len(self._t) else 0.0)
        for ax, (name, index, unit) in zip(axes, self.signals):
            y = self._y.get(name, np.empty((1, 0)))
            rows = range(len(y)) if index is None else [index]
            for k in rows:
                ax.plot(t, y[k], lw=1.0, label=f"{name}[{k}]" if len(y) > 1 else name)
            ax.set_ylabel(f"{name} ({unit})")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7, loc="upper left")
        axes[-1].set_xlabel("t - newest row (s)")
        return fig

    def _repr_mimebundle_(self, **kwargs: Any) -> Any:
        if self._view is None:
            return {"text/plain": repr(self)}
        return self._view.widget._repr_mimebundle_(**kwargs)

    def __repr__(self) -> str:
        return (f"<LivePlot {[s[0] + ('' if s[1] is None else f'[{s[1]}]') for s in self.signals]}"
                f" rows={self.rows} frames={self.frames}>")


class _BqplotView:
    """The widgets: one bqplot Figure per signal, x fixed at [-window, 0], y autoscaled by
    the browser, and a status line."""

    _COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"]

    def __init__(self, live: LivePlot):
        try:
            import bqplot as bq
            import ipywidgets as widgets
        except ImportError as exc:  # the notebook extra
            raise ImportError("LivePlot draws with bqplot and ipywidgets: "
                              "pip install 'qddhand[notebook]' (or display=False)") from exc
        self.live = live
        self.lines: List[Any] = []
        figs = []
        for name, index, unit in live.signals:
            xs = bq.LinearScale(min=-live.window, max=0.0)
            ys = bq.LinearScale()
            n = 1 if index is not None or name.split(".")[1] not in _VECTORS else 2
            labels = [name] if n == 1 else [f"{name}[0]", f"{name}[1]"]
            line = bq.Lines(x=np.zeros(0), y=np.zeros((n, 0)), scales={"x": xs, "y": ys},
                            colors=self._COLORS[:n], labels=labels, display_legend=n > 1)
            axes = [bq.Axis(scale=xs, label="t - newest row (s)"),
                    bq.Axis(scale=ys, side="left", label=f"{name} ({unit})")]
            figs.append(bq.Figure(marks=[line], axes=axes, animation_duration=0,
                                  fig_margin={"top": 10, "bottom": 40, "left": 60, "right": 10},
                                  layout=widgets.Layout(height="180px", width="100%")))
            self.lines.append((line, name, index))
        self.label = widgets.HTML()
        self.widget = widgets.VBox(figs + [self.label])

    def draw(self) -> None:
        live = self.live
        t = live._t - live._t[-1]
        for line, name, index in self.lines:
            y = live._y[name] if index is None else live._y[name][index:index + 1]
            tt, yy = _envelope(t, y, live.max_points)
            with line.hold_sync():
                line.x = tt.astype(np.float32)
                line.y = yy.astype(np.float32)

    def status(self, s: Dict[str, float]) -> None:
        self.label.value = (f"<code>rows {s['rows']}, missing {s['seq_gaps']}, "
                            f"{s['fps']:.0f} frames/s, {s['draw_ms']:.1f} ms/frame</code>")


_VECTORS = {c["name"] for c in schema.SCHEMA if c["width"] == 2}
