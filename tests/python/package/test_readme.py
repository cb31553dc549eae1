"""Every example in README.md works as written, alone, in a fresh interpreter.

The ```python blocks run one by one in a new ``python -c`` of the installed package, in an empty
folder. A block that opens the real hand's ports (``"/dev/ttyUSB0"``, ``"/dev/ttyUSB1"`` outside a
comment) gets the virtual hand's two ptys in their place, which is all that changes. The ```sh
blocks run line by line in bash with the installed ``qddhand`` first on PATH (a line naming the
real hand's ports gets the virtual hand's, as above); ``qddhand virtual``
(which serves until Ctrl-C) is connected to and then stopped with SIGINT, and a ``--duration`` is
shortened to 2 s. The Quick start block is not run here: tests/run_all.sh runs its first line in a
fresh venv (the bare-machine step) and is its second line.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
README = ROOT / "README.md"
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.M | re.S)
DEVICE_PORTS = ("/dev/ttyUSB0", "/dev/ttyUSB1")
BIN = Path(sys.executable).parent


def _blocks(lang: str) -> list[str]:
    return [m.group(2) for m in FENCE.finditer(README.read_text()) if m.group(1) == lang]


def _code_part(line: str) -> str:
    return line.split("#", 1)[0]


def _is_quick_start(block: str) -> bool:
    return "tests/run_all.sh" in block


PYTHON_BLOCKS = _blocks("python")
SHELL_LINES = [line.strip() for block in _blocks("sh") if not _is_quick_start(block)
               for line in block.splitlines() if _code_part(line).strip()]


def _env() -> dict:
    env = dict(os.environ)
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    return env


def test_readme_has_the_examples_this_test_runs():
    assert len(PYTHON_BLOCKS) >= 3 and len(SHELL_LINES) >= 4
    quick = [b for b in _blocks("sh") if _is_quick_start(b)]
    assert len(quick) == 1
    lines = [line for line in quick[0].splitlines() if line.strip()]
    assert len(lines) == 2, "the Quick start is two command lines"
    assert "pip install ." in lines[0] and "qddhand demo --plot" in lines[0]
    assert lines[1] == "bash tests/run_all.sh"


@pytest.mark.parametrize("index", range(len(PYTHON_BLOCKS)))
def test_readme_python_example_runs_alone(index, tmp_path):
    code = PYTHON_BLOCKS[index]
    needs_device = any(f'"{port}"' in _code_part(line) for line in code.splitlines()
                       for port in DEVICE_PORTS)
    if needs_device:
        from qddhand.virtual import VirtualHand

        vh = VirtualHand().start()
        for port, pty in zip(DEVICE_PORTS, vh.ports):
            code = code.replace(f'"{port}"', repr(pty))
    try:
        proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=_env(),
                              capture_output=True, text=True, timeout=180)
    finally:
        if needs_device:
            vh.stop()
    assert proc.returncode == 0, f"README python block {index}:\n{code}\n{proc.stderr}"
    out = proc.stdout.strip()
    assert re.search(r"[-+]?\d+\.\d+", out), f"block {index} printed no measurement: {out!r}"
    if "res.held" in code:  # the grasp example prints whether the ball was held first
        assert out.split()[0] == "True", out


def _shell_command(line: str) -> str:
    words = shlex.split(line, comments=True)
    assert words and words[0] == "qddhand", f"README shell example is not a qddhand command: {line}"
    return line


def _run_virtual(line: str, cwd: Path) -> None:
    """Starts the README's ``qddhand virtual`` line, reads its ports, uses them, stops it."""
    words = shlex.split(line, comments=True)
    duration = None
    if "--duration" in words:
        k = words.index("--duration")
        words[k + 1] = "2"  # the README's minute shortened
        duration = 2.0
    t0 = time.monotonic()
    proc = subprocess.Popen(words, cwd=cwd, env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        left = proc.stdout.readline().split()
        right = proc.stdout.readline().split()
        assert left[:1] == ["left"] and right[:1] == ["right"], (left, right, proc.stderr.read())
        ports = (left[1], right[1])
        assert all(os.path.exists(p) for p in ports)
        if duration is None:
            import qddhand as qh

            with qh.Hand.connect(*ports) as hand:
                hand.left.joint_impedance([1.2, 0.6], stiffness=0.5, damping=0.01)
                hand.run(0.3)
                assert hand.left.state.t > 0.2
            proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=15) == 0, proc.stderr.read()
        if duration is not None:
            assert duration <= time.monotonic() - t0 < duration + 12
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.parametrize("line", SHELL_LINES)
def test_readme_shell_example_runs(line, tmp_path):
    _shell_command(line)
    words = shlex.split(line, comments=True)
    if words[1] == "virtual":
        _run_virtual(line, tmp_path)
        return
    vh = None
    if any(port in _code_part(line) for port in DEVICE_PORTS):  # the virtual hand's ptys instead
        from qddhand.virtual import VirtualHand

        vh = VirtualHand().start()
        for port, pty in zip(DEVICE_PORTS, vh.ports):
            line = line.replace(port, pty)
    try:
        proc = subprocess.run(["bash", "-c", line], cwd=tmp_path, env=_env(),
                              capture_output=True, text=True, timeout=300)
    finally:
        if vh is not None:
            vh.stop()
    assert proc.returncode == 0, f"{line}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    if "--json" in words:
        data = json.loads(proc.stdout)
        if words[1] == "reproduce":
            runs = data if isinstance(data, list) else [data]
            assert runs and all(r["passed"] for r in runs)
            ids = [w for w in words[2:] if re.fullmatch(r"R\d+", w)]
            if ids:
                assert [r["id"] for r in runs] == ids
        if words[1] == "bench":
            assert data and all(isinstance(v, dict) and v for v in data.values())
    if "--plot" in words:
        pattern = words[words.index("--plot") + 1]
        if "{id}" in pattern:
            from qddhand import results

            ids = results.all_ids() if "--all" in words else [w for w in words if re.fullmatch(r"R\d+", w)]
            paths = [tmp_path / pattern.format(id=rid) for rid in ids]
        else:
            paths = [tmp_path / pattern]
        for path in paths:
            assert path.stat().st_size > 10_000, path
