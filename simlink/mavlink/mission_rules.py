"""PX4's mission upload rules and download frames (measured on PX4 SITL v1.18-dev, SIH).

What PX4's ``mavlink_mission.cpp`` answers, item by item, measured with pymavlink
(MISSION_ITEM_INT uploads, then a download):

- a position item (waypoint, takeoff, land, loiter, ROI, RTL, rally point) in frame 0 / 3 / 5 / 6
  is accepted and comes back in the ``_INT`` frame: 0 → 5 (GLOBAL_INT), 3 → 6
  (GLOBAL_RELATIVE_ALT_INT); the terrain frames 10 / 11 are refused with
  MAV_MISSION_UNSUPPORTED_FRAME, and so is any local or other frame;
- a command without a position (NAV_DELAY, DO_JUMP, DO_CHANGE_SPEED, camera, gimbal and mount
  commands, ...) must be in frame 2 (MISSION): in a global frame PX4 answers
  MAV_MISSION_UNSUPPORTED, as it does for a command it does not know (CONDITION_YAW 115);
- a fence vertex or circle (5001–5004) in frame 0 / 3 / 5 comes back in frame 5; a polygon
  vertex whose vertex count (param1) is below 3 or not finite (2, 0, NaN measured) is refused
  with MAV_MISSION_ERROR (PX4's console: "Fence: too few vertices"; no STATUSTEXT). A circle's
  radius is not checked (-5 and NaN are accepted), nor that the count matches the items
  (``simlink.autopilot.fence`` answers those as PX4 does once the fence is stored).

:func:`upload_result` is the MISSION_ACK result PX4 would send for one item (None: accepted);
:func:`stored_item` is the item as PX4 stores it (and a download returns it).
"""

from __future__ import annotations

import math
from dataclasses import replace

from pymavlink.dialects.v20 import common as mavlink2

from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import MavCmd, MavFrame, MavMissionType

M = mavlink2
C, F = MavCmd, MavFrame
#: commands PX4 accepts with a position (global frames 0 / 3 / 5 / 6)
POSITION_COMMANDS = frozenset(int(c) for c in (
    C.NAV_WAYPOINT, C.NAV_LOITER_UNLIM, C.NAV_LOITER_TURNS, C.NAV_LOITER_TIME,
    C.NAV_RETURN_TO_LAUNCH, C.NAV_LAND, C.NAV_TAKEOFF, C.NAV_LOITER_TO_ALT, C.NAV_VTOL_TAKEOFF,
    C.NAV_VTOL_LAND, C.DO_SET_ROI_LOCATION, C.DO_SET_ROI, C.DO_SET_HOME, C.NAV_RALLY_POINT))
#: commands PX4 accepts in frame 2 (MISSION)
MISSION_FRAME_COMMANDS = frozenset(int(c) for c in (
    C.NAV_RETURN_TO_LAUNCH, C.NAV_DELAY, C.DO_JUMP, C.DO_CHANGE_SPEED, C.DO_SET_SERVO,
    C.DO_LAND_START, C.DO_SET_ROI_NONE, C.DO_DIGICAM_CONTROL, C.DO_MOUNT_CONFIGURE,
    C.DO_MOUNT_CONTROL, C.DO_SET_CAM_TRIGG_DIST, C.DO_SET_CAM_TRIGG_INTERVAL, C.SET_CAMERA_MODE,
    C.SET_CAMERA_ZOOM, C.SET_CAMERA_FOCUS, C.DO_GIMBAL_MANAGER_PITCHYAW,
    C.DO_GIMBAL_MANAGER_CONFIGURE, C.IMAGE_START_CAPTURE, C.IMAGE_STOP_CAPTURE,
    C.DO_TRIGGER_CONTROL, C.VIDEO_START_CAPTURE, C.VIDEO_STOP_CAPTURE, C.DO_VTOL_TRANSITION,
    C.DO_SET_HOME))
#: the frame PX4 stores a position item in: the ``_INT`` one
_POSITION_FRAMES = {int(F.GLOBAL): int(F.GLOBAL_INT), int(F.GLOBAL_RELATIVE_ALT):
                    int(F.GLOBAL_RELATIVE_ALT_INT), int(F.GLOBAL_INT): int(F.GLOBAL_INT),
                    int(F.GLOBAL_RELATIVE_ALT_INT): int(F.GLOBAL_RELATIVE_ALT_INT)}
_POLYGON_VERTICES = frozenset(int(c) for c in (C.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                                                C.NAV_FENCE_POLYGON_VERTEX_EXCLUSION))
_FENCE_FRAMES = frozenset(int(f) for f in (F.GLOBAL, F.GLOBAL_RELATIVE_ALT, F.GLOBAL_INT,
                                           F.GLOBAL_RELATIVE_ALT_INT))


def upload_result(item: MissionItem, mission_type: int) -> int | None:
    """PX4's MISSION_ACK result for ``item`` of plan ``mission_type``; None if it is accepted."""
    if mission_type == MavMissionType.FENCE:  # its other commands are not checked (not measured)
        if item.frame not in _FENCE_FRAMES:
            return M.MAV_MISSION_UNSUPPORTED_FRAME
        if item.command in _POLYGON_VERTICES and not (math.isfinite(item.param1)
                                                       and item.param1 >= 3):
            return M.MAV_MISSION_ERROR
        return None
    if item.frame == M.MAV_FRAME_MISSION:
        return None if item.command in MISSION_FRAME_COMMANDS else M.MAV_MISSION_UNSUPPORTED
    if item.frame in _POSITION_FRAMES:
        return None if item.command in POSITION_COMMANDS else M.MAV_MISSION_UNSUPPORTED
    return M.MAV_MISSION_UNSUPPORTED_FRAME


def stored_item(item: MissionItem, mission_type: int) -> MissionItem:
    """``item`` in the frame PX4 stores and returns: 0 → 5, 3 → 6; fence vertices → 5."""
    if mission_type == MavMissionType.FENCE and item.frame in _FENCE_FRAMES:
        return replace(item, frame=M.MAV_FRAME_GLOBAL_INT)
    frame = _POSITION_FRAMES.get(item.frame, item.frame)
    return item if frame == item.frame else replace(item, frame=frame)
