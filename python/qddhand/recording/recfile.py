"""Recordings on disk: Parquet files, streamed in row groups (docs/recordings.md).

A file holds one flat table: ``t`` and one column per value, ``<side>.<column>`` for scalars and
``<side>.<column>[i]`` for the i-th component of a vector (the schema's names, docs/state.md).
Each field carries its ``unit`` (and ``frame``) as Parquet field metadata; the file's key-value
metadata ``qddhand`` is one JSON object: the hand description, backend, versions, units, start
time. Values keep their C++ types, so reading a file back gives the recorded arrays exactly:
report columns are float32 in the firmware (``qdd::FingerReport``) and stored as float32, flags
and codes as uint8, ``seq`` as int64, time and a simulator's truth as float64.

Writing needs pyarrow, and ``to_pandas`` pandas: ``pip install 'qddhand[record]'``.
"""

from __future__ import annotations

import json
import os
import re
from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np

from ..api import schema

__all__ = ["FORMAT", "Writer", "read", "flat_columns", "units", "EXTRA"]

FORMAT = "qddhand-recording/1"  #: the metadata's "format": bumped when the layout changes
EXTRA = "pip install 'qddhand[record]'"  #: what installs the optional dependencies

_BY_NAME = {c["name"]: c for c in schema.SCHEMA}
_COMPONENT = re.compile(r"^(.*)\[(\d+)\]$")


def _pyarrow() -> Any:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ImportError(f"recordings on disk need pyarrow (Parquet): {EXTRA}") from None
    return pa, pq


def _column_info(key: str) -> Optional[dict]:
    """The schema row of ``<side>.<column>``; None for ``t``, ``<side>.t`` and world data."""
    side, _, name = key.partition(".")
    return _BY_NAME.get(name) if side in ("left", "right") else None


def unit(key: str) -> str:
    """The unit of a recording key (``t`` -> s; world data: see docs/recordings.md)."""
    if key == "t" or key.endswith(".t"):
        return "s"
    info = _column_info(key)
    if info is not None:
        return info["unit"]
    if key == "hand_pose" or key.endswith(".pose"):
        return "m, m, rad"
    if key.endswith(".force"):
        return "N"
    return ""


def units(data: Dict[str, np.ndarray]) -> Dict[str, str]:
    """Unit per flat column name."""
    return {name: unit(key) for key, arr in data.items() for name in _names(key, arr)}


def _names(key: str, arr: np.ndarray) -> Tuple[str, ...]:
    if arr.ndim == 1:
        return (key,)
    return tuple(f"{key}[{i}]" for i in range(arr.shape[1]))


def _dtype(key: str) -> Any:
    """The stored type: the C++ type of the value (exact round trip)."""
    info = _column_info(key)
    if info is None or info["source"] != "report":
        return np.float64
    if info["name"] == "seq":
        return np.int64
    if info["width"] == 1:
        return np.uint8  # mode, faults and 0/1 flags are bytes in the report
    return np.float32


def flat_columns(data: Dict[str, np.ndarray]) -> Dict[str, np.ndarray]:
    """``{flat name: 1-D array}``: vectors split into ``name[0]``, ``name[1]``... (float64)."""
    out: Dict[str, np.ndarray] = {}
    for key, arr in data.items():
        a = np.asarray(arr)
        if a.ndim == 1:
            out[key] = a
        elif a.ndim == 2:
            for i in range(a.shape[1]):
                out[f"{key}[{i}]"] = a[:, i]
        else:
            raise ValueError(f"data: {key!r} has shape {a.shape}; expected (N,) or (N, k)")
    return out


class Writer:
    """Appends recording chunks (dicts as ``Recording.data``) to a Parquet file, one row group
    per chunk. The first chunk fixes the columns; later chunks must have the same keys."""

    def __init__(self, path: Any, metadata: Dict[str, Any], *, compression: str = "zstd"):
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path: expected a file name (str or os.PathLike), got {path!r}")
        path = os.fspath(path)
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise ValueError(f"path: folder {folder!r} does not exist")
        if os.path.isdir(path):
            raise ValueError(f"path: {path!r} is a folder; give a file name such as run.parquet")
        self._pa, self._pq = _pyarrow()
        self.path = path
        self._metadata = dict(metadata, format=FORMAT)
        self._compression = compression
        self._writer: Any = None
        self._keys: Optional[Tuple[str, ...]] = None
        self.rows = 0  #: rows written so far

    def _open(self, data: Dict[str, np.ndarray]) -> None:
        pa = self._pa
        fields = []
        for key, arr in data.items():
            info = _column_info(key)
            meta = {"unit": unit(key)}
            if info is not None and info["frame"]:
                meta["frame"] = info["frame"]
            for name in _names(key, np.asarray(arr)):
                fields.append(pa.field(name, pa.from_numpy_dtype(_dtype(key)), metadata=meta))
        self._metadata["units"] = units(data)
        self._metadata["shapes"] = {k: list(np.asarray(a).shape[1:]) for k, a in data.items()}
        meta = {"qddhand": json.dumps(self._metadata)}
        self._schema = pa.schema(fields, metadata=meta)
        # Measured on 10 s chunks (docs/recordings.md): dictionaries never pay off on sensor
        # floats (2.5x the write time); splitting a float's bytes into streams lets zstd find
        # the slowly changing exponents and leading mantissa bytes (-15 % in size).
        floats = {f.name: "BYTE_STREAM_SPLIT" for f in fields if pa.types.is_floating(f.type)}
        self._writer = self._pq.ParquetWriter(self.path, self._schema, use_dictionary=False, write_statistics=False,
                                              column_encoding=floats,
                                              compression=self._compression)
        self._keys = tuple(data)

    def write(self, data: Dict[str, np.ndarray]) -> None:
        """Appends one chunk (no-op when it has no rows, except that the first fixes the
        columns)."""
        if self._writer is None:
            self._open(data)
        if tuple(data) != self._keys:
            raise ValueError(f"data: columns changed mid-recording ({sorted(set(data) ^ set(self._keys))})")
        n = len(data["t"])
        if n == 0:
            return
        arrays = []
        for key, arr in data.items():
            a = np.asarray(arr)
            dt = _dtype(key)
            cols = (a,) if a.ndim == 1 else tuple(a[:, i] for i in range(a.shape[1]))
            arrays += [self._pa.array(np.ascontiguousarray(c, dtype=dt)) for c in cols]
        self._writer.write_table(self._pa.Table.from_arrays(arrays, schema=self._schema))
        self.rows += n

    def close(self, commands: Sequence[dict] = ()) -> None:
        """Writes the footer, with ``commands`` (the accepted commands, known only at the end)
        under the key ``qddhand_commands``; a file with no chunk at all is not created."""
        if self._writer is not None:
            self._writer.add_key_value_metadata({"qddhand_commands": json.dumps(list(commands))})
            self._writer.close()
            self._writer = None


def _open_table(path: Any) -> Tuple[Any, Dict[str, Any]]:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path: expected a file name (str or os.PathLike), got {path!r}")
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"path: no recording at {path!r}")
    _, pq = _pyarrow()
    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises ArrowInvalid and friends
        raise ValueError(f"path: {path!r} is not a Parquet recording ({exc})") from None
    raw = (table.schema.metadata or {}).get(b"qddhand")
    if raw is None:
        raise ValueError(f"path: {path!r} is a Parquet file without qddhand metadata")
    meta = json.loads(raw)
    if meta.get("format") != FORMAT:
        raise ValueError(f"path: {path!r} has format {meta.get('format')!r}; this qddhand reads {FORMAT}")
    footer = pq.ParquetFile(path).metadata.metadata or {}
    meta["commands"] = json.loads(footer.get(b"qddhand_commands", b"[]"))
    return table, meta


def read(path: Any) -> Tuple[Dict[str, np.ndarray], Dict[str, Any]]:
    """``(data, metadata)`` of a file: data as ``Recording.data`` (float64, vectors (N, k))."""
    table, meta = _open_table(path)
    flat = {name: table.column(name).to_numpy().astype(np.float64) for name in table.column_names}
    data: Dict[str, np.ndarray] = {}
    for key, shape in meta["shapes"].items():
        if not shape:
            data[key] = flat[key]
        else:
            data[key] = np.stack([flat[f"{key}[{i}]"] for i in range(shape[0])], axis=1) \
                if len(flat["t"]) else np.zeros((0, shape[0]))
    return data, meta


def to_pandas(data: Dict[str, np.ndarray], metadata: Dict[str, Any]) -> Any:
    """A DataFrame of flat columns; ``df.attrs["units"]`` maps each to its unit and
    ``df.attrs["metadata"]`` holds the file's metadata."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError(f"to_pandas needs pandas: {EXTRA}") from None
    df = pd.DataFrame(flat_columns(data), copy=False)
    df.attrs["units"] = units(data)
    df.attrs["metadata"] = metadata
    return df
