"""Mission feasibility: out-of-range positions, non-finite heights, and (as PX4) an item flown to
a height at or above the fence ceiling GF_MAX_VER_DIST."""

from __future__ import annotations

import math

from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import MavCmd, MavFrame
from simlink.autopilot.feasibility import mission_problem

REL = int(MavFrame.GLOBAL_RELATIVE_ALT_INT)


def _mission(*heights_m: float) -> list[MissionItem]:
    items = [MissionItem(0, REL, int(MavCmd.NAV_TAKEOFF), x=473977000, y=85456000,
                         z=heights_m[0])]
    items.append(MissionItem(1, int(MavFrame.MISSION), int(MavCmd.DO_CHANGE_SPEED), 1.0, 3.0))
    items += [MissionItem(2 + k, REL, int(MavCmd.NAV_WAYPOINT), x=473977000 + 100 * k,
                          y=85456000, z=h) for k, h in enumerate(heights_m[1:])]
    return items


def test_a_height_at_the_ceiling_is_a_geofence_violation_numbered_from_one():
    items = _mission(5.0, 8.0, 12.0)
    assert mission_problem(items) is None                          # no ceiling (0)
    assert mission_problem(items, ceiling_m=12.5) is None
    assert mission_problem(items, ceiling_m=12.0) == "Geofence violation for waypoint 4"
    assert mission_problem(items, ceiling_m=3.5) == "Geofence violation for waypoint 1"


def test_position_problems_come_first_and_nan_heights_are_named():
    items = _mission(5.0, math.nan)
    assert mission_problem(items, ceiling_m=3.0) == "Geofence violation for waypoint 1"
    assert mission_problem(items) == "item 2: altitude nan m not finite"
