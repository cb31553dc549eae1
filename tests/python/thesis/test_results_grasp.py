"""Results R7-R13 in the MuJoCo world (quick runs): each passes its criterion (docs/hand.md), and the
metrics behind the verdict say what the criterion says."""

import json

import pytest

from qddhand import cli, results


def _run(rid):
    res = results.get(rid)(quick=True)
    assert res.passed, f"{rid}: {res.metrics}"
    return res.metrics


def test_r7_objects_held_by_friction():
    m = _run("R7")
    for name in ("ball", "box"):
        assert m[name]["held"] and abs(m[name]["shift_mm"]) <= m[name]["sag_tolerance_mm"]


def test_r8_force_limit_keeps_fragile_objects_whole_and_matters():
    m = _run("R8")
    for name in ("chip", "egg"):
        assert m[name]["peak_force_n"] <= m[name]["limit_n"] + m[name]["tolerance_n"]
        assert not m[name]["broken"]
        assert m[name]["unlimited_broken"]  # the same grasp without the limit breaks it
        assert m[name]["unlimited_peak_force_n"] > m[name]["break_force_n"]


def test_r9_form_closure_holds_beyond_friction():
    m = _run("R9")
    assert min(abs(p[0]) + abs(p[1]) for p in m["pulls_n"]) > m["friction_could_hold_n"]
    assert m["max_move_mm"] < 10.0


def test_r10_pliers_wrench():
    assert _run("R10")["kept_throughout"]


def test_r11_smack_and_snatch():
    m = _run("R11")
    balls = [v for k, v in m.items() if k.startswith("ball")]
    assert len(balls) >= 2 and all(v["held"] and v["fired_before_bottom"] for v in balls)
    eggs = [v for k, v in m.items() if k.startswith("egg")]
    assert eggs and all(v["egg_mm"] == [44.0, 57.0] for v in eggs)  # a hen's egg
    # Unbroken: the closing impact stays under the break force; the trigger fired on the way down.
    assert all(v["held"] and v["fired_before_bottom"] and v["peak_force_n"] < v["break_force_n"]
               for v in eggs)


def test_r12_ball_rotates_and_translates():
    m = _run("R12")
    rot = [v for k, v in m.items() if k.startswith("rotate")]
    # Rolling without slip at both contacts (the tip centres' rolling plus the tips' own turn
    # with the distal links), to within a tenth; the tip-centre estimate alone is exceeded.
    assert rot and all(abs(v["slip"]) <= 0.1 for v in rot)
    assert all(v["ratio"] > 1.0 for v in rot)
    # And it moves with its contact points (tip centres plus their surfaces' roll), to a tenth.
    tr = [v for k, v in m.items() if k.startswith("translate")]
    assert tr and all(abs(v["slip"]) <= 0.1 and v["translation_mm"] > 0 for v in tr)


def test_r13_cylinder_turns():
    m = _run("R13")
    s = m["screwdriver"]
    # The way the pressing strokes roll it (negative), by the no-slip angle of the tips' motion
    # while both touch it (tip centres plus the tips' own turn), to within a tenth.
    assert s["rolling_estimate_rad"] < 0 and s["turn_rad"] < 0
    assert abs(s["slip"]) <= 0.1 and s["no_slip_rad"] < 0


def test_cli_reproduce_json(capsys):
    rc = cli.main(["reproduce", "R7", "--json", "--quick"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["id"] == "R7" and out["passed"] is True


@pytest.mark.parametrize("rid", ["R7", "R8", "R9", "R10", "R11", "R12", "R13", "R14", "R15"])
def test_world_results_pass_for_another_noise_seed(rid):
    """The grasps are tuned with seed 0; another seed's sensor noise must pass as well (R8's
    card broke for other seeds while the force limit also capped the damping)."""
    res = results.get(rid)(quick=True, seed=1)
    assert res.passed, f"{rid} seed 1: {res.metrics}"
