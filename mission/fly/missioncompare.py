"""Download-and-compare of mission items: what a vehicle may change and still hold the same plan.

A vehicle stores mission items in its own form and hands that form back on download. The
comparison accepts an item downloaded unchanged and, besides, exactly the normalisations PX4
applies (measured on PX4 SITL v1.18-dev, SIH; PX4's ``mavlink_mission.cpp`` parse/format pair),
nothing more, so a corrupted or different plan still fails:

- **frames**: the float and ``_INT`` variants of a global frame are one frame (0 = 5, 3 = 6,
  10 = 11); PX4 answers MISSION_REQUEST_INT in the ``_INT`` frame (3 -> 6, 0 -> 5).
- **positional mission/rally items** (global frame): PX4 keeps lat/lon/alt and only the params
  the command uses, zeroing the rest: NAV_WAYPOINT keeps param1 (hold) and param2 (acceptance
  radius), NAV_LAND param2 (precision land), NAV_TAKEOFF none; all three keep the yaw param4,
  wrapped to [0, 360) deg (NaN stays NaN); every other positional command
  (DO_SET_ROI_LOCATION, DO_SET_ROI, NAV_RALLY_POINT, ...) comes back with params 1-4 = 0.
- **fence items**: always frame 5 (whatever global frame went up) and ``autocontinue`` 0;
  polygon vertices keep param1 = the vertex count rounded to an integer, circles param1 =
  the radius; params 2-4 = 0.
- **frame 2 (MAV_FRAME_MISSION) items**: unchanged (DO_CHANGE_SPEED, IMAGE_START_CAPTURE,
  DO_DIGICAM_CONTROL, DO_SET_ROI_NONE, NAV_RETURN_TO_LAUNCH, x/y/z included).
- ``autocontinue`` is one bit on PX4 (2 -> 0); ``current`` is the vehicle's own and never
  compared.

Floats travel as float32: params and altitude compare to 1e-6 relative, 1e-4 absolute; NaN
equals NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import MavCmd, MavFrame, MavMissionType

GLOBAL_FRAMES = frozenset({MavFrame.GLOBAL, MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_INT,
                           MavFrame.GLOBAL_RELATIVE_ALT_INT, MavFrame.GLOBAL_TERRAIN_ALT,
                           MavFrame.GLOBAL_TERRAIN_ALT_INT})
"""MAV_FRAME values whose x/y are latitude/longitude (degrees * 1e7 in MISSION_ITEM_INT)."""
CANONICAL_FRAME = {MavFrame.GLOBAL_INT: MavFrame.GLOBAL,
                   MavFrame.GLOBAL_RELATIVE_ALT_INT: MavFrame.GLOBAL_RELATIVE_ALT,
                   MavFrame.GLOBAL_TERRAIN_ALT_INT: MavFrame.GLOBAL_TERRAIN_ALT}
"""``_INT`` frame -> its float twin (the same frame for a download-and-compare)."""
TYPE_NAMES = {int(t): t.name.lower() for t in MavMissionType if t != MavMissionType.ALL}

NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF = MavCmd.NAV_WAYPOINT, MavCmd.NAV_LAND, MavCmd.NAV_TAKEOFF
FENCE_POLYGON_COMMANDS = frozenset({MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                                    MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION})
FENCE_CIRCLE_COMMANDS = frozenset({MavCmd.NAV_FENCE_CIRCLE_INCLUSION,
                                   MavCmd.NAV_FENCE_CIRCLE_EXCLUSION})
FRAME_MISSION = MavFrame.MISSION
FRAME_GLOBAL_INT = MavFrame.GLOBAL_INT

_KEPT_PARAMS = {NAV_WAYPOINT: (1, 2), NAV_LAND: (2,), NAV_TAKEOFF: ()}
"""Positional commands whose params PX4 keeps (besides the yaw param4)."""


@dataclass(frozen=True)
class Mismatch:
    """One difference between uploaded and downloaded items."""

    mission_type: int
    seq: int
    uploaded: MissionItem | None
    downloaded: MissionItem | None

    def __str__(self) -> str:
        return (f"{TYPE_NAMES.get(self.mission_type, self.mission_type)} item {self.seq}: "
                f"uploaded {self.uploaded}, downloaded {self.downloaded}")


def canonical_frame(frame: int) -> int:
    """The float twin of an ``_INT`` global frame (5 -> 0, 6 -> 3, 11 -> 10), else ``frame``."""
    return CANONICAL_FRAME.get(int(frame), int(frame))


def _wrap_deg(v: float) -> float:
    if not math.isfinite(v):
        return v
    w = math.fmod(v, 360.0)
    return w + 360.0 if w < 0 else w


def px4_stored(item: MissionItem) -> MissionItem:
    """``item`` as PX4 hands it back on download (see the module docstring; measured)."""
    it = replace(item, autocontinue=int(item.autocontinue) & 1)
    if it.mission_type == MavMissionType.FENCE:  # lat/lon/alt, vertex count or radius, frame 5
        p1 = it.param1
        if it.command in FENCE_POLYGON_COMMANDS and math.isfinite(p1):
            p1 = float(int(p1 + 0.5))
        return replace(it, frame=FRAME_GLOBAL_INT, param1=p1, param2=0.0, param3=0.0,
                       param4=0.0, autocontinue=0)
    if it.frame in GLOBAL_FRAMES:
        kept = _KEPT_PARAMS.get(it.command)
        if kept is None:
            return replace(it, param1=0.0, param2=0.0, param3=0.0, param4=0.0)
        vals = {k: (getattr(it, f"param{k}") if k in kept else 0.0) for k in (1, 2, 3)}
        return replace(it, param1=vals[1], param2=vals[2], param3=vals[3],
                       param4=_wrap_deg(it.param4))
    return it


def _close(a: float, b: float, *, angle: bool = False) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-4):
        return True
    return angle and abs(abs(a - b) - 360.0) <= 1e-3  # 0 and 359.99998 after a wrap


def same_fields(a: MissionItem, b: MissionItem) -> bool:
    """Field by field after a float32 round trip; frames by :func:`canonical_frame`; not
    ``current`` (the vehicle's own) nor ``seq`` / ``mission_type`` (the caller's)."""
    if canonical_frame(a.frame) != canonical_frame(b.frame):
        return False
    if (a.command, a.x, a.y, int(a.autocontinue)) != (b.command, b.x, b.y, int(b.autocontinue)):
        return False
    return all(_close(getattr(a, k), getattr(b, k), angle=k == "param4")
               for k in ("param1", "param2", "param3", "param4", "z"))


def same_item(uploaded: MissionItem, downloaded: MissionItem) -> bool:
    """True when ``downloaded`` is ``uploaded`` as stored unchanged or as PX4 stores it."""
    return same_fields(uploaded, downloaded) or same_fields(px4_stored(uploaded), downloaded)


def compare(uploaded: Sequence[MissionItem], downloaded: Sequence[MissionItem],
            mission_type: int = MavMissionType.MISSION) -> list[Mismatch]:
    """Item-by-item differences that :func:`same_item` does not explain (and missing items)."""
    out = []
    for k in range(max(len(uploaded), len(downloaded))):
        a = uploaded[k] if k < len(uploaded) else None
        b = downloaded[k] if k < len(downloaded) else None
        if a is None or b is None or not same_item(
                replace(a, seq=k, mission_type=mission_type),
                replace(b, seq=k, mission_type=mission_type)):
            out.append(Mismatch(mission_type, k, a, b))
    return out
