"""qddhand.tune (docs/sweeps.md): Optuna finds circle gains that beat a bad start on the task's
cost within its constraints, the same ones for the same seed, and a study resumes from its
storage (a trial an interruption left running runs again)."""

from __future__ import annotations

import pytest

pytest.importorskip("pandas")
optuna = pytest.importorskip("optuna")

import qddhand as qh  # noqa: E402
from qddhand import trials, tune  # noqa: E402

SPACE = {"stiffness": (100.0, 3000.0, "log"), "damping": (0.3, 10.0, "log")}
FIXED = {"seconds": 1.0}  # one radian of the thesis circle: ~15 ms per trial
BAD = {"stiffness": 120.0, "damping": 8.0}  # soft and over-damped: the tip lags far behind


def test_tuned_gains_beat_a_bad_start_within_the_constraints() -> None:
    task = tune.circle_task(max_overshoot=0.002, max_current=2.0, max_force=5.0)
    res = tune.tune(trials.circle, SPACE, *task, n_trials=12, fixed=FIXED, start=[BAD], workers=2, seed=1)
    first = res.study.trials[0]
    assert first.params == BAD  # the start ran first
    # R4: the mean error falls ~6x from 200 to 1500 N/m; a soft, over-damped start lags more,
    # so half of its error is a loose bar for a sampler that can reach 1500 N/m and beyond.
    assert res.cost < 0.5 * first.value
    assert all(c <= 0 for c in res.constraints) and len(res.constraints) == 3
    assert res.outcome["peak_current_a"] <= 2.0 and res.outcome["overshoot_m"] <= 0.002
    assert res.n_trials == 12
    # The result applies to a finger directly.
    with qh.Hand.simulated() as hand, hand.record() as rec:
        res.apply(hand.left)
        hand.left.follow(qh.paths.circle((0.0, 0.06), 0.02, 0.0, 0.2, 0.2), **res.impedance)
    cmd = rec.commands[0]
    assert cmd["command"] == "cartesian_impedance"
    assert cmd["stiffness"] == [res.params["stiffness"]] * 2 and cmd["damping"] == [res.params["damping"]] * 2


def test_same_seed_same_study_whatever_the_workers() -> None:
    cost, cons = tune.circle_task()
    a = tune.tune(trials.circle, SPACE, cost, cons, n_trials=4, fixed=FIXED, batch=2, workers=0, seed=5)
    b = tune.tune(trials.circle, SPACE, cost, cons, n_trials=4, fixed=FIXED, batch=2, workers=2, seed=5)
    assert [t.params for t in a.study.trials] == [t.params for t in b.study.trials]
    assert [t.value for t in a.study.trials] == [t.value for t in b.study.trials]


def test_study_resumes_from_its_journal(tmp_path) -> None:
    store = str(tmp_path / "study.journal")
    cost, cons = tune.circle_task()
    kw = dict(fixed=FIXED, batch=2, workers=0, seed=2, storage=store, study_name="circle")
    tune.tune(trials.circle, SPACE, cost, cons, n_trials=4, **kw)
    # An interrupted run leaves a trial RUNNING in the storage: it is run again on resume.
    journal = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(store))
    study = optuna.load_study(study_name="circle", storage=journal)
    cut = study.ask({"stiffness": optuna.distributions.FloatDistribution(100.0, 3000.0, log=True),
                     "damping": optuna.distributions.FloatDistribution(0.3, 10.0, log=True)})
    res = tune.tune(trials.circle, SPACE, cost, cons, n_trials=6, **kw)
    states = [t.state for t in res.study.trials]
    assert res.n_trials == 6 and states.count(optuna.trial.TrialState.COMPLETE) == 6
    assert res.study.trials[cut.number].state == optuna.trial.TrialState.FAIL
    rerun = [t for t in res.study.trials if t.number > cut.number and t.params == cut.params]
    assert len(rerun) == 1 and rerun[0].state == optuna.trial.TrialState.COMPLETE


def test_study_resumes_from_sqlite(tmp_path) -> None:
    cost, cons = tune.circle_task()
    kw = dict(fixed=FIXED, batch=2, workers=0, seed=4, storage=f"sqlite:///{tmp_path / 'study.db'}")
    first = tune.tune(trials.circle, SPACE, cost, cons, n_trials=2, **kw)
    ran = [t.params for t in first.study.trials]  # read now: the study lives in the database
    more = tune.tune(trials.circle, SPACE, cost, cons, n_trials=3, **kw)
    assert (first.n_trials, more.n_trials) == (2, 3)
    assert [t.params for t in more.study.trials[:2]] == ran


def test_bad_arguments_raise_naming_them() -> None:
    cost, cons = tune.circle_task()
    with pytest.raises(ValueError, match=r"space\['stiffness'\]"):
        tune.tune(trials.circle, {"stiffness": (10.0, 1.0)}, cost, cons, n_trials=1)
    with pytest.raises(ValueError, match="n_trials"):
        tune.tune(trials.circle, SPACE, cost, cons, n_trials=0)
    with pytest.raises(ValueError, match="max_current"):
        tune.circle_task(max_current=-1.0)


def test_grasp_task_finds_the_gentlest_snatch_that_holds() -> None:
    # R11's ball (200 N/m, 6 N s/m); a softer grasp squeezes less, too soft lets it go.
    space = {"stiffness": (50.0, 400.0, "log"), "damping": (2.0, 10.0)}
    res = tune.tune(trials.smack, space, *tune.grasp_task(), n_trials=4, fixed={"object": "ball"},
                    batch=2, seed=3)
    done = [t for t in res.study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    held = [t for t in done if t.user_attrs["outcome"]["success"]]
    assert res.outcome["success"] and res.constraints == [0.0]
    assert res.cost == min(t.value for t in held)  # the least peak force among the holds
    assert res.impedance["stiffness"] == (res.params["stiffness"],) * 2


def test_tune_on_a_dask_cluster_matches_local_processes() -> None:
    distributed = pytest.importorskip("dask.distributed")
    cost, cons = tune.circle_task()
    local = tune.tune(trials.circle, SPACE, cost, cons, n_trials=4, fixed=FIXED, batch=2, workers=2, seed=9)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        remote = tune.tune(trials.circle, SPACE, cost, cons, n_trials=4, fixed=FIXED, client=client, seed=9)
    # batch defaults to the cluster's 2 threads, so the same trials are asked for and told.
    assert [t.params for t in remote.study.trials] == [t.params for t in local.study.trials]
    assert remote.params == local.params and remote.cost == local.cost
