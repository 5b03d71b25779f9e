"""Mission feasibility: can the stored mission be flown at all? (checked before it is flown)

PX4's navigator runs its mission feasibility checks on every new mission and refuses to start an
infeasible one: MISSION_START is denied ("Mission start denied! No valid mission") and a switch
to Mission mode is not made ("Switching to Mission is currently not available"). Those are the
answers simlink gives too (measured on PX4 SITL v1.18-dev:
``tests/px4/test_px4_mission_safety.py``).

What is checked here is what simlink could otherwise only fly into the ground or off the map:
a positional item (waypoint, takeoff, land, ROI) in a global frame with a latitude outside
±90° or a longitude outside ±180°, and a waypoint or takeoff with a non-finite altitude.
PX4 itself does not check these (measured: it ACKs a waypoint at latitude 214° and, started,
flies north without end; a waypoint with a NaN altitude and it hovers after takeoff, forever):
simlink refuses them in PX4's form rather than copy a flight that helps no one. PX4 does check the
geofence: an item whose position is outside it makes the mission infeasible (measured: a takeoff
at 5 m under GF_MAX_VER_DIST 3.5 m, "Geofence violation for waypoint 1", numbered from 1, and
the mission never starts); simlink checks that ceiling for the items flown to a height above
home (relative-altitude frames), and the uploaded fence's polygons and circles
(:mod:`simlink.autopilot.fence`) for the items PX4 counts as positions (waypoint, loiters,
takeoff, land; not an ROI): measured on PX4, a waypoint (seq 2) 40 m east of home outside a
fence 20 m about it is ACKed, then "Geofence violation for waypoint 3" and MISSION_START is
denied. Items simlink
does not support at all (commands, frames) still stop the mission when they are reached
(:mod:`simlink.autopilot.executor`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from mission.core.geodesy import GeoOrigin
from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import MavCmd, MavFrame
from simlink.autopilot.fence import Fence

MAV_CMD_NAV_WAYPOINT = int(MavCmd.NAV_WAYPOINT)
MAV_CMD_NAV_LOITER_TIME = int(MavCmd.NAV_LOITER_TIME)
MAV_CMD_NAV_LAND = int(MavCmd.NAV_LAND)
MAV_CMD_NAV_TAKEOFF = int(MavCmd.NAV_TAKEOFF)
MAV_CMD_DO_SET_ROI_LOCATION = int(MavCmd.DO_SET_ROI_LOCATION)
#: items whose x / y are a latitude / longitude (MISSION_ITEM_INT, degE7)
POSITIONAL = frozenset({MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LAND, MAV_CMD_NAV_TAKEOFF,
                        MAV_CMD_DO_SET_ROI_LOCATION, MAV_CMD_NAV_LOITER_TIME})
#: the items PX4's feasibility check holds to the fence (``MissionBlock::item_contains_position``)
FENCED = frozenset(int(c) for c in (
    MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_UNLIM, MavCmd.NAV_LOITER_TIME, MavCmd.NAV_LAND,
    MavCmd.NAV_TAKEOFF, MavCmd.NAV_LOITER_TO_ALT))
#: items flown to their altitude (land descends to the ground; an ROI's NaN altitude = ground)
NEEDS_ALTITUDE = frozenset({MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_LOITER_TIME})
GLOBAL_FRAMES = frozenset(int(f) for f in (
    MavFrame.GLOBAL, MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_INT,
    MavFrame.GLOBAL_RELATIVE_ALT_INT, MavFrame.GLOBAL_TERRAIN_ALT, MavFrame.GLOBAL_TERRAIN_ALT_INT))
LAT_MAX_E7 = 900_000_000
LON_MAX_E7 = 1_800_000_000

#: PX4's answers to a mission it will not fly (measured), reused verbatim
START_DENIED = "Mission start denied! No valid mission"
MODE_NOT_AVAILABLE = "Switching to Mission is currently not available"


def item_problem(item: MissionItem) -> str | None:
    """Why ``item`` cannot be flown (``"item 1: latitude 214.0000000 deg out of range"``), or None.

    The item number is the seq, as MAVLink counts.
    """
    if item.command not in POSITIONAL or item.frame not in GLOBAL_FRAMES:
        return None
    if not item.x == item.y == 0:        # lat = lon = 0 means "here"
        if not -LAT_MAX_E7 <= item.x <= LAT_MAX_E7:
            return f"item {item.seq}: latitude {item.x * 1e-7:.7f} deg out of range"
        if not -LON_MAX_E7 <= item.y <= LON_MAX_E7:
            return f"item {item.seq}: longitude {item.y * 1e-7:.7f} deg out of range"
    if item.command in NEEDS_ALTITUDE and not math.isfinite(item.z):
        return f"item {item.seq}: altitude {item.z} m not finite"
    return None


RELATIVE_FRAMES = frozenset(int(f) for f in (MavFrame.GLOBAL_RELATIVE_ALT,
                                              MavFrame.GLOBAL_RELATIVE_ALT_INT))


def mission_problem(items: Iterable[MissionItem], ceiling_m: float = 0.0,
                    fence: Fence | None = None, origin: GeoOrigin | None = None) -> str | None:
    """The first reason the mission cannot be flown, or None when it can be started.

    ``ceiling_m``: GF_MAX_VER_DIST (0: none); an item flown to a height at or above it is a
    geofence violation, in PX4's words. ``fence`` (with ``origin``, the geodetic origin of its
    local frame): a positional item outside it is one too."""
    for item in items:
        problem = item_problem(item)
        if problem is not None:
            return problem
        if (ceiling_m > 0 and item.command in NEEDS_ALTITUDE and item.frame in RELATIVE_FRAMES
                and item.z >= ceiling_m):
            return f"Geofence violation for waypoint {item.seq + 1}"
        if (fence and origin is not None and item.command in FENCED
                and item.frame in GLOBAL_FRAMES and not item.x == item.y == 0
                and not fence.allows(origin.to_enu(item.x * 1e-7, item.y * 1e-7))):
            return f"Geofence violation for waypoint {item.seq + 1}"
    return None
