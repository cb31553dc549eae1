"""Recordings (docs/recordings.md): :class:`Recording` (``hand.record()``), the rows of every
impedance period of both fingers with the commands the fingers accepted, in memory or
streamed to a Parquet file (:mod:`.recfile`), and :func:`load_recording`.

A Recording reads the hand's rows from its :class:`~qddhand.api.backend.RowBus`, beside any
other reader (a live plot), so it sits above the API and the backends: it serves
``Hand.record`` through :func:`qddhand.api.hand.serve`.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, Dict, Optional, Sequence, Tuple

import numpy as np

from ..api import core, schema
from ..api import hand as _hand
from ..api.hand import _NUMBER

if TYPE_CHECKING:
    from ..api.hand import Hand

__all__ = ["Recording", "load_recording"]


class Recording:
    """Context manager returned by :meth:`Hand.record`; ``data`` is filled on exit.

    ``data`` is a dict of numpy arrays, one row per impedance period: ``t`` and, for each
    finger, ``<side>.<column>`` for every schema column the backend produces (docs/state.md;
    ``Recording.columns(backend)`` lists them). ``<side>.seq`` counts up by one per row, so a
    gap is a lost sample.

    With a ``path`` the rows stream to that Parquet file while the hand runs (every
    ``flush_every`` s of hand time), so memory stays bounded however long the recording;
    ``data`` then reads the file back. :meth:`save` writes an in-memory recording,
    :meth:`to_pandas` gives flat columns (``left.x[0]``) with units, and
    :func:`load_recording` reads a file (docs/recordings.md).
    """

    def __init__(self, hand: Optional["Hand"], path: Any = None, *, flush_every: float = 10.0):
        if type(flush_every) not in _NUMBER or not (0 < float(flush_every) <= 3600):
            raise ValueError(f"flush_every: expected 0 < s <= 3600, got {flush_every!r}")
        self._hand = hand
        self._data: Optional[Dict[str, np.ndarray]] = {}
        self._writer: Any = None
        self._flush_every = float(flush_every)
        self._next_flush = 0.0
        self.metadata: Dict[str, Any] = {}  #: hand description, backend, versions, start time
        self.path: Optional[str] = None  #: the file, when streamed or loaded
        #: Commands the fingers accepted while recording, in order: dicts with ``t`` (hand
        #: time, s), ``finger``, ``command`` and the arguments in SI units (also in metadata).
        self.commands: list = []
        if path is not None:
            from . import recfile

            self._writer = recfile.Writer(path, {})  # checks path and pyarrow before any run
            self.path = self._writer.path

    @staticmethod
    def columns(backend: str) -> Tuple[str, ...]:
        """Per-finger column names a backend records ("internal", "mujoco", "serial")."""
        return schema.columns(backend)

    @property
    def data(self) -> Dict[str, np.ndarray]:
        """The rows: in memory, or read back from the file of a streamed recording."""
        if self._data is None:
            from . import recfile

            self._data, self.metadata = recfile.read(self.path)
        return self._data

    def __enter__(self) -> "Recording":
        hand = self._hand
        if hand is None:
            raise RuntimeError("a loaded recording cannot record again")
        if hand._recordings:  # the backend has one recorder per finger
            raise RuntimeError("hand.record(): a recording is already in progress on this hand; "
                               "end it first (one recorder per finger)")
        self.metadata = _metadata(hand)
        self._chunks: list = []  # rows taken early for another consumer (a live plot)
        if self._writer is not None:
            self._writer._metadata.update(self.metadata)
            self._next_flush = hand.t + self._flush_every
        hand._rows.attach(self)
        self.metadata["commands"] = self.commands
        hand._recordings.append(self)
        return self

    # -- a consumer of the hand's rows (RowBus) ------------------------------------------
    chunk = None  #: no wish for shorter run() chunks (a live plot has one)

    def _wants(self, t: float) -> bool:
        """Rows are due: a streamed recording's flush time has come."""
        return self._writer is not None and t >= self._next_flush

    def _feed(self, rows: Dict[str, np.ndarray]) -> None:
        """Rows the bus took from the backend: kept, or written when a flush is due."""
        if rows and len(rows.get("t", ())):
            self._chunks.append(rows)
        if self._writer is not None and self._hand.t >= self._next_flush:
            self._write_chunks()
            self._next_flush = self._hand.t + self._flush_every

    def _write_chunks(self) -> None:
        if self._chunks:
            self._writer.write(_concat(self._chunks))
        self._chunks = []

    def __exit__(self, *exc: Any) -> None:
        hand = self._hand
        hand._recordings.remove(self)
        hand._rows.detach(self)  # feeds this recording its last rows
        if self._writer is None:
            self._data = _concat(self._chunks)
            self._chunks = []
            return
        try:
            self._write_chunks()
        finally:
            self._writer.close(self.commands)
        self._data = None  # read back on demand: the rows live on disk

    def save(self, path: Any) -> str:
        """Writes the recording to a Parquet file (``.parquet``); returns its path. Needs
        pyarrow (``pip install 'qddhand[record]'``)."""
        from . import recfile

        meta = {k: v for k, v in self.metadata.items() if k != "commands"}
        w = recfile.Writer(path, meta)
        try:
            w.write(self.data)
        finally:
            w.close(self.metadata.get("commands", []))
        return w.path

    def to_pandas(self) -> Any:
        """A pandas DataFrame, one flat column per value (``t``, ``left.mode``, ``left.x[0]``,
        ``left.x[1]``...); ``df.attrs["units"]`` maps each column to its unit and
        ``df.attrs["metadata"]`` holds the metadata. Needs pandas."""
        from . import recfile

        return recfile.to_pandas(self.data, self.metadata)

    def __repr__(self) -> str:
        n = len(self._data["t"]) if self._data else None
        where = f" {self.path}" if self.path else ""
        return f"<Recording{where} rows={n if n is not None else 'on disk'}>"


def _concat(chunks: Sequence[Dict[str, np.ndarray]]) -> Dict[str, np.ndarray]:
    """Row chunks (dicts of arrays, one row per period) joined in order."""
    chunks = [c for c in chunks if c]
    if len(chunks) == 1:
        return chunks[0]
    if not chunks:
        return {}
    return {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}


def load_recording(path: Any) -> Recording:
    """Reads a recording file written by :meth:`Recording.save` or ``hand.record(path)``:
    ``.data`` holds the arrays as recorded, ``.metadata`` the hand description, backend,
    versions and units."""
    from . import recfile

    rec = Recording(None)
    rec._data, rec.metadata = recfile.read(path)
    rec.commands = rec.metadata["commands"]
    rec.path = os.fspath(path)
    return rec


def _metadata(hand: "Hand") -> Dict[str, Any]:
    """What a recording file says about where it came from."""
    import datetime

    return {
        "backend": hand.kind,
        "qddhand_version": core.__version__,
        "protocol_version": int(core.PROTOCOL_VERSION),
        "hand": hand.config.to_dict(),
        "impedance_period_s": hand.period,
        "hand_time_at_start_s": hand.t,
        # Over serial: the columns and the rate the link streamed (fewer rows than ticks when
        # the rate is below the impedance rate); None on a simulator.
        "telemetry": hand.backend.telemetry,
        "start_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(),
    }


_hand.serve(Recording=Recording, load_recording=load_recording)
