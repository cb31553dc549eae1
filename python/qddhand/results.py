"""The registry of reproducible thesis results (docs/hand.md section 6) and of benchmarks.

Each result is a function ``run(plot: str | None = None, quick: bool = False) -> Result`` that
runs its experiment in simulation, measures its metrics from the run, judges them against the
criteria of docs/hand.md and optionally writes its figure. ``qddhand reproduce R3`` and the tests call
the same function, so the metrics come from one place.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any, Callable, Dict

__all__ = ["Result", "register", "get", "all_ids", "register_bench", "benches"]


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
# Modules that register results or benchmarks when imported; missing ones are skipped so that a
# partial install (no MuJoCo) still runs the rest.
_PROVIDERS = (
    "qddhand.experiments",        # R1-R6, R16 on the internal plant
    "qddhand.world.experiments",  # R7-R13 in the MuJoCo world
    "qddhand.world.palm_experiments",  # R14-R15 in the MuJoCo world
    "qddhand.bench",              # simulation and core benchmarks
    "qddhand.link_bench",         # serial link / virtual hand benchmarks
    "qddhand.world.bench",        # MuJoCo world benchmark
    "qddhand.ident.report",       # I1: system identification on a hidden-truth hand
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
    """Registered ids: the thesis results in numeric order (R1, R2, ..., R16), then the
    others (I1: identification, docs/identification.md)."""
    _load()
    return sorted(_RESULTS, key=lambda k: (not k.startswith("R"), len(k), k))


def register_bench(name: str) -> Callable[[Callable[[], Dict[str, Any]]], Callable[[], Dict[str, Any]]]:
    """Decorator: registers a benchmark returning a dict of measured figures."""

    def wrap(fn: Callable[[], Dict[str, Any]]) -> Callable[[], Dict[str, Any]]:
        _BENCHES[name] = fn
        return fn

    return wrap


def benches() -> Dict[str, Callable[[], Dict[str, Any]]]:
    """All registered benchmarks by name."""
    _load()
    return dict(_BENCHES)
