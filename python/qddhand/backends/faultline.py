"""A noisy serial line for testing a link: a byte-level fault proxy between a client and a finger.

``FaultProxy(upstream)`` opens a pseudo-terminal whose path (``proxy.port``) a client opens in
place of the finger's port, and forwards every byte both ways through real termios I/O,
damaging each byte with probability ``rate``: a bit flipped, the byte dropped, the byte sent
twice, or the frame cut short (every byte up to the next 0x00 delimiter dropped). It works the
same in front of the virtual hand and in front of real fingers.

The proxy also decodes the stream it *delivers* (with the protocol's own decoder), so a test can
check the receivers' counters against it and prove that nothing damaged got through: every
valid frame it delivered must be byte-identical to a frame the sender wrote (``forged`` counts
the others; with CRC-16 about one damaged frame in 65536 would pass).

    from qddhand.faultline import FaultProxy
    with qh.VirtualHand() as vh, FaultProxy(vh.ports[0], rate=0.01) as left, \\
            FaultProxy(vh.ports[1], rate=0.01) as right:
        hand = qh.Hand.connect(left.port, right.port)
"""

from __future__ import annotations

import collections
import os
import random
import select
import termios
import threading
import tty
from dataclasses import dataclass, field
from typing import Deque, Dict, Optional, Set, Tuple

from .. import _core

__all__ = ["FaultProxy", "LineStats", "KINDS"]

#: The kinds of damage, drawn with equal odds for each damaged byte.
KINDS: Tuple[str, ...] = ("flip", "drop", "duplicate", "truncate")
_MAX_WIRE = max(_core.PROTOCOL_WIRE_SIZES.values()) + 8  # longer chunks are bad frames anyway


@dataclass
class LineStats:
    """What one direction of the proxy saw and did (all counts since start or reset)."""

    bytes_in: int = 0          #: bytes read from the sender
    bytes_out: int = 0         #: bytes written to the receiver
    flipped: int = 0           #: bytes with one bit flipped
    dropped: int = 0           #: bytes not forwarded
    duplicated: int = 0        #: bytes forwarded twice
    truncated: int = 0         #: frames cut short (bytes up to the next 0x00 dropped)
    frames_in: int = 0         #: frames the sender wrote
    valid_out: int = 0         #: delivered chunks that decode as frames
    bad_out: int = 0           #: delivered chunks that do not (CRC, COBS, length)
    forged: int = 0            #: valid delivered frames the sender never wrote
    valid_types: Dict[int, int] = field(default_factory=dict)  #: valid_out by message type

    def damaged(self) -> int:
        """Bytes damaged in any way."""
        return self.flipped + self.dropped + self.duplicated + self.truncated


class _Direction:
    """One way through the proxy: damage, then classify what was delivered."""

    def __init__(self, seed: int):
        self.rng = random.Random(seed)
        self.stats = LineStats()
        self.rate = 0.0
        self._cutting = False
        self._in = bytearray()    # the sender's current frame
        self._out = bytearray()   # the receiver's current chunk
        self._sent: Deque[bytes] = collections.deque(maxlen=4096)
        self._sent_set: Set[bytes] = set()
        self.lock = threading.Lock()

    def _remember(self, chunk: bytes) -> None:
        if len(self._sent) == self._sent.maxlen:
            old = self._sent[0]
            self._sent_set.discard(old)
        self._sent.append(chunk)
        self._sent_set.add(chunk)

    def _deliver(self, out: bytearray, b: int) -> None:
        out.append(b)
        st = self.stats
        if b != 0:
            self._out.append(b)
            return
        chunk = bytes(self._out)
        self._out.clear()
        if not chunk:
            return
        try:
            if len(chunk) > _MAX_WIRE:
                raise ValueError("overlong")
            msg_type, _seq, _payload = _core.protocol_decode(chunk)
        except ValueError:
            st.bad_out += 1
            return
        st.valid_out += 1
        st.valid_types[msg_type] = st.valid_types.get(msg_type, 0) + 1
        if chunk not in self._sent_set:
            st.forged += 1

    def process(self, data: bytes) -> bytes:
        out = bytearray()
        with self.lock:
            st = self.stats
            rate = self.rate
            for b in data:
                st.bytes_in += 1
                if b == 0:
                    if self._in:
                        st.frames_in += 1
                        self._remember(bytes(self._in))
                        self._in.clear()
                else:
                    self._in.append(b)
                if self._cutting:  # a cut frame: its rest is gone, counted once as truncated
                    if b != 0:
                        continue
                    self._cutting = False
                if rate > 0.0 and self.rng.random() < rate:
                    kind = KINDS[self.rng.randrange(len(KINDS))]
                    if kind == "flip":
                        st.flipped += 1
                        b ^= 1 << self.rng.randrange(8)
                    elif kind == "drop":
                        st.dropped += 1
                        continue
                    elif kind == "duplicate":
                        st.duplicated += 1
                        self._deliver(out, b)
                    elif kind == "truncate" and b != 0:
                        st.truncated += 1
                        self._cutting = True
                        continue
                self._deliver(out, b)
            st.bytes_out += len(out)
        return bytes(out)


def _raw(fd: int) -> None:
    tty.setraw(fd, termios.TCSANOW)


class FaultProxy:
    """A pty that forwards to ``upstream`` (a serial port path), damaging bytes at ``rate``.

    ``rate`` (probability per byte, 0 to 0.5) applies to both directions unless
    ``rate_to_device`` / ``rate_to_host`` are set; all three can be changed while it runs.
    ``seed`` makes the damage reproducible for a given byte stream. ``stats()`` returns the
    :class:`LineStats` of both directions (``to_device``, ``to_host``). ``unplugged = True``
    discards everything both ways, as a pulled cable would (the ports stay open).
    """

    def __init__(self, upstream: str, rate: float = 0.01, *, seed: int = 0,
                 rate_to_device: Optional[float] = None, rate_to_host: Optional[float] = None):
        if not isinstance(upstream, str) or not upstream:
            raise TypeError(f"upstream: expected a serial port path, got {upstream!r}")
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise TypeError(f"seed: expected an int, got {seed!r}")
        self.upstream = upstream
        self._down = _Direction(2 * seed)      # client -> device
        self._up = _Direction(2 * seed + 1)    # device -> client
        self.rate = rate
        if rate_to_device is not None:
            self.rate_to_device = rate_to_device
        if rate_to_host is not None:
            self.rate_to_host = rate_to_host
        self._master = -1
        self._slave = -1
        self._dev = -1
        self._thread: Optional[threading.Thread] = None
        self._stop = threading.Event()
        self.port = ""
        self.unplugged = False

    @staticmethod
    def _check_rate(name: str, value: float) -> float:
        if type(value) not in (int, float) or not (0.0 <= value <= 0.5):
            raise ValueError(f"{name}: expected a probability per byte from 0 to 0.5, got {value!r}")
        return float(value)

    @property
    def rate(self) -> float:
        """Damage probability per byte (both directions; the larger if they differ)."""
        return max(self._down.rate, self._up.rate)

    @rate.setter
    def rate(self, value: float) -> None:
        self._down.rate = self._up.rate = self._check_rate("rate", value)

    @property
    def rate_to_device(self) -> float:
        """Damage probability per byte, client -> device."""
        return self._down.rate

    @rate_to_device.setter
    def rate_to_device(self, value: float) -> None:
        self._down.rate = self._check_rate("rate_to_device", value)

    @property
    def rate_to_host(self) -> float:
        """Damage probability per byte, device -> client."""
        return self._up.rate

    @rate_to_host.setter
    def rate_to_host(self, value: float) -> None:
        self._up.rate = self._check_rate("rate_to_host", value)

    def start(self) -> "FaultProxy":
        """Opens the pty and the upstream port and starts forwarding."""
        if self._thread is not None:
            return self
        self._dev = os.open(self.upstream, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        try:
            _raw(self._dev)
            self._master, self._slave = os.openpty()
            _raw(self._slave)
            os.set_blocking(self._master, False)
            self.port = os.ttyname(self._slave)
        except BaseException:
            self.stop()
            raise
        self._stop.clear()
        self._thread = threading.Thread(target=self._loop, name="qddhand-fault-proxy",
                                        daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stops forwarding and closes everything (to the client: the device vanished)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
            self._thread = None
        for name in ("_master", "_slave", "_dev"):
            fd = getattr(self, name)
            if fd >= 0:
                os.close(fd)
                setattr(self, name, -1)

    close = stop

    def stats(self) -> Dict[str, LineStats]:
        """Counters of both directions: ``{'to_device': ..., 'to_host': ...}`` (copies)."""
        out = {}
        for name, d in (("to_device", self._down), ("to_host", self._up)):
            with d.lock:
                s = d.stats
                out[name] = LineStats(**{**s.__dict__, "valid_types": dict(s.valid_types)})
        return out

    @staticmethod
    def _write_all(fd: int, data: bytes, stop: threading.Event) -> None:
        view = memoryview(data)
        while view and not stop.is_set():
            try:
                n = os.write(fd, view)
                view = view[n:]
            except BlockingIOError:
                select.select([], [fd], [], 0.01)
            except OSError:
                return  # the other side went away; the reader notices

    def _loop(self) -> None:
        pairs = {self._master: (self._dev, self._down), self._dev: (self._master, self._up)}
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select(list(pairs), [], [], 0.05)
            except (OSError, ValueError):
                return
            for fd in ready:
                try:
                    data = os.read(fd, 4096)
                except BlockingIOError:
                    continue
                except OSError:
                    # EIO on a pty master: the client closed its side (it may open it again).
                    if fd == self._master:
                        select.select([], [], [], 0.01)
                        continue
                    return  # the device vanished: so does the proxy's line
                if not data or self.unplugged:
                    continue
                dest, direction = pairs[fd]
                self._write_all(dest, direction.process(data), self._stop)

    def __enter__(self) -> "FaultProxy":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def __del__(self) -> None:
        try:
            self.stop()
        except Exception:
            pass
