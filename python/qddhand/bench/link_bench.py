"""Link benchmarks (``qddhand bench``): the binary protocol over the virtual hand at 921600 baud.

Figures: ping and command round trips (median, p99), command -> first telemetry reflecting it,
sustained telemetry rate per finger with both fingers streaming (and whether anything was
lost), link utilisation, and bytes per command + telemetry cycle next to the same values in
SimpleFOC's ASCII Commander / monitor format. Goals (issue 4): round trip <= 1 ms median,
1 kHz telemetry per finger sustained with nothing lost.

The virtual hand paces bytes at 10 bits per byte and runs the firmware against the wall clock,
so the round trips include serialisation, the firmware's 5 kHz polling and the host's reader
thread; a USB-UART bridge adds its own latency on real hardware (typically 1 ms per USB frame
unless its latency timer is lowered).
"""

from __future__ import annotations

import time
from typing import Any, Dict, List, Sequence

import numpy as np

from ..backends.serial import PROTOCOL_WIRE_SIZES, SerialFinger
from ..thesis.stability import simplefoc_ascii_bytes
from ..thesis.results import register_bench

__all__ = ["link_bench", "simplefoc_ascii_bytes", "binary_cycle_bytes"]

BAUD = 921600.0
BYTES_PER_S = BAUD / 10.0  # 8N1


def binary_cycle_bytes() -> Dict[str, int]:
    """Wire bytes of one joint-impedance command, its ack and one telemetry frame."""
    s = PROTOCOL_WIRE_SIZES
    return {"command": int(s["joint_impedance"]), "ack": int(s["ack"]),
            "telemetry": int(s["telemetry"])}


def _sleep_us(us: float) -> None:
    time.sleep(us * 1e-6)  # not a busy wait: the virtual hand's threads need the cores


def _stats(x: List[float]) -> Dict[str, float]:
    a = np.asarray(x) * 1e3
    return {"median_ms": float(np.median(a)), "p99_ms": float(np.percentile(a, 99)),
            "max_ms": float(np.max(a))}


def _telemetry_values(finger: Any) -> List[Any]:
    """The values one telemetry frame carries (docs/protocol.md), as numbers."""
    st, raw = finger.state(), finger.telemetry()
    vals: List[Any] = [int(round(raw["t"] * 1e6)), int(raw["ack_seq"]), int(raw["mode"]),
                       int(raw["flags"]), int(raw["faults"]), int(raw["trajectory_free"])]
    desired = st.theta_desired if raw["mode"] == 1 else st.x_desired
    for v in (st.q, st.q_dot, desired, st.i_q, st.i_d, st.tau_joint, st.tau_motor,
              st.temperature, st.force_command):
        vals.extend(float(x) for x in v)
    vals += [int(raw["rx_ok"]), int(raw["rx_bad"])]
    return vals


# long: one measurement: the virtual hand, then each link's timing loop in the order reported
@register_bench("link")
def link_bench(samples: int = 300, stream_seconds: float = 2.0) -> Dict[str, Any]:
    """Runs the link benchmark against a fresh virtual hand; returns the figures."""
    from ..backends.virtual import VirtualHand

    out: Dict[str, Any] = {"baud": BAUD}
    with VirtualHand() as vh:
        left_port, right_port = vh.ports
        fingers = [SerialFinger(p) for p in (left_port, right_port)]  # every tick: 1 kHz
        try:
            f = fingers[0]
            time.sleep(0.05)
            theta = f.state().theta
            # Requests at random phase to the 1 kHz telemetry, as a client's would be (back to
            # back they phase-lock to it and every one waits behind a telemetry frame).
            rng = np.random.default_rng(0)
            ping = []
            for _ in range(samples):
                _sleep_us(rng.uniform(0, 1000))
                ping.append(f.ping())
            ack, to_tel = [], []
            for i in range(samples):
                _sleep_us(rng.uniform(0, 1000))
                target = theta + (0.0, 0.002 * (i % 2))
                t0 = time.perf_counter()
                host0 = time.monotonic()
                f.finger_port.set_joint_impedance(target, [0.5, 0.5], [0.01, 0.01])
                ack.append(time.perf_counter() - t0)
                f.wait_ack(f.last_seq, 0.5)
                # what the client sees: the waiter wakes on the frame's arrival
                to_tel.append(time.monotonic() - host0)
            f.finger_port.set_idle()
            out["ping_round_trip"] = _stats(ping)
            out["command_ack_round_trip"] = _stats(ack)
            out["command_to_telemetry"] = _stats(to_tel)

            # Sustained telemetry at 1 kHz on both fingers, with commands at 100 Hz.
            before = [g.stats() for g in fingers]
            for g in fingers:
                g.start_recording()
            t_end = time.monotonic() + stream_seconds
            while time.monotonic() < t_end:
                fingers[1].finger_port.set_joint_impedance(fingers[1].state().theta,
                                           [0.5, 0.5], [0.01, 0.01])
                time.sleep(0.01)
            recs = [g.stop_recording() for g in fingers]
            after = [g.stats() for g in fingers]
            per = []
            for side, (rec, b, a) in enumerate(zip(recs, before, after)):
                t = rec["t"]
                span = float(t[-1] - t[0]) if len(t) > 1 else float("nan")
                bytes_rx = a["bytes_rx"] - b["bytes_rx"]
                wall = stream_seconds
                per.append({
                    "telemetry_hz": (len(t) - 1) / span if span > 0 else 0.0,
                    "lost": int(a["telemetry_lost"] - b["telemetry_lost"]),
                    "bad_frames": int(a["bad_frames"] - b["bad_frames"]),
                    "device_tx_dropped": int(vh.stats(side)["tx_dropped"]),
                    "utilisation_device_to_host": bytes_rx / (wall * BYTES_PER_S),
                })
            out["stream"] = {"left": per[0], "right": per[1], "seconds": stream_seconds}

            bin_b = binary_cycle_bytes()
            ascii_b = simplefoc_ascii_bytes([*target, 0.5, 0.5, 0.01, 0.01],
                                            _telemetry_values(fingers[0]))
            bin_cycle = bin_b["command"] + bin_b["ack"] + bin_b["telemetry"]
            ascii_cycle = ascii_b["command"] + ascii_b["telemetry"]
            out["bytes_per_cycle"] = {
                "binary": bin_b, "binary_total": bin_cycle,
                "simplefoc_ascii": ascii_b, "simplefoc_ascii_total": ascii_cycle,
                "ratio_ascii_over_binary": ascii_cycle / bin_cycle,
                "max_telemetry_hz_binary": BYTES_PER_S / bin_b["telemetry"],
                "max_telemetry_hz_ascii": BYTES_PER_S / ascii_b["telemetry"],
            }
            out["goals"] = {
                # The goal is command -> telemetry <= 1 ms median; the acknowledgement
                # alone is reported too. At 921600 baud a 71-byte telemetry frame (the default columns) takes
                # 0.76 ms on the wire, so command -> telemetry cannot reach 1 ms here.
                "command_ack_median_le_1ms": out["command_ack_round_trip"]["median_ms"] <= 1.0,
                "command_to_telemetry_median_le_1ms":
                    out["command_to_telemetry"]["median_ms"] <= 1.0,
                "telemetry_1khz_nothing_lost": all(
                    p["telemetry_hz"] >= 995 and p["lost"] == 0 and p["device_tx_dropped"] == 0
                    for p in per),
            }
        finally:
            for g in fingers:
                g.close()
    return out
