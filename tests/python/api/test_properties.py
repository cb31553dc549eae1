"""Property-based tests (Hypothesis) of the command API on the internal simulated hand.

No sequence of valid commands -- joint and Cartesian impedance, paths, the trigger, idle,
parameters while idle, clearing faults, a starved watchdog -- drives a current beyond its
limit or a state to NaN; refused commands and invalid arguments raise and change nothing.

"Change nothing" is checked against a twin: a second hand with the same seed gets every
command the first one applied and nothing else; the simulation is deterministic, so after
each step both must show the very same state (bit for bit), refusals and bad input included.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import qddhand as qh  # noqa: E402
from qddhand import _core, paths  # noqa: E402
from qddhand.hand import SIDES  # noqa: E402

# Deterministic for CI: the same examples on every run, no example database, no deadline
# (the first example pays for imports).
CI = settings(derandomize=True, database=None, deadline=None, max_examples=60,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
              **({"phases": [Phase.explicit, Phase.generate], "report_multiple_bugs": False}
                 if os.environ.get("QDD_PROPERTIES_NO_SHRINK") else {}))

CFG = qh.HandConfig.thesis()
REACH = CFG.finger.l1 + CFG.finger.l2  # m: |x_d| beyond this is refused ('unreachable')
SAFE_PARAMS = {  # registers a user may change while idle, with ranges that keep the hand sane
    "control.safe_damping": (0.0, 0.1),
    "control.watchdog_timeout": (0.02, 1.0),
    "motor.max_current": (1.0, 10.0),
    "control.tau_star": (0.0, 0.05),
    "control.theta2_threshold": (0.0, 0.2),
}
MARGIN = _core.JOINT_LIMIT_MARGIN - 0.01  # rad, inside the firmware's float edge

FLOAT_COLUMNS = ("q", "q_dot", "theta", "theta_dot", "x", "x_dot", "i_q", "i_d", "iq_ref",
                 "u_q", "u_d", "tau_joint_desired", "tau_joint", "tau_motor", "temperature",
                 "force_command")  # finite always (force is NaN at a singular pose; setpoints
                                   # are NaN outside their mode: docs/state.md)
COMPARED = FLOAT_COLUMNS + ("force", "x_desired", "theta_desired", "mode", "faults",
                            "safe_state", "trajectory_running", "trigger_armed")


def current_tolerance(cfg: qh.HandConfig, max_current: float, q_dot: np.ndarray) -> np.ndarray:
    """How far a measured current (A) may pass the clamped reference, per row and motor.

    The clamp acts on the reference (|iq_ref| <= motor.max_current). The PI current loop has
    its zero on the winding's pole (ki/kp = R/L) and at the 5 kHz FOC rate tracks a reference
    step without overshoot; what it lets through is a voltage it has not yet integrated:
    a change of back-EMF kt * d(omega) (a finger stopped at its end stop) and the d-q
    cross-coupling p * omega * L * i. Before the integrator catches up (its time constant is
    (R + kp) / ki = 0.9 ms) the winding resistance and the proportional gain turn such a
    voltage error dV into a current error of at most dV / (R + kp). Speeds are taken over the
    rows within 5 ms (the velocity estimate is filtered with 2 ms). Sensing adds its noise
    (6 sigma on each of two phase readings), the calibration offset and one ADC step.
    """
    m, d, c = cfg.motor, cfg.driver, cfg.control
    kt = 60.0 / (2.0 * math.pi * m.kv)  # N m/A = V s/rad
    n = len(q_dot)
    lo = np.maximum(np.arange(n) - 5, 0)
    hi = np.minimum(np.arange(n) + 2, n)
    w_max = np.array([np.abs(q_dot[a:b]).max(axis=0) for a, b in zip(lo, hi)])
    dw = np.array([np.ptp(q_dot[a:b], axis=0) for a, b in zip(lo, hi)])
    dv = kt * dw + m.pole_pairs * w_max * m.phase_inductance * max_current
    adc_step = d.adc_range / d.current_sense_gain / 2 ** d.adc_bits
    sensing = 6.0 * d.current_noise * math.sqrt(2.0) + abs(d.current_offset) + adc_step
    return dv / (m.phase_resistance + c.current_kp) + sensing


def check_rows(rec: dict, hand: qh.Hand) -> None:
    """Every impedance tick of a recording: currents within limits, states finite. Each
    finger's limit is the one its firmware holds (set_param acts on one finger)."""
    cfg = hand.config
    kt = 60.0 / (2.0 * math.pi * cfg.motor.kv)
    v_limit = cfg.driver.bus_voltage / math.sqrt(3.0)  # SVPWM linear range
    for finger, side in zip(hand.fingers, SIDES):
        max_current = finger.get_param("motor.max_current")
        if len(rec.get(f"{side}.i_q", ())) == 0:
            continue
        col = {name: rec[f"{side}.{name}"] for name in FLOAT_COLUMNS}
        for name, v in col.items():
            assert np.isfinite(v).all(), f"{side}.{name} not finite"
        # The clamp itself, in float: exact up to rounding.
        assert np.abs(col["iq_ref"]).max() <= max_current * (1 + 1e-6), side
        assert np.abs(col["tau_motor"]).max() <= kt * max_current * (1 + 1e-5), side
        # The voltage vector stays on the SVPWM circle (U_d first, U_q what is left).
        assert np.hypot(col["u_q"], col["u_d"]).max() <= v_limit * (1 + 1e-5), side
        tol = current_tolerance(cfg, max_current, col["q_dot"])
        for name in ("i_q", "i_d"):
            excess = np.abs(col[name]) - (max_current + tol)
            k = np.unravel_index(np.argmax(excess), excess.shape)
            assert excess[k] <= 0, (f"{side}.{name} = {col[name][k]:.3f} A at row {k[0]}, limit "
                                    f"{max_current} A + {tol[k]:.3f} A")


def run_through(hand: qh.Hand, seconds: float) -> list:
    """Runs ``seconds`` of hand time through any faults: Hand.run stops within 50 ms of a newly
    latched fault with FingerFaultError, and goes on when called again. Returns the errors."""
    end = round(hand.t / hand.period) + round(seconds / hand.period)  # periods
    errors = []
    while round(hand.t / hand.period) < end:
        try:
            hand.run((end - round(hand.t / hand.period)) * hand.period)
        except qh.FingerFaultError as exc:
            errors.append(exc)
    return errors


def state_of(finger: qh.Finger) -> dict:
    s = finger.state
    return {name: np.asarray(getattr(s, name)) for name in COMPARED}


def assert_same(a: qh.Hand, b: qh.Hand, what: str) -> None:
    for fa, fb in zip(a.fingers, b.fingers):
        sa, sb = state_of(fa), state_of(fb)
        for name in COMPARED:
            np.testing.assert_array_equal(sa[name], sb[name], err_msg=f"{what}: {fa.side}.{name}")


# ---- strategies ----------------------------------------------------------------------------
unit = st.floats(0.0, 1.0)
side = st.integers(0, 1)


def pair(lo: float, hi: float):
    return st.tuples(st.floats(lo, hi), st.floats(lo, hi)).map(list)


@st.composite
def reachable(draw, inner: float = 0.0, outer: float = 0.98):
    """A fingertip target within reach (m), anywhere around the base."""
    r = REACH * draw(st.floats(inner, outer))
    a = draw(st.floats(-math.pi, math.pi))
    return [r * math.cos(a), r * math.sin(a)]


force_limit = st.one_of(st.none(), st.floats(0.0, 20.0), pair(0.0, 20.0))
cart_gains = st.fixed_dictionaries({"stiffness": st.one_of(st.floats(0, 3000), pair(0, 3000)),
                                    "damping": st.one_of(st.floats(0, 30), pair(0, 30)),
                                    "force_limit": force_limit})


@st.composite
def a_path(draw):
    """1-12 segments of qddhand.paths within reach (longer than the 8-slot ring streams)."""
    parts = []
    for _ in range(draw(st.integers(1, 12))):
        kind = draw(st.sampled_from(("hold", "line", "circle")))
        dur = draw(st.floats(0.002, 0.08))
        if kind == "hold":
            parts.append(paths.hold(draw(reachable(0.2, 0.9)), dur))
        elif kind == "line":
            parts.append(paths.line(draw(reachable(0.2, 0.9)), dur))
        else:
            c = draw(reachable(0.3, 0.6))
            r = draw(st.floats(0.002, 0.02))
            a0 = draw(st.floats(-math.pi, math.pi))
            parts.append(paths.circle(c, r, a0, a0 + draw(st.floats(-2 * math.pi, 2 * math.pi)), dur))
    return paths.concat(*parts)


command = st.one_of(
    st.tuples(st.just("joint"), side, st.fixed_dictionaries({
        # Valid targets: the joint limits, and up to kJointLimitMargin (0.15 rad) past them
        # (a push into a stop); farther is refused as joint_limit (backends/test_bad_input.py).
        "theta_d": st.tuples(st.floats(CFG.finger.theta1_min - MARGIN, CFG.finger.theta1_max + MARGIN),
                             st.floats(CFG.finger.theta2_min - MARGIN, CFG.finger.theta2_max + MARGIN)).map(list),
        "stiffness": st.one_of(st.floats(0, 50), pair(0, 50)),  # N m/rad: saturates the clamp
        "damping": st.one_of(st.floats(0, 0.5), pair(0, 0.5))})),
    st.tuples(st.just("cartesian"), side, st.tuples(reachable(), cart_gains)),
    st.tuples(st.just("unreachable"), side, st.tuples(reachable(1.02, 3.0), cart_gains)),
    st.tuples(st.just("follow"), side, st.tuples(a_path(), cart_gains, st.booleans())),
    st.tuples(st.just("idle"), side, st.none()),
    st.tuples(st.just("arm"), side, st.tuples(st.floats(1e-3, 0.02), reachable(), cart_gains)),
    st.tuples(st.just("disarm"), side, st.none()),
    st.tuples(st.just("param"), side, st.tuples(st.sampled_from(sorted(SAFE_PARAMS)), unit)),
    st.tuples(st.just("clear"), side, st.none()),
    st.tuples(st.just("heartbeat"), st.just(0), st.booleans()),
)
# The command, then run this long (s): at least one period, so that the state (the report of
# the latest impedance tick) shows the command before the next one is judged by it.
step = st.tuples(command, st.floats(0.001, 0.25))

MOTION = {"joint", "cartesian", "unreachable", "follow", "arm"}


def apply(hand: qh.Hand, name: str, s: int, args) -> None:
    f = hand.fingers[s]
    if name == "joint":
        f.joint_impedance(**args)
    elif name in ("cartesian", "unreachable"):
        x_d, g = args
        f.cartesian_impedance(x_d, **g)
    elif name == "follow":
        path, g, loop = args
        f.follow(path, loop=loop and len(path) <= 8, **g)
    elif name == "idle":
        f.idle()
    elif name == "arm":
        d, x_d, g = args
        f.arm_trigger(d, x_d, **g)
    elif name == "disarm":
        f.disarm_trigger()
    elif name == "param":
        reg, u = args
        lo, hi = SAFE_PARAMS[reg]
        f.set_param(reg, lo + (hi - lo) * u)
    elif name == "clear":
        f.clear_faults()
    elif name == "heartbeat":
        hand.set_heartbeat(args)


@settings(CI, max_examples=int(os.environ.get("QDD_PROPERTIES_EXAMPLES", "150")))
@given(steps=st.lists(step, min_size=1, max_size=8))
def test_no_valid_command_sequence_drives_a_current_beyond_its_limit(steps) -> None:
    with qh.Hand.simulated(seed=3) as hand, qh.Hand.simulated(seed=3) as twin:
        for (name, s, args), seconds in steps:
            before = state_of(hand.fingers[s])
            idle_before = int(before["mode"]) == 0 and not before["trajectory_running"]
            faulted = int(before["faults"]) != 0
            try:
                apply(hand, name, s, args)
            except qh.CommandRefusedError as exc:
                # Refused only for a reason the API documents, and it changed nothing.
                msg = str(exc)
                if name in MOTION and faulted:  # a latched fault is checked first
                    assert "fault" in msg, msg
                elif name == "unreachable":
                    assert "unreachable" in msg, msg
                elif name in MOTION:
                    raise
                elif name == "param":
                    assert not idle_before and "wrong_mode" in msg, msg
                else:
                    raise
            else:
                assert name != "unreachable", "a target beyond l1 + l2 was accepted"
                assert not (faulted and name in MOTION), f"{name} accepted with faults latched"
                if name == "param":
                    assert idle_before
                apply(twin, name, s, args)
            assert_same(hand, twin, f"after {name}")
            with hand.record() as rec:
                errors = run_through(hand, seconds)
            twin_errors = run_through(twin, seconds)
            assert [(e.finger, e.faults, e.t) for e in errors] == \
                [(e.finger, e.faults, e.t) for e in twin_errors]
            check_rows(rec.data, hand)
            assert_same(hand, twin, f"{seconds:.3f} s after {name}")


@CI
@given(steps=st.lists(st.tuples(st.sampled_from(("joint", "cartesian", "follow")), st.floats(0, 1)),
                      min_size=1, max_size=4))
def test_a_starved_watchdog_trips_and_then_refuses_motion(steps) -> None:
    """Without heartbeat an active finger trips 'watchdog' within watchdog_timeout plus one
    period, goes to the safe state, and refuses every motion command until clear_faults."""
    with qh.Hand.simulated(seed=5) as hand:
        f = hand.left
        timeout = hand.config.control.watchdog_timeout
        hand.set_heartbeat(False)
        for name, u in steps:
            f.clear_faults()
            if name == "joint":
                f.joint_impedance([1.2, 0.5 + u], stiffness=2.0, damping=0.05)
            elif name == "cartesian":
                f.cartesian_impedance([0.02 * u, 0.07], stiffness=500, damping=5)
            else:
                f.follow(paths.line([0.0, 0.06 + 0.02 * u], 5.0), stiffness=500, damping=5)
            t0 = hand.t
            with hand.record() as rec:
                errors = run_through(hand, timeout + 0.01)
            # Hand.run names the trip once, within its 50 ms chunk.
            assert [(e.finger, e.faults) for e in errors] == [("left", ["watchdog"])]
            assert timeout - hand.period < errors[0].t - t0 <= timeout + 0.05 + hand.period
            t = rec.data["t"] - rec.data["t"][0]
            tripped = rec.data["left.faults"].astype(int) & 0x10 != 0
            assert tripped.any()
            # The command fed the watchdog at t = 0; it trips at the first tick past the timeout.
            assert t[np.argmax(tripped)] <= timeout + 2 * hand.period
            assert t[np.argmax(tripped)] > timeout - hand.period
            assert f.state.safe_state and int(f.state.mode) == 1
            assert "watchdog" in f.faults
            assert np.isfinite(f.state.theta_desired).all()  # holds where it tripped
            for refused in (lambda: f.joint_impedance([1, 1], 1, 0.1),
                            lambda: f.cartesian_impedance([0, 0.07], 100, 1),
                            lambda: f.arm_trigger(0.01, [0, 0.07], 100, 1),
                            lambda: f.follow(paths.hold([0, 0.07], 0.1), 100, 1)):
                with pytest.raises(qh.CommandRefusedError, match="fault"):
                    refused()
            assert f.state.safe_state


# ---- invalid input ----------------------------------------------------------------------
bad_number = st.sampled_from([math.nan, math.inf, -math.inf, 1e39, True, False, "1.0", None,
                              [1.0, 2.0, 3.0], [[1.0, 2.0]], [math.nan, 1.0], (1.0, "a"),
                              np.array([1.0, math.inf]), np.zeros((2, 2)), b"ab"])
negative = st.one_of(st.floats(-1e6, -1e-9), st.tuples(st.floats(0, 1), st.floats(-10, -1e-9)).map(list))
GOOD = {"joint_impedance": {"theta_d": [1.0, 0.8], "stiffness": 1.0, "damping": 0.1},
        "cartesian_impedance": {"x_d": [0.0, 0.07], "stiffness": 300.0, "damping": 3.0,
                                "force_limit": 5.0},
        "arm_trigger": {"displacement": 0.01, "x_d": [0.0, 0.07], "stiffness": 300.0,
                        "damping": 3.0, "force_limit": 5.0},
        "follow": {"path": paths.line([0.0, 0.07], 0.1), "stiffness": 300.0, "damping": 3.0}}
GAINS = ("stiffness", "damping", "force_limit")


@st.composite
def bad_call(draw):
    """A command with exactly one invalid argument."""
    method = draw(st.sampled_from(sorted(GOOD)))
    kwargs = dict(GOOD[method])
    arg = draw(st.sampled_from(sorted(kwargs)))
    if arg == "path":
        value = draw(st.sampled_from([np.zeros((3, 5)), np.full((1, 7), math.nan),
                                      np.array([[7.0, 0.1, 0, 0.07, 0, 0, 0]]),
                                      np.array([[1.0, -0.1, 0, 0.07, 0, 0, 0]]),
                                      np.array([[2.0, 0.1, 0, 0.07, 0.0, 0, 1]]), "line", None]))
    elif arg == "displacement":
        value = draw(st.sampled_from([math.nan, math.inf, 0.0, -0.01, None, [0.1, 0.2]]))
    elif arg in GAINS and draw(st.booleans()):
        value = draw(negative)
    else:
        value = draw(bad_number)
    if arg == "force_limit" and (value is None or value is math.inf or
                                 (isinstance(value, np.ndarray) and value.shape == (2,))):
        value = -1.0  # None and +inf mean "no limit": valid
    if arg == "x_d" and value is None:
        value = math.nan
    kwargs[arg] = value
    return method, arg, kwargs


@CI
@given(calls=st.lists(bad_call(), min_size=1, max_size=6), seconds=st.floats(0.0, 0.05))
def test_invalid_input_raises_before_anything_is_applied(calls, seconds) -> None:
    with qh.Hand.simulated(seed=7) as hand, qh.Hand.simulated(seed=7) as twin:
        for h in (hand, twin):
            h.left.cartesian_impedance([0.0, 0.07], stiffness=200, damping=2)
            h.run(0.02)
        for method, arg, kwargs in calls:
            with pytest.raises((ValueError, TypeError)) as info:
                getattr(hand.left, method)(**kwargs)
            # Caught by the API's checks, not by the firmware (that would be a refusal).
            assert not isinstance(info.value, qh.CommandRefusedError), (method, arg, info.value)
            hand.run(seconds)
            twin.run(seconds)
            assert_same(hand, twin, f"{method}({arg}={kwargs[arg]!r})")


@CI
@given(value=bad_number, which=st.sampled_from(("run", "set_param", "get_param")))
def test_invalid_run_and_parameter_arguments_raise(value, which) -> None:
    with qh.Hand.simulated(seed=9) as hand, qh.Hand.simulated(seed=9) as twin:
        if which == "run":
            with pytest.raises((ValueError, TypeError)):
                hand.run(value)
            with pytest.raises(ValueError):
                hand.run(-0.1)
        elif which == "set_param":
            if not (isinstance(value, float) and not math.isfinite(value)):
                value = math.nan
            with pytest.raises(ValueError):
                hand.left.set_param("control.safe_damping", value)
            for name in ("control.nope", 3, None):
                with pytest.raises((ValueError, TypeError)):
                    hand.left.set_param(name, 0.01)
        else:
            with pytest.raises((ValueError, TypeError)):
                hand.left.get_param(value if not isinstance(value, str) else "x." + value)
        hand.run(0.01)
        twin.run(0.01)
        assert_same(hand, twin, which)
        assert hand.left.get_param("control.safe_damping") == twin.left.get_param("control.safe_damping")


# Found by these properties before the API checked types (float() took True and "0.01").
@pytest.mark.parametrize("call", ["arm_trigger_bool", "arm_trigger_str", "set_param_bool",
                                  "set_param_str", "run_bool", "run_str"])
def test_bools_and_strings_are_refused_as_numbers(call) -> None:
    with qh.Hand.simulated() as hand:
        f = hand.left
        with pytest.raises(TypeError):
            if call == "arm_trigger_bool":
                f.arm_trigger(True, [0.0, 0.07], 100, 1)
            elif call == "arm_trigger_str":
                f.arm_trigger("0.01", [0.0, 0.07], 100, 1)
            elif call == "set_param_bool":
                f.set_param("control.safe_damping", True)
            elif call == "set_param_str":
                f.set_param("control.safe_damping", "0.05")
            elif call == "run_bool":
                hand.run(True)
            else:
                hand.run("0.01")
