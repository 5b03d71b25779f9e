"""QGroundControl ``.plan`` files: build one from a verified path, write, read, convert to items.

The format follows what QGroundControl writes and loads and what MAVSDK's
``MissionRaw.import_qgroundcontrol_mission`` accepts (``/docs/qgc-plan.md``; facts gathered from
QGC master ``PlanMasterController`` / ``MissionItem`` / ``SimpleMissionItem`` /
``GeoFenceController`` / ``RallyPointController`` and MAVSDK ``mission_import.cpp``):

- top level ``fileType`` "Plan", ``groundStation``, ``version`` 1; mission ``version`` 2,
  ``firmwareType`` 12 (PX4), ``vehicleType`` 2 (quadrotor), ``plannedHomePosition``
  [lat, lon, alt AMSL], ``cruiseSpeed`` / ``hoverSpeed``, ``globalPlanAltitudeMode`` 1;
- SimpleItems only, exactly 7 params (NaN written as ``null``), JSON-bool ``autoContinue``,
  ``doJumpId`` = 1-based position; positional commands in frame 3 with the altitude trio
  (``AltitudeMode`` 1, ``Altitude`` == params[6], ``AMSLAltAboveTerrain`` null), the others in
  frame 2 without it;
- ``geoFence`` version 2 (polygons, then circles, each with a bool ``inclusion``), ``rallyPoints``
  version 2 (always present, possibly empty); JSON without NaN literals (``allow_nan=False``).

Item conversion (:meth:`QgcPlan.mission_items` and friends) mirrors MAVSDK's importer: seq from 0,
the first mission item current, lat/lon as ``round(deg * 1e7)``, fence vertices 5001/5002
(param1 = vertex count) and circles 5003/5004 (param1 = radius) in frame 0, rally points 5100 in
frame 3.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mission.core.atomic import write_text_atomic
from mission.core.errors import ScenarioError
from mission.core.geometry import Circle
from mission.core.jsonfile import load_file, load_text
from mission.export.waypoints import APPROACH_M, WaypointRoute, thin_path
from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import MavAutopilot, MavCmd, MavFrame, MavMissionType, MavType
from mission.scenario.model import Scenario

log = logging.getLogger(__name__)

NAV_WAYPOINT = int(MavCmd.NAV_WAYPOINT)
NAV_RETURN_TO_LAUNCH = int(MavCmd.NAV_RETURN_TO_LAUNCH)
NAV_LAND = int(MavCmd.NAV_LAND)
NAV_TAKEOFF = int(MavCmd.NAV_TAKEOFF)
DO_CHANGE_SPEED = int(MavCmd.DO_CHANGE_SPEED)
DO_SET_ROI_LOCATION = int(MavCmd.DO_SET_ROI_LOCATION)
DO_SET_ROI_NONE = int(MavCmd.DO_SET_ROI_NONE)
IMAGE_START_CAPTURE = int(MavCmd.IMAGE_START_CAPTURE)
FENCE_POLYGON_INCLUSION = int(MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION)
FENCE_POLYGON_EXCLUSION = int(MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
FENCE_CIRCLE_INCLUSION = int(MavCmd.NAV_FENCE_CIRCLE_INCLUSION)
FENCE_CIRCLE_EXCLUSION = int(MavCmd.NAV_FENCE_CIRCLE_EXCLUSION)
RALLY_POINT = int(MavCmd.NAV_RALLY_POINT)

FRAME_GLOBAL = int(MavFrame.GLOBAL)
FRAME_MISSION = int(MavFrame.MISSION)
FRAME_GLOBAL_RELATIVE_ALT = int(MavFrame.GLOBAL_RELATIVE_ALT)
ALT_MODE_RELATIVE = 1  # QGroundControl's AltitudeMode (not MAVLink): 1 = relative to home
FIRMWARE_PX4 = int(MavAutopilot.PX4)
VEHICLE_QUADROTOR = int(MavType.QUADROTOR)
MISSION_TYPE_MISSION, MISSION_TYPE_FENCE, MISSION_TYPE_RALLY = (
    int(MavMissionType.MISSION), int(MavMissionType.FENCE), int(MavMissionType.RALLY))

POSITIONAL = frozenset({NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF, DO_SET_ROI_LOCATION,
                        int(MavCmd.NAV_LOITER_UNLIM), int(MavCmd.NAV_LOITER_TIME),
                        int(MavCmd.NAV_LOITER_TO_ALT)})
"""Commands whose params 5-7 are lat/lon/alt (written in frame 3 with the altitude trio)."""


@dataclass(frozen=True)
class PlanItem:
    """One SimpleItem: MAV_CMD ``command``, MAV_FRAME ``frame``, 7 params (NaN = null).

    For positional commands ``params[4]``/``[5]`` are lat/lon [deg] and ``params[6]`` the altitude
    [m] in ``frame`` (3: above home).
    """

    command: int
    frame: int
    params: tuple[float, float, float, float, float, float, float]
    autocontinue: bool = True

    @property
    def positional(self) -> bool:
        return self.frame != FRAME_MISSION


@dataclass(frozen=True)
class FencePolygon:
    """A fence polygon: vertices ((lat_deg, lon_deg), ...), not closed."""

    vertices_deg: tuple[tuple[float, float], ...]
    inclusion: bool


@dataclass(frozen=True)
class FenceCircle:
    """A fence circle: centre (lat_deg, lon_deg), radius [m]."""

    center_deg: tuple[float, float]
    radius_m: float
    inclusion: bool


@dataclass(frozen=True)
class QgcPlan:
    """A ``.plan`` document (SimpleItems only).

    Attributes
    ----------
    home_deg : plannedHomePosition (lat_deg, lon_deg, alt_amsl_m).
    items : the mission items in order.
    polygons, circles : the geofence.
    rally_deg : rally points (lat_deg, lon_deg, alt_m above home).
    cruise_speed_m_s, hover_speed_m_s : QGC's planning speeds.
    """

    home_deg: tuple[float, float, float]
    items: tuple[PlanItem, ...]
    polygons: tuple[FencePolygon, ...] = ()
    circles: tuple[FenceCircle, ...] = ()
    rally_deg: tuple[tuple[float, float, float], ...] = ()
    cruise_speed_m_s: float = 5.0
    hover_speed_m_s: float = 5.0
    firmware_type: int = FIRMWARE_PX4
    vehicle_type: int = VEHICLE_QUADROTOR
    source: str = field(default="", compare=False)

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        """The JSON object QGC writes (NaN as None)."""
        items = []
        for n, it in enumerate(self.items, start=1):
            d: dict[str, Any] = {"type": "SimpleItem", "command": it.command, "frame": it.frame,
                                 "params": [_json_num(p) for p in it.params],
                                 "autoContinue": bool(it.autocontinue), "doJumpId": n}
            if it.positional:
                d.update({"AltitudeMode": ALT_MODE_RELATIVE if it.frame == 3 else 2,
                          "Altitude": _json_num(it.params[6]), "AMSLAltAboveTerrain": None})
            items.append(d)
        return {
            "fileType": "Plan",
            "groundStation": "QGroundControl",
            "version": 1,
            "mission": {
                "version": 2,
                "firmwareType": self.firmware_type,
                "vehicleType": self.vehicle_type,
                "cruiseSpeed": self.cruise_speed_m_s,
                "hoverSpeed": self.hover_speed_m_s,
                "globalPlanAltitudeMode": ALT_MODE_RELATIVE,
                "plannedHomePosition": [_json_num(v) for v in self.home_deg],
                "items": items,
            },
            "geoFence": {
                "version": 2,
                "polygons": [{"version": 1, "inclusion": p.inclusion,
                              "polygon": [[lat, lon] for lat, lon in p.vertices_deg]}
                             for p in self.polygons],
                "circles": [{"version": 1, "inclusion": c.inclusion,
                             "circle": {"center": list(c.center_deg), "radius": c.radius_m}}
                            for c in self.circles],
            },
            "rallyPoints": {"version": 2, "points": [list(p) for p in self.rally_deg]},
        }

    def to_json(self) -> str:
        """JSON text, 4-space indent as QGC, no NaN/Infinity literals."""
        return json.dumps(self.to_dict(), indent=4, allow_nan=False) + "\n"

    def write(self, path: str | Path) -> None:
        """Write atomically to ``path``."""
        write_text_atomic(path, self.to_json())

    @classmethod
    def read(cls, path: str | Path) -> QgcPlan:
        """Read and validate a ``.plan`` file (ScenarioError naming the file and field)."""
        data, src = load_file(path)
        return cls.from_dict(data, source=src)

    @classmethod
    def from_json(cls, text: str, source: str = "") -> QgcPlan:
        """Parse and validate ``.plan`` text (strict JSON: ``mission.core.jsonfile``)."""
        return cls.from_dict(load_text(text, source), source=source)

    @classmethod
    def from_dict(cls, data: Any, source: str = "") -> QgcPlan:
        """Validate a parsed ``.plan`` object (QGC's and MAVSDK's load rules for SimpleItems)."""
        return _Reader(source).plan(data)

    # ------------------------------------------------------------------ items
    def mission_items(self) -> list[MissionItem]:
        """The mission as MISSION_ITEM_INT items (mission_type 0), as MAVSDK imports it."""
        out = []
        for seq, it in enumerate(self.items):
            p = it.params
            if it.positional:
                x, y = _e7(p[4]), _e7(p[5])
            else:
                x, y = _trunc(p[4]), _trunc(p[5])
            out.append(MissionItem(seq=seq, frame=it.frame, command=it.command, param1=p[0],
                                   param2=p[1], param3=p[2], param4=p[3], x=x, y=y, z=p[6],
                                   current=int(seq == 0), autocontinue=int(it.autocontinue),
                                   mission_type=MISSION_TYPE_MISSION))
        return out

    def fence_items(self) -> list[MissionItem]:
        """The geofence as mission_type 1 items: polygon vertices first, then circles."""
        out: list[MissionItem] = []
        for poly in self.polygons:
            cmd = FENCE_POLYGON_INCLUSION if poly.inclusion else FENCE_POLYGON_EXCLUSION
            for lat, lon in poly.vertices_deg:
                out.append(MissionItem(seq=len(out), frame=FRAME_GLOBAL, command=cmd,
                                       param1=float(len(poly.vertices_deg)), x=_e7(lat),
                                       y=_e7(lon), autocontinue=0,
                                       mission_type=MISSION_TYPE_FENCE))
        for c in self.circles:
            cmd = FENCE_CIRCLE_INCLUSION if c.inclusion else FENCE_CIRCLE_EXCLUSION
            out.append(MissionItem(seq=len(out), frame=FRAME_GLOBAL, command=cmd,
                                   param1=float(c.radius_m), x=_e7(c.center_deg[0]),
                                   y=_e7(c.center_deg[1]), autocontinue=0,
                                   mission_type=MISSION_TYPE_FENCE))
        return [_replace_current(it, it.seq == 0) for it in out]

    def rally_items(self) -> list[MissionItem]:
        """The rally points as mission_type 2 items (5100, frame 3)."""
        return [MissionItem(seq=k, frame=FRAME_GLOBAL_RELATIVE_ALT, command=RALLY_POINT,
                            x=_e7(lat), y=_e7(lon), z=float(alt), current=int(k == 0),
                            autocontinue=0, mission_type=MISSION_TYPE_RALLY)
                for k, (lat, lon, alt) in enumerate(self.rally_deg)]

    def field_path(self, mission_type: int, seq: int) -> str:
        """The ``.plan`` field an item of :meth:`items_by_type` comes from, e.g.
        ``mission.items[3]``, ``geoFence.polygons[1].polygon[2]``, ``rallyPoints.points[0]``."""
        if mission_type == MISSION_TYPE_MISSION:
            return f"mission.items[{seq}]"
        if mission_type == MISSION_TYPE_RALLY:
            return f"rallyPoints.points[{seq}]"
        k = seq
        for n, poly in enumerate(self.polygons):
            if k < len(poly.vertices_deg):
                return f"geoFence.polygons[{n}].polygon[{k}]"
            k -= len(poly.vertices_deg)
        return f"geoFence.circles[{k}]"

    def items_by_type(self) -> dict[int, list[MissionItem]]:
        """{0: mission, 1: fence, 2: rally} items."""
        return {MISSION_TYPE_MISSION: self.mission_items(),
                MISSION_TYPE_FENCE: self.fence_items(),
                MISSION_TYPE_RALLY: self.rally_items()}

    @classmethod
    def from_items(cls, home_deg: tuple[float, float, float], mission: Sequence[MissionItem],
                   fence: Sequence[MissionItem] = (), rally: Sequence[MissionItem] = (),
                   **kw: Any) -> QgcPlan:
        """A plan from MAVLink items (e.g. downloaded from a vehicle); inverse of the above."""
        items = []
        for it in mission:
            positional = it.frame != FRAME_MISSION
            lat = it.x * 1e-7 if positional else float(it.x)
            lon = it.y * 1e-7 if positional else float(it.y)
            items.append(PlanItem(it.command, it.frame, (it.param1, it.param2, it.param3,
                                                         it.param4, lat, lon, it.z),
                                  bool(it.autocontinue)))
        polygons, circles = [], []
        k = 0
        fence = list(fence)
        while k < len(fence):
            it = fence[k]
            if it.command in (FENCE_CIRCLE_INCLUSION, FENCE_CIRCLE_EXCLUSION):
                circles.append(FenceCircle((it.x * 1e-7, it.y * 1e-7), float(it.param1),
                                           it.command == FENCE_CIRCLE_INCLUSION))
                k += 1
            elif it.command in (FENCE_POLYGON_INCLUSION, FENCE_POLYGON_EXCLUSION):
                n = int(it.param1)
                group = fence[k:k + n]
                if n < 3 or len(group) < n or any(g.command != it.command for g in group):
                    raise ScenarioError.at("", f"fence[{k}].param1", it.param1,
                                           "polygon vertex count does not match its items")
                polygons.append(FencePolygon(tuple((g.x * 1e-7, g.y * 1e-7) for g in group),
                                             it.command == FENCE_POLYGON_INCLUSION))
                k += n
            else:
                raise ScenarioError.at("", f"fence[{k}].command", it.command,
                                       "not a fence command (5001-5004)")
        rally_deg = tuple((it.x * 1e-7, it.y * 1e-7, float(it.z)) for it in rally)
        return cls(home_deg=home_deg, items=tuple(items), polygons=tuple(polygons),
                   circles=tuple(circles), rally_deg=rally_deg, **kw)


# ---------------------------------------------------------------------------- building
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
               *, options: PlanOptions | None = None) -> QgcPlan:
    """The ``.plan`` for ``scenario`` from the verified dense path (see :func:`export_plan`)."""
    return export_plan(scenario, path_xy_m, trajectory, options=options).plan


def export_plan(scenario: Scenario, path_xy_m: ArrayLike | None, trajectory: Any = None, *,
                options: PlanOptions | None = None) -> PlanExport:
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


# ---------------------------------------------------------------------------- reading
MAX_PLAN_ITEMS = 65_535
"""Most mission (and fence, rally) items: MISSION_COUNT carries a uint16."""

MAX_FRAME = 21
"""Largest MAV_FRAME value (MAV_FRAME_LOCAL_FLU)."""

MAX_ALT_M = 10_000.0
"""Largest |altitude| of a positional item, the home and rally points [m]."""

MAX_SPEED_M_S = 100.0
"""Largest cruiseSpeed / hoverSpeed [m/s]."""

_FLOAT32_MAX = 3.4028234663852886e38
_INT32_MAX = 2**31 - 1


class _Reader:
    def __init__(self, source: str):
        self.src = source

    def fail(self, path: str, value: Any, problem: str) -> ScenarioError:
        return ScenarioError.at(self.src, path, value, problem)

    def obj(self, d: Any, path: str, keys: tuple[str, ...]) -> dict[str, Any]:
        if not isinstance(d, dict):
            raise self.fail(path or "(top level)", d, "must be an object")
        for k in keys:
            if k not in d:
                raise ScenarioError.at(self.src, "", None,
                                       f"{_join(path, k)}: missing required field")
        return d

    def int_eq(self, d: dict[str, Any], key: str, path: str, want: int) -> None:
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, int) or v != want:
            raise self.fail(_join(path, key), v, f"must be the integer {want}")

    def num(self, v: Any, path: str, *, null_ok: bool = False) -> float:
        if v is None and null_ok:
            return math.nan
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(path, v, "must be a number" + (" or null" if null_ok else ""))
        try:
            x = float(v)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise self.fail(path, v, "must be a finite number" + (" or null" if null_ok else ""))
        if abs(x) > _FLOAT32_MAX:
            raise self.fail(path, v, "does not fit a MAVLink float (|value| <= 3.4e38)")
        return x

    def alt(self, v: float, path: str) -> float:
        if abs(v) > MAX_ALT_M:
            raise self.fail(path, v, f"altitude must be within +-{MAX_ALT_M:g} m")
        return v

    def latlon(self, v: Any, path: str, n: int) -> tuple[float, ...]:
        if not isinstance(v, list) or len(v) != n:
            raise self.fail(path, v, f"must be an array of {n} numbers")
        out = tuple(self.num(x, f"{path}[{k}]") for k, x in enumerate(v))
        if not -90 <= out[0] <= 90:
            raise self.fail(f"{path}[0]", v[0], "latitude must be in [-90, 90]")
        if not -180 <= out[1] <= 180:
            raise self.fail(f"{path}[1]", v[1], "longitude must be in [-180, 180]")
        if n == 3:
            self.alt(out[2], f"{path}[2]")
        return out

    def plan(self, data: Any) -> QgcPlan:
        top = self.obj(data, "", ("fileType", "version", "mission", "geoFence", "rallyPoints"))
        if top["fileType"] != "Plan":
            raise self.fail("fileType", top["fileType"], 'must be "Plan"')
        self.int_eq(top, "version", "", 1)
        m = self.obj(top["mission"], "mission", ("version", "firmwareType",
                                                 "plannedHomePosition", "items"))
        self.int_eq(m, "version", "mission", 2)
        home = self.latlon(m["plannedHomePosition"], "mission.plannedHomePosition", 3)
        if not isinstance(m["items"], list):
            raise self.fail("mission.items", m["items"], "must be an array")
        if len(m["items"]) > MAX_PLAN_ITEMS:
            raise ScenarioError.at(self.src, "", None, f"mission.items: {len(m['items']):,} "
                                   f"items (MAVLink carries at most {MAX_PLAN_ITEMS:,})")
        items = tuple(self.item(it, f"mission.items[{k}]") for k, it in enumerate(m["items"]))
        fence = self.obj(top["geoFence"], "geoFence", ("version", "polygons", "circles"))
        self.int_eq(fence, "version", "geoFence", 2)
        polygons = []
        for k, p in enumerate(_array(self, fence["polygons"], "geoFence.polygons")):
            path = f"geoFence.polygons[{k}]"
            p = self.obj(p, path, ("inclusion", "polygon"))
            verts = _array(self, p["polygon"], f"{path}.polygon")
            if len(verts) < 3:
                raise self.fail(f"{path}.polygon", verts, "needs at least 3 vertices")
            polygons.append(FencePolygon(
                tuple(self.latlon(v, f"{path}.polygon[{j}]", 2) for j, v in enumerate(verts)),
                self.bool(p["inclusion"], f"{path}.inclusion")))
        circles = []
        for k, c in enumerate(_array(self, fence["circles"], "geoFence.circles")):
            path = f"geoFence.circles[{k}]"
            c = self.obj(c, path, ("inclusion", "circle"))
            circ = self.obj(c["circle"], f"{path}.circle", ("center", "radius"))
            r = self.num(circ["radius"], f"{path}.circle.radius")
            if not 0 < r <= 1e6:
                raise self.fail(f"{path}.circle.radius", r, "must be > 0 and <= 1000000 m")
            circles.append(FenceCircle(self.latlon(circ["center"], f"{path}.circle.center", 2),
                                       r, self.bool(c["inclusion"], f"{path}.inclusion")))
        rally = self.obj(top["rallyPoints"], "rallyPoints", ("version", "points"))
        self.int_eq(rally, "version", "rallyPoints", 2)
        points = tuple(self.latlon(p, f"rallyPoints.points[{k}]", 3)
                       for k, p in enumerate(_array(self, rally["points"], "rallyPoints.points")))
        speeds = {k: self.num(m[k], f"mission.{k}") for k in ("cruiseSpeed", "hoverSpeed")
                  if k in m}
        for k, v in speeds.items():
            if not 0 < v <= MAX_SPEED_M_S:
                raise self.fail(f"mission.{k}", m[k], f"must be > 0 and <= {MAX_SPEED_M_S:g} m/s")
        n_fence = sum(len(p.vertices_deg) for p in polygons) + len(circles)
        for what, n in (("geoFence", n_fence), ("rallyPoints.points", len(points))):
            if n > MAX_PLAN_ITEMS:
                raise ScenarioError.at(self.src, "", None, f"{what}: {n:,} items (MAVLink "
                                       f"carries at most {MAX_PLAN_ITEMS:,})")
        for k in ("firmwareType", "vehicleType"):
            v = m.get(k, VEHICLE_QUADROTOR)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 255:
                raise self.fail(f"mission.{k}", v, "must be an integer in [0, 255]")
        return QgcPlan(home_deg=home, items=items, polygons=tuple(polygons),
                       circles=tuple(circles), rally_deg=points,
                       cruise_speed_m_s=speeds.get("cruiseSpeed", 5.0),
                       hover_speed_m_s=speeds.get("hoverSpeed", 5.0),
                       firmware_type=int(m["firmwareType"]),
                       vehicle_type=int(m.get("vehicleType", VEHICLE_QUADROTOR)),
                       source=self.src)

    def bool(self, v: Any, path: str) -> bool:
        if not isinstance(v, bool):
            raise self.fail(path, v, "must be true or false")
        return v

    def item(self, d: Any, path: str) -> PlanItem:
        d = self.obj(d, path, ("type", "command", "frame", "params", "autoContinue"))
        if d["type"] != "SimpleItem":
            raise self.fail(f"{path}.type", d["type"], 'must be "SimpleItem" (complex items '
                                                       "are not supported)")
        cmd, frame = d["command"], d["frame"]
        for key, v, hi in (("command", cmd, 65_535), ("frame", frame, MAX_FRAME)):
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= hi:
                raise self.fail(f"{path}.{key}", v, f"must be an integer in [0, {hi}]")
        params = d["params"]
        if not isinstance(params, list) or len(params) != 7:
            raise self.fail(f"{path}.params", params, "must be an array of exactly 7 values")
        vals = tuple(self.num(p, f"{path}.params[{k}]", null_ok=True)
                     for k, p in enumerate(params))
        trio = [k for k in ("AltitudeMode", "Altitude", "AMSLAltAboveTerrain") if k in d]
        if trio and len(trio) != 3:
            raise self.fail(path, sorted(trio), "AltitudeMode, Altitude and "
                                                "AMSLAltAboveTerrain must appear together")
        if frame != FRAME_MISSION and (math.isnan(vals[4]) or math.isnan(vals[5])):
            raise self.fail(f"{path}.params", params, f"frame {frame} needs lat/lon in "
                                                      "params[4], params[5]")
        if frame != FRAME_MISSION:
            if not -90 <= vals[4] <= 90:
                raise self.fail(f"{path}.params[4]", params[4], "latitude must be in [-90, 90]")
            if not -180 <= vals[5] <= 180:
                raise self.fail(f"{path}.params[5]", params[5],
                                "longitude must be in [-180, 180]")
            if not math.isnan(vals[6]):
                self.alt(vals[6], f"{path}.params[6]")
        else:
            for k in (4, 5):  # sent as int32 x, y
                if not math.isnan(vals[k]) and abs(vals[k]) > _INT32_MAX:
                    raise self.fail(f"{path}.params[{k}]", params[k],
                                    "does not fit MAVLink's int32 x/y")
        return PlanItem(cmd, frame, vals, self.bool(d["autoContinue"], f"{path}.autoContinue"))


def _array(r: _Reader, v: Any, path: str) -> list[Any]:
    if not isinstance(v, list):
        raise r.fail(path, v, "must be an array")
    return v


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _json_num(v: float) -> float | int | None:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return None
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return int(v)
    return v


def _e7(deg: float) -> int:
    return int(round(deg * 1e7)) if math.isfinite(deg) else 0


def _trunc(v: float) -> int:
    return int(v) if math.isfinite(v) else 0


def _replace_current(it: MissionItem, current: bool) -> MissionItem:
    return replace(it, current=int(current))
