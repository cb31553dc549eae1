"""System identification from recordings: ``qh.identify(recordings...)`` fits each motor's
kt, R, L, friction (Coulomb, viscous, breakaway), cogging (amplitude and phase) and rotor
inertia, and writes them into a hand description (docs/identification.md).

    import qddhand as qh
    from qddhand.ident import excite
    with qh.Hand.simulated(finger_attached=False, gravity=False) as hand:
        runs = excite.bench_runs(hand, "left")
    result = qh.identify(*runs)
    print(result.summary())
    open("my_hand.toml", "w").write(result.config.to_toml())
"""

from __future__ import annotations

import dataclasses
from typing import Any, Dict, List, Optional

import numpy as np

from ...api.config import HandConfig
from . import excite
from .fit import MotorSeries, Param, fit_breakaway, fit_electrical, fit_mechanical

__all__ = ["identify", "Identification", "Param", "excite"]

#: Description fields identified (per motor, averaged into the one [motor] section).
FIELDS = {"kt": "motor.kv", "R": "motor.phase_resistance", "L": "motor.phase_inductance",
          "J": "motor.rotor_inertia", "b": "motor.viscous_friction",
          "c": "motor.coulomb_friction", "static": "motor.static_friction",
          "A": "motor.cogging_amplitude"}


@dataclasses.dataclass
class Identification:
    """What :func:`identify` found: ``motors[(side, k)]`` maps each parameter name (kt, R, L,
    J, b, c, static, A, phi) to a :class:`Param` (value, standard error, unit, or the reason it
    is not resolved); ``config`` is the hand description with the fitted values (the mean over
    the motors identified: the description holds one motor; ``spread`` gives the relative
    difference between motors per parameter, which a single [motor] section cannot hold)."""

    motors: Dict[tuple, Dict[str, Param]]
    config: HandConfig
    spread: Dict[str, float]
    notes: List[str] = dataclasses.field(default_factory=list)  #: what was assumed or changed

    def to_json(self) -> Dict[str, Any]:
        return {"motors": {f"{s}.motor{k + 1}": {n: p.to_json() for n, p in ps.items()}
                           for (s, k), ps in self.motors.items()},
                "spread": self.spread, "notes": self.notes,
                "description": self.config.to_dict()["motor"]}

    def to_toml(self) -> str:
        """The identified description as TOML (:meth:`HandConfig.to_toml`), followed by comment
        lines with what its one [motor] section cannot hold: each motor's own values, the
        cogging phases, the notes."""
        lines = [self.config.to_toml().rstrip("\n"), "",
                 "# Identified per motor (qddhand identify; docs/identification.md). The [motor]",
                 "# section above holds the mean over these motors."]
        for (side, k), ps in self.motors.items():
            vals = ", ".join(f"{n} = {p.value:.6g} +- {p.std:.2g} {p.unit}"
                             for n, p in ps.items() if p.value is not None)
            lines.append(f"# {side} motor {k + 1}: {vals}")
        lines += [f"# note: {n}" for n in self.notes]
        return "\n".join(lines) + "\n"

    def to_truth(self) -> Any:
        """The identified hand as a hidden truth for the simulated plant (``qh.HandTruth``, the
        calibration module's; ``Hand.simulated(config=told, truth=result.to_truth())`` runs it
        under a firmware told ``told``): the plant is :attr:`config` (the mean over the
        motors) and each identified motor deviates from it by its own kt, R, L, friction,
        cogging (with its phase) and inertia, which one [motor] section cannot hold."""
        from ...backends.truth import HandTruth  # the hidden-truth plant of the simulated backends

        truth = HandTruth(self.config)
        m = self.config.motor
        mean = {"kt": self.config.torque_constant, "R": m.phase_resistance,
                "L": m.phase_inductance, "J": m.rotor_inertia, "b": m.viscous_friction,
                "c": m.coulomb_friction, "A": m.cogging_amplitude}
        scales = {"kt": "kt_scale", "R": "resistance_scale", "L": "inductance_scale",
                  "J": "inertia_scale", "b": "viscous_scale", "c": "coulomb_scale",
                  "A": "cogging_scale"}
        for (side, k), ps in self.motors.items():
            for name, field in scales.items():
                p = ps.get(name)
                if p is not None and p.value is not None and mean[name] > 0:
                    truth.set(side, k, field, p.value / mean[name])
            if ps.get("phi") is not None and ps["phi"].value is not None:
                truth.set(side, k, "cogging_phase", ps["phi"].value)
        return truth

    def summary(self) -> str:
        lines = []
        for (side, k), ps in self.motors.items():
            lines.append(f"{side} motor {k + 1}:")
            for name, p in ps.items():
                if p.value is None:
                    lines.append(f"  {name:7s} not resolved: {p.note}")
                else:
                    lines.append(f"  {name:7s} {p.value:.6g} +- {p.std:.2g} {p.unit}")
        for name, v in self.spread.items():
            lines.append(f"spread between motors, {name}: {v * 100:.1f} %")
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def _series(rec: Any, side: str, k: int, finger_attached: Optional[bool]) -> Optional[MotorSeries]:
    d = rec.data
    if f"{side}.q" not in d:
        return None
    meta = getattr(rec, "metadata", {}) or {}
    info = meta.get("ident", {}) or {}
    if info.get("side") not in (None, side):
        return None  # an excitation run of the other finger
    attached = info.get("finger_attached")
    if attached is None:
        attached = finger_attached
    if attached is None:
        # an excitation run is a bench run (docs/identification.md); any other recording is
        # taken as made with the finger on, which feeds the voltage equation only
        attached = not info
    dt = float(meta.get("impedance_period_s") or np.median(np.diff(d["t"])))
    get = lambda name: (np.asarray(d[f"{side}.{name}"], dtype=float)[:, k]
                        if f"{side}.{name}" in d else None)
    mode = np.asarray(d[f"{side}.mode"]).astype(int)
    faults = np.asarray(d[f"{side}.faults"]).astype(int)
    safe = np.asarray(d.get(f"{side}.safe_state", np.zeros_like(mode))).astype(int)
    return MotorSeries(dt=dt, q=get("q"), i_q=get("i_q"), i_d=get("i_d"), u_q=get("u_q"),
                       u_d=get("u_d"), temperature=get("temperature"),
                       active=(mode != 0) & (faults == 0) & (safe == 0), iq_ref=get("iq_ref"),
                       run=str(info.get("run", "")), free=not attached,
                       ramps=info.get("ramps"))


# long: the argument checks, the per-motor fits and the description they make, in order
def identify(*recordings: Any, config: Optional[HandConfig] = None,
             finger_attached: Optional[bool] = None, cutoff: float = 40.0,
             mechanism_friction_share: float = 0.5) -> Identification:
    """Fits every motor that moves in ``recordings`` (:class:`qddhand.hand.Recording`, as
    recorded or loaded by ``qh.load_recording``); docs/identification.md.

    ``config``: the description the fitted values go into (default: the recordings' own
    ``hand`` metadata, else the defaults); pole pairs, cogging periods, encoder resolution and
    the FOC period are taken from it as known. ``finger_attached`` says whether the finger was
    on for recordings that do not say (``metadata["ident"]["finger_attached"]``); unsaid, an
    excitation run (:mod:`qddhand.ident.excite`) counts as detached and any other recording as
    attached. Attached runs feed only the voltage equation.

    ``mechanism_friction_share``: the share of the description's ``motor.coulomb_friction``
    and ``static_friction`` ("bearing + belt") that belongs to the belt and differential and
    so is absent on a detached bench; the bench values are divided by ``1 - share`` for the
    description (0.5 is the simulated plant's assumption, cpp/src/plant/finger_plant.hpp
    ``PlantOptions::mechanism_friction_share``; measure yours, docs/identification.md).
    """
    share = mechanism_friction_share
    if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0.0 <= share < 1.0:
        raise ValueError(f"mechanism_friction_share: expected 0 <= share < 1, got {share!r}")
    if not recordings:
        raise ValueError("recordings: expected at least one recording")
    for r in recordings:
        if not hasattr(r, "data"):
            raise TypeError(f"recordings: expected qddhand Recordings, got {type(r).__name__}")
    if config is None:
        hand_meta = (recordings[0].metadata or {}).get("hand")
        config = HandConfig.from_dict(hand_meta) if hand_meta else HandConfig.thesis()
    elif not isinstance(config, HandConfig):
        raise TypeError(f"config: expected a qddhand.HandConfig, got {type(config).__name__}")
    base = config
    p = base.motor.pole_pairs
    foc_period = 1.0 / (base.control.impedance_rate * base.control.foc_ratio)
    v_limit = base.driver.bus_voltage / np.sqrt(3.0)
    motors: Dict[tuple, Dict[str, Param]] = {}
    for side in ("left", "right"):
        for k in range(2):
            series = [s for s in (_series(r, side, k, finger_attached) for r in recordings) if s is not None]
            series = [s for s in series if s.active.sum() > 100 and np.ptp(s.q[s.active]) > 0.05]
            if not series:
                continue
            el = fit_electrical(series, pole_pairs=p, foc_period=foc_period, v_limit=v_limit,
                                ambient=base.motor.ambient_temperature, cutoff=cutoff)
            ps: Dict[str, Param] = dict(el)
            if el["kt"].value is not None:
                mech = fit_mechanical(series, kt=el["kt"].value, kt_std=el["kt"].std,
                                      cogging_periods=base.motor.cogging_periods, cutoff=cutoff)
                ps.update(mech)
                if mech["A"].value is not None:
                    ps["static"] = fit_breakaway(series, kt=el["kt"].value,
                                                 cogging=(mech["A"].value, mech["phi"].value),
                                                 cogging_periods=base.motor.cogging_periods,
                                                 counts_per_rev=base.encoder.counts_per_rev, motor=k)
            for name in ("c", "static"):
                p_b = ps.get(name)
                if p_b is not None and p_b.value is not None:
                    ps[name + "_bench"] = p_b
                    ps[name] = Param(p_b.value / (1 - share), p_b.std / (1 - share), p_b.unit,
                                     f"bench {p_b.value:.4g} N m / (1 - {share:g}): with the "
                                     f"belt and differential; {p_b.note}")
            motors[(side, k)] = ps
    cfg = base.copy()
    spread: Dict[str, float] = {}
    for name, field in FIELDS.items():
        vals = [ps[name].value for ps in motors.values() if name in ps and ps[name].value is not None]
        if not vals:
            continue
        mean = float(np.mean(vals))
        if len(vals) > 1:
            spread[name] = float(np.ptp(vals) / abs(mean))
        cfg.set(field, 60.0 / (2 * np.pi * mean) if name == "kt" else mean)
    notes = ["kt from the back-EMF, (3/2) x the q-axis EMF per rad/s (amplitude-invariant d-q, "
             "docs/hand.md section 5); kv = 60 / (2 pi kt)",
             f"friction: detached-bench values / (1 - mechanism_friction_share = {share:g})"]
    for name in FIELDS:
        if name not in spread and not any(name in ps and ps[name].value is not None
                                          for ps in motors.values()):
            notes.append(f"{FIELDS[name]} not identified: kept at {cfg.get(FIELDS[name]):.6g}")
    if cfg.motor.static_friction < cfg.motor.coulomb_friction:
        what = "fitted" if "static" in spread or any(
            ps.get("static") is not None and ps["static"].value is not None
            for ps in motors.values()) else "the description's (not identified)"
        notes.append(f"{what} breakaway {cfg.motor.static_friction:.4g} N m is below the "
                     f"Coulomb friction {cfg.motor.coulomb_friction:.4g} N m; the description "
                     f"requires static >= Coulomb, so static_friction is written equal to it")
        cfg.motor.static_friction = cfg.motor.coulomb_friction
    cfg.validate()
    return Identification(motors, HandConfig.from_dict(cfg.to_dict()), spread, notes)
