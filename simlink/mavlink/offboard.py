"""SET_POSITION_TARGET_LOCAL_NED (84) → the autopilot's offboard setpoint, plus its echo.

Decoding (type_mask, LOCAL_NED / BODY_NED frames, PX4's accepted combinations) is the
autopilot's :func:`simlink.autopilot.offboard.setpoint_from_type_mask`; this module only checks
the addressing, feeds the vehicle's attitude in for BODY_NED, hands the setpoint on and keeps the
POSITION_TARGET_LOCAL_NED (85) echo that telemetry streams while in OFFBOARD. PX4 drops invalid
setpoints with a log line and no answer; so does this.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

from pymavlink.dialects.v20 import common as mavlink2

from simlink.autopilot.offboard import OffboardSetpoint, setpoint_from_type_mask
from simlink.mavlink.routing import addressed_to

log = logging.getLogger(__name__)


class OffboardInput:
    """Turns SET_POSITION_TARGET_LOCAL_NED messages into ``sink(setpoint, t_s)`` calls.

    Parameters
    ----------
    sink : callable
        ``Autopilot.offboard_setpoint(sp, t_s)``.
    attitude : callable
        Returns ``(yaw_ned_rad, quat_wxyz)`` of the vehicle now (for BODY_NED setpoints).
    """

    def __init__(self, sink: Callable[[OffboardSetpoint, float], object],
                 attitude: Callable[[], tuple[float, Sequence[float]]],
                 sysid: int = 1, compid: int = 1):
        self.sink = sink
        self.attitude = attitude
        self.sysid = sysid
        self.compid = compid
        self.accepted = 0
        self.rejected = 0
        self.echo: mavlink2.MAVLink_message | None = None
        self._last_reason = ""
        self._last_warn_s = -1e9

    def handle(self, msg: mavlink2.MAVLink_message, t_s: float) -> bool:
        """Handle ``msg`` if it is SET_POSITION_TARGET_LOCAL_NED; True if it was."""
        if msg.get_type() != "SET_POSITION_TARGET_LOCAL_NED":
            return False
        if not addressed_to(msg, self.sysid, self.compid):
            return True
        yaw, quat = self.attitude()
        try:
            sp = setpoint_from_type_mask(
                int(msg.type_mask), int(msg.coordinate_frame), (msg.x, msg.y, msg.z),
                (msg.vx, msg.vy, msg.vz), (msg.afx, msg.afy, msg.afz), msg.yaw, msg.yaw_rate,
                vehicle_yaw_ned_rad=yaw, vehicle_quat_wxyz=quat)
        except ValueError as e:
            self.rejected += 1
            reason = str(e)
            # a bad stream at 50 Hz would flood the log: one warning per second at most
            if reason != self._last_reason and t_s - self._last_warn_s >= 1.0:
                log.warning("offboard setpoint dropped: %s", reason)
                self._last_warn_s = t_s
            else:
                log.debug("offboard setpoint dropped: %s", reason)
            self._last_reason = reason
            return True
        self.accepted += 1
        self._last_reason = ""
        self.sink(sp, t_s)
        self.echo = mavlink2.MAVLink_position_target_local_ned_message(
            int(t_s * 1000) & 0xFFFFFFFF, int(msg.coordinate_frame), int(msg.type_mask),
            msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, msg.afx, msg.afy, msg.afz, msg.yaw,
            msg.yaw_rate)
        return True
