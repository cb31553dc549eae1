"""qddhand.sweep (docs/sweeps.md): deterministic for a seed, resumable from its store, a failed
trial recorded without ending the sweep, and the same DataFrame on local processes and on a
Dask LocalCluster. Trials are short circles on the internal plant (0.3 s of hand time each)."""

from __future__ import annotations

import json

import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("tqdm")

from qddhand import sweep, trials  # noqa: E402

SHORT = 0.3  # s of hand time per circle trial: a few milliseconds of wall time


def _space() -> dict:
    return {"stiffness": (150.0, 1500.0), "damping": [1.0, 2.0, 4.0], "seconds": SHORT}


def _same(a, b) -> None:
    """Equal results: every column but the trials' own wall time."""
    pd.testing.assert_frame_equal(a.drop(columns="wall_s"), b.drop(columns="wall_s"))


def test_grid_and_sample_are_deterministic() -> None:
    g = sweep.grid(stiffness=[200.0, 500.0], damping=[1.0, 3.0], seconds=SHORT)
    assert [(p["stiffness"], p["damping"]) for p in g] == [(200.0, 1.0), (200.0, 3.0), (500.0, 1.0), (500.0, 3.0)]
    a, b, c = (sweep.sample(6, _space(), seed=3), sweep.sample(6, _space(), seed=3),
               sweep.sample(6, _space(), seed=4))
    assert a == b and a != c
    assert all(150.0 <= p["stiffness"] <= 1500.0 and p["damping"] in (1.0, 2.0, 4.0) for p in a)
    assert len({p["seed"] for p in a}) == 6  # each trial its own sensor-noise seed


def test_run_is_deterministic_across_worker_counts() -> None:
    ps = sweep.sample(6, _space(), seed=7)
    one = sweep.run(trials.circle, ps, workers=0, progress=False)
    two = sweep.run(trials.circle, ps, workers=2, progress=False)
    _same(one, two)
    _same(one, sweep.run(trials.circle, ps, workers=2, progress=False, chunk=4))  # 4 + 2 a task
    assert list(one["stiffness"]) == [p["stiffness"] for p in ps]  # rows in the params' order
    assert one["error"].isna().all()
    # R4's behaviour through the sweep: the stiffer finger tracks the circle more closely.
    lo, hi = (sweep.run(trials.circle, sweep.grid(stiffness=[200.0, 1500.0], damping=1.5, seconds=2.0),
                        workers=0, progress=False)["mean_error_m"])
    assert hi < lo / 2  # R4 measures 2.1 mm -> 0.35 mm over one lap


def test_failed_trial_is_recorded_and_the_sweep_goes_on(tmp_path) -> None:
    ps = sweep.grid(stiffness=[300.0, -5.0, 600.0], seconds=SHORT)
    df = sweep.run(trials.circle, ps, workers=2, progress=False, store=tmp_path / "s.jsonl")
    assert df["error"].isna().tolist() == [True, False, True]
    assert df["error"][1].startswith("ValueError: stiffness:")  # names the parameter
    assert df["mean_error_m"].notna().tolist() == [True, False, True]
    # Finished, failed or not: a rerun runs neither again (retry_errors runs the failed one).
    assert len((tmp_path / "s.jsonl").read_text().splitlines()) == 3
    sweep.run(trials.circle, ps, workers=0, progress=False, store=tmp_path / "s.jsonl")
    assert len((tmp_path / "s.jsonl").read_text().splitlines()) == 3
    sweep.run(trials.circle, ps, workers=0, progress=False, store=tmp_path / "s.jsonl", retry_errors=True)
    assert len((tmp_path / "s.jsonl").read_text().splitlines()) == 4


_CALLS: list = []
_INTERRUPT = [False]


def _counting(p: dict) -> dict:
    """A circle that counts its calls (this process: workers=0); while _INTERRUPT is set, the
    one whose ``stop`` is set is interrupted (Ctrl-C)."""
    _CALLS.append(p["stiffness"])
    if p.get("stop") and _INTERRUPT[0]:
        raise KeyboardInterrupt
    q = {k: v for k, v in p.items() if k != "stop"}
    return trials.circle(q)


def test_interrupted_sweep_resumes_without_rerunning(tmp_path) -> None:
    store = tmp_path / "r.jsonl"
    ps = [dict(p, stop=(i == 3)) for i, p in enumerate(sweep.grid(stiffness=[200.0, 300.0, 400.0, 500.0, 600.0], seconds=SHORT))]
    _CALLS.clear()
    _INTERRUPT[0] = True
    with pytest.raises(KeyboardInterrupt):
        sweep.run(_counting, ps, workers=0, progress=False, store=store)
    _INTERRUPT[0] = False
    # Only the trial in flight is lost: the three before it are in the store.
    assert [json.loads(line)["params"]["stiffness"] for line in store.read_text().splitlines()] == [200.0, 300.0, 400.0]
    # A line cut short by a kill is ignored, and that trial runs again.
    with open(store, "a") as f:
        f.write('{"trial_id": "abc", "par')
    _CALLS.clear()
    df = sweep.run(_counting, ps, workers=0, progress=True, store=store)
    assert _CALLS == [500.0, 600.0]  # the finished ones were skipped, the rest ran once
    assert df["error"].isna().all() and len(df) == 5
    again = sweep.run(_counting, ps, workers=0, progress=False, store=store)
    _same(df, again)


def test_bad_arguments_raise_naming_them() -> None:
    with pytest.raises(TypeError, match="params"):
        sweep.run(trials.circle, {"stiffness": 1.0}, progress=False)
    with pytest.raises(ValueError, match="workers"):
        sweep.run(trials.circle, [{}], workers=-1, progress=False)
    with pytest.raises(TypeError, match="importable by name"):
        sweep.run(lambda p: {}, [{}], workers=2, progress=False)
    assert sweep.run(lambda p: {"one": 1}, [{}], workers=0, progress=False)["one"][0] == 1
    with pytest.raises(ValueError, match="chunk"):
        sweep.run(trials.circle, [{}], chunk=0, progress=False)
    with pytest.raises(TypeError, match=r"params\[0\]\['k'\]"):
        sweep.run(trials.circle, [{"k": object()}], progress=False)
    with pytest.raises(ValueError, match=r"space\['k'\]"):
        sweep.sample(3, {"k": (2.0, 1.0)})
    with pytest.raises(ValueError, match="unknown parameters"):
        trials.circle({"stifness": 100.0})


def test_dask_local_cluster_gives_the_same_dataframe() -> None:
    distributed = pytest.importorskip("dask.distributed")
    ps = sweep.sample(6, _space(), seed=11) + [{"stiffness": -1.0, "seconds": SHORT}]
    local = sweep.run(trials.circle, ps, workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        remote = sweep.run(trials.circle, ps, client=client, progress=False)
        _same(local, sweep.run(trials.circle, ps, client=client, progress=False, chunk=3))
    _same(local, remote)
    assert remote["error"].notna().sum() == 1  # the bad trial is an error there too
    with pytest.raises(TypeError, match="client"):
        sweep.run(trials.circle, ps, client=object(), progress=False)


_SCRIPT = """
import signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)  # even when started in the background
from qddhand import sweep, trials
ps = [{"seconds": 0.5, "seed": i} for i in range(int(sys.argv[2]))]
df = sweep.run(trials.circle, ps, store=sys.argv[1], workers=2, progress=False)
print(len(df), int(df["error"].isna().sum()))
"""


def test_ctrl_c_on_local_processes_keeps_the_finished_trials(tmp_path) -> None:
    import os
    import signal
    import subprocess
    import sys
    import time

    store, n = tmp_path / "c.jsonl", 400  # ~8 ms a trial: seconds of work, cut early
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, "-c", _SCRIPT, str(store), str(n)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while (not store.exists() or len(store.read_text().splitlines()) < 5) and time.monotonic() - t0 < 60:
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "KeyboardInterrupt" in err
    first = [json.loads(line)["trial_id"] for line in store.read_text().splitlines()]
    assert 5 <= len(first) < n
    again = subprocess.run([sys.executable, "-c", _SCRIPT, str(store), str(n)], env=env,
                           capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and again.stdout.split() == [str(n), str(n)], again.stderr
    ids = [json.loads(line)["trial_id"] for line in store.read_text().splitlines()]
    assert len(ids) == len(set(ids)) == n  # the rerun ran only the trials not yet stored
    assert ids[:len(first)] == first
