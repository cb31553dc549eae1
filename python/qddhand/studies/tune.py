"""Gains that minimise a task's cost under constraints, found by Optuna (docs/sweeps.md).

:func:`tune` asks Optuna's TPE sampler for a batch of gain sets, runs them as trials through
:func:`qddhand.sweep.run` (local processes or a Dask cluster: the same execution layer), tells
Optuna their costs and constraint values, and repeats until ``n_trials`` have run. With
``storage`` (a journal file, or an ``sqlite:///`` URL) the study lives on disk: a rerun with the
same storage and name continues it, and a trial an interruption left running is run again.

    from qddhand import tune, trials
    task = tune.circle_task(max_current=2.0)          # mean error; overshoot, current, force limits
    res = tune.tune(trials.circle, {"stiffness": (100.0, 4000.0, "log"),
                                    "damping": (0.3, 10.0, "log")}, *task, n_trials=40)
    hand.left.follow(path, **res.impedance)           # the tuned gains, applied directly
    res.apply(hand.left)                              # or hold where it is with them

The result is a :class:`TuneResult`: the best feasible gain set, its cost and outcomes.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

from . import sweep

__all__ = ["TuneResult", "tune", "circle_task", "grasp_task", "Task"]

Cost = Callable[[Dict[str, Any]], float]
#: Constraint values of an outcome: each <= 0 when satisfied (Optuna's convention).
Constraints = Callable[[Dict[str, Any]], Sequence[float]]
Task = Tuple[Cost, Optional[Constraints]]

_GAINS = ("stiffness", "damping", "stiffness_y", "damping_y", "force_limit")


@dataclasses.dataclass
class TuneResult:
    """The best feasible trial of a study (lowest cost with every constraint <= 0)."""

    params: Dict[str, Any]  #: every parameter of the best trial (tuned and fixed)
    cost: float  #: its cost
    outcome: Dict[str, Any]  #: its outcomes (the trial function's dict)
    constraints: List[float]  #: its constraint values (each <= 0)
    n_trials: int  #: trials in the study (finished, failed included)
    study: Any = dataclasses.field(repr=False, default=None)  #: the optuna.Study

    @property
    def impedance(self) -> Dict[str, Any]:
        """Keyword arguments of :meth:`qddhand.Finger.cartesian_impedance` / ``follow``:
        ``stiffness`` and ``damping`` as (X, Y) pairs (N/m, N s/m) and ``force_limit`` (N or
        None) from the tuned parameters (Y = X unless ``stiffness_y``/``damping_y`` were tuned)."""
        p = self.params
        if "stiffness" not in p or "damping" not in p:
            raise ValueError("impedance: the study did not tune stiffness and damping; see .params")
        k, b = float(p["stiffness"]), float(p["damping"])
        return {"stiffness": (k, float(p.get("stiffness_y", k))),
                "damping": (b, float(p.get("damping_y", b))),
                "force_limit": p.get("force_limit")}

    def apply(self, finger: Any, x_d: Any = None) -> None:
        """Cartesian impedance with the tuned gains on ``finger`` (a :class:`qddhand.Finger`),
        toward ``x_d`` (m, finger frame; default: where the fingertip is now)."""
        if x_d is None:
            x_d = finger.state.x
        finger.cartesian_impedance(x_d, **self.impedance)


def circle_task(*, max_overshoot: float = 0.002, max_current: float = 2.0, max_force: float = 5.0) -> Task:
    """The thesis circle (:func:`qddhand.trials.circle`): the mean tracking error (m) is the
    cost; the overshoot outside the circle (m), the peak motor current (A) and the peak
    commanded force (N) must stay within their limits."""
    for name, v in (("max_overshoot", max_overshoot), ("max_current", max_current), ("max_force", max_force)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name}: expected a finite number > 0, got {v!r}")

    def cost(o: Dict[str, Any]) -> float:
        return float(o["mean_error_m"])

    def constraints(o: Dict[str, Any]) -> List[float]:
        return [o["overshoot_m"] - max_overshoot, o["peak_current_a"] - max_current,
                o["peak_force_n"] - max_force]
    return cost, constraints


def grasp_task() -> Task:
    """Smack-and-snatch (:func:`qddhand.trials.smack`): the least peak contact force (N) among
    gain sets that hold the object (success is the constraint)."""

    def cost(o: Dict[str, Any]) -> float:
        return float(o["peak_force_n"])

    def constraints(o: Dict[str, Any]) -> List[float]:
        return [0.0 if o["success"] else 1.0]
    return cost, constraints


def _suggest(trial: Any, space: Mapping[str, Any]) -> Dict[str, Any]:
    out = {}
    for k, v in space.items():
        if isinstance(v, tuple) and len(v) in (2, 3):
            log = len(v) == 3 and v[2] == "log"
            out[k] = trial.suggest_float(k, float(v[0]), float(v[1]), log=log)
        elif isinstance(v, list):
            out[k] = trial.suggest_categorical(k, v)
        else:
            raise ValueError(f"space[{k!r}]: expected (low, high), (low, high, 'log') or a list "
                             f"of choices, got {v!r}")
    return out


def _check_space(space: Any) -> None:
    if not isinstance(space, Mapping) or not space:
        raise TypeError(f"space: expected a non-empty dict name -> (low, high[, 'log']) or list, got {space!r}")
    for k, v in space.items():
        if isinstance(v, tuple):
            ok = len(v) in (2, 3) and all(isinstance(x, (int, float)) and math.isfinite(x) for x in v[:2]) \
                and v[0] < v[1] and (len(v) == 2 or (v[2] == "log" and v[0] > 0))
            if not ok:
                raise ValueError(f"space[{k!r}]: expected (low, high) with low < high, or (low, high, "
                                 f"'log') with 0 < low < high, got {v!r}")
        elif not (isinstance(v, list) and v):
            raise ValueError(f"space[{k!r}]: expected a range tuple or a non-empty list, got {v!r}")


def _study(storage: Any, name: str, seed: int) -> Any:
    import optuna

    # TPE weighs each trial's constraint values (Trial.set_constraint) when it samples.
    sampler = optuna.samplers.TPESampler(seed=int(seed))
    if storage is not None and not str(storage).startswith(("sqlite:", "postgresql:", "mysql:")):
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend

        storage = JournalStorage(JournalFileBackend(str(storage)))
    return optuna.create_study(study_name=name, storage=storage, sampler=sampler, direction="minimize",
                               load_if_exists=True)


# long: the argument checks, the Optuna study and its loop, in order
def tune(trial: sweep.Trial, space: Mapping[str, Any], cost: Cost, constraints: Optional[Constraints] = None,
         *, n_trials: int = 40, fixed: Optional[Mapping[str, Any]] = None, start: Sequence[Mapping[str, Any]] = (),
         seed: int = 0, storage: Any = None, study_name: str = "qddhand", workers: Optional[int] = None,
         client: Any = None, batch: Optional[int] = None, progress: bool = False) -> TuneResult:
    """Minimises ``cost(outcome)`` over ``space`` subject to ``constraints(outcome) <= 0``.

    * ``trial``: a trial function (:mod:`qddhand.trials`); ``fixed``: parameters every trial
      gets besides the tuned ones (e.g. ``{"seconds": 2.0}``).
    * ``space``: name -> ``(low, high)``, ``(low, high, "log")`` or a list of choices.
    * ``start``: gain sets to try first (e.g. the ones in use), enqueued once.
    * ``n_trials``: the study's size (trials already in ``storage`` count).
    * ``workers`` / ``client``: as :func:`qddhand.sweep.run`; ``batch`` trials are asked for
      at a time (default: one per worker), so the run is deterministic for ``seed``.
    * ``storage``: a journal file path or a database URL; ``study_name`` names the study in it.
      One tune() at a time per study: on start it takes trials left running for interrupted.
    * ``progress``: a tqdm progress bar over the study's trials on stderr.
    Raises RuntimeError when no trial was feasible.
    """
    optuna = sweep.require("optuna")

    if not callable(trial) or not callable(cost) or (constraints is not None and not callable(constraints)):
        raise TypeError("trial, cost, constraints: expected functions (see qddhand.tune.circle_task)")
    _check_space(space)
    if isinstance(n_trials, bool) or not isinstance(n_trials, int) or n_trials < 1:
        raise ValueError(f"n_trials: expected an integer >= 1, got {n_trials!r}")
    if batch is None:
        batch = sum(client.nthreads().values()) if client is not None else (
            sweep.default_workers() if workers is None else max(1, workers))
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch: expected an integer >= 1, got {batch!r}")
    fixed = dict(fixed or {})
    verbosity = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # one line per trial otherwise
    try:
        study = _study(storage, study_name, seed)
        running = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
        for ft in running:  # left running by an interruption: failed, and asked for again
            study.tell(ft.number, state=optuna.trial.TrialState.FAIL)
            study.enqueue_trial(ft.params, skip_if_exists=False)
        if not study.trials:
            for s in start:
                study.enqueue_trial(dict(s))
        bar = None
        if progress:  # one bar for the study (each batch's sweep runs without its own)
            from tqdm.auto import tqdm

            bar = tqdm(total=n_trials, initial=min(_finished(study), n_trials), desc="tune", unit="trial", leave=False)
        while _finished(study) < n_trials:
            left = n_trials - _finished(study)
            asked = [study.ask() for _ in range(min(batch, left))]
            params = [{**fixed, **_suggest(t, space)} for t in asked]
            df = sweep.run(trial, params, workers=workers, client=client, progress=False)
            if bar is not None:
                bar.update(len(asked))
            for t, row in zip(asked, df.to_dict("records")):
                if row["error"] is not None:
                    t.set_user_attr("error", row["error"])
                    study.tell(t, state=optuna.trial.TrialState.FAIL)
                    continue
                outcome = {k: v for k, v in row.items() if k not in params[0] and k not in sweep.META}
                value = float(cost(outcome))
                if constraints is not None:
                    for j, c in enumerate(constraints(outcome)):
                        c = float(c)  # an outcome that could not be measured (NaN) is infeasible
                        t.set_constraint(f"c{j:02d}", math.inf if math.isnan(c) else c)
                t.set_user_attr("outcome", outcome)
                if math.isfinite(value):
                    study.tell(t, value)
                else:
                    t.set_user_attr("error", f"cost is {value}")
                    study.tell(t, state=optuna.trial.TrialState.FAIL)
        if bar is not None:
            bar.close()
    finally:
        optuna.logging.set_verbosity(verbosity)
    return _best(study, fixed)


def _finished(study: Any) -> int:
    """Trials that ran: complete, or failed with an error (not those an interruption cut)."""
    import optuna

    S = optuna.trial.TrialState
    return sum(1 for t in study.get_trials(deepcopy=False)
               if t.state == S.COMPLETE or (t.state == S.FAIL and "error" in t.user_attrs))


def _best(study: Any, fixed: Dict[str, Any]) -> TuneResult:
    import optuna

    done = [t for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
            if all(c <= 0 for c in t.constraints.values())]
    if not done:
        raise RuntimeError(f"tune: no feasible trial among {len(study.trials)}; widen the space or "
                           "relax the constraints")
    best = min(done, key=lambda t: (t.value, t.number))
    return TuneResult({**fixed, **best.params}, float(best.value), dict(best.user_attrs["outcome"]),
                      [best.constraints[k] for k in sorted(best.constraints)], _finished(study), study)
