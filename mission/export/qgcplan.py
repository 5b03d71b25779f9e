"""QGroundControl ``.plan`` files: the document, written, read and converted to MAVLink items.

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

A plan is built from a verified path by :mod:`mission.export.planbuild`.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from mission.core.atomic import write_text_atomic
from mission.core.errors import ScenarioError
from mission.core.jsonfile import load_file, load_text
from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import MavAutopilot, MavCmd, MavFrame, MavMissionType, MavType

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
        if trio:
            self.altitude_fields(d, path, vals[6])
        return PlanItem(cmd, frame, vals, self.bool(d["autoContinue"], f"{path}.autoContinue"))


    def altitude_fields(self, d: dict[str, Any], path: str, sent_m: float) -> None:
        """QGroundControl's own altitude of an item (``SimpleMissionItem::load``): AltitudeMode
        and Altitude are numbers (Altitude null: NaN), or QGC refuses the file. In the relative,
        absolute and terrain-frame modes QGC shows Altitude while ``params[6]`` is what goes to
        the vehicle: the two must agree."""
        mode = self.num(d["AltitudeMode"], f"{path}.AltitudeMode")
        shown = self.num(d["Altitude"], f"{path}.Altitude", null_ok=True)
        if int(mode) in _ALT_SHOWN_AS_SENT and not math.isnan(shown) \
                and not abs(shown - sent_m) <= 1e-3:
            raise self.fail(f"{path}.Altitude", d["Altitude"],
                            f"QGroundControl shows this altitude but params[6] = {sent_m:g} is "
                            "what the vehicle flies: make them agree")


#: QGC's AltitudeMode values whose Altitude is params[6] itself (1 relative to home, 2 above mean
#: sea level, 4 terrain frame); 3 (calculated above terrain) turns it into an AMSL params[6]
_ALT_SHOWN_AS_SENT = frozenset({1, 2, 4})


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
