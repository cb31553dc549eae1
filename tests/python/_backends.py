"""The three backends every cross-backend test opens the same way (backends/test_conformance.py,
recording/test_recording.py): the internal simulated hand, the MuJoCo world (no object) and the
virtual hand (the firmware behind pseudo-terminals, over the serial link); gravity off, both
fingers at rest at START."""

from __future__ import annotations

import numpy as np
import pytest

import qddhand as qh

BACKENDS = ("internal", "mujoco", "virtual")
START = np.array([np.pi / 2, np.pi / 4])  # rad: where every finger starts


def open_hand(kind: str):
    """(hand, closer) for one backend."""
    if kind == "internal":
        hand = qh.Hand.simulated(gravity=False, theta0=START)
        return hand, hand.close
    if kind == "mujoco":
        pytest.importorskip("mujoco")
        hand = qh.Hand.simulated(world="mujoco", gravity=0.0, theta0=START)
        return hand, hand.close
    from qddhand.virtual import VirtualHand

    vh = VirtualHand(gravity=False).start()
    try:
        hand = vh.connect()
    except BaseException:
        vh.stop()
        raise

    def close() -> None:
        hand.close()
        vh.stop()

    # The virtual fingers start at rest at the plant's START pose.
    np.testing.assert_allclose(hand.left.state.theta, START, atol=2e-3)
    return hand, close
