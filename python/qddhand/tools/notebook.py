"""What the tuning notebooks (examples/notebooks, docs/notebooks.md) share: one line picks the
hand, and one environment variable shortens every run for the tests.

    from qddhand.notebook import open_hand, quick
    hand = open_hand("sim")        # or "virtual", or "/dev/ttyUSB0,/dev/ttyUSB1"
    seconds = 0.5 if quick() else 5.0
"""

from __future__ import annotations

import os
import time
from typing import Any

from ..api.hand import Hand
from .pytest_plugin import parse_target

__all__ = ["open_hand", "quick", "run_realtime", "QUICK_ENV"]

#: Set to 1 by tests/python/tools/test_notebooks.py: the notebooks then run short versions.
QUICK_ENV = "QDDHAND_NOTEBOOK_QUICK"


def quick() -> bool:
    """True when ``QDDHAND_NOTEBOOK_QUICK=1``: short runs (the tests); else full durations."""
    return os.environ.get(QUICK_ENV, "") == "1"


def open_hand(target: str = "sim", *, telemetry: Any = None, **sim_options: Any) -> Hand:
    """The hand a notebook drives, named as the pytest plugin names it (``--qddhand``):

    * ``"sim"``: ``Hand.simulated(**sim_options)`` (options of :class:`qddhand.sim.SimBackend`,
      e.g. ``hold="locked"``, ``finger_attached=False``);
    * ``"virtual"``: a :class:`qddhand.virtual.VirtualHand` started here (the firmware behind
      two pseudo-terminals), connected over serial; ``hand.close()`` stops it too;
    * ``"PORT_LEFT,PORT_RIGHT"``: real fingers, ``Hand.connect``.

    ``sim_options`` apply to the simulated hand only (a real rotor is locked by hand);
    ``telemetry`` (column names, docs/protocol.md) to a serial hand only: a simulated hand
    has every column."""
    if not isinstance(target, str):
        raise TypeError(f"target: expected 'sim', 'virtual' or 'PORT_LEFT,PORT_RIGHT', "
                        f"got {target!r}")
    kind, ports = parse_target(target)
    if kind == "sim":
        return Hand.simulated(**sim_options)
    if kind == "virtual":
        from ..backends.virtual import VirtualHand

        vh = VirtualHand().start()
        hand = vh.connect(telemetry=telemetry)
        close = hand.close

        def close_both() -> None:  # the virtual fingers live as long as the hand
            try:
                close()
            finally:
                vh.stop()

        hand.close = close_both  # type: ignore[method-assign]
        hand.virtual = vh  # type: ignore[attr-defined]
        return hand
    assert ports is not None
    return Hand.connect(*ports, telemetry=telemetry)


def run_realtime(hand: Hand, seconds: float, chunk: float = 0.01) -> None:
    """``hand.run(seconds)`` paced to the wall clock, so a live plot shows a simulated hand as
    it happens (a simulation computes faster than real time; a serial hand runs in real time
    anyway). ``chunk`` (s) of hand time per step of the pacing."""
    if type(seconds) not in (int, float) or not 0 <= seconds <= 3600:
        raise ValueError(f"seconds: expected 0 to 3600 s, got {seconds!r}")
    if type(chunk) not in (int, float) or not 0 < chunk <= 1:
        raise ValueError(f"chunk: expected 0 < s <= 1, got {chunk!r}")
    if hand.kind == "serial":
        hand.run(seconds)
        return
    start, done = time.monotonic(), 0.0
    while done < seconds - 1e-12:
        step = min(chunk, seconds - done)
        hand.run(step)
        done += step
        ahead = done - (time.monotonic() - start)
        if ahead > 0:
            time.sleep(ahead)
