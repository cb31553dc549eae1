"""Shared by tests/python and tests/hil: a test that runs past its timeout is named, and the
interpreter's garbage collector does not stall the real-time tests.

pytest-timeout (the ``timeout`` settings in pyproject.toml) stops a hung run with its "thread"
method, which works whatever the test's threads are doing (a SIGALRM handler would wait for
the main thread to get back to Python bytecode, which a blocked C++ call never does): it dumps
every thread's stack and ends the process. Its dump does not say which test it was; this
timer says so first, then hands over to pytest-timeout's own.

The virtual hand runs in real time, and part of what its tests exercise runs in Python threads
of the test process (qddhand.faultline's proxies, the recorders' writers). A full collection of
the oldest generation stops every Python thread for as long as it takes to traverse every
object the session has kept: up to 218 ms inside a test, measured at load 9-11 over four test
files (test_recording, test_sweep, test_schema, test_fault_injection), which matches the 0.222 s
gap that once starved a finger's telemetry past a 0.2 s watchdog. So each test module starts
with the garbage collected and what survives frozen (gc.freeze: moved to a generation the
collector never traverses): a collection then walks only what the module itself made (the
longest pause inside a test over the same four files: 13 ms). What a module leaves behind is
collected when the next one starts."""

from __future__ import annotations

import gc
import threading

import pytest

try:
    from pytest_timeout import timeout_timer as _dump_and_exit
except ImportError:  # pytest-timeout absent or reorganised: its own timer (or none) applies
    _dump_and_exit = None


# optionalhook: without pytest-timeout (a user running pytest outside the test command) there is
# no such hook to validate against, and nothing to name.
@pytest.hookimpl(tryfirst=True, optionalhook=True)
def pytest_timeout_set_timer(item, settings):
    if _dump_and_exit is None or settings.method != "thread":
        return None

    def expire() -> None:
        capman = item.config.pluginmanager.getplugin("capturemanager")
        if capman:  # to the terminal, not into the test's captured output
            capman.suspend_global_capture(item)
        terminal = item.config.get_terminal_writer()
        terminal.line()
        terminal.sep("+", f"TIMEOUT: {item.nodeid} still running after {settings.timeout:g} s")
        _dump_and_exit(item, settings)

    timer = threading.Timer(settings.timeout, expire)
    timer.name = f"pytest-timeout {item.nodeid}"
    timer.daemon = True

    def cancel() -> None:
        timer.cancel()
        timer.join()

    item.cancel_timeout = cancel  # what pytest-timeout's pytest_timeout_cancel_timer calls
    timer.start()
    return True


@pytest.fixture(scope="module", autouse=True)
def _collected_and_frozen():
    """Each module: the garbage collected, the survivors frozen (see the docstring above)."""
    gc.unfreeze()
    gc.collect()
    gc.freeze()
    yield
