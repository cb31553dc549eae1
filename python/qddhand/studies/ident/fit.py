"""Least-squares fits of a motor's physics from recordings (docs/identification.md).

Two linear models per motor, fitted separately for each motor of each finger:

* the d-q voltage equation (docs/hand.md section 5; cpp/src/plant/motor_model.hpp, flux
  lambda = kt / (3/2 p), so the q-axis back-EMF is p lambda w = (2/3) kt w):
      u_q = R i_q + L (di_q/dt + w_e i_d) + (2/3) kt w cos(delta)
      u_d = R i_d + L (di_d/dt - w_e i_q) + (2/3) kt w sin(delta)
  with the commanded voltage turned by the rotor's advance over the FOC period it is held for
  (the firmware's Park angle is the one sampled at the period's start), and R scaled by
  copper's temperature coefficient at the recorded winding-temperature estimate;
* the rotor's torque balance with the finger detached (free rotors):
      kt i_q = J q_dd + b w + c sign(w) + A sin(N q + phi)
  N = motor.cogging_periods; rows where the rotor sticks are left out.

Every signal and every regressor column goes through the same zero-phase low-pass filter
(the models are linear in their parameters, so the filter commutes with them): encoder
quantisation and current-sense noise are averaged away while no phase is lost.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

__all__ = ["Param", "lowpass", "fit_electrical", "fit_mechanical", "fit_breakaway",
           "COPPER_TEMPCO"]

#: Copper's resistance rise per kelvin (1/K), the physical constant the plant also uses.
COPPER_TEMPCO = 0.00393


@dataclasses.dataclass
class Param:
    """One identified value: ``value`` and its standard error ``std`` (same unit), or
    ``value`` None with ``note`` saying why the data cannot resolve it."""

    value: Optional[float]
    std: Optional[float]
    unit: str
    note: str = ""

    def to_json(self) -> Dict[str, Any]:
        return {"value": self.value, "std": self.std, "unit": self.unit, "note": self.note}


def _scipy_signal() -> Any:
    try:
        from scipy import signal
    except ImportError:
        raise ImportError("identification needs scipy: pip install 'qddhand[identify]'") from None
    return signal


def lowpass(x: np.ndarray, cutoff: float, dt: float) -> np.ndarray:
    """Zero-phase 4th-order Butterworth low-pass (``cutoff`` Hz) along axis 0."""
    signal = _scipy_signal()
    sos = signal.butter(4, cutoff * 2.0 * dt, output="sos")
    return signal.sosfiltfilt(sos, np.asarray(x, dtype=float), axis=0)


def _lstsq(a: np.ndarray, y: np.ndarray, decimate: int) -> Tuple[np.ndarray, np.ndarray, float]:
    """Solution, standard errors and RMS residual. The filtered rows are correlated over about
    ``decimate`` samples, so the covariance counts only every ``decimate``-th row as independent."""
    scale = np.sqrt(np.mean(a ** 2, axis=0))
    scale[scale == 0] = 1.0
    x, *_ = np.linalg.lstsq(a / scale, y, rcond=None)
    x = x / scale
    r = y - a @ x
    n_eff = max(len(y) / decimate - a.shape[1], 1.0)
    sigma2 = float(r @ r) / len(y) * len(y) / max(len(y) - a.shape[1], 1)
    cov = np.linalg.pinv(a.T @ a) * sigma2 * len(y) / (n_eff + a.shape[1])
    return x, np.sqrt(np.clip(np.diag(cov), 0, None)), float(np.sqrt(np.mean(r ** 2)))


@dataclasses.dataclass
class MotorSeries:
    """One motor's signals from one recording (SI units, one row per impedance period)."""

    dt: float
    q: np.ndarray
    i_q: np.ndarray
    i_d: np.ndarray
    u_q: Optional[np.ndarray]
    u_d: Optional[np.ndarray]
    temperature: Optional[np.ndarray]
    active: np.ndarray  # rows where the finger was in an active mode without faults
    iq_ref: Optional[np.ndarray]
    run: str
    free: bool  # finger detached and rotors free: the torque balance holds
    ramps: Optional[list] = None  # breakaway ramps (metadata["ident"]["ramps"])


def _velocity(q: np.ndarray, dt: float) -> np.ndarray:
    return np.gradient(q, dt)


def _valid(mask: np.ndarray, cutoff: float, dt: float) -> np.ndarray:
    """Rows whose filter window holds only rows of ``mask`` (the filter's reach is a few
    periods of ``cutoff``)."""
    reach = int(np.ceil(1.5 / (cutoff * dt)))
    bad = ~mask
    if reach > 0 and bad.any():
        ker = np.ones(2 * reach + 1)
        bad = np.convolve(bad.astype(float), ker, "same") > 0
    return ~bad


def fit_electrical(series: Sequence[MotorSeries], *, pole_pairs: float, foc_period: float,
                   v_limit: float, ambient: float, cutoff: float = 40.0) -> Dict[str, Param]:
    """R (at ``ambient``), L and kt from the voltage equation over every recording that holds
    u_q and u_d (not over serial: telemetry does not carry them, docs/state.md)."""
    rows_a, rows_y = [], []
    decimate = 1
    for s in series:
        if s.u_q is None or s.u_d is None or len(s.q) < 50:
            continue
        dt = s.dt
        w = _velocity(s.q, dt)
        # Mean rotor advance over the held FOC period turns the applied voltage back by phi.
        phi = pole_pairs * w * foc_period / 2.0
        ud = s.u_d * np.cos(phi) + s.u_q * np.sin(phi)
        uq = s.u_q * np.cos(phi) - s.u_d * np.sin(phi)
        temp = s.temperature if s.temperature is not None else np.full_like(w, ambient)
        rscale = 1.0 + COPPER_TEMPCO * (temp - ambient)
        unsat = np.hypot(s.u_q, s.u_d) < 0.95 * v_limit
        ok = _valid(s.active & unsat, cutoff, dt)
        f = lambda x: lowpass(x, cutoff, dt)
        wf, iq, id_, uqf, udf = f(w), f(s.i_q), f(s.i_d), f(uq), f(ud)
        iqr, idr = f(s.i_q * rscale), f(s.i_d * rscale)
        diq, did = np.gradient(iq, dt), np.gradient(id_, dt)
        # The speed couplings are products: filtered as products of the raw signals (the
        # product of filtered signals differs wherever a current steps at speed).
        we_id, we_iq = f(pole_pairs * w * s.i_d), f(pole_pairs * w * s.i_q)
        zero = np.zeros_like(wf)
        # di/dt gets its own coefficient: the recorded voltage is the first FOC tick's of
        # each impedance period, right after the i_q reference stepped, so it carries the
        # current PI's proportional kick (kp x the reference step) besides L di/dt; L is
        # taken from the speed couplings w_e L i alone.
        # An electrical-offset error delta (the firmware's d-q frame turned from the rotor's)
        # shows as a d-axis back-EMF, (2/3) kt w sin(delta): its own column.
        a_q = np.c_[iqr, we_id, 2.0 / 3.0 * wf, diq, zero]
        a_d = np.c_[idr, -we_iq, zero, did, 2.0 / 3.0 * wf]
        rows_a += [a_q[ok], a_d[ok]]
        rows_y += [uqf[ok], udf[ok]]
        decimate = max(decimate, int(round(1.0 / (2.0 * cutoff * dt))))
    if not rows_a:
        why = "no recording with u_q and u_d (serial telemetry does not carry them)"
        return {k: Param(None, None, u, why) for k, u in (("kt", "N m/A"), ("R", "ohm"), ("L", "H"),
                                                           ("offset_error", "rad"))}
    a, y = np.concatenate(rows_a), np.concatenate(rows_y)
    x, se, rms = _lstsq(a, y, decimate)
    note = f"{len(y) // 2} rows, RMS residual {rms * 1e3:.2f} mV"
    return {"R": Param(float(x[0]), float(se[0]), "ohm", note),
            "L": Param(float(x[1]), float(se[1]), "H", note),
            "kt": Param(float(np.hypot(x[2], x[4])), float(se[2]), "N m/A", note),
            "offset_error": Param(float(np.arctan2(x[4], x[2])), float(se[4] / x[2]), "rad",
                                  "the firmware's electrical angle minus the rotor's, from the "
                                  "d-axis back-EMF; " + note)}


def _torque_rows(s: MotorSeries, cutoff: float, cogging_periods: float,
                 stick_speed: float) -> Tuple[np.ndarray, np.ndarray]:
    """The torque balance's filtered columns [q_dd, w, sign(w), sin(N q), cos(N q), q_ddd]
    and filtered i_q, over the rows where the rotor slips."""
    dt = s.dt
    nyq_cog = 200.0  # Hz: cogging ripple above this is too fast to move the rotor or be sampled
    w_raw = _velocity(s.q, dt)
    f = lambda x: lowpass(x, cutoff, dt)
    wf = f(w_raw)
    acc = np.gradient(wf, dt)
    w_fast = lowpass(w_raw, 4 * cutoff, dt)
    slow = cogging_periods * np.abs(wf) / (2 * np.pi) < nyq_cog
    cs = np.where(slow, np.sin(cogging_periods * s.q), 0.0)
    cc = np.where(slow, np.cos(cogging_periods * s.q), 0.0)
    ok = _valid(s.active & (np.abs(w_fast) > stick_speed), cutoff, dt)
    # A timing offset d between the encoder and the current samples turns J q_dd + b w
    # into J q_dd(t + d) + b w(t + d) ~ ... + J d q_ddd + b d q_dd: the jerk column takes
    # J d (a nuisance) so that it does not load b.
    jerk = np.gradient(acc, dt)
    a = np.c_[acc, wf, f(np.sign(w_fast)), f(cs), f(cc), jerk]
    return a[ok], f(s.i_q)[ok]


def fit_mechanical(series: Sequence[MotorSeries], *, kt: float, kt_std: float,
                   cogging_periods: float, cutoff: float = 40.0,
                   stick_speed: float = 0.3) -> Dict[str, Any]:
    """J, b, c and the cogging A, phi from the free-rotor recordings; kt from the voltage fit
    turns the per-amp fit into torques (its relative error adds in quadrature).

    Two stages: the dynamics (J, b, c, with the cogging terms) from the fast runs (chirp,
    current steps, anything not marked "sweep"); then the cogging from the slow sweeps with J
    and b held, Coulomb friction refitted with it. At the sweeps' slow speeds the rotor
    crawls from detent to detent, which leaves the viscous and inertia terms unresolved there
    (their fit would trade b against the stick-slip's jerks), while the ripple itself stands
    out."""
    decimate = max(int(round(1.0 / (2.0 * cutoff * s.dt))) for s in series) if series else 1
    fast = [_torque_rows(s, cutoff, cogging_periods, stick_speed) for s in series
            if s.free and s.run not in ("breakaway", "sweep") and len(s.q) >= 50]
    slow = [_torque_rows(s, cutoff, cogging_periods, stick_speed) for s in series
            if s.free and s.run == "sweep" and len(s.q) >= 50]
    if not fast and not slow:
        why = "no free-rotor recording (finger detached) to fit the torque balance"
        return {"J": Param(None, None, "kg m^2", why), "b": Param(None, None, "N m s/rad", why),
                "c": Param(None, None, "N m", why), "A": Param(None, None, "N m", why),
                "phi": Param(None, None, "rad", why)}
    first = fast or slow
    a, y = np.concatenate([r[0] for r in first]), np.concatenate([r[1] for r in first])
    x, se, rms = _lstsq(a, y, decimate)
    rel_kt = kt_std / kt
    out: Dict[str, Any] = {}
    note = f"{len(y)} rows, RMS residual {rms * 1e3:.1f} mA"
    for k, (name, unit) in enumerate(zip(("J", "b", "c"), ("kg m^2", "N m s/rad", "N m"))):
        v = kt * x[k]
        out[name] = Param(float(v), float(abs(v) * np.hypot(se[k] / max(abs(x[k]), 1e-30), rel_kt)), unit, note)
    cog, cog_se = x[3:5], se[3:5]
    if fast and slow:
        a2, y2 = np.concatenate([r[0] for r in slow]), np.concatenate([r[1] for r in slow])
        y2 = y2 - a2[:, [0, 1, 5]] @ x[[0, 1, 5]]  # the dynamics held from the first stage
        x2, se2, rms2 = _lstsq(a2[:, 2:5], y2, decimate)
        cog, cog_se = x2[1:3], se2[1:3]
        # Coulomb friction from both stages, weighted by their variances (independent rows):
        # the fast runs see it at speed, the sweeps while crawling.
        w1, w2 = 1.0 / se[2] ** 2, 1.0 / se2[0] ** 2
        c = (w1 * x[2] + w2 * x2[0]) / (w1 + w2)
        c_se = 1.0 / np.sqrt(w1 + w2)
        out["c"] = Param(float(kt * c), float(kt * c * np.hypot(c_se / c, rel_kt)), "N m",
                         f"fast runs {kt * x[2]:.4g}, sweeps {kt * x2[0]:.4g} N m; {out['c'].note}")
        note = f"sweeps: {len(y2)} rows, RMS residual {rms2 * 1e3:.1f} mA"
    amp = kt * np.hypot(cog[0], cog[1])
    amp_se = kt * np.hypot(cog_se[0], cog_se[1]) / np.sqrt(2)
    out["A"] = Param(float(amp), float(np.hypot(amp_se, amp * rel_kt)), "N m", note)
    # A sin(Nq + phi) = A cos(phi) sin(Nq) + A sin(phi) cos(Nq)
    out["phi"] = Param(float(np.arctan2(cog[1], cog[0])), float(amp_se / max(amp, 1e-30)), "rad", note)
    return out


def fit_breakaway(series: Sequence[MotorSeries], *, kt: float, cogging: Tuple[float, float],
                  cogging_periods: float, counts_per_rev: float, motor: int) -> Param:
    """Static friction from the breakaway trials (:func:`qddhand.ident.excite.breakaway`):
    the current reference at the slip's onset times kt, less the cogging torque at the rest
    angle (a rotor at rest holds |tau - cogging| < breakaway)."""
    count = 2 * np.pi / counts_per_rev
    amp, phi = cogging
    found: List[float] = []
    for s in series:
        if s.run != "breakaway" or not s.free or not s.ramps:
            continue
        ref = s.iq_ref if s.iq_ref is not None else lowpass(s.i_q, 50.0, s.dt)
        for ramp in s.ramps:
            first, slip = int(ramp[0]), int(ramp[1 + motor])
            if slip < 0 or first < 20:
                continue
            q_rest = float(np.median(s.q[first - 20:first]))
            # After breakaway the rotor accelerates from rest, x = a (t - t0)^2 / 2: it needs
            # twice as long to 8 counts as to 2, so t0 = 2 t2 - t8 (the encoder's first
            # counts alone would read the slip late, when the torque has risen further).
            dev = np.abs(s.q[first:slip + 1] - q_rest)
            t2, t8 = np.nonzero(dev >= 2 * count)[0], np.nonzero(dev >= 8 * count)[0]
            if len(t2) == 0 or len(t8) == 0:
                continue
            j = first + max(int(round(2 * t2[0] - t8[0])), 0)
            tau = kt * float(ref[j])
            found.append(abs(tau - amp * np.sin(cogging_periods * q_rest + phi)))
    if len(found) < 2:
        return Param(None, None, "N m", "fewer than two breakaway trials in the recordings "
                     "(qddhand.ident.excite.breakaway)")
    v = np.array(found)
    return Param(float(np.median(v)), float(1.25 * np.std(v) / np.sqrt(len(v))), "N m",
                 f"{len(v)} trials, spread {np.std(v) * 1e3:.2f} mN m")
