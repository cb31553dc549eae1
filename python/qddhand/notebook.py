"""What the tuning notebooks (examples/notebooks, docs/notebooks.md) share: one line picks the
hand, and one environment variable shortens every run for the tests.

    from qddhand.notebook import open_hand, quick
    hand = open_hand("sim")        # or "virtual", or "/dev/ttyUSB0,/dev/ttyUSB1"
    seconds = 0.5 if quick() else 5.0
"""

from __future__ import annotations

import os
from typing import Any

from .hand import Hand
from .pytest_plugin import parse_target

__all__ = ["open_hand", "quick", "QUICK_ENV"]

#: Set to 1 by tests/python/test_notebooks.py: the notebooks then run short versions.
QUICK_ENV = "QDDHAND_NOTEBOOK_QUICK"


def quick() -> bool:
    """True when ``QDDHAND_NOTEBOOK_QUICK=1``: short runs (the tests); else full durations."""
    return os.environ.get(QUICK_ENV, "") == "1"


def open_hand(target: str = "sim", **sim_options: Any) -> Hand:
    """The hand a notebook drives, named as the pytest plugin names it (``--qddhand``):

    * ``"sim"``: ``Hand.simulated(**sim_options)`` (options of :class:`qddhand.sim.SimBackend`,
      e.g. ``hold="locked"``, ``finger_attached=False``);
    * ``"virtual"``: a :class:`qddhand.virtual.VirtualHand` started here (the firmware behind
      two pseudo-terminals), connected over serial; ``hand.close()`` stops it too;
    * ``"PORT_LEFT,PORT_RIGHT"``: real fingers, ``Hand.connect``.

    ``sim_options`` apply to the simulated hand only (a real rotor is locked by hand)."""
    if not isinstance(target, str):
        raise TypeError(f"target: expected 'sim', 'virtual' or 'PORT_LEFT,PORT_RIGHT', got {target!r}")
    kind, ports = parse_target(target)
    if kind == "sim":
        return Hand.simulated(**sim_options)
    if kind == "virtual":
        from .virtual import VirtualHand

        vh = VirtualHand().start()
        hand = vh.connect()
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
    return Hand.connect(*ports)
