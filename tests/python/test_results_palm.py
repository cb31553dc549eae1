"""Results R14-R15 in the MuJoCo world (quick runs): each passes its SPEC criterion, and the
metrics behind the verdict say what the criterion says."""

from qddhand import results


def _run(rid):
    res = results.get(rid)(quick=True)
    assert res.passed, f"{rid}: {res.metrics}"
    return res.metrics


def test_r14_pencil_slides_against_the_palm():
    m = _run("R14")
    assert m["slide_mm"] > 3.0 and m["held"]
    # The card: this hand cannot bring its fingertips within a card's length of the palm, so
    # R14 reports why instead of claiming a slide. Elbow-out, theta2's limit keeps the tips
    # above the card's far end (face pinch and edge pinch both leave a gap to the palm);
    # elbow-in, the elbow would cross the card's plane long before.
    card = m["card"]
    assert card["reachable"] is False
    assert card["tip_y_min_elbow_out_mm"] > card["card_length_along_y_mm"]
    assert card["palm_gap_face_pinch_mm"] > card["palm_gap_edge_pinch_mm"] > 3.0
    assert card["tip_y_min_elbow_in_clear_mm"] > card["card_length_along_y_mm"] + 20.0
    # ... and the simulated attempt agrees: the tips stop at theta2's limit above the card's
    # end, the palm never touches it, nothing slides.
    assert card["attempt_tip_y_lowest_mm"] > card["card_length_along_y_mm"] + 1.5
    assert card["attempt_theta2_lowest_rad"] < card["theta2_min_rad"] + 0.05
    assert card["attempt_palm_force_max_n"] == 0.0 and abs(card["attempt_slide_mm"]) < 1.0


def test_r15_coin_ends_between_the_fingertips():
    m = _run("R15")
    case = m["wait_15mm_below"]
    assert case["held"] and case["between_tips"] and case["table_force_n"] == 0.0
    assert case["left_force_n"] > 0.0 and case["right_force_n"] > 0.0
