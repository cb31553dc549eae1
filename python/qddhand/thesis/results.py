"""The registry of reproducible thesis results (docs/hand.md section 6), of the reports built on
many trials (S1-S3, docs/sweeps.md) and of benchmarks.

Each result is a function ``run(plot: str | None = None, quick: bool = False) -> Result`` that
runs its experiment in simulation, measures its metrics from the run, judges them against the
criteria of docs/hand.md and optionally writes its figure. ``qddhand reproduce R3`` and the tests call
the same function, so the metrics come from one place. Thesis results have ids R1, R2, ...
(:func:`all_ids`, what ``--all`` runs); reports S1, S2, ... (:func:`report_ids`) take minutes
and run by name.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any, Callable, Dict

__all__ = ["Result", "register", "get", "all_ids", "report_ids", "other_ids", "register_bench", "benches",
           "default_benches"]


@dataclasses.dataclass
class Result:
    """The outcome of one reproduced result."""

    id: str
    passed: bool
    metrics: Dict[str, Any]
    criteria: str = ""
    plot: str | None = None

    def to_json(self) -> Dict[str, Any]:
        """The JSON form `qddhand reproduce --json` prints: ``{"id", "passed", "metrics"}`` (+ criteria and plot path)."""
        out: Dict[str, Any] = {"id": self.id, "passed": bool(self.passed), "metrics": _plain(self.metrics)}
        if self.criteria:
            out["criteria"] = self.criteria
        if self.plot:
            out["plot"] = self.plot
        return out


def _plain(value: Any) -> Any:
    """numpy scalars/arrays -> JSON-friendly Python values."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


_RESULTS: Dict[str, Callable[..., Result]] = {}
_BENCHES: Dict[str, Callable[[], Dict[str, Any]]] = {}
_OPTIONAL_BENCHES: set = set()  # run only when asked for by name (slow: minutes)
# Modules that register results or benchmarks when imported; missing ones are skipped so that a
# partial install (no MuJoCo) still runs the rest.
_PROVIDERS = (
    "qddhand.thesis.experiments",        # R1-R6, R16 on the internal plant
    "qddhand.thesis.world_experiments",  # R7-R13 in the MuJoCo world
    "qddhand.thesis.palm_experiments",   # R14-R15 in the MuJoCo world
    "qddhand.bench",                     # simulation and core benchmarks
    "qddhand.bench.link_bench",          # serial link / virtual hand benchmarks
    "qddhand.bench.world_bench",         # MuJoCo world benchmark
    "qddhand.thesis.ident_report",       # I1: system identification on a hidden-truth hand
    "qddhand.thesis.sweep_reports",      # S1-S2: reports over many trials
    "qddhand.thesis.stability",          # S3: the stability map
    "qddhand.bench.sweep_bench",         # sweep throughput (optional: qddhand bench --sweep)
)


def _load() -> None:
    for name in _PROVIDERS:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is None or not name.startswith(exc.name):
                raise


def register(result_id: str) -> Callable[[Callable[..., Result]], Callable[..., Result]]:
    """Decorator: registers ``run(plot=None, quick=False) -> Result`` under an id like "R3"."""

    def wrap(fn: Callable[..., Result]) -> Callable[..., Result]:
        _RESULTS[result_id] = fn
        return fn

    return wrap


def get(result_id: str) -> Callable[..., Result]:
    """The runner of a result; ValueError naming the known ids otherwise."""
    _load()
    key = result_id.upper()
    if key not in _RESULTS:
        raise ValueError(f"result: unknown id {result_id!r}; known: {all_ids()}")
    return _RESULTS[key]


def all_ids() -> list[str]:
    """The thesis results' ids in numeric order (R1, R2, ..., R16)."""
    _load()
    return sorted((k for k in _RESULTS if k.startswith("R")), key=lambda k: (len(k), k))


def other_ids() -> list[str]:
    """Ids of the package's own results that are neither thesis results nor many-trial
    reports (I1: identification on a hidden-truth hand, docs/identification.md)."""
    _load()
    return sorted((k for k in _RESULTS if k[0] not in "RS"), key=lambda k: (len(k), k))


def report_ids() -> list[str]:
    """The many-trial reports' ids in numeric order (S1, S2, ...; docs/sweeps.md)."""
    _load()
    return sorted((k for k in _RESULTS if k.startswith("S")), key=lambda k: (len(k), k))


def register_bench(name: str, *, optional: bool = False
                   ) -> Callable[[Callable[[], Dict[str, Any]]], Callable[[], Dict[str, Any]]]:
    """Decorator: registers a benchmark returning a dict of measured figures; an ``optional``
    one runs only when named (``qddhand bench --only NAME`` or its own flag)."""

    def wrap(fn: Callable[[], Dict[str, Any]]) -> Callable[[], Dict[str, Any]]:
        _BENCHES[name] = fn
        if optional:
            _OPTIONAL_BENCHES.add(name)
        return fn

    return wrap


def benches() -> Dict[str, Callable[[], Dict[str, Any]]]:
    """All registered benchmarks by name."""
    _load()
    return dict(_BENCHES)


def default_benches() -> list[str]:
    """The benchmarks ``qddhand bench`` runs when none is named (the optional ones left out)."""
    _load()
    return [k for k in _BENCHES if k not in _OPTIONAL_BENCHES]
