"""HEARTBEAT and STATUSTEXT as PX4 sends them.

HEARTBEAT (MAVLink common #0, 1 Hz from sysid 1 / compid 1): type QUADROTOR (2), autopilot PX4
(12), ``base_mode`` and ``custom_mode`` from :mod:`mission.mavlink.vocabulary`,
``system_status`` from the autopilot (STANDBY disarmed, ACTIVE armed, CRITICAL in a failsafe,
...), mavlink_version 3.
STATUSTEXT: 50 characters per message; longer texts are split in chunks sharing an ``id`` as the
MAVLink spec allows.
"""

from __future__ import annotations

import itertools

from pymavlink.dialects.v20 import common as mavlink2

from mission.mavlink.vocabulary import FlightMode, base_mode

MAV_TYPE_QUADROTOR = mavlink2.MAV_TYPE_QUADROTOR
MAV_AUTOPILOT_PX4 = mavlink2.MAV_AUTOPILOT_PX4
_TEXT_LEN = 50
_ids = itertools.count(1)


def heartbeat(mode: FlightMode, armed: bool, system_status: int) -> mavlink2.MAVLink_message:
    """The vehicle's HEARTBEAT for its current mode and arming state."""
    return mavlink2.MAVLink_heartbeat_message(
        MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, base_mode(mode, armed), mode.custom_mode,
        int(system_status), 3)


def statustext(text: str, severity: int = mavlink2.MAV_SEVERITY_INFO
               ) -> list[mavlink2.MAVLink_message]:
    """STATUSTEXT message(s) for ``text`` (chunked when longer than 50 characters)."""
    data = text.encode("utf-8", errors="replace")
    if len(data) <= _TEXT_LEN:
        return [mavlink2.MAVLink_statustext_message(int(severity), data, 0, 0)]
    ident = next(_ids) % 65535 + 1
    chunks = [data[i:i + _TEXT_LEN] for i in range(0, len(data), _TEXT_LEN)]
    if len(chunks[-1]) == _TEXT_LEN:
        chunks.append(b"")  # a short final chunk marks the end
    return [mavlink2.MAVLink_statustext_message(int(severity), c, ident, k)
            for k, c in enumerate(chunks)]
