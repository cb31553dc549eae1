"""``qddhand monitor``: live telemetry of a connected (or virtual) hand in the terminal.

Passive: it connects without uploading a hand description (it adopts the device's) and sends no
command, only the heartbeat. Each refresh shows, per finger, the mode, joint angles, fingertip
position and force, currents and winding temperatures, latched faults by name, and the link's
health: telemetry frames per second, lost and damaged frames, re-sends and the state's age.
On a terminal the screen is redrawn in place; piped, one block is printed per refresh.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, Dict, List, Optional

import numpy as np

from ..api import core

__all__ = ["render", "main", "add_arguments"]



def _mode_name(mode: Any) -> str:
    """The control mode's name from the C++ enum (qdd::ControlMode), lower case."""
    names = {int(v): k.lower() for k, v in core.ControlMode.__members__.items()}
    return names.get(int(mode), str(mode))


def _vec(v: Any, scale: float = 1.0, fmt: str = "{:+8.3f}") -> str:
    a = np.asarray(v, dtype=float) * scale
    return " ".join(fmt.format(x) for x in a)


def render(hand: Any, previous: Optional[List[Dict[str, int]]], dt: float) -> str:
    """One screen: both fingers' state and link health. ``previous`` is the link counters of
    the last refresh (None at the first), ``dt`` the seconds since it (for rates)."""
    lines = []
    for side, (finger, link) in enumerate(zip(hand.fingers, hand.backend.fingers)):
        stats = link.stats()
        try:
            st = finger.state
        except Exception as exc:  # noqa: BLE001 - a lost finger is what the monitor shows
            lines.append(f"{finger.side:5s} LOST: {exc}")
            continue
        if previous is not None and dt > 0:
            prev = previous[side]
            rate = (stats["telemetry"] - prev["telemetry"]) / dt
            lost = stats["telemetry_lost"] - prev["telemetry_lost"]
            bad = stats["bad_frames"] - prev["bad_frames"]
            resends = stats["resends"] - prev["resends"]
            link_text = (f"telemetry {rate:6.0f} Hz, lost {lost}, damaged {bad}, "
                         f"re-sends {resends} since the last refresh")
        else:
            link_text = "telemetry: measuring"
        faults = ", ".join(st.fault_names) or "none"
        lines += [
            f"{finger.side:5s} t {st.t:9.3f} s  mode {_mode_name(st.mode):9s} "
            f"faults: {faults}",
            f"      theta (rad) {_vec(st.theta)}   x (mm) {_vec(st.x, 1e3, '{:+7.1f}')}   "
            f"force (N) {_vec(st.force, 1.0, '{:+6.2f}')}",
            f"      i_q (A) {_vec(st.i_q, 1.0, '{:+6.2f}')}   temperature (degC) "
            f"{_vec(st.temperature, 1.0, '{:5.1f}')}",
            f"      link: {link_text}; state age {st.age * 1e3:.1f} ms",
        ]
    return "\n".join(lines)


def add_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("ports", nargs="*", metavar="PORT",
                   help="the left and the right finger's serial ports (or --virtual)")
    p.add_argument("--virtual", action="store_true",
                   help="watch a virtual hand started here instead of real fingers")
    p.add_argument("--refresh", type=float, default=5.0, metavar="HZ",
                   help="screen refreshes per second (default 5; 0.2 to 50)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after S seconds (default: run until Ctrl-C)")
    from . import add_baud_argument

    add_baud_argument(p)
    return p


def main(args: argparse.Namespace) -> int:
    from ..api.hand import Hand
    from ..backends.serial import LinkError

    if not 0.2 <= args.refresh <= 50:
        print(f"monitor: --refresh: expected 0.2 to 50 per second, got {args.refresh}",
              file=sys.stderr)
        return 2
    if args.duration is not None and not args.duration > 0:
        print(f"monitor: --duration: expected a positive number of seconds, got {args.duration}",
              file=sys.stderr)
        return 2
    if args.virtual == bool(args.ports) or (args.ports and len(args.ports) != 2):
        print("monitor: give two ports (LEFT RIGHT) or --virtual", file=sys.stderr)
        return 2
    vh = None
    try:
        if args.virtual:
            from ..backends.virtual import VirtualHand

            vh = VirtualHand().start()
            ports = vh.ports
        else:
            ports = args.ports
        hand = Hand.connect(*ports, baud=args.baud, upload_config=False)
    except (LinkError, ValueError, TypeError) as exc:
        print(f"monitor: {exc}", file=sys.stderr)
        if vh is not None:
            vh.stop()
        return 2
    tty = sys.stdout.isatty()
    period = 1.0 / args.refresh
    t0 = last = time.monotonic()
    previous = None
    try:
        with hand:
            while args.duration is None or time.monotonic() - t0 < args.duration:
                time.sleep(period)
                now = time.monotonic()
                screen = render(hand, previous, now - last)
                previous = [f.stats() for f in hand.backend.fingers]
                last = now
                if tty:
                    sys.stdout.write("\x1b[H\x1b[2J" + screen + "\n")
                else:
                    sys.stdout.write(screen + "\n\n")
                sys.stdout.flush()
    except KeyboardInterrupt:
        pass
    finally:
        if vh is not None:
            vh.stop()
    return 0
