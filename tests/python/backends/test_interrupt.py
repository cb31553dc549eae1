"""Ctrl-C stops Hand.run() on every backend within 0.1 s and leaves the fingers limp.

The test sends itself SIGINT, so it installs the handler it relies on
(``signal.default_int_handler``) and restores the old one afterwards: a process started in the
background by a non-interactive shell (``cmd &`` in a script, ``nohup``, some CI runners)
inherits SIGINT as ignored, and Python then installs no KeyboardInterrupt handler at all."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

import qddhand as qh

DELAY = 0.3  # s of wall time from the start of run() to the Ctrl-C
# The run the Ctrl-C stops, in s of hand time: long enough that only the interrupt ends it, and
# bounded, so that a lost interrupt fails ("DID NOT RAISE") instead of waiting. The virtual hand
# keeps real time: 30 s, 100 times DELAY. The simulators compute 20-60 s of hand time per second
# here (6-17 s had passed at the Ctrl-C): 600 s is 10-30 s of computing, and still three times
# DELAY on a machine ten times as fast.
LONG_RUN = {"internal": 600.0, "mujoco": 600.0, "virtual": 30.0}
# Wall time from the signal to run() raising: the claim is about wall time (a person's Ctrl-C),
# 0.1 s (README, Hand.run): run() calls the backend in 50 ms chunks of hand time and sees the
# interrupt between two (at most one chunk: 50 ms of real time on the virtual hand, a few ms of
# computing on a simulator), then sends both fingers idle (over serial a request/reply each).
# Measured here in 17 runs started as background jobs (SIGINT inherited ignored) beside two
# CPU-bound processes, load average 6-12 on the 2 cores: 3-57 ms on the virtual hand, 0-20 ms on
# the simulators. What a loaded scheduler adds is the main thread waiting for a core after the
# chunk, a few of its 24 ms scheduling periods at worst, so the bound is the claim plus 0.1 s.
# It is counted from the signal, not from the timer's start: how late a starved timer thread
# wakes up is not run()'s latency.
STOP_BOUND = 0.1 + 0.1  # s


@pytest.fixture
def ctrl_c_raises():
    """SIGINT raises KeyboardInterrupt during the test, whatever disposition pytest inherited."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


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
def test_ctrl_c_stops_a_long_run_and_idles_the_fingers(kind, ctrl_c_raises):
    hand, close = _open(kind)
    sent = []

    def ctrl_c() -> None:
        sent.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(DELAY, ctrl_c)
    try:
        hand.left.joint_impedance(hand.left.state.theta, 0.3, 0.01)
        hand.step()
        t_start = hand.t
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            hand.run(LONG_RUN[kind])
        stopped = time.monotonic()
        assert sent, "KeyboardInterrupt before the Ctrl-C was sent"
        latency = stopped - sent[0]
        print(f"{kind}: run() raised {latency * 1e3:.0f} ms after the signal, "
              f"{hand.t - t_start:.3f} s of hand time into the run")
        assert latency < STOP_BOUND, latency
        hand.step()
        assert hand.left.state.mode == 0 and hand.right.state.mode == 0
        np.testing.assert_array_equal(np.isnan(hand.left.state.theta_desired), [True, True])
    finally:
        timer.cancel()
        close()
