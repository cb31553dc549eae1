"""The tuning notebooks (examples/notebooks, docs/notebooks.md) run top to bottom in a real
kernel (nbclient) with short durations (QDDHAND_NOTEBOOK_QUICK=1), and their widgets work:
each test sets sliders in the live kernel and checks, with tolerances from the physics, that
the callback measured the new setting -- a slider whose callback is broken fails here.

The checks run in the kernel just before the notebook's cell that lets go of the hand (it
starts with "# Let go of the hand"), so they drive the same objects a user's clicks do."""

import os
import re
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
pytest.importorskip("ipywidgets")
pytest.importorskip("bqplot")

import qddhand  # noqa: E402
from qddhand.notebook import QUICK_ENV  # noqa: E402

NB_DIR = Path(__file__).resolve().parents[3] / "examples" / "notebooks"
NAMES = ("impedance_tuning", "current_loop_tuning", "grasp_design", "bring_up")
CELL_TIMEOUT = 150  # s: one cell, far above the slowest (a whole notebook takes 10-60 s here)


def _run(name, checks, tmp_path, monkeypatch, *, after="", backend=None):
    """Executes notebook ``name``, ``checks`` before its cell that lets go of the hand and
    ``after`` at the end; a failed assertion in the kernel fails the test with its message."""
    monkeypatch.setenv(QUICK_ENV, "1")
    # The kernel imports the qddhand this process imports (a source tree or the install).
    here = str(Path(qddhand.__file__).resolve().parents[1])
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([here, os.environ.get("PYTHONPATH", "")]))
    nb = nbformat.read(NB_DIR / f"{name}.ipynb", as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    if backend is not None:  # the one line a user changes
        code[0].source = re.sub(r'^BACKEND = "[^"]*"', f'BACKEND = "{backend}"', code[0].source)
    close = next(i for i, c in enumerate(nb.cells)
                 if c.cell_type == "code" and c.source.startswith("# Let go of the hand"))
    nb.cells.insert(close, nbformat.v4.new_code_cell(checks))
    nb.cells.append(nbformat.v4.new_code_cell(after or "pass"))
    # A kernel that stops answering says where it is: its threads' stacks go to a file after
    # CELL_TIMEOUT - 20 s (a notebook takes 10-60 s here, at load 10), and a cell still running
    # at CELL_TIMEOUT fails the test with that file -- well inside pytest-timeout's 300 s, which
    # would end the whole session.
    stacks = tmp_path / "kernel_stacks.txt"
    nb.cells.insert(0, nbformat.v4.new_code_cell(
        "import faulthandler as _fh\n"
        f"_fh.dump_traceback_later({CELL_TIMEOUT - 20}, repeat=True, file=open({str(stacks)!r}, 'w'))"))
    for i, c in enumerate(nb.cells):
        c["id"] = f"cell-{i}"
    client = nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    try:
        client.execute()
    except nbclient.exceptions.CellTimeoutError as e:
        where = stacks.read_text() if stacks.exists() else "(no stacks written)"
        raise AssertionError(f"{name}: a cell ran past {CELL_TIMEOUT} s; the kernel's threads "
                             f"{CELL_TIMEOUT - 20} s into it:\n{where}") from e
    return nb


def test_every_notebook_switches_backend_in_its_first_code_cell():
    """The one line a user changes is the first code cell's BACKEND; QUICK comes from the
    environment (qddhand.notebook.quick) so that the tests shorten every run."""
    assert sorted(p.stem for p in NB_DIR.glob("*.ipynb")) == sorted(NAMES)
    for name in NAMES:
        nb = nbformat.read(NB_DIR / f"{name}.ipynb", as_version=4)
        first = next(c for c in nb.cells if c.cell_type == "code").source
        assert re.match(r'BACKEND = "(sim|mujoco)"  # ', first), name
        assert "QUICK = quick()" in first, name
        assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), \
            f"{name}: committed with outputs"


def test_impedance_tuning(tmp_path, monkeypatch):
    checks = """
from qddhand.world.experiments import tip_friction_force
# The motors' friction and cogging (uncompensated) at the tip bound what a push measures:
# the 2 N push deflects the tip by (2 N -+ band) / k.
band = tip_friction_force(hand.config, X0, cogging=True, axis=1)
for k in (120.0, 900.0):
    k_slider.value = k
    assert last["k"] == k, last["k"]
    # The law the firmware ran, identified from its rows (float32 arithmetic: ~1e-6).
    assert abs(last["k_law"] / k - 1) < 1e-3, (k, last["k_law"])
    lo, hi = k * 2.0 / (2.0 + band), k * 2.0 / (2.0 - band)
    assert lo <= last["k_push"] <= hi, (k, last["k_push"], lo, hi)
b_slider.value = 0.5
light = last["overshoot"]
b_slider.value = 5.0
assert abs(last["b_law"] / 5.0 - 1) < 1e-3, last["b_law"]
# more damping, a larger damping ratio b / (2 sqrt(k m)): less overshoot
assert last["overshoot"] < light, (light, last["overshoot"])
# R4's criteria (docs/hand.md section 6) on the sweep: the error falls with stiffness, the
# highest stiffness rings (> 3x the base's oscillation) and more damping cures it (< 1/3).
e = [s["mean_error"] for s in sweep]
assert e[0] > e[1] > e[2], e
assert sweep[3]["oscillation"] > 3 * sweep[0]["oscillation"], sweep
assert sweep[4]["oscillation"] < sweep[3]["oscillation"] / 3, sweep
assert err.max() < 0.01  # the circle: within 1 cm everywhere (R4)
"""
    _run("impedance_tuning", checks, tmp_path, monkeypatch)


def test_current_loop_tuning(tmp_path, monkeypatch):
    checks = """
kp_slider.value = 0.08   # 'ki = kp R / L' is ticked: ki follows
assert abs(last_iq["ki"] - 0.08 * R / L) < 1e-9 and last_iq["kp"] == 0.08
# With the pole cancelled the loop is first order, tau = L / kp, plus the PWM's delay of
# between none and one FOC period (TS, the row spacing here) and the area's noise (current
# sense 0.05 A rms: ~0.15 TS): a slider that did not reach the firmware gives L / 0.15.
delay = last_iq["tau"] - L / 0.08
assert -0.3 * TS <= delay <= 1.3 * TS, (last_iq["tau"], L / 0.08, TS)
match.value = False
ki_slider.value = 4000.0   # ten times the matched integral gain: it overshoots
assert last_iq["ki"] == 4000.0 and last_iq["overshoot"] > 0.3, last_iq["overshoot"]
# The sweep: measured bandwidth within the design's and the delay's bounds at every kp.
for s in sweep:
    assert 0 <= s["tau"] - L / s["kp"] <= 1.3 * TS, (s["kp"], s["tau"])
# R2's criterion: i_d RMS with its PI at most half of that with U_d = 0 (the motor spun most).
assert rms["on"][0] <= 0.5 * rms["off"][0], rms
"""
    _run("current_loop_tuning", checks, tmp_path, monkeypatch)


def test_current_loop_tuning_on_the_virtual_hand(tmp_path, monkeypatch):
    """The one-line switch on the current-loop notebook: over serial it asks for the current
    loop's telemetry columns, so the firmware's i_q reference and its PI's U_q are recorded at
    the impedance rate (1 kHz fits 921600 baud with those columns) and plotted."""
    checks = """
assert bench.kind == "serial" and "iq_ref" in bench.backend.telemetry["columns"], bench.backend.telemetry
assert abs(TS - 1e-3) < 1e-12, TS   # every impedance tick travels with these columns
r = last_iq
step = r["iq_ref"][:, 0] > 0
# The reference the firmware applied is the step asked for: AMP within the column's 1 mA count.
assert step.sum() >= 0.9 * STEP_S / TS, step.sum()
assert abs(r["iq_ref"][step, 0] - AMP).max() <= 1e-3, r["iq_ref"][step, 0]
assert np.isfinite(r["u_q"]).all()
# Positive current into a rotor that starts from rest and turns forward takes U_q = R i_q plus
# the back-EMF, both positive, and never more than the bus (the PI's output is bounded by it).
assert r["u_q"][step, 0].mean() > 0.5 * R * AMP, r["u_q"][step, 0].mean()
assert abs(r["u_q"]).max() <= cfg.driver.bus_voltage, abs(r["u_q"]).max()
"""
    _run("current_loop_tuning", checks, tmp_path, monkeypatch, backend="virtual")


def test_grasp_design(tmp_path, monkeypatch):
    checks = """
# R8 (docs/hand.md section 6): with its limit each object is held unbroken; without, all break.
for r in table:
    assert r["broken"] == (r["limit"] is None), (r["object"], r["limit"], r["why"])
obj_choice.value = "chip"
limit_slider.value = 0.5
assert (last_grasp["object"], last_grasp["limit"]) == ("chip", 0.5)
# R8's criterion: peak <= limit + motor friction and cogging + finger weight at the tip
assert last_grasp["held"] and not last_grasp["broken"], last_grasp["why"]
assert last_grasp["peak"] <= 0.5 + last_grasp["tolerance"], last_grasp["peak"]
limit_slider.value = 2.0   # past the chip's 1.2 N break force, even before the tolerance
assert last_grasp["broken"] and last_grasp["peak"] > 1.2, last_grasp["why"]
obj_choice.value = "egg"
limit_slider.value = 0.2   # friction 2 mu F = 0.28 N cannot carry the egg's 0.57 N
assert last_grasp["held"] is False and not last_grasp["broken"], last_grasp["why"]
snatch_slider.value = 25.0   # fires after the bottom of the stroke: the ball is gone
assert last_snatch["t_fired"] > last_snatch["t_bottom"] and not last_snatch["held"], last_snatch["why"]
snatch_slider.value = 4.0    # R11's threshold: before the bottom, held
assert last_snatch["t_fired"] < last_snatch["t_bottom"] and last_snatch["held"], last_snatch["why"]
"""
    _run("grasp_design", checks, tmp_path, monkeypatch)


_BRING_UP = """
assert len(direction) == 4 and all(r["ok"] for r in direction), direction
assert len(torque_sign) == 4 and all(r["ok"] for r in torque_sign), torque_sign
# The live plot saw every row while the fingers idled: one per period, none missing.
assert live.seq_gaps == 0
assert live.rows >= {min_rows} * WATCH_S / hand.period, live.rows
# Calibration found the plant's mounting (no hidden truth: direction +1, the description's 7
# pole pairs to within the alignment check's 10 %), identification its kt (within 5 %, the
# identification's bound, docs/identification.md).
motors = [m for s in ("left", "right") for m in getattr(calibration, s).motors]
assert len(motors) == 4 and all(m.direction == 1 for m in motors), motors
assert all(abs(m.pole_pairs / cfg.motor.pole_pairs - 1) < 0.1 for m in motors), motors
kt = [ps["kt"].value for ps in identified.motors.values()]
assert kt and all(abs(v / cfg.torque_constant - 1) < 0.05 for v in kt), kt
"""
_HIL_PASSED = ('assert hil.returncode == 0, hil.stdout[-2000:]\n'
               'assert "1 passed" in hil.stdout')


def test_bring_up(tmp_path, monkeypatch):
    # simulated: exactly one row per period
    _run("bring_up", _BRING_UP.format(min_rows=1.0), tmp_path, monkeypatch, after=_HIL_PASSED)
    assert (tmp_path / "test_my_hand.py").exists()


def test_bring_up_on_the_virtual_hand(tmp_path, monkeypatch):
    """The one-line switch: the same notebook on the virtual hand over serial (real time);
    telemetry paces with the wall clock, so at least 90 % of the rows of the watch."""
    _run("bring_up", _BRING_UP.format(min_rows=0.9), tmp_path, monkeypatch, after=_HIL_PASSED,
         backend="virtual")


def test_open_hand_names_hands_as_the_pytest_plugin_does():
    from qddhand.notebook import open_hand, run_realtime

    with open_hand("sim", hold="locked", finger_attached=False) as hand:
        assert hand.kind == "internal" and hand.backend.options["hold"] == "locked"
        with pytest.raises(ValueError, match="seconds"):
            run_realtime(hand, -1.0)
        with pytest.raises(ValueError, match="chunk"):
            run_realtime(hand, 0.1, chunk=0.0)
        t0 = hand.t
        run_realtime(hand, 0.05)
        assert abs(hand.t - t0 - 0.05) < 1e-9  # hand time advanced by what was asked
    with pytest.raises(ValueError, match="--qddhand"):
        open_hand("/dev/ttyUSB0")  # one port: the plugin's message names both forms
    with pytest.raises(TypeError, match="target"):
        open_hand(None)
