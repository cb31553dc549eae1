"""The tools layer, the highest (the layers: :mod:`qddhand`): the command line
(:mod:`.cli`), the terminal monitor (:mod:`.monitor`), the demo (:mod:`.demo`), what the
notebooks share (:mod:`.notebook`), the pytest plugin (:mod:`.pytest_plugin`), the
generated tables of docs/protocol.md (:mod:`.protocol_doc`) and the generated typed stub
python/qddhand/_core.pyi (:mod:`.stubgen`); below, what they share.
"""

from __future__ import annotations

import argparse

__all__ = ["add_baud_argument"]


def add_baud_argument(p: argparse.ArgumentParser) -> None:
    """--baud, the serial speed, as every command that opens the fingers' ports takes it."""
    p.add_argument("--baud", type=float, default=921600.0, metavar="BITS",
                   help="serial speed (default 921600)")
