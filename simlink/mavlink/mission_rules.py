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
- a fence vertex or circle (5001–5004) in frame 0 / 3 / 5 comes back in frame 5.

:func:`upload_result` is the MISSION_ACK result PX4 would send for one item (None: accepted);
:func:`stored_item` is the item as PX4 stores it (and a download returns it).
"""

from __future__ import annotations

from dataclasses import replace

from pymavlink.dialects.v20 import common as mavlink2

from mission.mavlink.missionitem import MissionItem

M = mavlink2
#: commands PX4 accepts with a position (global frames 0 / 3 / 5 / 6)
POSITION_COMMANDS = frozenset({
    16, 17, 18, 19, 20, 21, 22, 31, 84, 85,      # waypoint, loiters, RTL, land, takeoff, VTOL
    195, 201, 179,                               # ROI location, DO_SET_ROI, DO_SET_HOME
    5100,                                        # rally point
})
#: commands PX4 accepts in frame 2 (MISSION)
MISSION_FRAME_COMMANDS = frozenset({
    20, 93, 177, 178, 183, 189, 197, 203, 204, 205, 206, 214, 530, 531, 532, 1000, 1001,
    2000, 2001, 2003, 2500, 2501, 3000, 179,
})
_POSITION_FRAMES = {0: 5, 3: 6, 5: 5, 6: 6}
_FENCE_FRAMES = frozenset({0, 3, 5, 6})


def upload_result(item: MissionItem, mission_type: int) -> int | None:
    """PX4's MISSION_ACK result for ``item`` of plan ``mission_type``; None if it is accepted."""
    if mission_type == 1:        # the fence's commands are not checked here (not measured)
        return None if item.frame in _FENCE_FRAMES else M.MAV_MISSION_UNSUPPORTED_FRAME
    if item.frame == M.MAV_FRAME_MISSION:
        return None if item.command in MISSION_FRAME_COMMANDS else M.MAV_MISSION_UNSUPPORTED
    if item.frame in _POSITION_FRAMES:
        return None if item.command in POSITION_COMMANDS else M.MAV_MISSION_UNSUPPORTED
    return M.MAV_MISSION_UNSUPPORTED_FRAME


def stored_item(item: MissionItem, mission_type: int) -> MissionItem:
    """``item`` in the frame PX4 stores and returns: 0 → 5, 3 → 6; fence vertices → 5."""
    if mission_type == 1 and item.frame in _FENCE_FRAMES:
        return replace(item, frame=M.MAV_FRAME_GLOBAL_INT)
    frame = _POSITION_FRAMES.get(item.frame, item.frame)
    return item if frame == item.frame else replace(item, frame=frame)
