"""Excitation runs for system identification (docs/identification.md), on any backend through
the public :class:`qddhand.Hand` API, each returning a :class:`qddhand.hand.Recording`.

The runs are meant for a motor bench: the finger detached (``Hand.simulated(finger_attached=
False)``, or the belts off on a real hand), so that each rotor obeys ``J q_dd = kt i_q -
friction - cogging`` alone. The firmware's joint limits still apply to the joint angles the
motors stand for (``theta = G q``), so every run keeps the motors within
:data:`MOTOR_TRAVEL` of where they start and stays inside the joint range from the homing pose.

Each recording's ``metadata["ident"]`` says which run it is, the side, and whether the finger
was attached where the backend knows; :func:`qddhand.identify` reads it
(docs/identification.md, "Runs").
"""

from __future__ import annotations

from typing import Any, Dict, List

import numpy as np

from ...api import core
from ...api.hand import Hand
from ...recording import Recording

__all__ = ["MOTOR_TRAVEL", "motor_stiffness", "chirp", "sweep", "breakaway", "current_steps",
           "bench_runs"]

#: Largest excursion (rad) of a motor from its start angle in any run: 3 rad of both motors
#: moves each joint by at most 3 / n1 = 1.17 rad, inside the joint range from the homing pose
#: (docs/hand.md section 3: theta1 in (0, 3), theta2 in (-pi/2, 3 pi/4); home (pi/2, pi/4)).
MOTOR_TRAVEL = 3.0

_SETPOINT_EVERY = 2  # impedance periods per setpoint update (500 Hz at the default 1 kHz)


def motor_stiffness(hand: Hand, k_motor: float, b_motor: float) -> tuple:
    """Joint gains (N m/rad, N m s/rad) that act as ``k_motor``, ``b_motor`` on each motor
    separately: G^T diag(k1, k2) G is diagonal when k2 = n2^2 k1 (docs/hand.md section 3), and
    then equals k1 / (2 n1^2) on each motor."""
    n1, n2 = hand.config.transmission.n1, hand.config.transmission.n2
    k1, b1 = 2.0 * n1 ** 2 * k_motor, 2.0 * n1 ** 2 * b_motor
    return np.array([k1, n2 ** 2 * k1]), np.array([b1, n2 ** 2 * b1])


def _check_side(side: Any) -> int:
    if side in (0, "left"):
        return 0
    if side in (1, "right"):
        return 1
    raise ValueError(f"side: expected 'left' or 'right', got {side!r}")


def _positive(value: Any, name: str, upper: float = np.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    if not (np.isfinite(v) and 0.0 < v <= upper):
        raise ValueError(f"{name}: expected 0 < {name} <= {upper}, got {value!r}")
    return v


def _track(hand: Hand, side: int, q_d: np.ndarray, k_motor: float, b_motor: float,
           run: Dict[str, Any]) -> Recording:
    """Plays motor-angle targets ``q_d`` ((N, 2), rad, one per impedance period) under joint
    impedance that acts motor by motor, recording every period; returns to idle after."""
    finger = hand.fingers[side]
    tr = core.Transmission(hand.config.transmission.n1, hand.config.transmission.n2)
    k, b = motor_stiffness(hand, k_motor, b_motor)
    theta_d = tr.joint_angles(q_d)
    with hand.record() as rec:
        for i in range(0, len(q_d), _SETPOINT_EVERY):
            finger.joint_impedance(theta_d[i], k, b)
            for _ in range(min(_SETPOINT_EVERY, len(q_d) - i)):
                hand.step()
    finger.idle()
    rec.metadata["ident"] = dict(run, side=finger.side, k_motor=k_motor, b_motor=b_motor,
                                 finger_attached=_attached(hand))
    return rec


def _attached(hand: Hand) -> Any:
    """Whether the finger is on, where the backend knows (the simulated hand's option, the
    MuJoCo world); None elsewhere: :func:`qddhand.identify` then takes an excitation run as a
    bench run."""
    if hand.kind == "mujoco":
        return True  # the MuJoCo world always has the fingers on
    options = getattr(hand.backend, "options", None)
    if isinstance(options, dict) and "finger_attached" in options:
        return bool(options["finger_attached"])
    return None


def _start(hand: Hand, side: int) -> np.ndarray:
    hand.step()
    return np.asarray(hand.fingers[side].state.q, dtype=float)


def chirp(hand: Hand, side: Any = "left", *, seconds: float = 8.0, f0: float = 0.5,
          f1: float = 12.0, amplitude: float = MOTOR_TRAVEL, max_acceleration: float = 2000.0,
          k_motor: float = 1.0, b_motor: float = 0.006) -> Recording:
    """A logarithmic chirp of both motors' angle targets from ``f0`` to ``f1`` Hz (motor 2 a
    quarter period behind motor 1, so the two are not the same signal), amplitude ``amplitude``
    rad but at most ``max_acceleration / (2 pi f)^2`` so that the current stays moderate.

    It excites the inertia (fast part), viscous friction and back-EMF (speed), R (current).
    """
    s = _check_side(side)
    seconds = _positive(seconds, "seconds", 600.0)
    f0, f1 = _positive(f0, "f0", 100.0), _positive(f1, "f1", 100.0)
    amplitude = _positive(amplitude, "amplitude", MOTOR_TRAVEL)
    q0 = _start(hand, s)
    t = np.arange(int(round(seconds / hand.period))) * hand.period
    rate = np.log(f1 / f0) / seconds
    f = f0 * np.exp(rate * t)
    phase = 2 * np.pi * f0 * (np.exp(rate * t) - 1.0) / rate
    amp = np.minimum(amplitude, max_acceleration / (2 * np.pi * f) ** 2)
    ramp = np.clip(t / 0.5, 0.0, 1.0)  # starts from rest without a jump
    q_d = q0 + (ramp * amp)[:, None] * np.c_[np.sin(phase), -np.cos(phase)]
    return _track(hand, s, q_d, k_motor, b_motor, {"run": "chirp"})


def sweep(hand: Hand, side: Any = "left", *, speeds: tuple = (0.5, 1.0, 2.0, 4.0, 10.0),
          travel: float = 2.5, k_motor: float = 1.0, b_motor: float = 0.006) -> Recording:
    """Slow and faster constant-speed sweeps: each motor's target goes back and forth over
    ``travel`` rad at each of ``speeds`` (rad/s), motor 2 in the opposite direction to motor 1.

    They resolve cogging (its ripple, cogging_periods x speed / 2 pi, stays well below the
    500 Hz Nyquist limit of a 1 kHz recording) and Coulomb friction.
    """
    s = _check_side(side)
    travel = _positive(travel, "travel", MOTOR_TRAVEL)
    for v in speeds:
        _positive(v, "speeds", 200.0)
    q0 = _start(hand, s)
    legs: List[np.ndarray] = []
    pos = 0.0
    for v in speeds:
        n = int(round(travel / v / hand.period))
        for target in (travel / 2, -travel / 2, 0.0):
            n_leg = max(2, int(round(abs(target - pos) / v / hand.period)))
            legs.append(np.linspace(pos, target, n_leg))
            pos = target
        legs.append(np.full(max(1, n // 10), pos))
    x = np.concatenate(legs)
    q_d = q0 + np.c_[x, -x]
    return _track(hand, s, q_d, k_motor, b_motor, {"run": "sweep"})


def breakaway(hand: Hand, side: Any = "left", *, trials: int = 8, current_rate: float = 2.0,
              max_current: float = 0.5) -> Recording:
    """Breakaway trials in the motor current mode, both motors at once: each trial holds the
    rotors stiffly at a new start angle (spread over one cogging period, so that the cogging
    torque at rest differs from trial to trial), releases them (zero current) to settle in a
    detent, then ramps each motor's i_q at ``current_rate`` A/s, alternating direction, until
    the encoder sees that rotor slip (eight counts; its current then drops to zero) or
    ``max_current`` A. The ramps' rows are listed in ``metadata["ident"]["ramps"]`` ([first
    row, slip row of motor 1, of motor 2], -1 for none) for the fit
    (docs/identification.md, "Breakaway")."""
    s = _check_side(side)
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or trials < 1:
        raise ValueError(f"trials: expected an integer >= 1, got {trials!r}")
    current_rate = _positive(current_rate, "current_rate", 100.0)
    max_current = _positive(max_current, "max_current", hand.config.motor.max_current)
    finger = hand.fingers[s]
    tr = core.Transmission(hand.config.transmission.n1, hand.config.transmission.n2)
    count = 2 * np.pi / hand.config.encoder.counts_per_rev
    cog_period = 2 * np.pi / hand.config.motor.cogging_periods
    k_hold, b_hold = motor_stiffness(hand, 1.0, 0.006)
    dt = hand.period
    q0 = _start(hand, s)
    ramps: List[list] = []
    row = 0

    def steps(periods: int) -> None:
        nonlocal row
        for _ in range(periods):
            hand.step()
        row += periods

    with hand.record() as rec:
        for j in range(trials):
            start = q0 + cog_period * (j + 0.5) / trials * np.array([1.0, -1.0])
            finger.joint_impedance(tr.joint_angles(start), k_hold, b_hold)
            steps(150)
            finger.motor_currents([0.0, 0.0])
            steps(100)  # released: the rotors settle where cogging lets them
            rest = np.asarray(finger.state.q, dtype=float)
            sign = (1.0 if j % 2 == 0 else -1.0) * np.array([1.0, -1.0])
            first, slip = row, [-1, -1]
            for n in range(int(round(max_current / current_rate / dt))):
                i_q = np.where(np.array(slip) < 0, sign * (n + 1) * dt * current_rate, 0.0)
                finger.motor_currents(i_q)
                steps(1)
                q_now = np.asarray(finger.state.q, dtype=float)
                for m in range(2):
                    if slip[m] < 0 and abs(q_now[m] - rest[m]) > 8 * count:
                        slip[m] = row - 1
                if min(slip) >= 0:
                    break
            ramps.append([first, slip[0], slip[1]])
            finger.motor_currents([0.0, 0.0])
            steps(50)
    finger.idle()
    rec.metadata["ident"] = {"run": "breakaway", "finger_attached": _attached(hand),
                             "side": finger.side,
                             "ramps": ramps, "current_rate": current_rate}
    return rec


def current_steps(hand: Hand, side: Any = "left", *, levels: tuple = (0.5, 1.0, 2.0, 3.0),
                  cycles: int = 3, travel: float = 2.5) -> Recording:
    """Current steps in the motor current mode: each motor's i_q switches between +level and
    -level (each of ``levels`` A in turn, ``cycles`` back-and-forth swings each) so that the
    rotor swings between -travel and +travel rad about its start: the step to the braking
    sign comes when the rotor, decelerating at 60 % of the description's kt level / J,
    would stop at the end of its travel. Fast and large: J (acceleration), back-EMF and
    viscous friction (speed), R (current). A rotor beyond :data:`MOTOR_TRAVEL` ends the run
    at zero current."""
    s = _check_side(side)
    travel = _positive(travel, "travel", MOTOR_TRAVEL - 0.5)
    for lv in levels:
        _positive(lv, "levels", hand.config.motor.max_current)
    if isinstance(cycles, bool) or not isinstance(cycles, (int, np.integer)) or cycles < 1:
        raise ValueError(f"cycles: expected an integer >= 1, got {cycles!r}")
    finger = hand.fingers[s]
    cfg = hand.config
    k_hold, b_hold = motor_stiffness(hand, 1.0, 0.006)
    q0 = _start(hand, s)
    with hand.record() as rec:
        for level in levels:
            # braking assumed at 60 % of the description's kt level / J, so that a rotor whose
            # true kt / J is up to 40 % below the description's still stops inside its travel
            decel = 0.6 * cfg.torque_constant * level / cfg.motor.rotor_inertia  # rad/s^2
            drive = np.array([level, -level])  # motor 2 swings the other way
            swings = np.zeros(2)
            i_q = drive.copy()
            while swings.min() < 2 * cycles:
                finger.motor_currents(i_q)
                hand.step()
                st = finger.state
                x = np.asarray(st.q, dtype=float) - q0
                v = np.asarray(st.q_dot, dtype=float)
                if np.abs(x).max() > MOTOR_TRAVEL:
                    finger.motor_currents([0.0, 0.0])
                    hand.run(0.2)
                    raise RuntimeError(f"current_steps: a motor of the {finger.side} finger "
                                       f"went {np.abs(x).max():.2f} rad from its start "
                                       f"(limit {MOTOR_TRAVEL} rad); currents zeroed")
                stop = x + v * np.abs(v) / (2 * decel)  # where braking would stop the rotor
                for m in range(2):
                    if i_q[m] > 0 and stop[m] >= travel or i_q[m] < 0 and stop[m] <= -travel:
                        i_q[m] = -i_q[m]
                        swings[m] += 1
            # Brake at the same level to rest (a coasting rotor would run on for metres of
            # travel against its small friction), then hold where it stopped.
            for _ in range(int(1.0 / hand.period)):
                v = np.asarray(finger.state.q_dot, dtype=float)
                if np.abs(v).max() < 2.0:
                    break
                finger.motor_currents(np.where(np.abs(v) < 2.0, 0.0, -np.sign(v) * level))
                hand.step()
            finger.joint_impedance(finger.state.theta, k_hold, b_hold)
            hand.run(0.2)
    finger.idle()
    rec.metadata["ident"] = {"run": "current_steps", "finger_attached": _attached(hand),
                             "side": finger.side, "levels": list(levels)}
    return rec


def bench_runs(hand: Hand, side: Any = "left", *, quick: bool = False) -> List[Recording]:
    """The standard set of motor-bench runs (finger detached): a chirp, the sweeps and the
    breakaway trials; ``quick`` shortens them (tests)."""
    out = [chirp(hand, side, seconds=4.0 if quick else 10.0),
           sweep(hand, side, speeds=(0.5, 2.0, 8.0) if quick else (0.5, 1.0, 2.0, 4.0, 10.0)),
           current_steps(hand, side, cycles=2 if quick else 8),
           breakaway(hand, side, trials=8 if quick else 40)]
    return out
