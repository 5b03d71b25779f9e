"""mission.fly.vehicle's stream requests: what the flight client keeps on a trimmed link."""

from __future__ import annotations

import io
from types import SimpleNamespace

from pymavlink.dialects.v20 import common as mavlink

from mission.fly.vehicle import DIAGNOSTIC_INTERVAL_S, VehicleLink

SET_MESSAGE_INTERVAL = 511


def _intervals_asked(link_action) -> dict[int, float]:
    """{message id: interval [us]} of the SET_MESSAGE_INTERVAL commands ``link_action`` sends."""
    wire = io.BytesIO()
    conn = SimpleNamespace(mav=mavlink.MAVLink(wire, 255, 190))
    link = VehicleLink(conn, target_system=1)
    link_action(link)
    parser = mavlink.MAVLink(None)
    msgs = parser.parse_buffer(wire.getvalue()) or []
    return {int(m.param1): m.param2 for m in msgs
            if m.get_type() == "COMMAND_LONG" and m.command == SET_MESSAGE_INTERVAL}


def test_trimming_keeps_the_land_detectors_inputs_at_2_hz_for_the_session_log():
    # a NAV_LAND PX4 did not detect (CI) could not be explained from the tlog: the range
    # finder's reading (DISTANCE_SENSOR) and PX4's distance to the ground (ALTITUDE
    # bottom_clearance) had been switched off with the other unread streams
    asked = _intervals_asked(lambda link: link.trim_streams(0.0))
    want_us = DIAGNOSTIC_INTERVAL_S * 1e6
    assert asked[mavlink.MAVLINK_MSG_ID_DISTANCE_SENSOR] == want_us == 500000
    assert asked[mavlink.MAVLINK_MSG_ID_ALTITUDE] == want_us
    assert asked[mavlink.MAVLINK_MSG_ID_HIGHRES_IMU] == -1  # still off
    assert asked[mavlink.MAVLINK_MSG_ID_ATTITUDE] == 20000
