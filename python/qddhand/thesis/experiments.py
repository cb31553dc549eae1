"""The single-finger thesis results R1-R6 and the workspace R16 (docs/hand.md section 6), measured on
the internal simulated hand (:mod:`qddhand.sim`): the plant in C++ under the firmware
application itself; paths are the firmware's trajectory ring playing :mod:`qddhand.paths`
segments (R4: one circle segment, R5: four lines). Each ``run(plot=None, quick=False, seed=0)``
runs its experiment, measures its metrics from the recorded signals and judges them against
their criteria (docs/hand.md); ``quick``
shortens the runs where the criteria still hold (tests use it).

    qddhand reproduce R3 --json --plot r3.png
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from ..api import core
from ..api import paths
from ..library import plot as draw  # figures (docs/plots.md); `plot` is the argument naming the file
from ..api.config import HandConfig
from .results import Result, register
from ..backends.sim import SimBackend

__all__ = ["r1_torque_constant", "r2_id_control", "r3_stiffness", "r4_circle",
           "r5_rectangle", "r6_special_case", "r16_workspace", "circle_path",
           "rectangle_path", "circle_segments", "rectangle_segments"]

_INF2 = np.array([np.inf, np.inf])


def _pair(v: float) -> np.ndarray:
    return np.array([float(v), float(v)])


def _mean_state(be: SimBackend, periods: int, keys: List[str]) -> Dict[str, np.ndarray]:
    """Runs ``periods`` and returns the mean of recorded left-finger signals."""
    be.start_recording(periods)
    be.step(periods)
    d = be.stop_recording()
    return {k: d["left." + k].mean(axis=0) for k in keys}


# --------------------------------------------------------------------------------------------
@register("R1")
def r1_torque_constant(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """R1: motor torque vs measured current on a dynamometer (rotors locked, finger detached).

    The controller's joint impedance is set so that both motors are asked for the same i_q; the
    dynamometer reads the shaft torque, the controller's FOC reports the measured i_q. The slope
    of a least-squares line through (i_q, torque) must equal kt = 60/(2 pi KV) within 2 %.
    """
    cfg = HandConfig.thesis()
    be = SimBackend(cfg, seed, finger_attached=False, hold="locked")
    kt = be.sim.torque_constant
    tr = core.Transmission(cfg.transmission.n1, cfg.transmission.n2)
    levels = np.linspace(-6.0, 6.0, 7 if quick else 13)  # A, inside motor.max_current = 8 A
    be.step(1)  # the controller has measured theta once
    theta = be.state(0).theta
    k_joint = 1.0  # N m/rad: theta_d offset (rad) = joint torque (N m)
    currents, torques = [], []
    for i_ref in levels:
        tau_joint = tr.joint_torques(np.array([kt * i_ref, kt * i_ref]))
        be.port(0).set_joint_impedance(theta + tau_joint / k_joint, _pair(k_joint), _pair(0.0))
        be.step(50)  # current loop settles in a few ms
        m = _mean_state(be, 100 if quick else 200, ["i_q", "shaft_torque", "i_q_true"])
        currents.append(m["i_q"])
        torques.append(m["shaft_torque"])
    currents, torques = np.array(currents), np.array(torques)
    slopes = [float(np.polyfit(currents[:, k], torques[:, k], 1)[0]) for k in range(2)]
    rel = [abs(s / kt - 1.0) for s in slopes]
    resid = max(float(np.max(np.abs(torques[:, k] - np.polyval(np.polyfit(currents[:, k], torques[:, k], 1), currents[:, k])))) for k in range(2))
    passed = max(rel) <= 0.02
    if plot:
        fig, ax = draw.figure()
        for k in range(2):
            ax[0, 0].plot(currents[:, k], torques[:, k] * 1e3, "o", label=f"motor {k + 1}: slope {slopes[k] * 1e3:.2f} mN m/A")
        xs = np.array([levels[0], levels[-1]])
        ax[0, 0].plot(xs, kt * xs * 1e3, "k--", label=f"kt = {kt * 1e3:.2f} mN m/A")
        ax[0, 0].set_xlabel("measured i_q (A)")
        ax[0, 0].set_ylabel("shaft torque (mN m)")
        ax[0, 0].grid(True, alpha=0.3)
        ax[0, 0].legend(fontsize=8)
        ax[0, 0].set_title("R1: torque vs current (rotor locked)")
        draw.save(fig, plot)
    return Result("R1", passed, {"kt": kt, "slope_motor1": slopes[0], "slope_motor2": slopes[1],
                                 "slope_error_max": max(rel), "max_residual_nm": resid,
                                 "levels": len(levels)},
                  criteria="fitted slope of shaft torque vs measured i_q within 2 % of kt", plot=plot)


# --------------------------------------------------------------------------------------------
def _r2_run(id_control: bool, quick: bool, seed: int) -> Dict[str, np.ndarray]:
    cfg = HandConfig.thesis()
    be = SimBackend(cfg, seed, finger_attached=False, id_control=id_control)
    be.step(1)  # the controller has measured theta once
    theta = be.state(0).theta
    be.port(0).set_joint_impedance(theta, _pair(0.3), _pair(0.004))
    be.step(100)
    be.start_recording(4000)
    pulses = 2 if quick else 4
    for p in range(pulses):
        # Disturb the motor by hand (a torque on rotor 1), hold, release: i_q spikes as the
        # impedance pulls it back, and the rotor turns fast enough for i_d to show.
        sign = 1.0 if p % 2 == 0 else -1.0
        be.set_external_motor_torque(0, [sign * 0.06, 0.0])
        be.step(150)
        be.set_external_motor_torque(0, [0.0, 0.0])
        be.step(250)
    return be.stop_recording()


@register("R2")
def r2_id_control(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """R2: i_d with its PI on vs U_d = 0, a single motor (finger detached) under joint
    impedance, disturbed by hand and released. The RMS of the measured i_d must be clearly
    lower with the PI (criterion: at most half of the U_d = 0 RMS)."""
    on = _r2_run(True, quick, seed)
    off = _r2_run(False, quick, seed)
    rms = lambda d, k: float(np.sqrt(np.mean(d[k][:, 0] ** 2)))
    rms_on, rms_off = rms(on, "left.i_d"), rms(off, "left.i_d")
    iq_peak = float(np.max(np.abs(on["left.i_q"][:, 0])))
    passed = rms_on <= 0.5 * rms_off and iq_peak > 5 * rms_on
    if plot:
        fig, ax = draw.figure(ncols=2, size=(5.5, 4.0))
        for j, (d, title) in enumerate(((on, "(a) with the i_d PI"), (off, "(b) U_d = 0"))):
            t = d["t"] - d["t"][0]
            draw.line_plot(ax[0, j], t, [("i_q", d["left.i_q"][:, 0]), ("i_d", d["left.i_d"][:, 0])],
                            "t (s)", "current (A)", "R2 " + title)
        draw.save(fig, plot)
    return Result("R2", passed, {"id_rms_with_pi": rms_on, "id_rms_without_pi": rms_off,
                                 "ratio": rms_off / max(rms_on, 1e-12), "iq_peak": iq_peak},
                  criteria="measured i_d RMS with the PI <= half of that with U_d = 0", plot=plot)


# --------------------------------------------------------------------------------------------
#: The stiffnesses R3 runs (N/m): the thesis's 1 N/cm and the range of docs/hand.md section 6
#: (50 to 2000 N/m) around it.
R3_STIFFNESSES = (50.0, 100.0, 200.0, 500.0, 1000.0, 1500.0, 2000.0)


def _r3_press(stiffness: float, quick: bool, seed: int, calibrated: bool = False) -> Dict[str, Any]:
    """One scale run at ky = ``stiffness``: x_d stepped into the scale, the scale's mean force
    against the finger's own displacement y - y_d at each step, and their fitted line.
    ``calibrated``: the hand first runs its own calibration (current-sense offsets, alignment
    and each motor's cogging profile, docs/calibration.md), so the firmware feeds the cogging
    ripple forward."""
    cfg = HandConfig.thesis()
    # A digital scale is a load cell: far stiffer than the default table contact (assumption:
    # 2e5 N/m, i.e. 0.04 mm at 8.2 N), so the finger barely moves while the force rises; its
    # pan is as stiff in shear (the tip sticks to it with a 2 um deflection per newton).
    cfg.contact.stiffness = 2.0e5
    cfg.contact.tangential_stiffness = 2.0e5
    cfg.contact.damping = 100.0
    y_s = 0.07  # scale surface (m, finger frame)
    be = SimBackend(cfg, seed)
    if calibrated:  # before the scale is put under the finger: the alignment turns the rotors
        from ..api.hand import Hand

        Hand(be).calibrate(("sense_offset", "align", "cogging"))
    be.set_surface("left", (0.0, y_s), (0.0, 1.0))
    fk = core.Finger2R.from_config(cfg)
    be.place(0, fk.inverse([0.0, y_s + 0.004]))
    k = np.array([stiffness, stiffness])
    b = np.array([2.0, 2.0])
    f_max = 8.2  # N, the thesis's largest tested tip force
    # From 1 N to 1 N past 8.2 N, or as far as x_d stays within reach (2 % inside l1 + l2: at
    # ky = 50 N/m, 8.2 N needs x_d 16.4 cm beyond the scale, at the edge of the workspace).
    reach = 0.98 * (cfg.finger.l1 + cfg.finger.l2) + y_s
    # Nine steps in both variants (quick only settles and averages for less): with five, the
    # fit of the calibrated hand leans on its first step and reads 2-3 % high.
    steps = np.linspace(1.0 / stiffness, min((f_max + 1.0) / stiffness, reach), 9)
    disp, force, y_meas = [], [], []
    for d in steps:
        x_d = np.array([0.0, y_s - d])
        be.port(0).set_cartesian_impedance(x_d, k, b, _INF2)
        be.step(300 if quick else 500)
        m = _mean_state(be, 200 if quick else 400, ["x", "contact_force", "x_desired"])
        disp.append(m["x"][1] - m["x_desired"][1])
        force.append(m["contact_force"][1])
        y_meas.append(m["x"][1])
    disp, force = np.array(disp), np.array(force)
    slope, intercept = np.polyfit(disp, force, 1)
    return {"disp": disp, "force": force, "slope": float(slope), "intercept": float(intercept),
            "error": float(abs(slope / stiffness - 1.0)), "force_max": float(force.max()),
            "travel": float(max(y_meas) - min(y_meas))}


# long: one thesis experiment: its run, its metrics and its criteria together
@register("R3")
def r3_stiffness(plot: Optional[str] = None, quick: bool = False, seed: int = 0,
                 stiffness: float = 100.0,
                 sweep: Optional[Tuple[float, ...]] = R3_STIFFNESSES) -> Result:
    """R3: the fingertip presses a scale (a fixed compliant surface below it, toward the palm,
    normal +Y) with Cartesian impedance ky; x_d is moved into the surface step by step. The
    slope of the scale's force vs the displacement the finger sees (y - y_d from its encoders)
    must be within 3 % of ky, at the thesis's ky = ``stiffness`` (1 N/cm) with the force
    reaching 8.2 N, and at every ky of ``sweep`` (50 to 2000 N/m; None: the one ky alone).

    The scale lies toward the palm because 8.2 N at 1 N/cm needs x_d 8.2 cm beyond the
    surface: pressing away from the palm would put x_d beyond the finger's reach l1 + l2,
    which the firmware refuses (kUnreachable); toward the palm it stays within reach.
    The fingertip sticks to the scale (stick-slip friction, docs/hand.md section 5): with the
    side load far below mu F_n it does not slide along it through the motors' cogging."""
    main = _r3_press(stiffness, quick, seed)
    kys = [float(stiffness)] + [float(v) for v in (sweep or ()) if float(v) != float(stiffness)]
    runs = {kys[0]: main}
    for ky in kys[1:]:
        runs[ky] = _r3_press(ky, quick, seed)
    kys = sorted(runs)
    errors = [runs[ky]["error"] for ky in kys]
    # The same sweep on the hand after its own calibration (cogging fed forward): the cogging
    # ripple's stiffness at the detents the rotors rest in, which shares the load with the scale
    # and moves the uncalibrated slopes by up to -3.4 % (seeds 0-5), is compensated.
    cal = {ky: _r3_press(ky, quick, seed, calibrated=True) for ky in kys}
    cal_errors = [cal[ky]["error"] for ky in kys]
    passed = bool(main["error"] <= 0.03 and main["force_max"] >= 8.2 and max(cal_errors) <= 0.03)
    if plot:
        fig, ax = draw.figure(ncols=2, size=(5.5, 4.0))
        disp, force = main["disp"], main["force"]
        ax[0, 0].plot(disp * draw.MM, force, "o", label="scale reading")
        xs = np.linspace(0, disp.max(), 2)
        ax[0, 0].plot(xs * draw.MM, main["slope"] * xs + main["intercept"], "-",
                      label=f"fit: {main['slope']:.1f} N/m")
        ax[0, 0].plot(xs * draw.MM, stiffness * xs, "k--", label=f"commanded ky = {stiffness:.0f} N/m")
        ax[0, 0].set_xlabel("displacement y - y_d, finger frame (mm)")
        ax[0, 0].set_ylabel("scale force (N)")
        ax[0, 0].grid(True, alpha=0.3)
        ax[0, 0].legend(fontsize=8)
        ax[0, 0].set_title("R3: fingertip force vs displacement")
        ax[0, 1].semilogx(kys, [100 * (runs[ky]["slope"] / ky - 1.0) for ky in kys], "o-",
                          label="as built")
        ax[0, 1].semilogx(kys, [100 * (cal[ky]["slope"] / ky - 1.0) for ky in kys], "s-",
                          label="calibrated (cogging fed forward)")
        ax[0, 1].legend(fontsize=8)
        ax[0, 1].axhspan(-3, 3, color="0.9")
        ax[0, 1].set_xlabel("commanded ky (N/m)")
        ax[0, 1].set_ylabel("slope error (%)")
        ax[0, 1].grid(True, alpha=0.3)
        ax[0, 1].set_title("R3 across stiffness (criterion +-3 %)")
        draw.save(fig, plot)
    return Result("R3", passed, {"stiffness_commanded": stiffness, "slope": main["slope"],
                                 "slope_error": main["error"], "intercept_n": main["intercept"],
                                 "force_max_n": main["force_max"], "tip_travel_m": main["travel"],
                                 "stiffnesses": kys, "slopes": [runs[ky]["slope"] for ky in kys],
                                 "slope_errors": errors, "slope_error_max": max(errors),
                                 "calibrated_slopes": [cal[ky]["slope"] for ky in kys],
                                 "calibrated_slope_errors": cal_errors,
                                 "calibrated_slope_error_max": max(cal_errors),
                                 "seed": seed},
                  criteria="force/displacement slope within 3 % of ky: at 1 N/cm as the thesis's "
                           "hand (uncalibrated, force reaching 8.2 N) and, after the hand's own "
                           "calibration (cogging fed forward), at every ky run (50-2000 N/m)",
                  plot=plot)


# --------------------------------------------------------------------------------------------
def circle_path(seconds: float, period: float = 1e-3) -> np.ndarray:
    """The thesis circle x_d = 2 cos t, y_d = 2 sin t + 6 (cm), in m, one row per period."""
    t = np.arange(int(round(seconds / period))) * period
    return np.c_[0.02 * np.cos(t), 0.02 * np.sin(t) + 0.06]


def rectangle_path(seconds_per_lap: float = 8.0, laps: float = 1.0, period: float = 1e-3,
                   corners: Tuple[float, float, float, float] = (-0.02, 0.05, 0.02, 0.075)) -> np.ndarray:
    """A rectangle (x0, y0, x1, y1 in m), counter-clockwise from (x0, y0) at constant speed."""
    x0, y0, x1, y1 = corners
    pts = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s_total = seg.sum()
    n = int(round(seconds_per_lap * laps / period))
    s = (np.arange(n) * period / seconds_per_lap % 1.0) * s_total
    cum = np.r_[0.0, np.cumsum(seg)]
    i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, 3)
    frac = (s - cum[i]) / seg[i]
    return pts[i] + frac[:, None] * (pts[i + 1] - pts[i])


def circle_segments(seconds: float) -> np.ndarray:
    """The thesis circle as one :mod:`qddhand.paths` circle segment: 1 rad/s from angle 0."""
    return paths.circle((0.0, 0.06), 0.02, 0.0, seconds, seconds)


def rectangle_segments(seconds_per_lap: float = 8.0,
                       corners: Tuple[float, float, float, float] = (-0.02, 0.05, 0.02, 0.075)) -> np.ndarray:
    """One lap of :func:`rectangle_path` as four lines from (x0, y0), constant speed."""
    x0, y0, x1, y1 = corners
    pts = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    return paths.concat(*(paths.line(p, seconds_per_lap * s / seg.sum()) for p, s in zip(pts[1:], seg)))


def _track(segments: np.ndarray, start: np.ndarray, periods: int, stiffness: float,
           damping: float, seed: int, finger_attached: bool = True,
           loop: bool = False) -> Dict[str, np.ndarray]:
    """The left finger, placed at rest at ``start`` and held there for one period, follows
    ``segments`` on the firmware's ring for ``periods`` impedance periods."""
    cfg = HandConfig.thesis()
    be = SimBackend(cfg, seed, finger_attached=finger_attached)
    fk = core.Finger2R.from_config(cfg)
    be.place(0, fk.inverse(start))
    be.port(0).set_cartesian_impedance(np.asarray(start, dtype=float), _pair(stiffness), _pair(damping), _INF2)
    be.step(1)  # the ring starts from the measured fingertip
    be.port(0).follow(segments, _pair(stiffness), _pair(damping), _INF2, loop)
    be.start_recording(periods)
    be.step(periods)
    return be.stop_recording()


def _errors(d: Dict[str, np.ndarray]) -> np.ndarray:
    """Tracking error (m) as the encoders see it: |x - x_d| per period."""
    return np.linalg.norm(d["left.x"] - d["left.x_desired"], axis=1)


def _oscillation(d: Dict[str, np.ndarray], window: int = 50) -> float:
    """RMS (m) of the tracking error above ~1000/window Hz: the error minus its moving average
    over ``window`` periods. Smooth lag scores near zero, overshoot-and-ring scores high."""
    e = d["left.x"] - d["left.x_desired"]
    ker = np.ones(window) / window
    hp = np.stack([e[:, k] - np.convolve(e[:, k], ker, "same") for k in range(2)], axis=1)
    hp = hp[window:-window]
    return float(np.sqrt(np.mean(np.sum(hp ** 2, axis=1))))


@register("R4")
def r4_circle(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """R4: the thesis circle at several stiffnesses with constant damping, the highest also with
    more damping, and the base run repeated with the finger detached (motors only).

    Criteria: error < 1 cm everywhere at the base stiffness; mean error falls as stiffness rises
    (the highest with its cure); the highest stiffness oscillates (oscillation index > 3x the
    base's) and more damping cures it (< 1/3 of it); motors-only mean error below the finger's.
    """
    seconds = 2 * np.pi * (1.0 if quick else 2.0)
    path = circle_path(seconds)  # for the figure
    seg, n = circle_segments(seconds), len(path)
    damping = 1.5  # N s/m, constant across the sweep
    sweep = [200.0, 500.0, 1500.0, 5000.0]  # N/m; 200 is the base run ("Fig. circle-A")
    cure_damping = 6.0
    runs = {k: _track(seg, path[0], n, k, damping, seed) for k in sweep}
    cured = _track(seg, path[0], n, sweep[-1], cure_damping, seed)
    detached = _track(seg, path[0], n, sweep[0], damping, seed, finger_attached=False)
    err = {k: _errors(d) for k, d in runs.items()}
    mean_err = [float(err[k].mean()) for k in sweep]
    osc = {k: _oscillation(d) for k, d in runs.items()}
    osc_cured = _oscillation(cured)
    mean_cured = float(_errors(cured).mean())
    mean_detached = float(_errors(detached).mean())
    base_max = float(err[sweep[0]].max())
    falls = all(a > b for a, b in zip(mean_err[:-2], mean_err[1:-1])) and mean_err[-2] > mean_cured
    oscillates = osc[sweep[-1]] > 3 * osc[sweep[0]]
    cured_ok = osc_cured < osc[sweep[-1]] / 3
    passed = bool(base_max < 0.01 and falls and oscillates and cured_ok and mean_detached < mean_err[0])
    if plot:
        fig, ax = draw.figure(ncols=2, nrows=2, size=(4.8, 4.4))
        cfg = HandConfig.thesis()
        draw.draw_path(ax[0, 0], cfg, path, [(f"k = {sweep[0]:.0f} N/m", runs[sweep[0]]["left.x"])],
                       f"R4 base (left finger): max error {base_max * 1000:.1f} mm")
        draw.draw_path(ax[0, 1], cfg, path, [(f"k = {k:.0f} N/m", runs[k]["left.x"]) for k in sweep[:-1]] +
                       [(f"k = {sweep[-1]:.0f} N/m, b = {cure_damping} N s/m", cured["left.x"])],
                       f"stiffness sweep, b = {damping} N s/m")
        draw.draw_path(ax[1, 0], cfg, path, [(f"k = {sweep[-1]:.0f} N/m, b = {damping} N s/m",
                                              runs[sweep[-1]]["left.x"])], "highest stiffness: oscillation")
        draw.draw_path(ax[1, 1], cfg, path, [("finger", runs[sweep[0]]["left.x"]),
                                             ("motors only", detached["left.x"])], "finger vs motors only")
        draw.save(fig, plot)
    metrics: Dict[str, Any] = {
        "stiffness": sweep, "damping": damping, "mean_error_m": mean_err,
        "max_error_m": [float(err[k].max()) for k in sweep], "base_max_error_m": base_max,
        "oscillation_m": [osc[k] for k in sweep], "cure_damping": cure_damping,
        "cured_oscillation_m": osc_cured, "cured_mean_error_m": mean_cured,
        "motors_only_mean_error_m": mean_detached, "seconds": seconds}
    return Result("R4", passed, metrics,
                  criteria="base max error < 1 cm; mean error falls with stiffness; highest "
                           "stiffness oscillates, more damping cures it; motors-only closer",
                  plot=plot)


@register("R5")
def r5_rectangle(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """R5: a 4 cm x 2.5 cm rectangle at 1.6 cm/s (four lines, looping on the firmware's ring),
    k = 500 N/m, b = 1.5 N s/m. Small error:
    mean below 2.5 mm and max below 5 mm after the first 0.5 s (start from rest)."""
    path = rectangle_path(8.0, 1.0 if quick else 2.0)  # for the figure
    d = _track(rectangle_segments(8.0), path[0], len(path), 500.0, 1.5, seed, loop=True)
    e = _errors(d)[500:]
    passed = bool(e.mean() < 0.0025 and e.max() < 0.005)
    if plot:
        fig, ax = draw.figure()
        draw.draw_path(ax[0, 0], HandConfig.thesis(), path, [("measured", d["left.x"])],
                       f"R5: rectangle (left finger), mean error {e.mean() * 1000:.2f} mm")
        draw.save(fig, plot)
    return Result("R5", passed, {"mean_error_m": float(e.mean()), "max_error_m": float(e.max()),
                                 "stiffness": 500.0, "damping": 1.5},
                  criteria="mean error < 2.5 mm and max < 5 mm", plot=plot)


# --------------------------------------------------------------------------------------------
_R6_START = np.array([0.03, 0.07])    # m: the finger starts on this point's theta2 < 0 branch
_R6_TARGET = np.array([-0.01, 0.08])  # m: both branches of it lie inside the joint limits


def _r6_run(special: bool, seconds: float, seed: int) -> Dict[str, np.ndarray]:
    cfg = HandConfig.thesis()
    be = SimBackend(cfg, seed, special_case=special)
    fk = core.Finger2R.from_config(cfg)
    be.place(0, _wrong_branch(fk, _R6_START))
    be.port(0).set_cartesian_impedance(_R6_TARGET, _pair(200.0), _pair(2.0), _INF2)
    n = int(round(seconds / be.period))
    be.start_recording(n)
    be.step(n)
    return be.stop_recording()


def _wrong_branch(fk: Any, x: Any) -> np.ndarray:
    """The theta2 < 0 elbow solution of x (the configuration the tau* rule must avoid)."""
    good = fk.inverse(x)
    l1, l2 = fk.l1, fk.l2
    t2 = -good[1]
    t1 = np.arctan2(x[1], x[0]) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    return np.array([t1, t2])


@register("R6")
def r6_special_case(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """R6: the finger starts on the theta2 < 0 elbow branch and is sent to x_d = (-1, 8) cm.
    Without the tau* rule it settles with theta2 < 0 (stuck on the wrong branch); with it,
    theta2 ends > 0 and the tip reaches x_d (within 5 mm)."""
    seconds = 1.5 if quick else 3.0
    off = _r6_run(False, seconds, seed)
    on = _r6_run(True, seconds, seed)
    th2_off = float(off["left.theta"][-1, 1])
    th2_on = float(on["left.theta"][-1, 1])
    err_on = float(np.linalg.norm(on["left.x"][-1] - on["left.x_desired"][-1]))
    engaged = float(on["left.special_case_active"].mean())
    passed = bool(th2_off < 0.0 and th2_on > 0.0 and err_on < 0.005)
    if plot:
        fig, ax = draw.figure(ncols=2, size=(5.0, 4.0))
        t = on["t"] - on["t"][0]
        draw.line_plot(ax[0, 0], t, [("without tau*", off["left.theta"][:, 1]),
                                      ("with tau*", on["left.theta"][:, 1])],
                        "t (s)", "theta2 (rad)", "R6: special case")
        cfg = HandConfig.thesis()
        a = ax[0, 1]
        draw.draw_hand(a, cfg, {"left": off["left.theta"][-1]}, sides=("left",), alpha=0.35, labels=False)
        draw.draw_hand(a, cfg, {"left": on["left.theta"][-1]}, sides=("left",),
                       targets={"left": on["left.x_desired"][-1]}, labels=False)
        draw.draw_path(a, cfg, None, [("tip, without tau* (final pose faint)", off["left.x"]),
                                      ("tip, with tau* (final pose dark)", on["left.x"])],
                       "tip paths, setpoint x", styles=[":", "-"])
        draw.save(fig, plot)
    return Result("R6", passed, {"theta2_final_without": th2_off, "theta2_final_with": th2_on,
                                 "final_error_with_m": err_on, "tau_star_engaged_fraction": engaged},
                  criteria="theta2 stays < 0 without tau*; ends > 0 with it, tip within 5 mm",
                  plot=plot)


# --------------------------------------------------------------------------------------------
@register("R16")
def r16_workspace(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """R16: both fingertips' workspaces from the joint limits, in the hand frame; they must
    overlap (a shared region where the fingers can meet an object)."""
    cfg = HandConfig.thesis()
    fk = core.Finger2R.from_config(cfg)
    frame = core.HandFrame.from_config(cfg)
    # Overlap: points of a regular hand-frame grid that both fingers reach inside their joint
    # limits (the core's inverse kinematics decides), so the area does not depend on sampling.
    cell = 0.004 if quick else 0.002
    span = cfg.finger.l1 + cfg.finger.l2
    xs = np.arange(-0.5 * cfg.hand.base_spacing - span, 0.5 * cfg.hand.base_spacing + span, cell)
    ys = np.arange(cfg.hand.base_height - span, cfg.hand.base_height + span, cell)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)

    def reach(side: str) -> np.ndarray:
        ok = np.zeros(len(grid), dtype=bool)
        for i, p in enumerate(frame.to_finger(side, grid)):
            try:
                fk.inverse(p)
                ok[i] = True
            except ValueError:
                pass
        return ok

    in_left, in_right = reach("left"), reach("right")
    area_left = float(in_left.sum()) * cell * cell
    area_shared = float((in_left & in_right).sum()) * cell * cell
    passed = bool(area_shared > 0.0 and (in_left & in_right).sum() >= 25)
    if plot:
        fig, ax = draw.figure(size=(6.0, 5.0))
        a = ax[0, 0]
        # The preferred theta2 > 0 pose of each finger at a pinch on the centre line.
        pinch_y = cfg.hand.base_height + 0.6 * span
        pose = {side: fk.inverse(frame.to_finger(side, [np.sign(frame.base(side)[0]) * 0.009, pinch_y]))
                for side in ("left", "right")}
        draw.draw_hand(a, cfg, pose, workspace=True)
        for side in ("left", "right"):
            b = frame.base(side)
            # The finger frame: X and Y arrows, 20 mm.
            for axis, name in (([0.02, 0.0], "X"), ([0.0, 0.02], "Y")):
                tip = frame.to_hand(side, axis)
                a.annotate("", xy=tip * draw.MM, xytext=b * draw.MM,
                           arrowprops=dict(arrowstyle="->", color="tab:red", lw=1.2))
                a.text(*(tip * draw.MM + 2.0), f"{side[0]}{name}", color="tab:red", fontsize=7)
        for h in a.legend(fontsize=7, loc="upper right").legend_handles:
            h.set_markersize(6)  # the workspace dots, legible
        draw.hand_axes(a, palm=False, title=f"R16: workspaces, shared {area_shared * 1e4:.1f} cm^2\n"
                       "finger frames (red) and a pinch, theta2 > 0 (black)")
        draw.save(fig, plot)
    return Result("R16", passed, {"shared_area_m2": area_shared, "left_area_m2": area_left,
                                  "shared_fraction": area_shared / area_left, "grid_cell_m": cell},
                  criteria="the two workspaces overlap (shared area > 0)", plot=plot)


def r4_cogging_compensation(truth: Any = None, quick: bool = False, seed: int = 0,
                            stiffness: float = 200.0, damping: float = 1.5) -> Dict[str, Any]:
    """R4's base circle (k = 200 N/m, b = 1.5 N s/m) and its motors-only run on a simulated hand
    with a hidden truth (default: each motor's cogging phase shifted, docs/calibration.md),
    calibrated with and without the cogging step: the mean tracking error (m) of each. The
    firmware measures the ripple in its calibration and feeds it forward (controller.hpp)."""
    from ..calibration import HandTruth
    from ..api.hand import Hand

    if truth is None:
        truth = HandTruth()
        for side in ("left", "right"):
            for m in (0, 1):
                truth.set(side, m, "cogging_phase", 1.0 + m)
                truth.set(side, m, "electrical_offset", 0.7 - m)
    seconds = 2 * np.pi * (1.0 if quick else 2.0)
    path = circle_path(seconds)
    seg, n = circle_segments(seconds), len(path)
    cfg = HandConfig.thesis()
    fk = core.Finger2R.from_config(cfg)
    out: Dict[str, Any] = {"stiffness": stiffness, "damping": damping, "seconds": seconds}
    for attached, name in ((True, "circle"), (False, "motors_only")):
        for comp in (False, True):
            steps = ["sense_offset", "align"] + (["cogging"] if comp else []) + \
                (["home"] if attached else [])  # detached: no stops to home against
            hand = Hand.simulated(truth=truth, seed=seed, finger_attached=attached)
            hand.calibrate(tuple(steps))
            be = hand.backend
            be.place(0, fk.inverse(path[0]))
            be.port(0).set_cartesian_impedance(np.asarray(path[0], dtype=float), _pair(stiffness),
                                       _pair(damping), _INF2)
            be.step(1)
            be.port(0).follow(seg, _pair(stiffness), _pair(damping), _INF2, False)
            be.start_recording(n)
            be.step(n)
            d = be.stop_recording()
            key = f"{name}_{'compensated' if comp else 'uncompensated'}_mean_error_m"
            out[key] = float(_errors(d).mean())
            hand.close()
    return out
