"""A ``.plan`` built from a verified path: the straight legs PX4 flies between waypoints, POI
waypoints with their camera and ROI items, speeds, fence and rally points
(:func:`export_plan`, :func:`build_plan`; the document itself is
:class:`mission.export.qgcplan.QgcPlan`, which this module fills).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mission.core.errors import ScenarioError
from mission.core.geometry import Circle
from mission.export.qgcplan import (
    DO_CHANGE_SPEED,
    DO_SET_ROI_LOCATION,
    DO_SET_ROI_NONE,
    FRAME_GLOBAL_RELATIVE_ALT,
    FRAME_MISSION,
    IMAGE_START_CAPTURE,
    NAV_LAND,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    FenceCircle,
    FencePolygon,
    PlanItem,
    QgcPlan,
)
from mission.export.waypoints import APPROACH_M, WaypointRoute, thin_path
from mission.scenario.model import Scenario

log = logging.getLogger(__name__)


POI_YAW_RATE_RAD_S = 0.8 * math.radians(45.0)
"""Bearing rate to the POI the leg into its waypoint is flown at: 0.8 x PX4's MPC_YAWRAUTO_MAX
(45 deg/s). Measured on PX4 SITL, substation: half of it flew 248-259 s, 0.8 x 234-237 s, every
photo in its disc either way; slow legs of 2 m instead of 3 m at 0.8 x: 226 s once, 302 s once
(PX4 passed a POI's waypoint before its heading was on the ROI and came back)."""
MIN_POI_SPEED_M_S = 0.5
"""Least speed of a leg into a POI's waypoint [m/s]."""
TIGHT_SPEED_M_S = 2.5
"""Speed of a leg that keeps less than safety + ``TIGHT_MARGIN_M`` [m/s]: PX4's tracking error
grows with speed (measured on PX4 SITL, substation: up to 1.0 m off the polyline at cruise,
4.95 m/s, after a slow POI leg; 0.44 m at 2.5 m/s)."""
TIGHT_MARGIN_M = 0.7
"""Legs keeping less than safety + this [m] are flown at ``TIGHT_SPEED_M_S`` (1.0 m measured
deviation at cruise - the 0.3 m issue 11 allows)."""

@dataclass(frozen=True)
class PlanOptions:
    """What :func:`build_plan` emits besides takeoff, waypoints and the end.

    Attributes
    ----------
    roi : DO_SET_ROI_LOCATION before each POI's waypoint, DO_SET_ROI_NONE after its photos.
    photos : IMAGE_START_CAPTURE (one photo) after each POI's waypoint.
    change_speed : DO_CHANGE_SPEED to the cruise speed after takeoff; with ``roi`` also a slower
        speed on each leg into a POI's waypoint (see ``poi_yaw_rate_rad_s``) and back to cruise
        after it, and ``tight_speed_m_s`` on legs that keep less than safety +
        ``TIGHT_MARGIN_M``; a DO_CHANGE_SPEED only where the speed changes.
    poi_yaw_rate_rad_s : the bearing rate to the POI [rad/s] the leg into a POI's waypoint is
        flown at: speed = rate x the waypoint's distance to the POI (PX4 counts a waypoint
        reached only once the heading is within MIS_YAW_ERR of the ROI; its yaw rate is at
        most MPC_YAWRAUTO_MAX, 45 deg/s by default; the default is 0.8 of that).
    fence : the geofence (inclusion polygon = bounds, an exclusion shape per obstacle; in 3-D
        only per obstacle reaching above ``max_altitude_m``: PX4's fence shapes have no top, so
        a low obstacle's shape would forbid the air above it; the band's top is the fence's
        ceiling through PX4's GF_MAX_VER_DIST, see docs/px4.md).
    cruise_speed_m_s : override the cruise speed (default: the timed trajectory's top
        horizontal speed, else ``vehicle.max_speed_m_s``).
    rally_xy_m : rally points ((x, y), ...) ENU [m], flown at ``altitude_m``.
    approach_m : length [m] of the slow leg into a POI's waypoint (``mission.export.waypoints``).
    """

    roi: bool = True
    photos: bool = True
    change_speed: bool = True
    fence: bool = True
    cruise_speed_m_s: float | None = None
    poi_yaw_rate_rad_s: float = POI_YAW_RATE_RAD_S
    tight_speed_m_s: float = TIGHT_SPEED_M_S
    rally_xy_m: tuple[tuple[float, float], ...] = ()
    approach_m: float = APPROACH_M


@dataclass(frozen=True)
class PlanExport:
    """A built plan and the straight-leg route it was made from."""

    plan: QgcPlan
    route: WaypointRoute
    cruise_speed_m_s: float


def build_plan(scenario: Scenario, path_xy_m: ArrayLike | None = None, trajectory: Any = None,
               *, options: PlanOptions | None = None, route: WaypointRoute | None = None
               ) -> QgcPlan:
    """The ``.plan`` for ``scenario`` from the verified dense path (see :func:`export_plan`)."""
    return export_plan(scenario, path_xy_m, trajectory, options=options, route=route).plan


def export_plan(scenario: Scenario, path_xy_m: ArrayLike | None, trajectory: Any = None, *,
                options: PlanOptions | None = None, route: WaypointRoute | None = None
                ) -> PlanExport:
    """Thin the verified path into waypoints and build the ``.plan``.

    Parameters
    ----------
    scenario : the scenario (origin for WGS84, altitude, POIs, obstacles, bounds, closed).
    path_xy_m : (N, 2) ENU [m], the verified dense path (``PlanResult.path_xy_m``); (N, 3) for a
        3-D scenario (``PlanResult.path_enu_m``): each waypoint at its own height, each ROI at
        its POI's ``z_m``, legs checked in 3-D.
    trajectory : the timed ``mission.timing.trajectory.Trajectory`` (its top speed is the cruise
        speed), or None.
    options : :class:`PlanOptions`.
    route : the waypoints, if they were thinned ahead: what
        ``thin_path(scenario, path_xy_m, approach_m=options.approach_m)`` returns (the pipeline
        thins in a forked child while the timing stage runs); None: thinned here.

    Items: NAV_TAKEOFF (frame 3, ``altitude_m``), DO_CHANGE_SPEED, then per waypoint
    [DO_CHANGE_SPEED (the speed of the leg into it, where it changes: POI, tight or cruise),
    DO_SET_ROI_LOCATION] NAV_WAYPOINT [IMAGE_START_CAPTURE, DO_SET_ROI_NONE], and NAV_LAND at
    the end (NAV_RETURN_TO_LAUNCH, frame 2, on a closed route). The ROI is active only on
    the leg into its POI's waypoint:
    while a ROI is active PX4 accepts a waypoint only with the heading within MIS_YAW_ERR
    (12 deg) of the bearing to the ROI (measured: with the ROI kept on, the substation's
    waypoints were passed within 0.05 m and not accepted), so the leg is flown slowly enough for
    PX4's yaw rate limit to follow the bearing.
    """
    opts = options or PlanOptions()
    src = scenario.source or scenario.name
    if path_xy_m is None:
        raise ScenarioError.at(src, "path_xy_m", None, "the verified dense path is required")
    if route is None:
        route = thin_path(scenario, path_xy_m, approach_m=opts.approach_m)
    cruise = _cruise_speed(scenario, trajectory, opts)
    alt = float(scenario.altitude_m)
    origin = scenario.origin

    def geo(xy: ArrayLike) -> tuple[float, float]:
        lat, lon, _ = origin.to_geodetic(np.array([*np.asarray(xy, float)[:2], 0.0]))
        return float(lat), float(lon)

    def positional(cmd: int, xy: ArrayLike, z: float, p1: float = 0.0, p2: float = 0.0,
                   p4: float = math.nan) -> PlanItem:
        lat, lon = geo(xy)
        return PlanItem(cmd, FRAME_GLOBAL_RELATIVE_ALT, (p1, p2, 0.0, p4, lat, lon, z))

    def plain(cmd: int, p1: float = 0.0, p2: float = 0.0, p3: float = 0.0) -> PlanItem:
        return PlanItem(cmd, FRAME_MISSION, (p1, p2, p3, 0.0, 0.0, 0.0, 0.0))

    poi_xy = {p.id: p.xy_m for p in scenario.pois}
    # the gimbal aims at a POI's real height in 3-D (the ground, as before, in 2-D)
    roi_z = {p.id: (float(scenario.altitude_m if p.z_m is None else p.z_m)
                    if scenario.is_3d else 0.0) for p in scenario.pois}
    wps = route.waypoints
    items = [positional(NAV_TAKEOFF, wps[0].xy_m, alt)]
    if opts.change_speed:
        items.append(plain(DO_CHANGE_SPEED, 1.0, round(cruise, 2), -1.0))
    slow = opts.change_speed and opts.roi
    tight = scenario.vehicle.safety_distance_m + TIGHT_MARGIN_M
    speed_now = cruise
    photo = 0
    for k, w in enumerate(wps):
        if k == 0 and not w.poi_ids:
            continue  # the takeoff point itself
        if opts.change_speed and k > 0:
            # the speed of the leg into this waypoint, set when the one before is reached
            if slow and w.poi_ids:
                d = min(float(np.hypot(*(np.asarray(w.xy_m) - poi_xy[p]))) for p in w.poi_ids)
                v = min(cruise, max(MIN_POI_SPEED_M_S, opts.poi_yaw_rate_rad_s * d))
            elif route.leg_clearance_m[k - 1] < tight:
                v = min(cruise, opts.tight_speed_m_s)
            else:
                v = cruise
            if round(v, 2) != round(speed_now, 2):
                items.append(plain(DO_CHANGE_SPEED, 1.0, round(v, 2), -1.0))
                speed_now = v
        if opts.roi and w.poi_ids:
            items.append(positional(DO_SET_ROI_LOCATION, poi_xy[w.poi_ids[0]],
                                    roi_z[w.poi_ids[0]], p4=0.0))
        wp_alt = alt if w.z_m is None else round(w.z_m, 3)
        items.append(positional(NAV_WAYPOINT, w.xy_m, wp_alt, p2=w.acceptance_radius_m))
        for n, pid in enumerate(w.poi_ids):
            if opts.roi and n > 0:
                items.append(positional(DO_SET_ROI_LOCATION, poi_xy[pid], roi_z[pid], p4=0.0))
            if opts.photos:
                photo += 1
                items.append(PlanItem(IMAGE_START_CAPTURE, FRAME_MISSION,
                                      (0.0, 0.0, 1.0, float(photo), 0.0, 0.0, 0.0)))
        if opts.roi and w.poi_ids:
            items.append(plain(DO_SET_ROI_NONE))
    if scenario.closed:
        items.append(plain(NAV_RETURN_TO_LAUNCH))
    else:
        items.append(positional(NAV_LAND, wps[-1].xy_m, 0.0))

    polygons: list[FencePolygon] = []
    circles: list[FenceCircle] = []
    if opts.fence:
        b = scenario.bounds
        corners = ((b.x_min_m, b.y_min_m), (b.x_max_m, b.y_min_m), (b.x_max_m, b.y_max_m),
                   (b.x_min_m, b.y_max_m))
        polygons.append(FencePolygon(tuple(geo(c) for c in corners), True))
        for obs in scenario.obstacles:
            if scenario.is_3d and obs.top_m < scenario.max_altitude_m:
                continue  # overflown: the fence (a 2-D shape to PX4) would forbid the space above
            if isinstance(obs, Circle):
                circles.append(FenceCircle(geo(obs.center_m), float(obs.radius_m), False))
            else:
                polygons.append(FencePolygon(tuple(geo(v) for v in obs.vertices_m), False))
    rally = tuple((*geo(xy), alt) for xy in opts.rally_xy_m)
    hlat, hlon, halt = origin.to_geodetic(np.array([*scenario.start_m, 0.0]))
    plan = QgcPlan(home_deg=(float(hlat), float(hlon), round(float(halt), 3)),
                   items=tuple(items), polygons=tuple(polygons), circles=tuple(circles),
                   rally_deg=rally, cruise_speed_m_s=round(cruise, 2),
                   hover_speed_m_s=round(cruise, 2), source=src)
    log.info("mission.plan: %d items (%d waypoints, %d photos), fence %d polygons + %d circles",
             len(items), sum(i.command == NAV_WAYPOINT for i in items), photo, len(polygons),
             len(circles))
    return PlanExport(plan, route, cruise)


def _cruise_speed(scenario: Scenario, trajectory: Any, opts: PlanOptions) -> float:
    vmax = float(scenario.vehicle.max_speed_m_s)
    if opts.cruise_speed_m_s is not None:
        v = opts.cruise_speed_m_s
        if not (isinstance(v, int | float) and 0 < v <= vmax):
            raise ScenarioError.at(scenario.source, "cruise_speed_m_s", v,
                                   f"must be in (0, vehicle.max_speed_m_s = {vmax:g}]")
        return float(v)
    if trajectory is None:
        return vmax
    t_s = np.arange(0.0, float(trajectory.duration_s), 0.1)
    vel = np.asarray(trajectory.sample_many(t_s).vel_enu_m_s, dtype=float)
    top = float(np.max(np.hypot(vel[:, 0], vel[:, 1]))) if len(vel) else 0.0
    return min(vmax, top) if top > 0.1 else vmax
