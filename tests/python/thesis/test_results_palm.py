"""Results R14-R15 in the MuJoCo world (quick runs) on the default hand: elbows out, the
theta2 > 0 branch, the tau* special case on. Each passes its criterion (docs/hand.md), and the metrics
behind the verdict agree with the physics of the task."""

import math

import pytest

from qddhand import HandConfig, results
from qddhand.world import objects as ob
from qddhand.world.palm_experiments import _PUSH


@pytest.fixture(scope="module")
def r14():
    res = results.get("R14")(quick=True)
    assert res.passed, res.metrics
    return res.metrics


@pytest.fixture(scope="module")
def r15():
    res = results.get("R15")(quick=True)
    assert res.passed, res.metrics
    return res.metrics


def _default_hand(m):
    cfg = HandConfig.thesis()
    assert cfg.hand.elbows_out and cfg.control.special_case  # the defaults...
    assert m["hand"]["elbows_out"] and m["hand"]["special_case"]  # ...are what ran


@pytest.mark.parametrize("name", ["pencil", "card"])
def test_r14_object_slides_against_the_palm(r14, name):
    _default_hand(r14)
    p, row = _PUSH[name], r14[name]["push1"]
    lift, travel = p["lift"] * 1e3, p["travel"] * 1e3
    # Held against gravity off the palm first, still held after the push.
    assert row["lift_held"] and row["held"]
    # The fingertips went most of the way toward the palm; the palm stopped the object once it
    # had come down by the lift (plus < 0.5 mm of contact give), so it slid in the fingertips
    # by the rest: more than half the travel past the palm, and more than 3 mm.
    assert -travel - 0.5 < row["tip_move_mm"] < -0.7 * travel
    assert -(lift + 0.5) < row["object_move_mm"] < 0.0
    assert row["slide_mm"] == pytest.approx(row["object_move_mm"] - row["tip_move_mm"])
    assert row["slide_mm"] > max(3.0, 0.5 * (travel - lift))
    # The palm pushed: more than the object's weight (that is what made it slide).
    obj = ob.card(upright=True) if name == "card" else ob.pencil()
    assert row["palm_force_peak_n"] > obj.mass * 9.81
    # Gravity keeps it on the palm while the fingertips open and come back: it sits where it
    # sat after the grasp, within the fingers' compliance.
    assert abs(row["reset_error_mm"]) < 2.0
    # Default branch all along: theta2 stays well above the tau* threshold, which never fires.
    assert row["theta2_min_rad"] > r14["hand"]["theta2_threshold_rad"] and not row["tau_star_engaged"]


@pytest.mark.parametrize("name", ["pencil", "card"])
def test_r14_halving_the_x_stiffness_lowers_the_palm_force(r14, name):
    # The thesis's heuristic: half the squeeze, so less friction for the palm to overcome.
    assert r14[name]["push1"]["palm_force_peak_n"] < r14[name]["full_x_stiffness"]["palm_force_peak_n"]


def test_r14_card_stays_below_its_buckling_load(r14):
    card, p = r14["card"]["push1"], _PUSH["card"]
    # Break force: the Euler load of the card between the palm and the pinch at its longest
    # (pinch height after the lift), pinned ends, E = 3 GPa, 63 mm x 0.3 mm section.
    span = p["y"] + p["lift"]
    euler = math.pi ** 2 * 3e9 * (0.063 * 0.0003 ** 3 / 12) / span ** 2
    assert card["break_force_n"] == pytest.approx(euler)
    assert not card["broken"] and card["peak_force_n"] < card["break_force_n"]
    # At every instant the palm force stays below the Euler load of the span it compresses.
    assert card["palm_over_buckling_load"] < 1.0
    # The light touch is what saves it: the same push with the X stiffness not halved bends it.
    full = r14["card"]["full_x_stiffness"]
    assert full["broken"] and full["peak_force_n"] > card["break_force_n"]


def test_r15_coin_ends_between_the_fingertips(r15):
    _default_hand(r15)
    case = r15["wait_15mm_below"]
    assert case["held"] and case["between_tips"] and case["table_force_n"] == 0.0
    assert case["left_force_n"] > 0.0 and case["right_force_n"] > 0.0
    # Hand X is vertical: the lower (left) fingertip carries the upper one's push plus the
    # coin's weight along the coin's face normal.
    weight = ob.coin().mass * 9.81
    normal = case["left_force_n"] - case["right_force_n"]
    assert normal == pytest.approx(weight * math.cos(case["coin_turn_rad"]), rel=0.15)
    # Dragged toward the palm over the edge: it started 10 mm past the edge and is 12 mm in
    # radius, so its disc is past the edge (to within 1 mm) before the hand backs away.
    assert case["coin_moved_mm"][1] < -(10.0 + 12.0 - 1.0)
    # Both fingers on the default branch, tau* on and never needed.
    assert case["theta2_min_rad"] > r15["hand"]["theta2_threshold_rad"] and not case["tau_star_engaged"]
