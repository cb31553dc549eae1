"""Writes the small seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/).

    python3 tests/fuzz/make_corpus.py

Frames follow docs/protocol.md: 0x00, COBS(type | seq LE | payload | CRC-16/CCITT-FALSE LE),
0x00. Telemetry layouts and the protocol version are read from the interface table
(cpp/include/qdd/interface.hpp), so the seeds follow its columns. fuzz_protocol's
frames_interface holds every host -> device message at its table size; the firmware-safety
seeds are programs in the opcode format of
fuzz_firmware_safety.cpp; each seed reaches one of the paths run.sh checks for. Seeds not
written here are fuzzer findings kept as regressions (fuzz_firmware_safety/overflowing_law,
fuzz_client/nan_temperature_budget).
"""

from __future__ import annotations

import pathlib
import re
import struct

ROOT = pathlib.Path(__file__).resolve().parent / "corpus"


def crc16(data: bytes) -> int:
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def cobs(data: bytes) -> bytes:
    out, block = bytearray(), bytearray()
    for b in data:
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
            if len(block) == 254:
                out += bytes([255]) + block
                block = bytearray()
    return bytes(out + bytes([len(block) + 1]) + block)


def frame(msg_type: int, seq: int, payload: bytes = b"") -> bytes:
    body = bytes([msg_type]) + struct.pack("<H", seq) + payload
    return b"\x00" + cobs(body + struct.pack("<H", crc16(body))) + b"\x00"


# ---- the interface table (cpp/include/qdd/interface.hpp), read so the seeds follow it -----
INTERFACE = ROOT.parent.parent.parent / "cpp" / "include" / "qdd" / "interface.hpp"


def telemetry_table() -> list:
    """(name, wire, scale, in_default) per telemetry column, in table order (bit i: row i)."""
    text = INTERFACE.read_text()
    block = text[text.index("#define QDD_TELEMETRY_COLUMNS(X)"):]
    block = block[:block.index("\n\n")]
    rows = re.findall(r'X\((k\w+),\s*(\w+),\s*\w+,\s*(k\w+),\s*([0-9.eE+-]+)f?,\s*"[^"]*",\s*'
                      r'"[^"]*",\s*([01])', block)
    assert rows, "no telemetry columns found in " + str(INTERFACE)
    return [(name, wire, float(scale), dflt == "1") for _, name, wire, scale, dflt in rows]


COLUMNS = telemetry_table()
COLUMN = {name: i for i, (name, _, _, _) in enumerate(COLUMNS)}
ALL_COLUMNS = (1 << len(COLUMNS)) - 1
DEFAULT_COLUMNS = sum(1 << i for i, c in enumerate(COLUMNS) if c[3])
PROTOCOL_VERSION = int(re.search(r"kProtocolVersion = (\d+);",
                                 (INTERFACE.parent / "protocol.hpp").read_text()).group(1))


def bits(*names: str) -> int:
    return sum(1 << COLUMN[n] for n in names)


# ---- device -> host (fuzz_client) ------------------------------------------------------
HELLO_REPLY, PONG, ACK, PARAM_VALUE, TELEMETRY, ERROR = 0x81, 0x82, 0x83, 0xA0, 0xC0, 0xE0
NAN = float("nan")
# fuzz_client's subscriptions: layout 1 the default columns, 2 every column, 3 the input's mask.
LAYOUT_DEFAULT, LAYOUT_ALL, LAYOUT_INPUT = 1, 2, 3
# Values per column (SI units), a plausible finger; desired by mode.
VALUES = {"q": (3.5, 0.5), "q_dot": (0.1, -0.1), "i_q": (1.2, -0.8), "i_d": (0.01, -0.01),
          "tau_joint": (0.03, -0.03), "tau_motor": (0.01, -0.01), "temperature": (26.0, 25.5),
          "force_command": (0.1, -0.1), "link": (10, 1), "iq_ref": (1.3, -0.9),
          "u_q": (2.0, -1.5), "u_d": (0.1, 0.0), "tau_joint_desired": (0.05, -0.05)}


def telemetry(time_us: int, ack_seq: int, mode: int, flags: int = 0, faults: int = 0,
              layout: int = LAYOUT_DEFAULT, columns: int = DEFAULT_COLUMNS) -> bytes:
    """A telemetry payload: header, then each column of `columns` in table order."""
    out = struct.pack("<IHBBBBB", time_us, ack_seq, mode, flags, faults, 6, layout)
    for i, (name, wire, scale, _) in enumerate(COLUMNS):
        if not (columns >> i) & 1:
            continue
        v = VALUES.get(name, ((1.0, 0.8) if mode == 1 else (0.0, 0.06)))
        if wire == "kF32":
            out += struct.pack("<2f", *v)
        elif wire == "kI16":
            out += struct.pack("<2h", *(max(-32767, min(32767, round(x / scale))) for x in v))
        else:
            out += struct.pack("<2H", *(int(x) for x in v))
    return out


def hello_reply(session: int) -> bytes:
    return struct.pack("<HIBIHfI", PROTOCOL_VERSION, 0x000200, 0, session, 52, 1000.0, 0x5EED1234)


def client_seeds() -> dict:
    # The input's mask (layout 3): angles, torques, setpoint and link counters, no velocities:
    # x_dot is NaN, force is rebuilt.
    mask = bits("q", "tau_joint", "desired", "link")
    head = struct.pack("<I", mask)
    stream = (frame(HELLO_REPLY, 1, hello_reply(0x1234))
              + frame(ACK, 2, bytes([0x16, 0, 0]))
              + b"".join(frame(TELEMETRY, k, telemetry(1000 * k, 2, 1 + k % 2, flags=0x20 * (k & 1)))
                         for k in range(4))
              + frame(TELEMETRY, 4, telemetry(5000, 2, 3, layout=LAYOUT_ALL, columns=ALL_COLUMNS))
              + frame(TELEMETRY, 5, telemetry(6000, 2, 1, layout=LAYOUT_INPUT, columns=mask))
              + frame(TELEMETRY, 6, telemetry(7000, 2, 1, layout=9))  # a layout never asked for
              + frame(PARAM_VALUE, 3, struct.pack("<Hf", 44, 0.2))
              + frame(PONG, 0) + frame(ERROR, 4, bytes([0x11, 10, 0]))
              + frame(ACK, 5, bytes([0x30, 12, 0])))  # a refused TrajAppend nobody waits for
    noisy = b"\x13\x37" + stream[:40] + b"\xff\x00\x00" + stream[40:] + b"\x01\x02"
    # Odd mode: [type selector][seq lo][seq hi][len][payload]...; selectors index
    # (Telemetry, Ack, Error, HelloReply, ParamValue, Pong); 6: raw type in the next byte.
    def odd(sel: int, seq: int, payload: bytes) -> bytes:
        return bytes([sel]) + struct.pack("<H", seq) + bytes([len(payload)]) + payload
    def odd6(msg_type: int, seq: int, payload: bytes) -> bytes:  # selector 6: any type
        return bytes([6]) + struct.pack("<H", seq) + bytes([len(payload), msg_type]) + payload
    wmask = bits("q", "q_dot", "temperature", "iq_ref")  # layout 3 of frames_wrapped
    bad_mode = bytearray(telemetry(7, 1, 1))
    bad_mode[6] = 4  # no such mode
    wrapped = (b"\x03" + struct.pack("<I", wmask) + odd(3, 1, hello_reply(7))
               + odd(0, 1, telemetry(5, 1, 2))
               + odd(0, 2, telemetry(0xFFFFFF00, 1, 0, faults=0x10, layout=LAYOUT_ALL,
                                     columns=ALL_COLUMNS))
               + odd(0, 3, telemetry(0x10, 1, 1, layout=LAYOUT_INPUT, columns=wmask))
               + odd(1, 9, bytes([0x30, 12, 0]))
               + odd(4, 3, struct.pack("<Hf", 2, NAN)) + odd6(0x20, 3, struct.pack("<H", 2))
               + odd(5, 0, b"abc")
               + odd(0, 4, telemetry(6, 1, 1)[:40])  # a telemetry frame of the wrong length
               + odd(0, 5, bytes(bad_mode)))
    return {"stream_session": b"\x02" + head + stream, "stream_noisy": b"\x04" + head + noisy,
            "frames_wrapped": wrapped}


# ---- host -> device (fuzz_protocol) ----------------------------------------------------
def protocol_seeds() -> dict:
    """Every host -> device message at its table size, valid values (odd mode: [type][seq lo]
    [seq hi][len][payload]...)."""
    def rec(t: int, seq: int, payload: bytes = b"") -> bytes:
        return bytes([t]) + struct.pack("<H", seq) + bytes([len(payload)]) + payload
    inf = float("inf")
    msgs = [
        (0x02, b"hi"), (0x16, struct.pack("<fIB", 500.0, DEFAULT_COLUMNS, 1)),
        (0x16, struct.pack("<fIB", 250.0, ALL_COLUMNS, 2)), (0x20, struct.pack("<H", 3)),
        (0x21, struct.pack("<Hf", 44, 0.2)), (0x22, b""), (0x41, b""),
        (0x11, struct.pack("<6f", 1.0, 0.8, 0.5, 0.5, 0.01, 0.01)),
        (0x17, struct.pack("<2f", 0.1, -0.1)),
        (0x12, struct.pack("<8f", 0.05, 0.06, 100, 100, 1, 1, inf, inf)),
        (0x13, struct.pack("<f8f", 0.005, 0.05, 0.06, 100, 100, 1, 1, 5, 5)), (0x14, b""),
        (0x30, struct.pack("<Bffffff", 1, 0.2, 0.05, 0.06, 0, 0, 0)),
        (0x31, struct.pack("<6fB", 100, 100, 1, 1, inf, inf, 0)), (0x32, b""),
        (0x15, b""), (0x10, b""), (0x40, struct.pack("<B", 1)), (0x10, b""),
        (0x16, struct.pack("<fIB", 0.0, 1 << 31, 3)),  # a column that does not exist
    ]
    return {"frames_interface": b"\x01" + b"".join(rec(t, k + 2, m) for k, (t, m) in enumerate(msgs))}


# ---- firmware safety programs (fuzz_firmware_safety) -----------------------------------
def u16(*v: int) -> bytes:
    return struct.pack(f"<{len(v)}H", *v)


IDLE, JOINT, CART, ARM, DISARM, CLEAR, SEG, START, TCLEAR, SETP, GETP, TEL, BEAT, TICKS, JUMP, \
    ENC, CURR, LINK, HELLO, FRAME, RAW, JOINT_FRAME, HOME = range(23)
RAW_VARIANT = 0x80


def joint(t1=30000, t2=40000, k=20000, b=1000) -> bytes:
    return bytes([JOINT]) + u16(t1, t2, k, k, b, b)


def ticks(n: int) -> bytes:  # n <= 256 FOC ticks of 200 us
    return bytes([TICKS, n - 1])


def firmware_seeds() -> dict:
    beat = bytes([BEAT])
    watchdog = joint() + ticks(256) * 6  # 307 ms silent: trips at 200 ms
    refusal = watchdog + joint() + bytes([CART]) + u16(30000, 0, 1000, 1000, 100, 100) + b"\x00" \
        + bytes([CLEAR]) + joint() + ticks(10)
    jump = bytes([CART]) + u16(40000, 16000, 20000, 20000, 500, 500) + b"\x01" + ticks(20) \
        + bytes([JUMP | RAW_VARIANT]) + struct.pack("<I", 250000) + ticks(5)
    # TEL: rate (u16 of the impedance rate), columns (u32: every column, the longest frames),
    # layout tag (u8).
    overflow = (bytes([HELLO]) + struct.pack("<I", 99) + bytes([TEL]) + u16(65535)
                + struct.pack("<IB", ALL_COLUMNS, 7) + bytes([LINK, 1]) + (ticks(256) + beat) * 2 + bytes([LINK, 2 + 3 * 20])
                + (ticks(128) + beat) * 2 + bytes([LINK, 0]) + ticks(50))
    joint_limit = joint() + ticks(20) + bytes([HOME]) + u16(65535, 60000) + ticks(10)
    current = joint(t1=65535, t2=0, k=65535, b=0) + (ticks(100) + beat) * 3
    sensor = joint() + ticks(10) + bytes([CURR | RAW_VARIANT]) + b"\xff" * 24 + ticks(10) \
        + bytes([ENC | RAW_VARIANT]) + u16(100, 9000) + ticks(5)
    traj = (bytes([SEG]) + bytes([1]) + u16(30000, 20000, 50000, 1000, 0, 0)
            + bytes([SEG]) + bytes([2]) + u16(30000, 32767, 50000, 30000, 0, 60000)
            + bytes([START]) + u16(0, 0, 20000, 20000, 200, 200) + b"\x00" + b"\x01"
            + (ticks(200) + beat) * 3 + ticks(256) * 4)
    params = bytes([SETP, 44]) + u16(20000) + bytes([SETP, 22]) + u16(10000) \
        + bytes([GETP]) + u16(3) + joint() + bytes([SETP, 44]) + u16(40000) + ticks(30)
    # The same safety paths through the protocol server: a session, commands as frames (they
    # feed the watchdog), a ping, then silence.
    session = (bytes([HELLO]) + struct.pack("<I", 5) + bytes([JOINT_FRAME]) + u16(30000, 40000, 20000, 20000, 1000, 1000)
               + ticks(200) + bytes([FRAME, 0x02]) + u16(9) + b"\x02hi" + ticks(200)
               + bytes([FRAME, 0x15]) + u16(10) + b"\x00" + ticks(256) * 5 + bytes([JOINT_FRAME])
               + u16(1, 2, 3, 4, 5, 6) + ticks(5))
    return {"watchdog": watchdog, "session": session, "fault_refusal": refusal, "clock_jump": jump,
            "tx_overflow": overflow, "joint_limit": joint_limit, "current_limit": current,
            "sensor_fault": sensor, "trajectory": traj, "params": params}


def main() -> None:
    for target, seeds in (("fuzz_client", client_seeds()), ("fuzz_protocol", protocol_seeds()),
                          ("fuzz_firmware_safety", firmware_seeds())):
        d = ROOT / target
        d.mkdir(parents=True, exist_ok=True)
        for name, data in seeds.items():
            (d / name).write_bytes(data)
            print(f"{d.relative_to(ROOT.parent)}/{name}: {len(data)} bytes")


if __name__ == "__main__":
    main()
