"""The virtual hand: both fingers' firmware on this machine, over the simulated plant.

The same firmware code the ESP32 runs (``firmware/app``, single precision) is compiled for the
host; its HAL reads the simulated plant's encoders and current sensors and drives its PWM. Each
finger gets a pseudo-terminal in raw mode; bytes cross at the configured baud rate (10 bits per
byte), optionally late, dropped or corrupted, and firmware time is the plant's time, paced to the
wall clock. A client cannot tell it from the real hand, so ``Hand.connect`` and the HIL tests run
against it unchanged.

    from qddhand.virtual import VirtualHand
    with VirtualHand() as vh, vh.connect() as hand:
        hand.left.joint_impedance([1.2, 0.6], stiffness=0.5, damping=0.01)
        hand.run(0.5)

Command line: ``qddhand virtual [--baud B] [--latency S] [--drop-rate P] [--corrupt-rate P]
[--seed N] [--config FILE] [--duration S]`` (or ``python -m qddhand.virtual``) prints the two
port paths and runs until Ctrl-C or for ``--duration`` seconds.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from typing import Any, Dict, Optional, Sequence, Tuple

from .. import _core
from .truth import as_truth
from ..api.config import HandConfig
from ..api.hand import Hand

__all__ = ["VirtualHand", "add_arguments", "main", "run"]


class VirtualHand:
    """Two virtual fingers behind two ptys; a context manager (starts on enter, stops on exit).

    baud (bits/s), latency (s, extra one-way delay per byte), drop_rate and corrupt_rate
    (probability per byte, each direction), realtime_factor (simulated s per wall s), seed,
    gravity (on the links), truth (None, a :class:`qddhand.HandTruth` or a TOML file of one:
    the plant's hidden truth, which the firmware is not told; docs/calibration.md),
    calibration_file (the fingers' calibration store, files ``<it>.left`` and ``<it>.right``
    as the ESP32's NVS; None: a calibration is not persisted).
    """

    def __init__(self, config: Optional[HandConfig] = None, *, baud: float = 921600.0,
                 latency: float = 0.0, drop_rate: float = 0.0, corrupt_rate: float = 0.0,
                 realtime_factor: float = 1.0, seed: int = 1, gravity: bool = True,
                 truth: Any = None, calibration_file: Any = None):
        config = HandConfig.thesis() if config is None else config
        if not isinstance(config, _core.HandConfigBase):
            raise TypeError(f"config: expected a qddhand.HandConfig, got {type(config).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
        self.config = config
        self._hand = _core.VirtualHand(config, baud=float(baud), latency=float(latency),
                                       drop_rate=float(drop_rate),
                                       corrupt_rate=float(corrupt_rate),
                                       realtime_factor=float(realtime_factor), seed=seed,
                                       gravity=bool(gravity), truth=as_truth(truth, config),
                                       calibration_file=_store(calibration_file))
        self._started = False

    def start(self) -> "VirtualHand":
        """Opens the ptys and starts both fingers."""
        if not self._started:
            self._hand.start()
            self._started = True
        return self

    def stop(self) -> None:
        """Stops both fingers and closes the ptys (to a client: the device vanished)."""
        if self._started:
            self._hand.stop()
            self._started = False

    close = stop

    @property
    def ports(self) -> Tuple[str, str]:
        """(left, right) pty paths, e.g. ('/dev/pts/5', '/dev/pts/6')."""
        if not self._started:
            raise RuntimeError("the virtual hand is not started (use start() or 'with')")
        left, right = self._hand.ports()
        return str(left), str(right)

    @property
    def running(self) -> bool:
        """True while both finger threads run."""
        return bool(self._hand.running)

    def stats(self, side: Any) -> Dict[str, Any]:
        """Firmware and link counters of one finger ('left'/'right' or 0/1) and its true
        joint angles (rad): rx_ok, rx_bad_crc, rx_bad_frame, rx_bad_payload, rx_rejected,
        commands_applied, rx_duplicate (repeats answered, not applied), tx_dropped, telemetry_sent,
        watchdog_trips, bytes_*, firmware_faults..."""
        return dict(self._hand.stats(side))

    def set_external_force(self, side: Any, force: Any) -> None:
        """A fingertip force (N, finger frame) on one finger's plant, held until changed."""
        self._hand.set_external_force(side, force)

    def connect(self, **options: Any) -> Hand:
        """``Hand.connect`` to this hand's ports (options as for ``SerialBackend``)."""
        left, right = self.ports
        return Hand.connect(left, right, config=self.config, **options)

    def __enter__(self) -> "VirtualHand":
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    def __del__(self) -> None:
        try:
            self.stop()
        except Exception:
            pass


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``qddhand virtual`` (shared by ``python -m qddhand.virtual``)."""
    parser.add_argument("--baud", type=float, default=921600.0, metavar="BITS_PER_S",
                        help="line rate of each pty; a byte takes 10 bits (default 921600)")
    parser.add_argument("--latency", type=float, default=0.0, metavar="S",
                        help="extra one-way delay of every byte in seconds, e.g. 0.001 for a "
                             "USB serial bridge (default 0)")
    parser.add_argument("--drop-rate", type=float, default=0.0, metavar="P",
                        help="probability that a byte is lost, each direction (default 0)")
    parser.add_argument("--corrupt-rate", type=float, default=0.0, metavar="P",
                        help="probability that a byte has a bit flipped, each direction "
                             "(default 0)")
    parser.add_argument("--seed", type=int, default=1, metavar="N",
                        help="seed of the plant's sensor noise and of the drop/corrupt draws "
                             "(default 1)")
    parser.add_argument("--config", default=None, metavar="FILE",
                        help="hand description in TOML (e.g. examples/my_hand.toml; default: "
                             "the thesis hand, docs/hand.md)")
    parser.add_argument("--truth", default=None, metavar="FILE",
                        help="the plant's hidden truth in TOML (docs/calibration.md, e.g. "
                             "examples/hidden_truth.toml): how the motors really differ from "
                             "the description the firmware is told (default: none)")
    parser.add_argument("--calibration-file", default=None, metavar="PATH",
                        help="where the fingers store their calibration (PATH.left, "
                             "PATH.right; loaded at start, as the ESP32's NVS; default: not "
                             "stored)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop after this many wall-clock seconds (default: run until "
                             "Ctrl-C)")
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``qddhand virtual``: start the virtual hand, print its two ports, run until Ctrl-C."""
    parser = add_arguments(argparse.ArgumentParser(
        prog="qddhand virtual", description="Run the virtual hand on two pseudo-terminals."))
    return run(parser.parse_args(list(argv) if argv is not None else None))


def run(args: argparse.Namespace) -> int:
    """Runs the virtual hand with parsed ``add_arguments`` options; 0 on a clean stop."""
    if args.duration is not None and not args.duration > 0:
        print(f"qddhand virtual: --duration: expected seconds > 0, got {args.duration}",
              file=sys.stderr)
        return 2
    try:
        config = HandConfig.from_toml(args.config) if args.config else HandConfig.thesis()
    except (OSError, ValueError, TypeError) as exc:
        print(f"qddhand virtual: --config {args.config}: {exc}", file=sys.stderr)
        return 2
    try:
        vh = VirtualHand(config, baud=args.baud, latency=args.latency, drop_rate=args.drop_rate,
                         corrupt_rate=args.corrupt_rate, seed=args.seed, truth=args.truth,
                         calibration_file=args.calibration_file)
    except (OSError, ValueError, TypeError) as exc:
        print(f"qddhand virtual: {exc}", file=sys.stderr)
        return 2
    done = threading.Event()
    previous = signal.getsignal(signal.SIGINT)
    try:
        signal.signal(signal.SIGINT, lambda *_: done.set())
        signal.signal(signal.SIGTERM, lambda *_: done.set())
    except ValueError:  # not the main thread
        pass
    with vh:
        left, right = vh.ports
        print(f"left  {left}")
        print(f"right {right}")
        print(f"connect with: qh.Hand.connect({left!r}, {right!r})", flush=True)
        deadline = None if args.duration is None else time.monotonic() + args.duration
        while not done.is_set():
            if deadline is not None and time.monotonic() >= deadline:
                break
            done.wait(0.2)
    try:
        signal.signal(signal.SIGINT, previous)
    except ValueError:
        pass
    return 0


def _store(path: Any) -> str:
    if path is None:
        return ""
    if not isinstance(path, (str, os.PathLike)) or isinstance(path, bytes):
        raise TypeError(f"calibration_file: expected a file path, got {path!r}")
    return os.fspath(path)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
