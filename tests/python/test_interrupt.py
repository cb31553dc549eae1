"""Ctrl-C stops Hand.run() on every backend within 0.1 s and leaves the fingers limp."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

import qddhand as qh


def _open(kind: str):
    if kind == "internal":
        h = qh.Hand.simulated()
        return h, h.close
    if kind == "mujoco":
        pytest.importorskip("mujoco")
        h = qh.Hand.simulated(world="mujoco")
        return h, h.close
    from qddhand.virtual import VirtualHand

    vh = VirtualHand().start()
    h = vh.connect()

    def close() -> None:
        h.close()
        vh.stop()

    return h, close


@pytest.mark.parametrize("kind", ["internal", "mujoco", "virtual"])
def test_ctrl_c_stops_a_long_run_and_idles_the_fingers(kind):
    hand, close = _open(kind)
    try:
        hand.left.joint_impedance(hand.left.state.theta, 0.3, 0.01)
        hand.step()
        delay = 0.3
        timer = threading.Timer(delay, lambda: os.kill(os.getpid(), signal.SIGINT))
        t0 = time.monotonic()
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            hand.run(1e4)  # hours of hand time, or of waiting on real fingers
        elapsed = time.monotonic() - t0
        timer.cancel()
        assert elapsed < delay + 0.1, elapsed
        hand.step()
        assert hand.left.state.mode == 0 and hand.right.state.mode == 0
        np.testing.assert_array_equal(np.isnan(hand.left.state.theta_desired), [True, True])
    finally:
        close()
