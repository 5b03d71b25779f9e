"""Command handler: every addressed command gets exactly one ACK, whatever its parameters."""

from __future__ import annotations

import math

from fake_autopilot import FakeAutopilot
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as m2

from simlink.mavlink.codec import Codec
from simlink.mavlink.commands import CommandHandler, autopilot_version
from simlink.mavlink.routing import ListOutbox
from simlink.mavlink.telemetry import StreamScheduler
from simlink.vehicle.sim import Simulation

ANY_FLOAT = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32),
                      st.sampled_from([0.0, 1.0, 21196.0, 2**31 - 1.0, -1.0]))
COMMANDS = st.one_of(st.sampled_from([400, 22, 21, 20, 176, 300, 512, 511, 510, 520, 519, 410,
                                      224, 178, 192]), st.integers(0, 65535))


def _handler():
    sim = Simulation(start_ned_m=(0.0, 0.0, 0.0))
    ap = FakeAutopilot(sim)
    streams = StreamScheduler({0: 1.0})
    return CommandHandler(ap, lambda _id: None, streams.set_interval, streams.interval_us,
                          lambda: 12.0), ap


def _rx(msg):
    (out,) = Codec(1, 1).decode(Codec(255, 190).encode(msg))
    return out


@settings(max_examples=300, deadline=None)
@given(cmd=COMMANDS, params=st.lists(ANY_FLOAT, min_size=7, max_size=7), as_int=st.booleans())
def test_one_ack_per_command_never_raises(cmd, params, as_int):
    h, _ = _handler()
    out = ListOutbox()
    if as_int:
        xy = [int(v) if math.isfinite(v) and abs(v) < 2**31 else 0 for v in params[4:6]]
        msg = m2.MAVLink_command_int_message(1, 1, 0, cmd, 0, 0, *params[:4], *xy, params[6])
    else:
        msg = m2.MAVLink_command_long_message(1, 1, cmd, 0, *params)
    assert h.handle(_rx(msg), out, 1.0)
    acks = out.of_type("COMMAND_ACK")
    assert len(acks) == 1 and acks[0].command == cmd
    assert (acks[0].target_system, acks[0].target_component) == (255, 190)
    assert acks[0].result in (0, 1, 2, 3, 4, 9)    # 9: COMMAND_UNSUPPORTED_MAV_FRAME (PX4)


def test_targets_as_px4():
    h, _ = _handler()
    out = ListOutbox()
    for ts, tc, cmd, answered in [(1, 1, 400, True), (1, 0, 400, True), (2, 1, 400, False),
                                  (1, 5, 400, False), (0, 0, 400, False), (0, 0, 520, True),
                                  (0, 7, 520, True)]:
        out.clear()
        h.handle(_rx(m2.MAVLink_command_long_message(ts, tc, cmd, 0, 0, 0, 0, 0, 0, 0, 0)),
                 out, 0.0)
        assert bool(out.of_type("COMMAND_ACK")) == answered, (ts, tc, cmd)


def test_takeoff_param7_amsl_or_height():
    h, ap = _handler()
    out = ListOutbox()
    for p7, want in [(math.nan, None), (20.0, 8.0), (5.0, 5.0)]:  # home AMSL 12 m
        h.handle(_rx(m2.MAVLink_command_long_message(1, 1, 22, 0, *[math.nan] * 6, p7)), out, 0)
        assert ap.calls[-1] == ("takeoff", want)


def test_autopilot_version_has_mission_int():
    av = autopilot_version()
    assert av.capabilities & m2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert av.capabilities & m2.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert av.flight_sw_version >> 24 == 1
