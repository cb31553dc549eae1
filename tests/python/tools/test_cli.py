"""The ``qddhand`` command line as a user runs it (the installed script, in a subprocess): the
one version, ``--help`` of every command explaining every option, and each option doing what
its help says. The table FLAG_RUNS must name every option the parser has, so a new option
without a test here fails ``test_every_option_is_exercised``."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

import pytest

from qddhand import cli

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[3]
QDDHAND = str(Path(sys.executable).parent / "qddhand")
MY_HAND = ROOT / "examples" / "my_hand.toml"


def _run(*args: str, cwd: Path | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([QDDHAND, *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = cli.build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _options(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in parser._actions if not isinstance(a, argparse._HelpAction)]


def test_version_is_pyproject_s_everywhere():
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    proc = _run("--version")
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"qddhand {version}"
    import qddhand

    assert qddhand.__version__ == metadata.version("qddhand") == version
    assert qddhand.core.__version__ == version  # the compiled module was built from the same


def test_installed_metadata_is_complete():
    meta = metadata.metadata("qddhand")
    assert meta["Summary"] and meta["License"] and meta["Requires-Python"]
    assert meta.get_all("Project-URL") and all("https://" in u for u in meta.get_all("Project-URL"))
    classifiers = meta.get_all("Classifier")
    assert "License :: OSI Approved :: MIT License" in classifiers
    assert any(c.startswith("Programming Language :: Python :: 3.") for c in classifiers)
    # The README is the description: the body of the metadata, or its Description header where
    # importlib_metadata (imported by Dask, as the sweep tests run it) answers for the stdlib.
    assert "qddhand demo --plot grasp.png" in (meta.get_payload() or meta["Description"] or "")


@pytest.mark.parametrize("command", sorted(_subparsers()))
def test_help_explains_every_option(command):
    proc = _run(command, "--help")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"usage: qddhand {command}")
    for action in _options(_subparsers()[command]):
        assert action.help and len(action.help) > 15, f"{command} {action.dest}: no real help"
        names = action.option_strings or [action.metavar or action.dest]
        assert all(name in proc.stdout for name in names), (command, names)


def test_top_level_help_lists_the_commands():
    proc = _run("--help")
    assert proc.returncode == 0
    for command in _subparsers():
        assert command in proc.stdout


# option -> the test below that runs it
FLAG_RUNS = {
    ("demo", "--plot"): "test_demo_plot",
    ("demo", "--movie"): "test_demo_plot",
    ("reproduce", "ids"): "test_reproduce_ids_json_plot_seed_quick",
    ("reproduce", "--json"): "test_reproduce_ids_json_plot_seed_quick",
    ("reproduce", "--plot"): "test_reproduce_ids_json_plot_seed_quick",
    ("reproduce", "--seed"): "test_reproduce_ids_json_plot_seed_quick",
    ("reproduce", "--quick"): "test_reproduce_ids_json_plot_seed_quick",
    ("reproduce", "--all"): "test_reproduce_all_quick",
    ("bench", "--json"): "test_bench_only_json",
    ("bench", "--only"): "test_bench_only_json",
    ("virtual", "--baud"): "test_virtual_every_option",
    ("virtual", "--latency"): "test_virtual_every_option",
    ("virtual", "--drop-rate"): "test_virtual_every_option",
    ("virtual", "--corrupt-rate"): "test_virtual_every_option",
    ("virtual", "--seed"): "test_virtual_every_option",
    ("virtual", "--config"): "test_virtual_every_option",
    ("virtual", "--duration"): "test_virtual_every_option",
    ("status", "left"): "test_status_reports_and_clears_faults",
    ("status", "right"): "test_status_reports_and_clears_faults",
    ("status", "--clear-faults"): "test_status_reports_and_clears_faults",
    ("status", "--json"): "test_status_reports_and_clears_faults",
    ("status", "--baud"): "test_status_reports_and_clears_faults",
    ("monitor", "ports"): "test_monitor_shows_live_telemetry",
    ("monitor", "--virtual"): "test_monitor_shows_live_telemetry",
    ("monitor", "--refresh"): "test_monitor_shows_live_telemetry",
    ("monitor", "--duration"): "test_monitor_shows_live_telemetry",
    ("monitor", "--baud"): "test_monitor_shows_live_telemetry",
    ("record", "left"): "test_record_ports_and_virtual",
    ("record", "right"): "test_record_ports_and_virtual",
    ("record", "-o"): "test_record_ports_and_virtual",
    ("record", "--duration"): "test_record_ports_and_virtual",
    ("record", "--virtual"): "test_record_ports_and_virtual",
    ("record", "--baud"): "test_record_ports_and_virtual",
    ("excite", "left"): "test_excite_and_identify",
    ("excite", "right"): "test_excite_and_identify",
    ("excite", "--simulated"): "test_excite_and_identify",
    ("excite", "--config"): "test_excite_and_identify",
    ("excite", "--side"): "test_excite_and_identify",
    ("excite", "-o"): "test_excite_and_identify",
    ("excite", "--quick"): "test_excite_and_identify",
    ("excite", "--seed"): "test_excite_and_identify",
    ("excite", "--truth"): "test_excite_and_identify",
    ("identify", "recordings"): "test_excite_and_identify",
    ("identify", "-o"): "test_excite_and_identify",
    ("identify", "--config"): "test_excite_and_identify",
    ("identify", "--friction-share"): "test_excite_and_identify",
    ("identify", "--finger"): "test_excite_and_identify",
    ("identify", "--json"): "test_excite_and_identify",
    ("virtual", "--truth"): "test_virtual_truth_and_calibration_file",
    ("virtual", "--calibration-file"): "test_virtual_truth_and_calibration_file",
    ("calibrate", "left"): "test_calibrate_ports_and_virtual",
    ("calibrate", "right"): "test_calibrate_ports_and_virtual",
    ("calibrate", "--virtual"): "test_calibrate_ports_and_virtual",
    ("calibrate", "--baud"): "test_calibrate_ports_and_virtual",
    ("calibrate", "--truth"): "test_calibrate_ports_and_virtual",
    ("calibrate", "--calibration-file"): "test_calibrate_ports_and_virtual",
    ("calibrate", "--realtime-factor"): "test_calibrate_ports_and_virtual",
    ("calibrate", "--steps"): "test_calibrate_ports_and_virtual",
    ("calibrate", "--timeout"): "test_calibrate_ports_and_virtual",
}


def test_every_option_is_exercised():
    have = {(cmd, a.option_strings[0] if a.option_strings else a.dest)
            for cmd, p in _subparsers().items() for a in _options(p)}
    assert have == set(FLAG_RUNS)
    assert all(name in globals() for name in FLAG_RUNS.values())


def test_demo_plot(tmp_path):
    proc = _run("demo", "--plot", "g.png", "--movie", "g.gif", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "held: yes" in proc.stdout and "animation: g.gif" in proc.stdout
    assert (tmp_path / "g.png").stat().st_size > 20_000
    assert (tmp_path / "g.gif").read_bytes()[:6] == b"GIF89a"


def test_reproduce_ids_json_plot_seed_quick(tmp_path):
    proc = _run("reproduce", "R16", "R1", "--quick", "--json", "--seed", "3",
                "--plot", "fig_{id}.png", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    runs = json.loads(proc.stdout)
    assert [r["id"] for r in runs] == ["R16", "R1"] and all(r["passed"] for r in runs)
    assert (tmp_path / "fig_R16.png").stat().st_size > 10_000
    assert (tmp_path / "fig_R1.png").stat().st_size > 10_000
    # The seed reaches the run: R1's noisy fit differs between seeds, R16's geometry does not.
    other = json.loads(_run("reproduce", "R1", "--quick", "--json", "--seed", "4").stdout)
    assert other["metrics"] != runs[1]["metrics"]
    assert json.loads(_run("reproduce", "R16", "--quick", "--json").stdout)["metrics"] == runs[0]["metrics"]


def test_reproduce_all_quick():
    proc = _run("reproduce", "--all", "--quick", "--json", timeout=300)
    assert proc.returncode == 0, proc.stderr
    from qddhand import results

    assert [r["id"] for r in json.loads(proc.stdout)] == results.all_ids()


@pytest.mark.parametrize("args, message", [
    ((), "give result ids"),
    (("R99",), "unknown id"),
    (("R1", "R16", "--plot", "one.png"), "'{id}'"),
])
def test_reproduce_rejects_bad_arguments(args, message):
    proc = _run("reproduce", *args)
    assert proc.returncode == 2 and message in proc.stderr


def test_bench_only_json():
    proc = _run("bench", "--only", "sim", "--json")
    assert proc.returncode == 0, proc.stderr
    figures = json.loads(proc.stdout)
    assert list(figures) == ["sim"] and figures["sim"]["realtime_factor"] > 1
    bad = _run("bench", "--only", "nope")
    assert bad.returncode == 2 and "known: " in bad.stderr


def _ports(proc: subprocess.Popen) -> tuple[str, str]:
    left = proc.stdout.readline().split()
    right = proc.stdout.readline().split()
    assert left[:1] == ["left"] and right[:1] == ["right"], (left, right)
    return left[1], right[1]


def test_virtual_every_option():
    """All options at once: the hand serves a client with the given config and stops by itself
    after --duration."""
    from qddhand import HandConfig, Hand

    duration = 3.0
    t0 = time.monotonic()
    proc = subprocess.Popen([QDDHAND, "virtual", "--baud", "1500000", "--latency", "0.0005",
                             "--drop-rate", "0", "--corrupt-rate", "0", "--seed", "7",
                             "--config", str(MY_HAND), "--duration", str(duration)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ports = _ports(proc)
        with Hand.connect(*ports, config=HandConfig.from_toml(MY_HAND)) as hand:
            hand.left.joint_impedance([1.2, 0.6], stiffness=0.5, damping=0.01)
            hand.run(0.5)
            assert hand.left.state.t > 0.4
        assert proc.wait(timeout=duration + 15) == 0, proc.stderr.read()
        assert time.monotonic() - t0 >= duration
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_virtual_until_ctrl_c_and_as_a_module():
    for argv in ([QDDHAND, "virtual"], [sys.executable, "-m", "qddhand.virtual", "--seed", "2"]):
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            ports = _ports(proc)
            assert all(os.path.exists(p) for p in ports)
            time.sleep(0.5)
            assert proc.poll() is None  # still serving
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=15) == 0
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


@pytest.mark.parametrize("args, message", [
    (("--drop-rate", "2"), "drop_rate"),
    (("--corrupt-rate", "-0.1"), "corrupt_rate"),
    (("--baud", "0"), "baud"),
    (("--seed", "-1"), "seed"),
    (("--latency", "-1"), "latency"),
    (("--duration", "0"), "--duration"),
    (("--config", "no_such_hand.toml"), "no_such_hand.toml"),
    (("--no-such-option",), "unrecognized arguments"),
])
def test_virtual_rejects_bad_values(args, message):
    proc = _run("virtual", *args, timeout=30)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr


def test_status_reports_and_clears_faults():
    import qddhand as qh
    from qddhand.virtual import VirtualHand

    with VirtualHand() as vh:
        left, right = vh.ports
        with vh.connect() as hand:  # leave the left finger with a watchdog fault
            hand.left.joint_impedance([1.2, 0.6], 0.5, 0.01)
            hand.set_heartbeat(False)
            with pytest.raises(qh.FingerFaultError):
                hand.run(hand.config.control.watchdog_timeout + 0.05)
        proc = _run("status", left, right)
        assert proc.returncode == 1, proc.stderr
        assert "fault watchdog: no command or heartbeat" in proc.stdout
        assert "faults latched on left" in proc.stdout
        assert "right: " in proc.stdout and f"protocol {qh.core.PROTOCOL_VERSION}" in proc.stdout
        time.sleep(1.2)  # the firmware measures its rates over a second of its clock
        proc = _run("status", left, right, "--json", "--clear-faults", "--baud", "921600")
        assert proc.returncode == 0, proc.stderr
        report = json.loads(proc.stdout)
        assert report["left"]["faults"] == ["watchdog"] and report["left"]["cleared"]
        assert report["right"]["faults"] == [] and report["right"]["config_matches"]
        # The rates the firmware achieved on its clock: 5 kHz FOC, 1 kHz impedance (the
        # virtual hand paces the firmware to the wall clock; a loaded host slows it a little).
        for side in ("left", "right"):
            assert 4500 <= report[side]["foc_rate"] <= 5050, report[side]
            assert report[side]["impedance_rate"] == pytest.approx(report[side]["foc_rate"] / 5)
        proc = _run("status", left, right)
        assert proc.returncode == 0 and proc.stdout.count("faults: none") == 2, proc.stdout
    proc = _run("status", "/dev/does-not-exist", "/dev/null", "--baud", "12345")
    assert proc.returncode == 2 and "baud" in proc.stderr


def test_monitor_shows_live_telemetry():
    import re

    proc = _run("monitor", "--virtual", "--duration", "1.3", "--refresh", "2")
    assert proc.returncode == 0, proc.stderr
    blocks = [b for b in proc.stdout.split("\n\n") if b.strip()]
    assert len(blocks) >= 2, proc.stdout
    last = blocks[-1]
    assert last.startswith("left") and "\nright" in last and "faults: none" in last
    rates = [float(r) for r in re.findall(r"telemetry\s+(\d+) Hz", last)]
    # 1 kHz telemetry, counted per second of wall time since the last refresh: at most the
    # 1 kHz (and a little for the refresh's own timing), and at least half of it, as a loaded
    # host slows the virtual hand below real time (755 Hz with the fingers' clocks 0.2 s apart,
    # at load average 11; README, "Known limitations").
    assert len(rates) == 2 and all(500 <= r <= 1100 for r in rates), last
    assert "theta (rad)" in last and "x (mm)" in last and "state age" in last
    from qddhand.virtual import VirtualHand

    with VirtualHand() as vh:  # real ports, at another baud rate the ptys ignore
        proc = _run("monitor", *vh.ports, "--duration", "0.6", "--refresh", "5", "--baud", "460800")
        assert proc.returncode == 0 and proc.stdout.count("\nright") >= 2, proc.stderr
    assert _run("monitor").returncode == 2
    assert "--refresh" in _run("monitor", "--virtual", "--refresh", "500").stderr
def test_record_ports_and_virtual(tmp_path):
    """qddhand record streams a hand's rows to a file that load_recording reads: from the
    virtual hand it starts itself, and from two ports (a virtual hand served here)."""
    import numpy as np

    import qddhand as qh
    from qddhand.virtual import VirtualHand

    proc = _run("record", "-o", "v.parquet", "--duration", "0.5", "--virtual", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "lost samples left 0 right 0" in proc.stdout, proc.stdout
    rec = qh.load_recording(tmp_path / "v.parquet")
    assert rec.metadata["backend"] == "serial"
    assert len(rec.data["t"]) >= 250  # 500 frames at 1 kHz; the last may still be in flight
    assert (np.diff(rec.data["right.seq"]) == 1).all()
    with VirtualHand() as vh:
        proc = _run("record", *vh.ports, "-o", str(tmp_path / "p.parquet"), "--duration", "0.3")
    assert proc.returncode == 0, proc.stderr
    assert len(qh.load_recording(tmp_path / "p.parquet").data["t"]) >= 150
    # At 460800 baud a 1 kHz telemetry stream does not fit (71 B x 10 bits x 1000 per second):
    # told the speed, the client asks for every second frame and loses none.
    with VirtualHand(baud=460800) as vh:
        proc = _run("record", *vh.ports, "-o", str(tmp_path / "s.parquet"), "--duration", "0.4",
                    "--baud", "460800")
    assert proc.returncode == 0, proc.stderr
    assert "lost samples left 0 right 0" in proc.stdout, proc.stdout
    slow = qh.load_recording(tmp_path / "s.parquet").data
    # Every second frame on the device's clock, none lost: that is the claim. The rows span the
    # 0.4 s run plus what arrived between the start of the recording and the start of run() and
    # what was in flight after it, which grows on a loaded host (209 rows, 0.416 s, beside two
    # CPU-bound processes), so the count has a floor (more than half the run) and no ceiling.
    assert len(slow["t"]) >= 120 and np.allclose(np.diff(slow["left.t"]), 2e-3)
    for bad, why in ((["-o", "x.parquet", "--duration", "1"], "LEFT RIGHT, or --virtual"),
                     (["-o", "x.parquet", "--duration", "0", "--virtual"], "--duration"),
                     (["-o", "no/such/x.parquet", "--duration", "1", "--virtual"], "path: folder")):
        proc = _run("record", *bad, cwd=tmp_path)
        assert proc.returncode == 2 and why in proc.stderr, (bad, proc.stderr)


def test_excite_and_identify(tmp_path):
    """qddhand excite writes one recording per bench run; qddhand identify fits them and writes
    a description (docs/identification.md)."""
    import qddhand as qh

    proc = _run("excite", "--simulated", "--quick", "--config", str(MY_HAND), "--side", "right",
                "--seed", "2", "-o", "runs", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    files = sorted((tmp_path / "runs").glob("right_*.parquet"))
    assert [f.name for f in files] == ["right_breakaway.parquet", "right_chirp.parquet",
                                       "right_current_steps.parquet", "right_sweep.parquet"]
    proc = _run("identify", *map(str, files), "-o", "hand.toml", "--config", str(MY_HAND),
                "--friction-share", "0.4", "--finger", "detached", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    m1 = out["motors"]["right.motor1"]
    # the share reached the fit: the description's friction is the bench's / (1 - 0.4)
    assert m1["c"]["value"] == pytest.approx(m1["c_bench"]["value"] / 0.6, rel=1e-12)
    cfg = qh.HandConfig.from_toml(tmp_path / "hand.toml")
    assert cfg.finger.l1 == qh.HandConfig.from_toml(MY_HAND).finger.l1  # --config's geometry
    # kt from the back-EMF: the quick runs hold it within 5 % (docs/identification.md)
    assert cfg.torque_constant == pytest.approx(qh.HandConfig.from_toml(MY_HAND).torque_constant,
                                                rel=0.05)
    for bad, why in ((["excite", "-o", "d"], "LEFT RIGHT"),
                     (["excite", "/dev/no-such-port-l", "/dev/no-such-port-r", "-o", "d"],
                      "no-such-port-l"),
                     (["identify", "missing.parquet", "-o", "h.toml"], "missing.parquet")):
        proc = _run(*bad, cwd=tmp_path)
        assert proc.returncode == 2 and why in proc.stderr, (bad, proc.stderr)
    assert not (tmp_path / "d").exists()  # nothing written when the run could not start
    proc = _run("excite", "/dev/a", "/dev/b", "--truth", "t.toml", "-o", "d", cwd=tmp_path)
    assert proc.returncode == 2 and "only with --simulated" in proc.stderr, proc.stderr
    if hasattr(qh, "HandTruth"):  # the hidden-truth plant: kt 10 % above what it is told
        (tmp_path / "t.toml").write_text("[left.motor0]\nkt_scale = 1.1\nelectrical_offset = 0.5\n")
        proc = _run("excite", "--simulated", "--quick", "--truth", "t.toml", "-o", "h", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        proc = _run("identify", *map(str, sorted((tmp_path / "h").glob("*.parquet"))), "-o",
                    "h.toml", "--json", cwd=tmp_path)
        kt = json.loads(proc.stdout)["motors"]["left.motor1"]["kt"]["value"]
        assert kt == pytest.approx(1.1 * qh.HandConfig.thesis().torque_constant, rel=0.05)


TRUTH = ROOT / "examples" / "hidden_truth.toml"


def test_virtual_truth_and_calibration_file(tmp_path):
    """A virtual hand on a hidden truth whose calibration is stored in the given file."""
    from qddhand import Hand

    store = tmp_path / "cal"
    proc = subprocess.Popen([QDDHAND, "virtual", "--truth", str(TRUTH), "--calibration-file",
                             str(store), "--duration", "15"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with Hand.connect(*_ports(proc)) as hand:
            res = hand.calibrate(("sense_offset", "align"))
            assert res.left.motors[0].direction == -1  # examples/hidden_truth.toml
        assert (tmp_path / "cal.left").stat().st_size == 93
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=15)
    bad = _run("virtual", "--truth", str(tmp_path / "none.toml"), "--duration", "1")
    assert bad.returncode == 2 and "none.toml" in bad.stderr


def test_calibrate_ports_and_virtual(tmp_path):
    from qddhand.virtual import VirtualHand

    proc = _run("calibrate", "--virtual", "--truth", str(TRUTH), "--calibration-file",
                str(tmp_path / "cal"), "--realtime-factor", "5", "--timeout", "30",
                "--steps", "sense_offset,align,home")
    assert proc.returncode == 0, proc.stderr
    assert "left: done, stored" in proc.stdout and "direction -1" in proc.stdout
    assert (tmp_path / "cal.right").exists()
    with VirtualHand(realtime_factor=5, baud=460800) as vh:
        proc = _run("calibrate", *vh.ports, "--steps", "sense_offset,align", "--baud", "460800")
        assert proc.returncode == 0, proc.stderr
        assert "right: done" in proc.stdout
    for bad in (("--virtual", "--steps", "wiggle"), ("only_left",)):
        proc = _run("calibrate", *bad)
        assert proc.returncode == 2 and "calibrate" in proc.stderr
