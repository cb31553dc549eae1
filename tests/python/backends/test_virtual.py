"""The serial link end to end against the virtual hand (firmware + plant behind ptys) and
against scripted fake devices: bad frames are counted and never applied, the client raises
clear exceptions within bounded time (vanished device, silence, version mismatch, CRC errors),
telemetry at 1 kHz arrives complete at 921600 baud, registers and MCU trajectories work."""

import math
import os
import struct
import threading
import time

import numpy as np
import pytest

import qddhand as qh
from qddhand import _core, paths
from qddhand.remote import (DeviceRefusedError, DisconnectedError, LinkError, LinkTimeoutError,
                            VersionMismatchError)
from qddhand.virtual import VirtualHand

BYTE_TIME = 10 / 921600  # s per byte at 921600 baud, 8N1
JOINT = 0x11
HELLO, HELLO_REPLY, TELEMETRY = 0x01, 0x81, 0xC0


@pytest.fixture
def vh():
    with VirtualHand() as v:
        yield v


def _joint_payload(theta_d=(1.6, 0.9), k=(0.5, 0.5), b=(0.01, 0.01)):
    return struct.pack("<6f", *theta_d, *k, *b)


def test_protocol_frames_round_trip_and_reject_bad_crc():
    wire = _core.protocol_encode(JOINT, 513, _joint_payload())
    assert wire[0] == 0 and wire[-1] == 0 and 0 not in wire[1:-1]  # a delimiter each side
    assert len(wire) == _core.PROTOCOL_WIRE_SIZES["joint_impedance"]
    assert _core.protocol_decode(wire) == (JOINT, 513, _joint_payload())
    bad = bytearray(wire)
    bad[5] ^= 0x10
    with pytest.raises(ValueError):
        _core.protocol_decode(bytes(bad))


def test_bad_frames_are_counted_and_never_applied(vh):
    f = _core.SerialFinger(vh.ports[0])
    try:
        f.ping()
        time.sleep(0.01)  # the counters are published once per impedance period
        before = vh.stats(0)
        good = _core.protocol_encode(JOINT, 700, _joint_payload())
        sent_bad = 0
        for i in range(len(good) - 1):  # every single-byte corruption
            bad = bytearray(good)
            bad[i] ^= 0x5A
            f.send_raw(bytes(bad))
            sent_bad += 1
        for k in range(2, len(good) - 1, 3):  # truncations (past the leading delimiter)
            f.send_raw(good[:k] + b"\x00")
            sent_bad += 1
        noise = np.random.default_rng(3).integers(0, 256, 4000, dtype=np.uint8).tobytes()
        f.send_raw(noise + b"\x00")
        f.ping()  # everything before it has been served once the pong is back
        time.sleep(0.05)
        after = vh.stats(0)
        bad = sum(after[k] - before[k] for k in ("rx_bad_crc", "rx_bad_frame", "rx_bad_payload"))
        assert bad >= sent_bad
        assert after["commands_applied"] == before["commands_applied"]
        assert f.state().mode == 0  # still idle
        assert f.telemetry()["rx_bad"] >= sent_bad  # reported in telemetry too
        f.finger_port.set_joint_impedance([1.6, 0.9], [0.5, 0.5], [0.01, 0.01])  # link works
        assert f.wait_ack(f.last_seq, 0.5).mode == 1
    finally:
        f.close()


def test_telemetry_at_1khz_arrives_complete(vh):
    f = _core.SerialFinger(vh.ports[0], telemetry_rate=1000.0)
    try:
        f.start_recording()
        time.sleep(1.0)
        rec = f.stop_recording()
        n = len(rec["t"])
        # Complete: one frame per ms of the device's clock, none missing, none lost or damaged.
        np.testing.assert_allclose(np.diff(rec["t"]), 1e-3, atol=1e-6)
        # The second of wall time holds at most a second of device time (the virtual hand never
        # runs ahead of the wall clock; its catch-up window is 20 ms) and, while it keeps real
        # time, about that; a loaded host slows it (README, "Known limitations"), so the floor
        # only asks for half.
        assert 500 <= n <= 1050
        assert f.stats()["telemetry_lost"] == 0
        assert f.stats()["bad_frames"] == 0
        assert vh.stats(0)["tx_dropped"] == 0
    finally:
        f.close()


def test_client_survives_the_device_vanishing(vh):
    hand = vh.connect()
    hand.left.joint_impedance(hand.left.state.theta, 0.5, 0.01)
    vh.stop()
    t0 = time.monotonic()
    with pytest.raises(DisconnectedError):
        for _ in range(100):
            hand.left.joint_impedance([1.6, 0.9], 0.5, 0.01)
            time.sleep(0.01)
    with pytest.raises(LinkError):
        hand.run(0.5)
    # Wall time: how long a program waits to learn that its device is gone. The pty's hang-up
    # is seen by the next command; were it missed, the loop's 100 commands would take 1 s and
    # each could wait its 0.5 s reply timeout once, so 2 s is the bound, far above what a loaded
    # scheduler adds (tens of ms at load 10).
    assert time.monotonic() - t0 < 2.0
    hand.close()
    hand.close()


@pytest.mark.parametrize("impairment", ["corrupt_rate", "drop_rate"])
def test_impaired_link_counts_bad_frames_and_keeps_running(impairment):
    with VirtualHand(**{impairment: 2e-3}, seed=5) as v:
        f = _core.SerialFinger(v.ports[0], timeout=0.3)
        try:
            time.sleep(0.5)
            st = f.stats()
            # ~71 B per telemetry frame: P(frame hit) ~ 13 %; each is caught by COBS or CRC
            assert st["bad_frames"] > 10
            assert st["telemetry_lost"] >= st["bad_frames"] // 2
            counter = "bytes_corrupted" if impairment == "corrupt_rate" else "bytes_dropped"
            assert v.stats(0)[counter] > 0
            assert np.all(np.isfinite(f.state().theta))
        finally:
            f.close()


def test_idempotent_commands_are_resent_over_a_noisy_line():
    """2e-3 corrupted bytes: ~8 % of command/ack pairs are lost; with 3 re-sends every one of
    40 setpoints gets through (P(fail) ~ 4e-5 each) and the device applied each at least once."""
    with VirtualHand(corrupt_rate=2e-3, seed=11) as v:
        f = _core.SerialFinger(v.ports[0], timeout=0.05, retries=3)
        try:
            for i in range(40):
                f.finger_port.set_joint_impedance([1.6, 0.9 + 1e-3 * i], [0.5, 0.5], [0.01, 0.01])
            f.finger_port.set_idle()
            time.sleep(0.01)
            assert v.stats(0)["commands_applied"] >= 41
        finally:
            f.close()


def test_registers_follow_the_field_table(vh):
    with vh.connect() as hand:
        backend = hand.backend
        assert backend.port(0).get_param("control.safe_damping") == pytest.approx(0.02)
        assert backend.port(0).set_param("control.safe_damping", 0.03) == pytest.approx(0.03)
        assert backend.port(0).get_param("control.safe_damping") == pytest.approx(0.03)
        with pytest.raises(DeviceRefusedError,
                           match=r"set_param control.safe_damping: refused: negative"):
            backend.port(0).set_param("control.safe_damping", -1.0)  # rule: >= 0
        with pytest.raises(ValueError):
            backend.port(0).set_param("no.such_field", 1.0)
        hand.left.joint_impedance(hand.left.state.theta, 0.5, 0.01)
        with pytest.raises(DeviceRefusedError, match="refused: wrong_mode"):  # only while idle
            backend.port(0).set_param("control.safe_damping", 0.04)


def test_trajectory_runs_on_the_mcu(vh):
    with vh.connect() as hand:
        c = np.array([0.0, 0.06])
        r = 0.02
        hand.left.follow(paths.concat(paths.line(c + [r, 0.0], 0.3),
                                      paths.circle(c, r, 0.0, 2 * math.pi, 1.0)),
                         stiffness=400.0, damping=4.0)
        hand.run(0.4)
        with hand.record() as rec:
            hand.run(0.8)
        x = rec.data["left.x"]
        dist = np.linalg.norm(x - c, axis=1)
        assert np.all(np.abs(dist - r) < 0.01)  # R4 (docs/hand.md): tracking error < 1 cm
        angles = np.unwrap(np.arctan2(x[:, 1] - c[1], x[:, 0] - c[0]))
        assert angles[-1] - angles[0] > 0.6 * 2 * math.pi * 0.8  # it goes round


class FakeDevice:
    """A scripted device on a pty: answers Hello with `reply(seq, payload)` frames."""

    def __init__(self, reply):
        self.master, slave = os.openpty()
        self.path = os.ttyname(slave)
        self._slave = slave
        self._reply = reply
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        buf = b""
        os.set_blocking(self.master, False)
        while not self._stop:
            try:
                buf += os.read(self.master, 4096)
            except (BlockingIOError, OSError):
                time.sleep(0.002)
                continue
            while b"\x00" in buf:
                frame, buf = buf.split(b"\x00", 1)
                if not frame:
                    continue
                try:
                    t, seq, payload = _core.protocol_decode(frame)
                except ValueError:
                    continue
                for out in self._reply(t, seq, payload):
                    os.write(self.master, out)

    def close(self):
        self._stop = True
        self._thread.join(1.0)
        os.close(self.master)
        os.close(self._slave)


def _hello_reply(seq, payload, version=_core.PROTOCOL_VERSION, finger=0):
    _, session = struct.unpack("<HI", payload)
    body = struct.pack("<HIBIHfI", version, 0x000200, finger, session,
                       len(qh.HandConfig.field_names()), 1000.0, 0)
    return _core.protocol_encode(HELLO_REPLY, seq, body)


def test_version_mismatch_raises():
    dev = FakeDevice(lambda t, seq, p: [_hello_reply(seq, p, version=99)] if t == HELLO else [])
    try:
        with pytest.raises(VersionMismatchError):
            _core.SerialFinger(dev.path, timeout=0.3)
    finally:
        dev.close()


@pytest.mark.parametrize("detail, named", [(0, "version 3 or older"), (3, "version 3,")])
def test_an_older_firmware_is_named(detail, named):
    """A device of another protocol refuses the Hello with Error version_mismatch; from version
    4 on its detail byte carries the device's version (a version-3 device sends 0), and connect
    says which side is older and what to do."""
    error, version_mismatch = 0xE0, 11  # Status::kVersionMismatch
    dev = FakeDevice(lambda t, seq, p: [_core.protocol_encode(error, seq, bytes(
        [HELLO, version_mismatch, detail]))] if t == HELLO else [])
    try:
        with pytest.raises(VersionMismatchError, match=f"protocol {named}") as e:
            _core.SerialFinger(dev.path, timeout=0.3)
        assert f"this client speaks {_core.PROTOCOL_VERSION}" in str(e.value)
        assert "flash the firmware" in str(e.value)
    finally:
        dev.close()


def test_silent_device_times_out_within_its_bound():
    dev = FakeDevice(lambda t, seq, p: [])
    try:
        t0 = time.monotonic()
        with pytest.raises(LinkTimeoutError):
            _core.SerialFinger(dev.path, timeout=0.2)
        # Wall time, as a timeout is: the Hello is sent up to 3 times, 0.2 s each, and 0.3 s is
        # left for opening the port and the threads' scheduling on a loaded host (tens of ms
        # at load 10).
        assert time.monotonic() - t0 < 3 * 0.2 + 0.3
        assert issubclass(LinkTimeoutError, TimeoutError)
    finally:
        dev.close()


def test_corrupted_replies_are_counted_not_believed():
    def reply(t, seq, p):
        if t == HELLO:
            return [_hello_reply(seq, p)]
        ack = _core.protocol_encode(0x83, seq, bytes([t, 0, 0]))
        tel = bytearray(_core.protocol_encode(TELEMETRY, 1, bytes(62)))
        tel[10] ^= 0x01  # CRC must catch it
        return [ack, bytes(tel)]

    dev = FakeDevice(reply)
    try:
        f = _core.SerialFinger(dev.path, timeout=0.3, heartbeat=0.0)
        f.ping()
        time.sleep(0.05)
        assert f.stats()["bad_frames"] >= 2
        assert f.state() is None
        f.close()
    finally:
        dev.close()


def test_missing_port_is_a_clear_error():
    with pytest.raises(LinkError, match="cannot open"):
        qh.Hand.connect("/dev/does-not-exist-0", "/dev/does-not-exist-1")


def test_stiffness_trigger_fires_on_the_mcu():
    """Smack-and-snatch over the link: the MCU switches stiffness when the fingertip is pushed
    past the threshold; afterwards the stiff spring holds it near x0 (0.5 N / 300 N/m = 1.7 mm).
    Gravity off: a 20 N/m spring would sag 15 mm under the links' 0.3 N."""
    with VirtualHand(gravity=False) as v, v.connect() as hand:
        finger = hand.left
        finger.joint_impedance([1.6, 0.9], 0.8, 0.02)
        hand.run(0.3)
        x0 = finger.state.x.copy()
        finger.cartesian_impedance(x0, 20.0, 0.5)
        hand.run(0.1)
        finger.arm_trigger(0.003, x0, 300.0, 3.0)
        hand.run(0.05)
        assert finger.state.trigger_armed and not finger.state.trigger_fired
        v.set_external_force(0, [-0.5, 0.0])  # would push 25 mm against 20 N/m
        hand.run(0.6)
        st = finger.state
        assert st.trigger_fired and not st.trigger_armed
        assert np.linalg.norm(st.x - x0) < 0.003 + 0.5 / 300.0


def test_cli_prints_the_two_ports(capsys):
    from qddhand import virtual

    assert virtual.main(["--duration", "0.2"]) == 0
    out = capsys.readouterr().out
    lines = [l.split()[-1] for l in out.splitlines() if l.startswith(("left", "right"))]
    assert len(lines) == 2 and all(p.startswith("/dev/") for p in lines)


def test_injected_latency_delays_every_reply():
    """A 2 ms one-way latency makes no round trip shorter than 4 ms (a lower bound from
    causality, not a timing target)."""
    with VirtualHand(latency=0.002) as v:
        f = _core.SerialFinger(v.ports[0], telemetry_rate=0.0)
        try:
            rt = [f.ping() for _ in range(10)]
            assert min(rt) >= 0.004
        finally:
            f.close()


def test_state_reports_the_fingertip_force_its_torques_stand_for():
    """Over the link the host reconstructs the commanded fingertip force F = J^-T tau_joint.
    At rest it must be the spring force K (x_d - x) at the reported x, and, with no motor
    friction or cogging to hold the finger, answer a 0.5 N push along X (the tolerance: the
    telemetry's 1e-4 N m torque steps through J^-T, noise and the velocity filter)."""
    cfg = qh.HandConfig()
    cfg.motor.coulomb_friction = 0.0
    cfg.motor.static_friction = 0.0
    cfg.motor.cogging_amplitude = 0.0
    x_d, k = np.array([0.0, 0.07]), 300.0
    with VirtualHand(cfg, gravity=False) as v, v.connect() as hand:
        finger = hand.left
        finger.cartesian_impedance(x_d, k, 3.0)
        hand.run(0.4)
        v.set_external_force(0, [0.5, 0.0])
        hand.run(0.6)
        st = finger.state
        assert st.force == pytest.approx(k * (x_d - st.x), abs=0.03)
        assert st.force[0] == pytest.approx(-0.5, abs=0.03)


def test_follow_streams_a_path_longer_than_the_ring(vh):
    """A 40-segment circle (5x the 8-slot ring) plays through the firmware's ring, kept topped
    up by the client's feeder: every segment is sent once, none refused, the ring never runs
    dry, the target stays on the polygon (|x_d - c| between r cos(pi/40) and r, which a skipped
    segment's chord would break) and the fingertip within R4's 1 cm of the circle (docs/hand.md)."""
    n, r, c = 40, 0.02, np.array([0.0, 0.07])
    ang = np.linspace(0.0, 2 * math.pi, n + 1)
    ring = c + r * np.c_[np.cos(ang), np.sin(ang)]
    path = paths.concat(paths.line(ring[0], 0.3), paths.polyline(ring[1:], 0.05))
    assert len(path) == n + 1
    with vh.connect() as hand:
        finger = hand.left
        finger.joint_impedance([1.2, 0.6], 0.8, 0.02)
        hand.run(0.3)
        duration = finger.follow(path, stiffness=400.0, damping=4.0)
        with hand.record() as rec:
            hand.run(duration + 0.05)
        stats = hand.backend.link_stats(0)
        assert stats["feed_sent"] == len(path) - 8  # the first 8 went before TrajStart
        assert stats["feed_refused"] == 0 and stats["feed_underruns"] == 0
        t, x, x_d = rec.data["left.t"], rec.data["left.x"], rec.data["left.x_desired"]
        on_circle = t > t[0] + 0.35  # after the lead-in line and the first segment
        rad_d = np.linalg.norm(x_d[on_circle] - c, axis=1)
        assert np.all(rad_d >= r * math.cos(math.pi / n) - 1e-6)
        assert np.all(rad_d <= r + 1e-6)
        turn = np.unwrap(np.arctan2(x_d[on_circle, 1] - c[1], x_d[on_circle, 0] - c[0]))
        assert turn[-1] - turn[0] > 2 * math.pi * (1 - 2.0 / n)
        assert np.all(np.abs(np.linalg.norm(x[on_circle] - c, axis=1) - r) < 0.01)
        np.testing.assert_allclose(x_d[-1], ring[-1], atol=1e-6)


def test_impedance_rate_change_paces_telemetry_and_velocity(vh):
    """control.impedance_rate 1000 -> 500 Hz: telemetry (every tick) comes every 2 ms of
    device time, and the reported q_dot is the firmware's filtered difference quotient of the
    reported q over those 2 ms (v += dt/(tau + dt) ((q - q_prev)/dt - v)), not 1 ms (the virtual
    hand once kept its 1 ms FOC clock: q_dot read 0.497x the truth)."""
    with vh.connect() as hand:
        finger = hand.left
        assert hand.backend.port(0).set_param("control.impedance_rate", 500.0) == 500.0
        assert hand.period == pytest.approx(0.002)
        finger.joint_impedance(finger.state.theta, 0.5, 0.01)
        hand.run(0.1)
        finger.joint_impedance(finger.state.theta + [0.3, -0.3], 0.5, 0.01)
        with hand.record() as rec:
            hand.run(0.3)
        assert hand.backend.link_stats(0)["telemetry_lost"] == 0
    t, q, q_dot = rec.data["left.t"], rec.data["left.q"], rec.data["left.q_dot"]
    assert len(t) > 100
    np.testing.assert_allclose(np.diff(t), 0.002, atol=1e-6)
    tau = hand.config.control.velocity_filter
    alpha = 0.002 / (tau + 0.002)
    v = q_dot[0].copy()
    model = [v.copy()]
    for k in range(1, len(t)):
        v = v + alpha * ((q[k] - q[k - 1]) / 0.002 - v)
        model.append(v.copy())
    model = np.asarray(model)
    assert np.abs(q_dot).max() > 1.0  # it moved (rad/s at the motors)
    # float32 q (~5 rad): 5e-7 rad / 2 ms = 2.4e-4 rad/s per difference
    np.testing.assert_allclose(q_dot, model, atol=2e-3)


def test_refusals_name_the_command_and_are_command_refused_errors(vh):
    """A device refusal is a DeviceRefusedError, which is the contract's CommandRefusedError:
    the 5 m target is unreachable (|x_d| > l1 + l2), a looping path must fit the 8-slot ring,
    and a latched fault names itself and the remedy."""
    with vh.connect() as hand:
        assert issubclass(DeviceRefusedError, qh.hand.CommandRefusedError)
        with pytest.raises(qh.hand.CommandRefusedError,
                           match=r"^cartesian_impedance: refused: unreachable"):
            hand.left.cartesian_impedance([5.0, 0.0], 100.0, 1.0)
        assert hand.left.state.mode == 0  # nothing applied
        ring = paths.polyline(np.c_[np.zeros(9), np.linspace(0.06, 0.07, 9)], 0.05)
        with pytest.raises(DeviceRefusedError, match=r"^follow: a looping path must fit the ring: 9 segments.*buffer_too_small"):
            hand.left.follow(ring, 100.0, 1.0, loop=True)
        hand.left.joint_impedance(hand.left.state.theta, 0.5, 0.01)
        hand.set_heartbeat(False)
        with pytest.raises(qh.FingerFaultError, match="left finger .*watchdog"):
            hand.run(hand.config.control.watchdog_timeout + 0.05)
        assert "watchdog" in hand.left.faults
        with pytest.raises(DeviceRefusedError, match=r"refused: fault .*watchdog.*clear_faults"):
            hand.left.joint_impedance(hand.left.state.theta, 0.5, 0.01)
        hand.set_heartbeat(True)
        hand.left.clear_faults()
        hand.run(0.01)
        assert hand.left.faults == [] and hand.left.state.safe_state == 1.0  # mode unchanged


def test_a_port_has_one_client_and_a_dropped_hand_frees_it(vh):
    """A second Hand on the same ports (a notebook cell run twice) is refused with a clear
    error and the first keeps working; a Hand that is dropped frees its ports at once (no
    reference cycle keeps them open until a garbage collection)."""
    import gc

    gc.disable()  # the ports must close by reference counting alone
    try:
        hand = vh.connect()
        with pytest.raises(LinkError, match="in use"):
            vh.connect()
        hand.step()
        assert hand.left.state.t > 0  # the first client's session is intact
        for _ in range(5):
            left = hand.left
            del hand, left
            hand = vh.connect()  # the previous Hand's ports are free again
        hand.close()
    finally:
        gc.enable()
