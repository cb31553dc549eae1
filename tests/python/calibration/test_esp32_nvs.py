"""The ESP32 firmware a user flashes, end to end from Python: its calibration record persists in
NVS across a power cycle (docs/calibration.md, "Where the record lives").

Two virtual ESP32 fingers (firmware/esp32/host/virtual_esp32.cpp: the ESP32 layer compiled
against SimpleFOC's sources, on the board model, behind pseudo-terminals) each keep their flash
in a file. ``Hand.calibrate()`` over the link stores the record there; the next start of the
same processes boots from it: no alignment sweep, the record loaded and in use. The binaries
come from the ESP32 step of the test command (``firmware/esp32/host/run.sh``), which needs
SimpleFOC's sources; where they are missing that step skips and so does this test.
"""

import os
import subprocess
import time
from pathlib import Path

import pytest

import qddhand as qh
from qddhand.calibration import FingerCalibration

ROOT = Path(__file__).resolve().parents[3]
OUT = Path(os.environ.get("QDD_ESP32_HOST_OUT", ROOT / "build" / "esp32-host"))
BINARIES = [OUT / f"esp32-virtual-finger-{side}" for side in ("left", "right")]

pytestmark = pytest.mark.skipif(
    not all(b.exists() for b in BINARIES),
    reason="the virtual ESP32 fingers are not built (firmware/esp32/host/run.sh builds them "
           "where SimpleFOC's sources are available)")


class _Fingers:
    """Both virtual ESP32 fingers, each with its flash in nvs_dir; the boot logs kept."""

    def __init__(self, nvs_dir: Path):
        self.procs = []
        self.ports = []
        self.logs = []
        try:
            for side, binary in zip(("left", "right"), BINARIES):
                log = open(nvs_dir / f"{side}.log", "w+")
                self.logs.append(log)
                self.procs.append(subprocess.Popen([str(binary), "--nvs", str(nvs_dir / f"{side}.nvs")],
                                                   stdout=log, stderr=subprocess.STDOUT))
            deadline = time.monotonic() + 60.0  # the sweeps' boot is ~10 s of board time
            while len(self.ports) < 2:
                assert time.monotonic() < deadline, "the virtual ESP32 fingers did not boot"
                assert all(p.poll() is None for p in self.procs), self.text()
                self.ports = [line.split()[1] for line in self.text().splitlines()
                              if line.startswith("PORT ")]
                time.sleep(0.1)
        except BaseException:
            self.stop()
            raise

    def text(self) -> str:
        out = []
        for log in self.logs:
            log.flush()
            log.seek(0)
            out.append(log.read())
        return "\n".join(out)

    def stop(self) -> None:
        for p in self.procs:
            p.terminate()
        for p in self.procs:
            p.wait(timeout=10)
        for log in self.logs:
            log.close()


def _boot(nvs_dir: Path):
    fingers = _Fingers(nvs_dir)
    log = fingers.text()
    assert log.count("BOOT ok") == 2, log
    return fingers, log


def test_calibration_stored_in_nvs_is_used_at_the_next_power_up(tmp_path):
    # First power-up, empty flash: each board aligns its motors at boot.
    fingers, log = _boot(tmp_path)
    try:
        assert log.count("aligned: direction") == 4 and "calibration from NVS" not in log, log
        hand = qh.Hand.connect(*fingers.ports)
        try:
            res = hand.calibrate()
            found = [f.motors for f in res.fingers]
            assert all(f.state == "done" and f.stored for f in res.fingers)
        finally:
            hand.close()
    finally:
        fingers.stop()
    assert all((tmp_path / f"{s}.nvs").stat().st_size > 0 for s in ("left", "right"))

    # Second power-up, same flash: no sweep; the record loaded and in use, as found.
    fingers, log = _boot(tmp_path)
    try:
        assert log.count("calibration from NVS") == 2 and "aligned: direction" not in log, log
        hand = qh.Hand.connect(*fingers.ports)
        try:
            for side in (0, 1):
                rep = hand.backend.calibration(side)
                assert rep["state"] == "loaded" and rep["stored"], rep
                assert rep["steps"] == 15  # sense offsets, alignment, homing, cogging
                back = FingerCalibration.from_report(("left", "right")[side], rep).motors
                for m in (0, 1):
                    # The stored floats come back bit for bit (the record's CRC holds).
                    assert back[m].electrical_offset == found[side][m].electrical_offset
                    assert back[m].zero_count == found[side][m].zero_count
                    assert back[m].cogging == found[side][m].cogging
            # The finger still does what it is told with the stored record: a joint pose held
            # within the static error a 1 N m/rad spring leaves against gravity, friction and
            # cogging (the host check's bound: 0.062 rad).
            target = hand.left.state.theta + [0.1, -0.1]
            hand.left.joint_impedance(target, stiffness=[1.0, 1.0], damping=[0.03, 0.03])
            hand.run(1.5)
            err = abs(hand.left.state.theta - target).max()
            assert err < 0.062, err
        finally:
            hand.close()
    finally:
        fingers.stop()
