"""Thermal protection and bursts (docs/hand.md section 4): the winding estimate derates each
motor's current limit before the over-temperature fault would trip, bursts run at
motor.max_current while the thermal budget lasts, and state.thermal_budget says how long."""

import math

import numpy as np

import qddhand as qh
from qddhand.sim import SimBackend
from qddhand.virtual import VirtualHand

CFG = qh.HandConfig.thesis()
M = CFG.motor
BAND = 10.0  # kThermalDerateBand (controller.hpp): derating starts 10 K below the fault
T_START = M.max_temperature - BAND
# The current whose copper loss the estimate sheds at max_temperature - 1 K (where the limit
# settles): 3/2 R I^2 = (T - T_amb) / R_th.
I_HOLD = math.sqrt((M.max_temperature - 1 - M.ambient_temperature)
                   / (1.5 * M.phase_resistance * M.thermal_resistance))


def budget(temp):
    """The budget's formula (controller.hpp thermal_budget), for the expected values."""
    net = 1.5 * M.phase_resistance * M.max_current ** 2 - (temp - M.ambient_temperature) / M.thermal_resistance
    return max(0.0, M.thermal_capacitance * (T_START - temp) / net)


def locked():
    """Both rotors held by the dynamometer, the finger detached: a stall."""
    be = SimBackend(CFG, 0, hold="locked", finger_attached=False)
    be.step(1)
    return be


def test_a_stall_at_max_current_bursts_then_derates_and_never_faults():
    be = locked()
    assert I_HOLD < M.max_current  # 5.5 A continuous against the 8 A limit: bursts are real
    b0 = be.state(0).thermal_budget[0]
    assert math.isclose(b0, budget(M.ambient_temperature), rel_tol=1e-5)
    be.port(0).set_motor_currents(np.array([M.max_current, M.max_current]))
    t, derate_at, peak = 0.0, None, 0.0
    while t < 600.0:  # 2.5 thermal time constants (R_th C = 240 s)
        be.step(5000)
        t += 5.0
        st = be.state(0)
        assert st.faults == 0, (t, st.temperature)
        peak = max(peak, st.temperature.max())
        if derate_at is None and st.current_limited:
            derate_at = t
    # The burst at 8 A lasts until the estimate reaches max_temperature - 10 K: the first-order
    # model's time, -tau ln(1 - rise / (P R_th)), with P = 3/2 R I^2 (the estimator's own model).
    p = 1.5 * M.phase_resistance * M.max_current ** 2
    tau = M.thermal_resistance * M.thermal_capacitance
    t_start = -tau * math.log(1 - (T_START - M.ambient_temperature) / (p * M.thermal_resistance))
    assert derate_at is not None and abs(derate_at - t_start) <= 5.0 + 0.02 * t_start
    assert derate_at >= b0  # the budget is a lower bound (the loss grows as it heats)
    st = be.state(0)
    # Settling at the holding current: the estimate approaches max_temperature - 1 K from
    # below, so the limit approaches I_HOLD from above (within 3 % after 600 s, 0.6 K short).
    assert np.all(np.abs(st.iq_ref) >= I_HOLD * 0.999) and np.all(np.abs(st.iq_ref) < I_HOLD * 1.03)
    assert peak < M.max_temperature and st.thermal_budget.max() == 0.0


def test_repeated_grasps_spend_and_recover_the_budget():
    be = locked()
    grasp, rest = 10.0, 5.0  # s at 8 A, s at 0 A
    starts, ends, peaks, grasp_end = [], [], [], []
    for _ in range(16):
        be.port(0).set_motor_currents(np.array([M.max_current, -M.max_current]))
        starts.append(be.state(0).thermal_budget[0])
        be.step(int(grasp * 1000))
        peaks.append(abs(be.state(0).iq_ref[0]))
        grasp_end.append(be.state(0).thermal_budget[0])
        be.port(0).set_motor_currents(np.array([0.0, 0.0]))
        be.step(int(rest * 1000))
        ends.append(be.state(0).thermal_budget[0])
        assert be.state(0).faults == 0
    # Each rest gives some budget back while there is budget left to measure.
    assert all(e > g for e, g in zip(ends[:3], grasp_end[:3]))
    # Early grasps get the full 8 A burst; the budget shrinks grasp by grasp (each heats more
    # than its rest cools: 64 W for 10 s against <= 9 W shed for 15 s).
    assert peaks[0] == M.max_current and starts[1] < starts[0]
    assert all(b2 <= b1 + 1e-6 for b1, b2 in zip(starts, starts[1:]))
    # The last grasps run derated, below the burst current, and the estimate stays below the
    # fault: derating, not the fault, ends the bursts.
    assert min(peaks[-3:]) < M.max_current
    assert max(be.state(0).temperature) < M.max_temperature


def test_the_budget_is_in_state_on_the_virtual_hand_too():
    with VirtualHand() as vh:
        with vh.connect() as hand:
            hand.step()
            st = hand.left.state
            np.testing.assert_allclose(st.thermal_budget, [budget(t) for t in st.temperature],
                                       rtol=1e-4)
