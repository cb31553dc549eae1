"""Many independent trials, one DataFrame row each (docs/sweeps.md).

A *trial* is a plain, importable function of a parameter dict that returns a dict of outcomes
(numbers, bools, strings); it builds its own Hand, so nothing unpicklable crosses a process
boundary. :func:`grid` and :func:`sample` make the parameter dicts, :func:`run` runs them on an
existing engine -- local processes (``concurrent.futures.ProcessPoolExecutor``, all cores by
default) or a Dask cluster (``client=dask.distributed.Client(...)``) -- and returns a pandas
DataFrame in the order of the parameters, whatever order they finished in.

    from qddhand import sweep, trials
    ps = sweep.grid(stiffness=[200.0, 500.0], damping=[1.0, 3.0], seed=[0, 1])
    df = sweep.run(trials.circle, ps, store="circle.jsonl")

With ``store`` every finished trial is appended to a JSON-lines file as it finishes, keyed by
its trial id (a hash of the trial function's name and its parameters): an interrupted sweep
loses only the trials in flight, and a rerun skips the ones the file holds. A trial that raises
is recorded with its error (column ``error``) and the sweep goes on.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import time
import traceback
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence

import numpy as np

__all__ = ["Trial", "grid", "sample", "trial_id", "run", "load_store", "default_workers", "require"]

#: A trial: parameters in, outcomes out (both flat dicts of JSON scalars or short lists).
Trial = Callable[[Dict[str, Any]], Dict[str, Any]]

#: Columns every result has besides the parameters and the outcomes.
META = ("trial_id", "error", "wall_s")


def require(module: str) -> Any:
    """Imports one of the sweep extra's packages, or ImportError naming the extra to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(f"{module} is needed for sweeps and tuning: pip install 'qddhand[sweep]' "
                          f"(pandas, pyarrow, tqdm, dask[distributed], optuna); {exc}") from exc


def default_workers() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _plain(value: Any, name: str) -> Any:
    """A JSON scalar (or a list of them) from a parameter or an outcome; TypeError otherwise."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v, name) for v in (value.tolist() if isinstance(value, np.ndarray) else value)]
    raise TypeError(f"{name}: expected a number, bool, string, None or a list of them, got "
                    f"{type(value).__name__} {value!r}")


def _check_params(params: Any) -> List[Dict[str, Any]]:
    if isinstance(params, Mapping):
        raise TypeError("params: expected a sequence of parameter dicts (sweep.grid / "
                        "sweep.sample), got one dict")
    out = []
    for i, p in enumerate(params):
        if not isinstance(p, Mapping):
            raise TypeError(f"params[{i}]: expected a dict, got {type(p).__name__}")
        out.append({str(k): _plain(v, f"params[{i}][{k!r}]") for k, v in p.items()})
    return out


def grid(**axes: Sequence[Any]) -> List[Dict[str, Any]]:
    """Every combination of the given values, the last axis varying fastest:
    ``grid(k=[1, 2], b=[0, 1])`` -> 4 dicts. A value that is not a list or tuple is a constant."""
    names = list(axes)
    values = [list(v) if isinstance(v, (list, tuple, np.ndarray)) else [v] for v in axes.values()]
    for n, v in zip(names, values):
        if not v:
            raise ValueError(f"{n}: expected at least one value")
    return _check_params(dict(zip(names, combo)) for combo in itertools.product(*values))


def sample(n: int, space: Mapping[str, Any], *, seed: int = 0, seed_key: str = "seed") -> List[Dict[str, Any]]:
    """``n`` random parameter dicts, the same for the same ``seed``. Each entry of ``space`` is a
    ``(low, high)`` tuple (uniform float), a list (a uniform choice of one element) or a
    constant. Unless ``space`` names it, every dict gets its own ``seed_key`` (an integer from
    the same generator: each trial's sensor-noise seed)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n: expected an integer >= 0, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected an integer >= 0, got {seed!r}")
    for k, v in space.items():
        if isinstance(v, tuple) and not (len(v) == 2 and all(math.isfinite(float(x)) for x in v) and v[0] <= v[1]):
            raise ValueError(f"space[{k!r}]: a tuple is a range (low, high) with low <= high, got {v!r}")
        if isinstance(v, list) and not v:
            raise ValueError(f"space[{k!r}]: an empty list has nothing to choose from")
    rng = np.random.default_rng(int(seed))
    out = []
    for _ in range(int(n)):
        p: Dict[str, Any] = {}
        for k, v in space.items():
            if isinstance(v, tuple):
                p[k] = float(rng.uniform(float(v[0]), float(v[1])))
            elif isinstance(v, list):
                p[k] = v[int(rng.integers(len(v)))]
            else:
                p[k] = v
        if seed_key not in space:
            p[seed_key] = int(rng.integers(0, 2 ** 31 - 1))
        out.append(p)
    return _check_params(out)


def _name(trial: Trial) -> str:
    return f"{getattr(trial, '__module__', '?')}.{getattr(trial, '__qualname__', repr(trial))}"


def trial_id(trial: Trial, params: Mapping[str, Any]) -> str:
    """16 hex digits: a hash of the trial function's qualified name and its parameters (key
    order does not matter), the key of a trial in a store."""
    text = json.dumps([_name(trial), _check_params([params])[0]], sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _execute(trial: Trial, params: Dict[str, Any]) -> Dict[str, Any]:
    """Runs one trial where it lands (a worker): outcomes or the error, and its wall time."""
    t0 = time.perf_counter()
    try:
        out = trial(dict(params))
        if not isinstance(out, Mapping):
            raise TypeError(f"trial {_name(trial)} returned {type(out).__name__}, expected a dict of outcomes")
        outcome = {str(k): _plain(v, f"outcome {k!r}") for k, v in out.items()}
        clash = sorted(set(outcome) & (set(params) | set(META)))
        if clash:
            raise ValueError(f"trial {_name(trial)}: outcome names {clash} clash with parameters or {META}")
        error = None
    except Exception as exc:  # noqa: BLE001 - a failed trial is a result, not the sweep's end
        outcome = {}
        last = traceback.extract_tb(exc.__traceback__)[-1:] or [None]
        where = f" (at {os.path.basename(last[0].filename)}:{last[0].lineno})" if last[0] else ""
        error = f"{type(exc).__name__}: {exc}{where}"
    return {"outcome": outcome, "error": error, "wall_s": time.perf_counter() - t0}


def _execute_chunk(trial: Trial, chunk: List[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """Several trials in one task: one round trip to the worker for all of them."""
    return [_execute(trial, p) for p in chunk]


def _lost(exc: BaseException, n: int) -> List[Dict[str, Any]]:
    """Results for a task whose worker was lost: errors that are not stored (a rerun retries)."""
    return [{"outcome": {}, "error": f"{type(exc).__name__}: {exc}", "wall_s": float("nan"),
             "transient": True}] * n


def load_store(path: Any) -> Dict[str, Dict[str, Any]]:
    """The records of a store file by trial id (``params``, ``outcome``, ``error``, ``wall_s``).
    A line cut short by an interruption is ignored (that trial runs again)."""
    records: Dict[str, Dict[str, Any]] = {}
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if isinstance(rec, dict) and "trial_id" in rec:
                    records[rec["trial_id"]] = rec
    except FileNotFoundError:
        pass
    return records


class _Store:
    """Appends one JSON line per finished trial and flushes it: a killed sweep keeps them."""

    def __init__(self, path: Any):
        self.path = None if path is None else os.fspath(path)
        self.file = None if self.path is None else open(self.path, "a", encoding="utf-8")

    def add(self, rec: Dict[str, Any]) -> None:
        if self.file is not None:
            self.file.write(json.dumps(rec, separators=(",", ":"), allow_nan=True) + "\n")
            self.file.flush()

    def close(self) -> None:
        if self.file is not None:
            self.file.close()


def _groups(n: int, chunk: int) -> List[List[int]]:
    return [list(range(i, min(i + chunk, n))) for i in range(0, n, chunk)]


def _engine(workers: Optional[int], client: Any, start_method: str) -> Callable[..., Any]:
    """A function that submits the trials to the chosen engine and returns a generator of
    (index, result) as they finish."""
    if client is not None:
        if workers is not None:
            raise ValueError("workers: give either workers (local processes) or client (Dask), not both")
        if not isinstance(client, require("dask.distributed").Client):
            raise TypeError(f"client: expected a dask.distributed.Client, got {type(client).__name__}")

        def dask(trial: Trial, todo: List[Dict[str, Any]], chunk: int) -> Iterable:
            from dask.distributed import as_completed

            groups = _groups(len(todo), chunk)
            futs = {client.submit(_execute_chunk, trial, [todo[i] for i in g], pure=False): g for g in groups}

            # Any exception of a future is a lost worker (KilledWorker and the like).
            return _collect(futs, as_completed, Exception, lambda: client.cancel(list(futs)))
        return dask
    if workers is None:
        workers = default_workers()
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 0:
        raise ValueError(f"workers: expected an integer >= 0 (0: in this process), got {workers!r}")
    if workers == 0:
        def inline(trial: Trial, todo: List[Dict[str, Any]], chunk: int) -> Any:
            return ((i, _execute(trial, p)) for i, p in enumerate(todo))
        return inline

    def local(trial: Trial, todo: List[Dict[str, Any]], chunk: int) -> Iterable:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed
        from concurrent.futures.process import BrokenProcessPool

        # fork (on Linux): workers start in milliseconds and a script needs no __main__ guard;
        # every worker is forked here, before the progress bar starts its monitor thread.
        # start_method="spawn" starts each worker clean instead.
        ctx = multiprocessing.get_context(start_method)
        groups = _groups(len(todo), chunk)
        pool = ProcessPoolExecutor(max_workers=min(int(workers), max(1, len(groups))), mp_context=ctx)
        futs = {pool.submit(_execute_chunk, trial, [todo[i] for i in g]): g for g in groups}

        # BrokenProcessPool: a worker died (a crash in C).
        return _collect(futs, as_completed, BrokenProcessPool,
                        lambda: pool.shutdown(wait=True, cancel_futures=True))
    return local



def _collect(futs: Dict[Any, List[int]], as_completed: Callable[[Any], Iterable], lost: Any,
             finish: Callable[[], Any]) -> Iterable:
    """(index, result) pairs of chunked futures as they complete (``futs``: future -> its
    trials' indices), a chunk whose future raised ``lost`` becoming error rows; ``finish``
    (cancel, shut down) runs however the iteration ends. Both engines collect this way."""
    try:
        for fut in as_completed(futs):
            g = futs[fut]
            try:
                res = fut.result()
            except lost as exc:  # noqa: BLE001 - the engine says what a lost worker raises
                res = _lost(exc, len(g))
            yield from zip(g, res)
    finally:
        finish()

# long: the argument checks, the resumable run on the engine and the DataFrame, in order
def run(trial: Trial, params: Sequence[Mapping[str, Any]], *, store: Any = None,
        workers: Optional[int] = None, client: Any = None, progress: bool = True,
        retry_errors: bool = False, start_method: str = "fork", chunk: int = 1) -> Any:
    """Runs ``trial`` once per parameter dict and returns a pandas DataFrame, one row per dict
    in their order: ``trial_id``, the parameters, the outcomes, ``error`` (None, or the
    exception's type, message and line) and ``wall_s`` (the trial's own wall time, s).

    * ``workers``: local processes (default: every core this process may use; 0 runs the
      trials here, one after the other). ``client``: a ``dask.distributed.Client`` instead.
    * ``store``: a JSON-lines file; finished trials are appended as they finish and trials it
      already holds are not run again (``retry_errors`` runs the failed ones again).
    * ``progress``: a tqdm progress bar on stderr.
    * ``chunk``: trials per task sent to a worker (1); more saves the per-task round trip
      (about a millisecond) for very short trials, and an interruption then loses up to a
      chunk per worker.
    * ``start_method``: how local workers start ("fork": fast, no ``__main__`` guard needed;
      "spawn" or "forkserver": clean processes, the script needs ``if __name__ == "__main__"``).
    Ctrl-C stops the sweep; every trial that finished is in the store.
    """
    pd = require("pandas")
    if progress:
        require("tqdm")
    if not callable(trial):
        raise TypeError(f"trial: expected a function of a parameter dict, got {type(trial).__name__}")
    if client is None and workers != 0:  # local workers get the trial by name (pickle)
        import pickle

        try:
            pickle.dumps(trial)
        except Exception as exc:  # noqa: BLE001 - any pickling failure means the same
            raise TypeError(f"trial: local worker processes need a function importable by name "
                            f"(defined at module level), got {trial!r} ({exc}); or use workers=0 "
                            "or a Dask client") from None
    ps = _check_params(params)
    if start_method not in ("fork", "spawn", "forkserver"):
        raise ValueError(f"start_method: expected 'fork', 'spawn' or 'forkserver', got {start_method!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk: expected an integer >= 1, got {chunk!r}")
    engine = _engine(workers, client, start_method)
    ids = [trial_id(trial, p) for p in ps]
    done = load_store(store) if store is not None else {}
    if retry_errors:
        done = {k: v for k, v in done.items() if v.get("error") is None}
    results: Dict[str, Dict[str, Any]] = {i: done[i] for i in ids if i in done}
    todo_ids = list(dict.fromkeys(i for i in ids if i not in results))  # a repeat runs once
    by_id = dict(zip(ids, ps))
    todo = [by_id[i] for i in todo_ids]
    st = _Store(store)
    try:
        finished = engine(trial, todo, int(chunk))  # submits every trial (starts the workers) now
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(ids), initial=len(ids) - len(todo), desc=_name(trial).split(".")[-1],
                       unit="trial", leave=False)
        try:
            for k, res in finished:
                rec = {"trial_id": todo_ids[k], "params": todo[k], **res}
                results[rec["trial_id"]] = rec
                if not rec.pop("transient", False):
                    st.add(rec)
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
            finished.close()  # stops the engine now (cancels what has not started)
    finally:
        st.close()
    rows = []
    for i, p in zip(ids, ps):
        r = results[i]
        rows.append({"trial_id": i, **p, **r.get("outcome", {}), "error": r.get("error"),
                     "wall_s": r.get("wall_s", float("nan"))})
    df = pd.DataFrame(rows)
    order = ["trial_id"] + [c for c in df.columns if c not in META] + ["error", "wall_s"]
    df = df[order]
    df.attrs["trial"] = _name(trial)  # which function made these rows
    return df
