"""System identification from recordings (docs/identification.md): excitation runs on a
simulated hand whose motors differ from the defaults, qh.identify, qddhand identify, and the
held-out reproduction of result I1."""

from __future__ import annotations

import math

import numpy as np
import pytest

import qddhand as qh
from qddhand import cli
from qddhand.ident import excite, report

pytest.importorskip("scipy")


@pytest.fixture(scope="module", params=sorted(report.TRUTHS))
def i1(request):
    """Result I1 (full-length runs, about 4 s) for each hidden truth."""
    return report.i1_identification(truth=request.param)


def test_each_parameter_within_its_bound(i1):
    # The bounds and why (5 % where the data resolves a parameter; the others from the
    # physics of the bench: viscous drag at the travel the joint limits allow, breakaway
    # against the current loop's noise) are report.BOUNDS, stated in docs/identification.md.
    for name, row in i1.metrics["parameters"].items():
        for motor, rel in enumerate(row["rel_error"]):
            assert abs(rel) <= report.BOUNDS[name][0], (
                f"{i1.metrics['truth']} motor {motor + 1} {name}: fit {row['fitted'][motor]:.4g} "
                f"vs truth {row['truth']:.4g} ({rel * 100:+.1f} %), bound "
                f"{report.BOUNDS[name][0] * 100:.0f} % ({report.BOUNDS[name][1]})")


def test_identified_description_reproduces_held_out_runs(i1):
    for run, row in i1.metrics["held_out"].items():
        # the brief's criterion: mean tracking error within 10 % of the recorded one
        assert row["identified_difference"] < 0.10, (run, row)
        # and the default description misses by at least twice as much: the truths change
        # inertia, friction and cogging by 25-100 %, which the circle and the step feel
        assert row["default_difference"] > 2 * row["identified_difference"], (run, row)
    assert i1.passed


def _bench(truth: qh.HandConfig, quick: bool = True):
    with qh.Hand.simulated(truth, seed=3, finger_attached=False, gravity=False) as hand:
        return excite.bench_runs(hand, "left", quick=quick)


@pytest.fixture(scope="module")
def default_runs():
    return _bench(qh.HandConfig.thesis())


def test_every_value_has_an_uncertainty_and_the_description_holds_the_fit(default_runs):
    res = qh.identify(*default_runs)
    assert set(res.motors) == {("left", 0), ("left", 1)}  # the right finger never moved
    for ps in res.motors.values():
        for name in ("kt", "R", "L", "J", "b", "c", "static", "A", "phi"):
            p = ps[name]
            assert p.value is not None and math.isfinite(p.std) and p.std > 0, (name, p)
    mean_kt = np.mean([ps["kt"].value for ps in res.motors.values()])
    assert res.config.torque_constant == pytest.approx(mean_kt, rel=1e-9)
    assert res.config.motor.rotor_inertia == pytest.approx(
        np.mean([ps["J"].value for ps in res.motors.values()]), rel=1e-9)
    # the written description loads back to the same values
    again = qh.HandConfig.from_dict(res.config.to_dict())
    assert again.to_dict() == res.config.to_dict()


def test_recordings_on_disk_give_the_same_fit_and_the_cli_writes_the_description(
        default_runs, tmp_path):
    pytest.importorskip("pyarrow")
    paths = [r.save(tmp_path / f"run{k}.parquet") for k, r in enumerate(default_runs)]
    mem = qh.identify(*default_runs)
    disk = qh.identify(*[qh.load_recording(p) for p in paths])
    for key, ps in mem.motors.items():
        for name in ("kt", "R", "J", "static"):
            # the file keeps each column's type, so the arrays and the fit are identical
            assert disk.motors[key][name].value == pytest.approx(ps[name].value, rel=1e-9)
    out = tmp_path / "my_hand.toml"
    assert cli.main(["identify", *paths, "-o", str(out)]) == 0
    cfg = qh.HandConfig.from_toml(out)
    assert cfg.motor.kv == pytest.approx(mem.config.motor.kv, rel=1e-9)
    # what one [motor] section cannot hold is written as comments: each motor, its phase
    text = out.read_text()
    assert "# left motor 1: " in text and "# left motor 2: " in text and "phi = " in text
    assert cli.main(["identify", str(tmp_path / "missing.parquet"), "-o", str(out)]) == 2


def test_serial_recordings_say_what_they_cannot_resolve(default_runs):
    # Over serial u_q, u_d and iq_ref do not travel (docs/state.md): no voltage equation, so
    # no kt, R, L -- and without kt the torque balance has no torque scale either.
    class Serialish:
        def __init__(self, rec):
            self.metadata = rec.metadata
            self.data = {k: v for k, v in rec.data.items()
                         if not k.endswith((".u_q", ".u_d", ".iq_ref"))}

    res = qh.identify(*[Serialish(r) for r in default_runs])
    for ps in res.motors.values():
        assert ps["kt"].value is None and "serial" in ps["kt"].note
        assert ps["R"].value is None and ps["L"].value is None
    assert res.config.motor.kv == qh.HandConfig.thesis().motor.kv  # kept, and said so:
    assert any("motor.kv not identified" in n for n in res.notes)


def test_attached_finger_feeds_only_the_voltage_equation(default_runs):
    class Unmarked:
        def __init__(self, rec):
            self.data = rec.data
            self.metadata = {k: v for k, v in rec.metadata.items() if k != "ident"}

    # a recording that does not say how it was made is taken as made with the finger on
    unmarked = [Unmarked(r) for r in default_runs]
    for ps in qh.identify(*unmarked).motors.values():
        assert ps["kt"].value is not None  # the voltage equation holds whatever is attached
        assert ps["J"].value is None and "detached" in ps["J"].note
    # said otherwise, the torque balance is fitted (J within its 5 % bound, report.BOUNDS)
    for ps in qh.identify(*unmarked, finger_attached=False).motors.values():
        assert ps["J"].value == pytest.approx(qh.HandConfig.thesis().motor.rotor_inertia, rel=0.05)
    # the simulated bench says the finger was off in each run's metadata
    assert all(r.metadata["ident"]["finger_attached"] is False for r in default_runs)


def test_bad_input_is_refused_before_anything_moves():
    with pytest.raises(ValueError, match="recordings"):
        qh.identify()
    with pytest.raises(TypeError, match="recordings"):
        qh.identify(42)
    with qh.Hand.simulated(finger_attached=False, gravity=False) as hand:
        with pytest.raises(ValueError, match="mechanism_friction_share"):
            qh.identify(hand.record(), mechanism_friction_share=1.0)
        with pytest.raises(ValueError, match="side"):
            excite.chirp(hand, "middle")
        with pytest.raises(ValueError, match="seconds"):
            excite.chirp(hand, seconds=0.0)
        with pytest.raises(ValueError, match="levels"):
            excite.current_steps(hand, levels=(hand.config.motor.max_current + 1.0,))
        with pytest.raises(ValueError, match="trials"):
            excite.breakaway(hand, trials=0)
        # nothing reached a motor: the finger is idle where it started
        assert hand.left.state.mode == 0
        assert hand.t == 0.0


@pytest.mark.skipif(not hasattr(qh, "HandTruth"), reason="needs the hidden-truth plant")
def test_hidden_truth_plant_each_motor_on_its_own():
    # The firmware is told the defaults; the plant's two motors differ from them, and from
    # each other (report.HIDDEN: kt -13 % / -7 %, inertia +30 % / +20 %, ...), with electrical offsets that the
    # calibration finds first. Each motor is fitted on its own.
    out = report.hidden_truth_run()
    for name, row in out["parameters"].items():
        if "rel_error" not in row:
            continue
        for motor, rel in enumerate(row["rel_error"]):
            assert abs(rel) <= report.BOUNDS[name][0], (name, motor, row)
    # the cogging phase, seen in the encoder's angle: within 0.05 rad of the ripple (about 5
    # standard errors of the fit; 0.05 / 84 rad of rotor angle)
    assert all(abs(e) < 0.05 for e in out["parameters"]["phi"]["error_rad"])
    # the calibration's residual electrical offset (within 2 electrical degrees, its own
    # criterion) shows in the d-axis back-EMF
    assert all(abs(d) < np.radians(2.0) for d in out["parameters"]["offset_error"]["fitted"])
    for run, row in out["held_out"].items():
        assert row["identified_difference"] < 0.10, (run, row)
        assert row["default_difference"] > 2 * row["identified_difference"], (run, row)
