"""The grasp library on any backend: world measurements where there are some, None elsewhere."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

import qddhand as qh
from qddhand import grasps
from qddhand.world import Table, ball


class _IdealPort:
    """An ideal finger's command port (what _core.FingerPort offers, the commands used here)."""

    def __init__(self, hand, side):
        self._hand, self._side = hand, side

    def set_cartesian_impedance(self, x_d, stiffness, damping, force_limit):
        h, s = self._hand, self._side
        h._f[s] = stiffness * (x_d - h._x[s])
        h._x[s] = np.array(x_d, dtype=float)

    def set_joint_impedance(self, *a):
        pass

    set_idle = arm_trigger = set_joint_impedance


class IdealFingers:
    """A Backend with no world: each fingertip sits exactly at its last Cartesian set point and
    reports the spring force it would need (like real fingers in free air, only ideal)."""

    kind = "serial"
    capabilities = frozenset()
    telemetry = None

    def __init__(self):
        self.config = qh.HandConfig.thesis()
        self.period = 1e-3
        self._t = 0.0
        self._x = [np.array([0.0, 0.085]), np.array([0.0, 0.085])]
        self._f = [np.zeros(2), np.zeros(2)]

    def port(self, side):
        return _IdealPort(self, side)

    def step(self, periods):
        self._t += periods * self.period

    def state(self, side):
        # What Finger.state offers (a FingerState's attributes), for a backend without truth.
        z = np.zeros(2)
        return SimpleNamespace(theta=z, theta_dot=z, x=self._x[side].copy(), x_dot=z, t=self._t,
                               force=self._f[side].copy(), force_command=self._f[side].copy(),
                               trigger_fired=0.0, faults=0, fault_names=[])

    def faults(self, side):
        return 0

    def start_recording(self):
        pass

    def stop_recording(self):
        return {}

    def time(self):
        return self._t

    def close(self):
        pass


def test_grasp_without_a_world_reports_none_and_uses_proprioception():
    # No world: nothing stops the fingertips, so nothing is held, and object figures are None.
    hand = qh.Hand(IdealFingers())
    res = grasps.force_closure_grasp(hand, (0.0, 0.12), 0.02, obj="ball", lift=0.03)
    assert res.peak_force is None and res.object_shift is None and res.broken is None
    assert res.held is False and res.tips_blocked is False
    assert res.command_peak_force > 0.0
    assert grasps.turn_cylinder(hand, (0.0, 0.12), 0.02, cycles=1).metrics["turn"] is None


def test_force_closure_grasp_holds_a_ball_and_measures_it():
    r, y = 0.02, 0.12
    hand = qh.Hand.simulated(world="mujoco", objects=[ball(r).at(0.0, y)],
                             table=Table(0.0, -0.012, 0.012), hand_pose=(0.0, r + y, math.pi))
    res = grasps.force_closure_grasp(hand, (0.0, y), r, obj="ball", depth=0.012, stiffness=400.0)
    assert res.held and res.tips_blocked and not res.broken
    # Squeeze ~ kx x depth = 4.8 N (minus what the ball's compliance and friction take).
    assert 3.5 < res.peak_force < 6.5
    assert abs(res.object_shift[1]) < 0.003
    # The same grasp without naming the object still judges from the fingers alone.
    hand2 = qh.Hand.simulated(world="mujoco", objects=[ball(r).at(0.0, y)],
                              table=Table(0.0, -0.012, 0.012), hand_pose=(0.0, r + y, math.pi))
    res2 = grasps.force_closure_grasp(hand2, (0.0, y), r, lift=0.0)
    assert res2.held is True and res2.peak_force is None


def test_bad_geometry_is_refused():
    with qh.Hand(IdealFingers()) as hand:
        with pytest.raises(ValueError, match="center"):
            grasps.force_closure_grasp(hand, (0.0, float("nan")), 0.02)
        with pytest.raises(ValueError, match="half_width"):
            grasps.force_closure_grasp(hand, (0.0, 0.1), -0.02)
        with pytest.raises(ValueError, match="force_limit"):
            grasps.fragile_grasp(hand, (0.0, 0.1), 0.02, 0.0)
        with pytest.raises(ValueError, match="theta_d"):
            grasps.form_closure_grasp(hand, [1.0, 2.0, 3.0])


def test_grasp_on_the_internal_plant_runs_and_finds_nothing_between_the_fingers():
    with qh.Hand.simulated() as hand:  # the C++ plant: real finger dynamics, no objects
        res = grasps.force_closure_grasp(hand, (0.0, 0.12), 0.02, obj="ball", lift=0.03)
    assert res.held is False and res.tips_blocked is False and res.peak_force is None
    assert res.metrics["lifted"] is False  # that base cannot move: the arm would lift


def test_grasps_run_on_the_virtual_hand():
    """The same grasp code over the serial link to the firmware (the virtual hand): with nothing
    between the fingers nothing is held, and smack-and-snatch's trigger fires on the MCU for the
    fingertip that something displaces (here an external force on the left one), not the other."""
    from qddhand.virtual import VirtualHand

    with VirtualHand(gravity=False) as v, v.connect() as hand:
        res = grasps.force_closure_grasp(hand, (0.0, 0.09), 0.02, lift=0.0)
        assert res.held is False and res.tips_blocked is False
        assert res.peak_force is None and res.object_shift is None and res.command_peak_force > 0.1
        # N, on the left fingertip. Enough to break the motors' detents when the trigger frees
        # the finger: cogging (0.004 N m) + static friction (0.0024 N m) hold up to about
        # 0.0064 N m per motor, which 0.3 N (0.004-0.006 N m on the motors here) does not always exceed once
        # the finger has come to rest (then nothing moves and nothing fires: seen at load 11).
        v.set_external_force(0, [-1.0, 0.0])
        res = grasps.smack_and_snatch(hand, reach=0.09, stroke=0.02, speed=0.2, lift=0.0)
        assert res.metrics["fired"] == [True, False]
        assert res.time_to_trigger is not None and 0.0 < res.time_to_trigger < 0.3
