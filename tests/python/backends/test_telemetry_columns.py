"""Telemetry the client chooses (docs/protocol.md, telemetry columns), over the virtual hand:
the default columns fit 1 kHz at 921600 baud and leave the current loop's columns out; asking
for them makes them travel; asking for more than the line carries every tick warns and streams
every second tick (never a silent halving); an explicit rate the line cannot carry is refused
naming the largest it carries; a column that is not carried is absent, never a zero."""

import re
import warnings

import numpy as np
import pytest

import qddhand as qh
from qddhand.api import schema
from qddhand.backends.serial import DeviceRefusedError, TelemetryRateWarning
from qddhand.backends.virtual import VirtualHand

CURRENT_LOOP = ["q", "q_dot", "desired", "i_q", "i_d", "iq_ref", "u_q", "u_d"]
ALL = [c["name"] for c in schema.TELEMETRY_COLUMNS]


@pytest.fixture
def vh():
    with VirtualHand() as v:
        yield v


def test_the_default_set_fits_every_tick_and_leaves_the_loop_columns_out(vh):
    with warnings.catch_warnings():
        warnings.simplefilter("error", TelemetryRateWarning)  # 1 kHz fits: no warning
        hand = vh.connect()
    with hand:
        tel = hand.backend.telemetry
        assert tel["columns"] == schema.DEFAULT_TELEMETRY
        assert tel["rate_hz"] == pytest.approx(hand.config.control.impedance_rate)
        assert "iq_ref" not in tel["state_columns"] and "x" in tel["state_columns"]
        st = hand.left.state
        with pytest.raises(AttributeError, match="telemetry"):
            st.iq_ref  # absent: the message says how to ask for it
        assert "iq_ref" not in st.to_dict()


def test_the_current_loop_columns_travel_when_asked_for(vh):
    with vh.connect(telemetry=CURRENT_LOOP) as hand:
        assert hand.backend.telemetry["rate_hz"] == pytest.approx(1000.0)
        hand.left.joint_impedance([1.2, 0.6], 0.5, 0.02)
        hand.run(0.1)
        iq = np.array([0.3, -0.2])
        hand.left.motor_currents(iq)
        with hand.record() as rec:
            hand.run(0.05)
        hand.left.idle()
        d = rec.data
        # The firmware's own references, as commanded, within the column's 1 mA count.
        assert np.abs(d["left.iq_ref"][-10:] - iq).max() <= 1e-3
        assert np.isfinite(d["left.u_q"]).all() and np.isfinite(d["left.u_d"]).all()
        # Not subscribed, so absent (tau_joint, and force, which is rebuilt from it).
        for gone in ("left.tau_joint", "left.force", "left.temperature", "left.thermal_budget"):
            assert gone not in d, gone
        assert "left.x" in d and "left.theta_desired" in d  # rebuilt from q and desired
        # One row per tick on the device's clock (the row count depends on the host's
        # scheduling around the run: no ceiling), 50 ticks at least most of them.
        assert len(d["t"]) >= 45 and np.allclose(np.diff(d["left.t"]), 1e-3), len(d["t"])


def test_more_columns_than_fit_every_tick_warn_and_stream_every_second_tick(vh):
    assert schema.telemetry_capacity(921600.0, ALL) < 1000.0  # the premise: all do not fit
    with pytest.warns(TelemetryRateWarning, match="every 2 ticks"):
        hand = vh.connect(telemetry=ALL)
    with hand:
        assert hand.backend.telemetry["rate_hz"] == pytest.approx(500.0)
        with hand.record() as rec:
            hand.run(0.1)
        n = len(rec.data["t"])
        assert n >= 45 and np.allclose(np.diff(rec.data["left.t"]), 2e-3), n  # every second tick
        assert {"left.iq_ref", "left.tau_joint_desired", "left.force"} <= set(rec.data)
        assert rec.metadata["telemetry"]["rate_hz"] == pytest.approx(500.0)


def test_an_explicit_rate_the_line_cannot_carry_is_refused(vh):
    cap = schema.telemetry_capacity(921600.0, ALL)
    with pytest.raises(DeviceRefusedError, match=re.escape("fit at most %.6g Hz" % cap)):
        vh.connect(telemetry=ALL, telemetry_rate=1000.0)
    with pytest.raises(ValueError, match="unknown telemetry column 'bogus'"):
        vh.connect(telemetry=["q", "bogus"])


def test_columns_change_while_connected(vh):
    with vh.connect() as hand:
        hand.backend.set_telemetry(columns=CURRENT_LOOP)
        hand.run(0.02)
        assert np.isfinite(hand.left.state.iq_ref).all()
        with pytest.raises(AttributeError):
            hand.left.state.tau_joint
        with pytest.raises(DeviceRefusedError, match="at most"):
            hand.backend.set_telemetry(columns=ALL, rate_hz=1000.0)
        assert hand.backend.telemetry["columns"] == CURRENT_LOOP  # the refusal changed nothing


def test_every_serial_column_is_carried_or_rebuilt():
    """Each schema column declared for serial names the telemetry columns it needs, all of
    which exist, and with every column subscribed the serial backend produces them all."""
    names = set(ALL)
    serial = [c for c in schema.SCHEMA if "serial" in c["backends"]]
    for c in serial:
        assert set(c["telemetry"]) <= names, c
    assert set(schema.columns("serial", ALL)) == {c["name"] for c in serial}
