"""pytest plugin shipped with qddhand (registered through the ``pytest11`` entry point).

``pytest --qddhand=sim`` | ``--qddhand=virtual`` | ``--qddhand=/dev/ttyUSB0,/dev/ttyUSB1`` selects
the backend that the ``hand`` fixture opens:

* ``sim``: ``Hand.simulated()`` (the C++ plant, computed as fast as it goes);
* ``virtual``: the firmware running on the simulated plant behind two pseudo-terminals
  (:class:`qddhand.virtual.VirtualHand`), reached through ``Hand.connect`` like real hardware;
* ``LEFT,RIGHT``: two serial ports of a real hand.

Fixtures: ``qddhand_target`` (the option's value, default ``sim``; a conftest may parametrise
it), ``hand_kind`` (``"sim"``, ``"virtual"`` or ``"hardware"``), ``hand`` (a fresh, closed-after
:class:`qddhand.Hand`), ``virtual_hand`` (the :class:`VirtualHand` behind ``hand`` when the
target is ``virtual``, else None). Tests that need a serial link call
``require_link(hand_kind)``.
"""

from __future__ import annotations

from typing import Any, Iterator, Optional, Tuple

import pytest

__all__ = ["parse_target", "require_link"]


def parse_target(value: Optional[str]) -> Tuple[str, Optional[Tuple[str, str]]]:
    """``"sim"`` / ``"virtual"`` / ``"PORT_L,PORT_R"`` -> (kind, ports). ValueError otherwise."""
    if value is None or value == "sim":
        return "sim", None
    if value == "virtual":
        return "virtual", None
    parts = [p.strip() for p in str(value).split(",")]
    if len(parts) != 2 or not all(parts):
        raise ValueError(f"--qddhand: expected 'sim', 'virtual' or 'PORT_LEFT,PORT_RIGHT', "
                         f"got {value!r}")
    return "hardware", (parts[0], parts[1])


def require_link(hand_kind: str) -> None:
    """Skips the calling test unless the hand is reached over a serial link."""
    if hand_kind == "sim":
        pytest.skip("needs a serial link (--qddhand=virtual or real ports)")


def pytest_addoption(parser: Any) -> None:
    group = parser.getgroup("qddhand")
    group.addoption("--qddhand", action="store", default=None, metavar="TARGET",
                    help="hand for the `hand` fixture: sim, virtual, or PORT_LEFT,PORT_RIGHT")


def pytest_configure(config: Any) -> None:
    value = config.getoption("qddhand", default=None)
    if value is not None:
        try:
            parse_target(value)  # fail early on a malformed option
        except ValueError as exc:
            raise pytest.UsageError(str(exc)) from None
    config.addinivalue_line("markers", "hil: a hardware-in-the-loop check (runs on any target)")


@pytest.fixture
def qddhand_target(request: Any) -> str:
    """The target named by --qddhand (default 'sim')."""
    return request.config.getoption("qddhand") or "sim"


@pytest.fixture
def hand_kind(qddhand_target: str) -> str:
    """'sim', 'virtual' or 'hardware'."""
    return parse_target(qddhand_target)[0]


@pytest.fixture
def virtual_hand(qddhand_target: str) -> Iterator[Any]:
    """The running VirtualHand when the target is 'virtual', else None."""
    kind, _ = parse_target(qddhand_target)
    if kind != "virtual":
        yield None
        return
    from ..backends.virtual import VirtualHand

    vh = VirtualHand().start()
    try:
        yield vh
    finally:
        vh.stop()


@pytest.fixture
def hand(qddhand_target: str, virtual_hand: Any) -> Iterator[Any]:
    """A fresh hand on the selected target, closed afterwards."""
    from ..api.hand import Hand

    kind, ports = parse_target(qddhand_target)
    if kind == "sim":
        h = Hand.simulated()
    elif kind == "virtual":
        h = virtual_hand.connect()
    else:
        assert ports is not None
        h = Hand.connect(*ports)
    try:
        yield h
    finally:
        h.close()
