"""The link through a byte-level fault proxy (qddhand.faultline) at 0.1 %, 1 % and 5 % of the
bytes damaged in both directions (flips, drops, duplicates, truncations), and fingers that
vanish or go silent.

What must hold at every rate: no damaged command reaches the firmware (every valid frame the
proxy delivered is one the client wrote), the receivers' counters equal what the proxy
delivered, and the link recovers once the noise stops. At 0.1 % and 1 %, connect and every
command succeed. A finger that goes silent is reported, by name, within its watchdog period.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

import qddhand as qh
from qddhand import paths
from qddhand.faultline import FaultProxy
from qddhand.remote import (DisconnectedError, FingerLostError, LatchedFaultWarning,
                            LinkTimeoutError)
from qddhand.virtual import VirtualHand

K, B = 0.5, 0.01  # joint stiffness (N m/rad) and damping (N m s/rad): a gentle hold
HOME = np.array([1.2, 0.6])  # rad, inside the joint limits


def _quiet(hand):
    """Stops all traffic (idle, no heartbeat, no telemetry) and lets the line drain, so that
    both ends' counters are final."""
    for f in hand.backend.fingers:
        f.finger_port.set_idle()
    hand.set_heartbeat(False)
    for f in hand.backend.fingers:
        f.set_telemetry(0.0)
    time.sleep(0.15)


def _crc_residual_bound(damaged: int, p: float = 1e-3) -> int:
    """Smallest n that more than n of `damaged` frames pass CRC-16 (2^-16 each) has a
    probability below p (Poisson)."""
    lam = damaged / 65536.0
    n, term = 0, math.exp(-lam)
    cdf = term
    while 1.0 - cdf >= p:
        n += 1
        term *= lam / n
        cdf += term
    return n


def _check_counters(vh, proxies, hand):
    """The firmware's and the client's frame counters equal what the proxy delivered."""
    for side, (proxy, link) in enumerate(zip(proxies, hand.backend.fingers)):
        line = proxy.stats()
        dev = vh.stats(side)
        down, up = line["to_device"], line["to_host"]
        # Nothing damaged passed as a frame, but for CRC-16's residual: a damaged frame decodes
        # with probability 2^-16. At 5 % per byte the host gets 9000-15000 damaged frames in a
        # run (more on a loaded host, whose run lasts longer): 0.14-0.23 forged ones expected,
        # and one was seen at load 11. So the count is bounded by the Poisson tail of that
        # expectation (exceeded with probability under 1e-3): 2 or 3 there, 1 towards the
        # device (~250 damaged commands).
        for d in (down, up):
            assert d.forged <= _crc_residual_bound(d.bad_out), d
        assert dev["rx_ok"] == down.valid_out
        assert dev["rx_bad_crc"] + dev["rx_bad_frame"] == down.bad_out
        cl = link.stats()
        assert cl["frames_rx"] == up.valid_out
        # A forged frame (CRC passed) may still fail the client's payload check and count as
        # bad there too (12559 against the proxy's 12558 with one forged, at load 11).
        assert up.bad_out <= cl["bad_frames"] <= up.bad_out + up.forged
        # Commands the firmware applied: never more than the valid command frames it got.
        commands = sum(n for t, n in down.valid_types.items() if 0x10 <= t < 0x80)
        assert dev["commands_applied"] <= commands
    return [p.stats() for p in proxies]


@pytest.mark.parametrize("rate", [0.001, 0.01, 0.05])
def test_a_noisy_line_never_applies_damage_and_recovers(rate):
    with VirtualHand() as vh, FaultProxy(vh.ports[0], seed=11) as pl, \
            FaultProxy(vh.ports[1], seed=12) as pr:
        noisy_connect = rate <= 0.01  # the issue asks for connect at 1 %
        pl.rate = pr.rate = rate if noisy_connect else 0.0
        hand = qh.Hand.connect(pl.port, pr.port, config=vh.config)
        try:
            pl.rate = pr.rate = rate
            sent = timeouts = refusals = lost = faults = 0
            for k in range(40):
                theta = HOME + 0.01 * np.sin([k, k + 1.0])  # a distinct command each time
                for finger in hand.fingers:
                    try:
                        finger.joint_impedance(theta, K, B)
                        sent += 1
                    except LinkTimeoutError:
                        timeouts += 1
                    except qh.CommandRefusedError:  # a watchdog trip at 5 % (lost heartbeats)
                        refusals += 1
                try:
                    hand.run(0.01)
                except FingerLostError:
                    lost += 1
                except qh.FingerFaultError:
                    faults += 1
            if rate <= 0.01:
                # Every command and every step went through (re-sends with the same seq).
                assert (timeouts, refusals, lost, faults) == (0, 0, 0, 0)
                # A path longer than the ring streams through the noise, in order. The feeder
                # is stop-and-wait: a segment per round trip through both proxies, and at 1 %
                # per byte about a third of them need a re-send 20 ms later (a 32-byte append
                # or its 10-byte Ack damaged), some 7 ms a segment on average. Segments of
                # 10 ms left no margin for a loaded host's longer round trips (the ring ran
                # dry at load average 8, the path half played); at 30 ms a segment, the ring
                # (8 of them) holds 240 ms, and the host has about 20 ms to spare per segment.
                f = hand.left
                x0 = f.state.x
                pts = x0 + np.c_[np.linspace(0, 0.004, 24), np.zeros(24)]
                path = paths.polyline(pts, 0.03)  # 24 segments of 30 ms; the ring holds 8
                duration = f.follow(path, 300.0, 3.0)
                hand.run(duration + 0.05)
                st = f.state
                assert st.x_desired == pytest.approx(pts[-1], abs=1e-6)
                assert hand.backend.fingers[0].stats()["feed_underruns"] == 0
            stats = {s: p.stats() for s, p in (("left", pl), ("right", pr))}
            assert all(s["to_device"].damaged() > 0 and s["to_host"].damaged() > 0
                       for s in stats.values())
            # Quiet line again: everything works at once, with no re-send needed. A re-send
            # that a loaded host makes anyway (a reply later than the adaptive re-send interval,
            # srtt + 4 rttvar: seen once at load average 9-10) reaches a device that applied the
            # original, which counts it as a duplicate and applies nothing: so the re-sends on
            # the quiet line are exactly the device's duplicates, and none made up for a loss.
            pl.rate = pr.rate = 0.0
            time.sleep(0.05)
            hand.clear_faults()
            hand.run(0.05)  # a re-send still in flight lands before the counts are taken
            resends = [f.stats()["resends"] for f in hand.backend.fingers]
            duplicates = [vh.stats(side)["rx_duplicate"] for side in (0, 1)]
            for k in range(10):
                for finger in hand.fingers:
                    finger.joint_impedance(HOME, K, B)
                hand.run(0.01)
            lost_before = [f.stats()["telemetry_lost"] for f in hand.backend.fingers]
            hand.run(0.3)
            assert [f.stats()["telemetry_lost"] for f in hand.backend.fingers] == lost_before
            resent = [f.stats()["resends"] - r for f, r in zip(hand.backend.fingers, resends)]
            assert resent == [vh.stats(side)["rx_duplicate"] - d
                              for side, d in zip((0, 1), duplicates)], resent
            _quiet(hand)
            _check_counters(vh, (pl, pr), hand)
            print(f"rate {rate:.3f}: {sent} commands applied, {timeouts} timeouts, "
                  f"{refusals} refused, {lost} lost, {faults} faults; damaged bytes "
                  + ", ".join(f"{s} {v['to_device'].damaged()}/{v['to_host'].damaged()}"
                              for s, v in stats.items()))
        finally:
            hand.close()


def test_connect_succeeds_at_one_percent_byte_errors():
    with VirtualHand() as vh, FaultProxy(vh.ports[0], rate=0.01, seed=3) as pl, \
            FaultProxy(vh.ports[1], rate=0.01, seed=4) as pr:
        for attempt in range(5):
            t0 = time.monotonic()
            with qh.Hand.connect(pl.port, pr.port, config=vh.config, clear_faults=True) as hand:
                hand.left.joint_impedance(HOME, K, B)
                hand.run(0.02)
                assert hand.left.state.mode == 1
            # Wall time (how long a user waits for connect): at 1 % per byte a Hello or its
            # reply is damaged now and then and sent again after the 0.5 s timeout: 5 s is ten
            # such re-sends, beyond what a loaded scheduler adds (tens of ms at load 10).
            assert time.monotonic() - t0 < 5.0, f"connect {attempt} took too long"


@pytest.mark.parametrize("watchdog", [0.1, 0.2, 0.5])
def test_a_silent_finger_is_reported_by_name_within_its_watchdog_period(watchdog):
    cfg = qh.HandConfig()
    cfg.set("control.watchdog_timeout", watchdog)
    with VirtualHand(cfg) as vh, FaultProxy(vh.ports[0], rate=0.0) as pl, \
            FaultProxy(vh.ports[1], rate=0.0) as pr:
        hand = qh.Hand.connect(pl.port, pr.port, config=vh.config)
        try:
            assert hand.config.control.watchdog_timeout == pytest.approx(watchdog)
            hand.run(0.05)
            assert hand.right.state.age < 0.05
            pr.unplugged = True  # the right finger's cable pulled: no error, just silence
            t0 = time.monotonic()
            with pytest.raises(FingerLostError, match=r"^right finger \(.*no telemetry for"):
                hand.run(5.0)
            detect = time.monotonic() - t0
            # Wall time, as the claim is: the client judges silence on the host's clock. Within
            # one watchdog period of the last frame, plus the 10 ms liveness poll, plus the
            # scheduling noise of the poll's thread and the main thread's wake-up: 4-10 ms over
            # the watchdog measured here at load average 10 on the 2 cores, so 50 ms in all.
            assert detect <= watchdog + 0.05, detect
            with pytest.raises(FingerLostError, match="right finger"):
                hand.right.state
            assert hand.left.state.mode == 0  # the other finger is fine
            last = hand.backend.fingers[1].last_state()
            assert last.age > watchdog
            print(f"silent finger detected after {detect * 1e3:.0f} ms "
                  f"(watchdog {watchdog * 1e3:.0f} ms)")
            pr.unplugged = False  # plugged back in: it reports again
            time.sleep(0.05)
            assert hand.right.state.age < 0.05
        finally:
            hand.close()


def test_a_vanished_device_raises_disconnected_naming_the_finger():
    vh = VirtualHand().start()
    hand = vh.connect()
    try:
        hand.run(0.02)
        vh.stop()  # both ptys closed: a hang-up
        with pytest.raises(DisconnectedError, match=r"^(left|right) finger \("):
            hand.run(1.0)
        with pytest.raises(DisconnectedError):
            hand.left.state
    finally:
        hand.close()
        vh.stop()


def test_connect_reports_faults_latched_before_the_session_and_clears_them_on_request():
    with VirtualHand() as vh:
        hand = vh.connect()
        hand.left.joint_impedance(HOME, K, B)
        hand.run(0.02)
        hand.backend.fingers[0].set_heartbeat(False)
        hand.backend.fingers[1].set_heartbeat(False)
        # The host "vanishes" without a goodbye: the device's watchdog trips.
        with pytest.raises(qh.FingerFaultError, match="left finger .*watchdog"):
            hand.run(hand.config.control.watchdog_timeout + 0.05)
        hand.close()
        with pytest.warns(LatchedFaultWarning, match=r"left finger .*watchdog.*clear_faults"):
            again = vh.connect()
        with again:
            assert again.faults == {"left": ["watchdog"], "right": []}
            with pytest.raises(qh.CommandRefusedError, match="watchdog"):
                again.left.joint_impedance(HOME, K, B)
            again.clear_faults()
            again.step()
            again.left.joint_impedance(HOME, K, B)
        with vh.connect(clear_faults=True) as third:  # nothing latched now: no warning
            assert third.faults == {"left": [], "right": []}
