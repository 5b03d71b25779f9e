"""Where a ``.plan``'s geofence lets the vehicle be, decided as PX4 decides it.

PX4's navigator (``navigator/geofence.cpp`` ``checkPointAgainstAllGeofences``) lets a point be
where it is

- closer to home than GF_MAX_HOR_DIST and less than GF_MAX_VER_DIST above home (either limit 0:
  none), and
- strictly inside *every* inclusion shape and not inside any exclusion shape: the polygons and
  circles of the uploaded fence are ANDed (``isInsidePolygonOrCircle``), so two inclusion shapes
  admit only their intersection.

A point on an exclusion shape's edge counts as inside it here (PX4's point-in-polygon leaves the
edge to rounding): the check errs on the side of the fence. Shapes are compared in the plan's
local ENU frame (``mission.core.geometry``'s exact shapes; the vertices through ``GeoOrigin``).

Two uses: :func:`fence_breach` finds the first point of a path the fence would not allow
(``mission fly`` refuses a plan that leaves its own fence), and :func:`plan_fence_problem` checks
a ``.plan``'s own items against its fence the way PX4's mission feasibility check does before it
flies them (measured on PX4 SITL v1.18-dev: a mission with a waypoint outside its fence is ACKed,
then "Geofence violation for waypoint 3" and MISSION_START is denied; a fence shape that does not
contain home is dropped with "Geofence invalid, doesn't contain Home position":
docs/simlink-autopilot.md). ``mission upload`` refuses such a plan before it is sent.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mission.core.geodesy import GeoOrigin
from mission.core.geometry import Circle, Polygon
from mission.export.qgcplan import QgcPlan
from mission.mavlink.missionitem import command_name
from mission.mavlink.vocabulary import MavCmd, MavFrame

#: the mission items PX4's feasibility check holds to the fence (its ``item_contains_position``:
#: an ROI may point outside)
FENCED_COMMANDS = frozenset(int(c) for c in (
    MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_UNLIM, MavCmd.NAV_LOITER_TURNS, MavCmd.NAV_LOITER_TIME,
    MavCmd.NAV_LAND, MavCmd.NAV_TAKEOFF, MavCmd.NAV_LOITER_TO_ALT, MavCmd.NAV_VTOL_TAKEOFF,
    MavCmd.NAV_VTOL_LAND))
_RELATIVE = frozenset(int(f) for f in (MavFrame.GLOBAL_RELATIVE_ALT,
                                       MavFrame.GLOBAL_RELATIVE_ALT_INT))
_AMSL = frozenset(int(f) for f in (MavFrame.GLOBAL, MavFrame.GLOBAL_INT))
_TERRAIN = frozenset(int(f) for f in (MavFrame.GLOBAL_TERRAIN_ALT, MavFrame.GLOBAL_TERRAIN_ALT_INT))


@dataclass(frozen=True)
class FenceLimits:
    """The vehicle's fence parameters (m; 0: no limit): GF_MAX_VER_DIST, GF_MAX_HOR_DIST."""

    ceiling_m: float = 0.0
    max_distance_m: float = 0.0

    @classmethod
    def of(cls, params: Sequence[object]) -> FenceLimits:
        """From parameters as set (``Param``-like: ``name``, ``value``); the last value of a
        name is the one the vehicle keeps."""
        last = {getattr(p, "name", ""): float(getattr(p, "value", 0.0)) for p in params}
        return cls(last.get("GF_MAX_VER_DIST", 0.0), last.get("GF_MAX_HOR_DIST", 0.0))


@dataclass(frozen=True)
class FenceBreach:
    """The first point the fence does not allow: its index and why (``"outside the inclusion
    fence geoFence.polygons[0]"``)."""

    index: int
    what: str


def fence_breach(plan: QgcPlan, origin: GeoOrigin, pos_enu_m: ArrayLike,
                 limits: FenceLimits = FenceLimits()) -> FenceBreach | None:
    """The first of the points ``pos_enu_m`` ((N, 3) ENU m about ``origin``, heights above
    home) that ``plan``'s fence and ``limits`` do not allow, or None."""
    pos = np.asarray(pos_enu_m, dtype=float).reshape(-1, 3)
    xy = pos[:, :2]
    bad = np.zeros(len(pos), dtype=bool)
    why = np.full(len(pos), "", dtype=object)

    def mark(hit: np.ndarray, what: str) -> None:
        new = hit & ~bad
        why[new] = what
        bad[:] |= hit

    for where, inclusion, shape in _shapes(plan, origin):
        d = shape.signed_distance(xy)
        if inclusion:
            mark(~(d < 0.0), f"outside the inclusion fence {where}")
        else:
            mark(~(d > 0.0), f"inside the exclusion shape {where}")
    if limits.ceiling_m > 0.0:
        mark(~(pos[:, 2] < limits.ceiling_m),
             f"at or above the fence ceiling GF_MAX_VER_DIST = {limits.ceiling_m:g} m")
    if limits.max_distance_m > 0.0:
        mark(~(np.hypot(xy[:, 0], xy[:, 1]) < limits.max_distance_m),
             f"GF_MAX_HOR_DIST = {limits.max_distance_m:g} m or more from home")
    if not bad.any():
        return None
    k = int(np.argmax(bad))
    return FenceBreach(k, str(why[k]))


def plan_fence_problem(plan: QgcPlan, limits: FenceLimits = FenceLimits()) -> str | None:
    """Why PX4 would not fly ``plan`` for its fence (a shape that leaves out the planned home,
    which PX4 drops; a fenced item outside what the fence allows), or None. Home is the plan's
    ``plannedHomePosition``; an item at latitude and longitude 0 (PX4: "here") is skipped, and
    an item over terrain (its height above home unknown) is held to the shapes only."""
    lat0, lon0, alt0 = plan.home_deg
    if not all(math.isfinite(v) for v in (lat0, lon0)):
        return None
    origin = GeoOrigin(lat0, lon0, alt0 if math.isfinite(alt0) else 0.0)
    # home first: at (0, 0, 0) no limit can refuse it, only a shape
    rows: list[tuple[int, tuple[float, float, float]]] = [(-1, (0.0, 0.0, 0.0))]
    for seq, it in enumerate(plan.items):
        if it.command not in FENCED_COMMANDS or it.frame not in _RELATIVE | _AMSL | _TERRAIN:
            continue
        lat, lon, alt = it.params[4], it.params[5], it.params[6]
        if not (math.isfinite(lat) and math.isfinite(lon)) or lat == lon == 0.0:
            continue
        e, n, _u = origin.to_enu(lat, lon)
        if it.frame in _RELATIVE:
            h = alt
        elif it.frame in _AMSL:
            h = alt - origin.alt_amsl_m
        else:
            h = -math.inf  # over terrain: the shapes only
        rows.append((seq, (float(e), float(n), h if math.isfinite(h) else -math.inf)))
    hit = fence_breach(plan, origin, [p for _s, p in rows], limits)
    if hit is None:
        return None
    seq = rows[hit.index][0]
    if seq < 0:
        return (f"the planned home (plannedHomePosition) is {hit.what}: PX4 drops that shape "
                "(\"Geofence invalid, doesn't contain Home position\") and the vehicle flies "
                "without it; move the fence or the home")
    it = plan.items[seq]
    return (f"{plan.field_path(0, seq)} ({command_name(it.command)} at "
            f"{it.params[4]:.7f}, {it.params[5]:.7f}, {it.params[6]:g} m) is {hit.what}: PX4 takes "
            f"the mission but will not fly it (\"Geofence violation for waypoint {seq + 1}\")")


def _shapes(plan: QgcPlan, origin: GeoOrigin) -> list[tuple[str, bool, Polygon | Circle]]:
    """The fence's shapes in ``origin``'s ENU frame: (field path, inclusion, shape)."""

    def enu(lat: float, lon: float) -> tuple[float, float]:
        e, n, _u = origin.to_enu(lat, lon)
        return float(e), float(n)

    out: list[tuple[str, bool, Polygon | Circle]] = []
    for k, poly in enumerate(plan.polygons):
        where = f"geoFence.polygons[{k}]"
        out.append((where, poly.inclusion,
                    Polygon(where, tuple(enu(lat, lon) for lat, lon in poly.vertices_deg))))
    for k, c in enumerate(plan.circles):
        where = f"geoFence.circles[{k}]"
        out.append((where, c.inclusion, Circle(where, enu(*c.center_deg), abs(c.radius_m))))
    return out


__all__ = ["FENCED_COMMANDS", "FenceBreach", "FenceLimits", "fence_breach", "plan_fence_problem"]
