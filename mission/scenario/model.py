"""The scenario file (``missions/*.json``): parsing, validation and the frozen ``Scenario`` model.

The format is a contract (see README "Scenario format" and ``mission/scenario.schema.json``).
Every error names the file, the field path and the value: ``substation.json: pois[3].radius_m = -2:
must be > 0``. Checks that need the occupancy grid (a POI that cannot be reached) live in
``worldmap``; everything else is checked here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from mission.core.errors import ScenarioError
from mission.core.geodesy import GeoOrigin
from mission.core.geometry import Circle, Obstacle, Polygon, clearance
from mission.core.jsonfile import load_file
from mission.core.prisms import prism_clearance
from mission.scenario.polygon_check import MAX_COORD_M as MAX_LOCAL_M
from mission.scenario.polygon_check import TOO_FAR, polygon_problem
from mission.scenario.ranges import (
    AIRFRAME_RADIUS_M,
    DEFAULT_MAX_ALTITUDE_M,
    DEFAULT_MIN_ALTITUDE_M,
    MAX_COORD_M,
    MAX_GA_WORK,
    MAX_POIS,
    MAX_SITE_M,
    METRICS,
    RANGES,
    SELECTIONS,
    SOLVERS,
)


@dataclass(frozen=True)
class Bounds:
    """The site rectangle in local ENU metres."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float

    def contains(self, pts_m: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """Boolean (N,) for points (N, 2) at least ``margin_m`` inside the rectangle."""
        p = np.atleast_2d(pts_m)
        return ((p[:, 0] >= self.x_min_m + margin_m) & (p[:, 0] <= self.x_max_m - margin_m)
                & (p[:, 1] >= self.y_min_m + margin_m) & (p[:, 1] <= self.y_max_m - margin_m))

    @property
    def width_m(self) -> float:
        return self.x_max_m - self.x_min_m

    @property
    def height_m(self) -> float:
        return self.y_max_m - self.y_min_m


@dataclass(frozen=True)
class Poi:
    """A point of interest: ``xy_m`` ENU at ``z_m`` above the ground (None: the scenario's
    ``altitude_m``), covered when the path passes within ``radius_m`` of it (a sphere; a disc in
    the 2-D case, where the path flies at ``altitude_m``)."""

    id: str
    xy_m: tuple[float, float]
    radius_m: float
    z_m: float | None = None




@dataclass(frozen=True)
class VehicleLimits:
    """The vehicle's limits (SI units; yaw rate in rad/s inside, ``_deg_s`` in the file)."""

    max_speed_m_s: float = 5.0
    max_accel_m_s2: float = 3.0
    max_jerk_m_s3: float = 10.0
    max_yaw_rate_rad_s: float = math.radians(90.0)
    safety_distance_m: float = 1.0
    max_climb_rate_m_s: float = 2.0
    max_descent_rate_m_s: float = 1.0
    #: tilt budget of the flown thrust direction (the paper's 20 deg); the timing stage keeps
    #: |a_h + drag_per_mass v_h| <= g tan(max_tilt) less the tracking allowance (docs/tilt.md).
    max_tilt_deg: float = 20.0
    #: horizontal linear drag over mass (1/s) the tilt budget allows for: simlink's airframe,
    #: 0.08 N s/m on 0.5 kg (``simlink/airframe/params.py``); 0 for the paper's drag-free model.
    drag_per_mass_1_s: float = 0.16
    #: the vehicle's MAVLink system id (PX4's MAV_SYS_ID): ``mission.params``' Vehicle-Id column,
    #: which QGroundControl loads into that vehicle only
    mav_sys_id: int = 1

    def tilt_accel_m_s2(self, gravity_m_s2: float = 9.80665) -> float:
        """The horizontal specific force (m/s^2) the tilt budget allows: ``g tan(max_tilt)``."""
        return gravity_m_s2 * math.tan(math.radians(self.max_tilt_deg))


@dataclass(frozen=True)
class PlannerConfig:
    """Planner knobs with their documented defaults (README "planner")."""

    grid_step_m: float = 0.25
    max_grid_cells: int = 4_000_000
    energy_factor: float = 1.0
    time_factor: float = 1.0
    seed: int = 0
    solver: str = "memetic"
    metric: str = "auto"
    ga_population: int = 100
    ga_generations: int = 500
    ga_selection: str = "truncation"
    ga_mutation_rate: float = 0.0
    # B-spline optimisation (issue 3): weights of the paper's eps_total terms and the knobs.
    spline_degree: int = 5
    control_spacing_m: float = 2.0
    w_velocity: float = 1.0
    w_acceleration: float = 1.0
    w_jerk: float = 10.0  # smoother curvature: fewer slow-downs in the timing stage
    w_obstacle: float = 100.0
    w_boundary: float = 100.0
    w_poi: float = 100.0
    w_time: float = 1.0
    repair_tries: int = 4
    clearance_margin_m: float = 0.3  # optimiser aims for safety_distance_m + this (grid error)
    coverage_margin: float = 0.2  # optimiser aims within radius_m * (1 - this) of each POI




@dataclass(frozen=True)
class Scenario:
    """A validated scenario. All coordinates local ENU metres about ``origin``."""

    name: str
    origin: GeoOrigin
    bounds: Bounds
    altitude_m: float
    start_m: tuple[float, float]
    end_m: tuple[float, float]
    closed: bool
    coverage_radius_m: float
    pois: tuple[Poi, ...]
    obstacles: tuple[Obstacle, ...]
    vehicle: VehicleLimits = field(default_factory=VehicleLimits)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    source: str = ""
    #: the altitude band the path keeps (takeoff and landing legs aside), m above the ground
    min_altitude_m: float = DEFAULT_MIN_ALTITUDE_M
    max_altitude_m: float = DEFAULT_MAX_ALTITUDE_M

    @classmethod
    def from_file(cls, path: str | Path) -> Scenario:
        """Read and validate a scenario JSON file."""
        data, src = load_file(path)
        return cls.from_dict(data, source=src)

    @classmethod
    def from_dict(cls, data: Any, source: str = "") -> Scenario:
        """Validate a parsed scenario object."""
        return _Parser(source).scenario(data)

    # --- convenience views -------------------------------------------------------------------
    @property
    def poi_xy_m(self) -> np.ndarray:
        """POI positions (N, 2) ENU."""
        return np.array([p.xy_m for p in self.pois], dtype=float).reshape(-1, 2)

    @property
    def poi_z_m(self) -> np.ndarray:
        """POI heights (N,) above the ground, m: each ``z_m``, else ``altitude_m``."""
        return np.array([self.altitude_m if p.z_m is None else p.z_m for p in self.pois],
                        dtype=float)

    @property
    def poi_xyz_m(self) -> np.ndarray:
        """POI positions (N, 3) ENU, z above the ground (``poi_z_m``)."""
        return np.column_stack([self.poi_xy_m, self.poi_z_m])

    @property
    def n_route_nodes(self) -> int:
        """The nodes the ordering solves: start, the POIs, and end unless the route is closed."""
        return len(self.pois) + (1 if self.closed else 2)

    @property
    def is_3d(self) -> bool:
        """True if any obstacle has a ``height_m`` or any POI a ``z_m``: the site is 3-D. Else it
        is the paper's 2-D case (every POI at ``altitude_m``, every obstacle unbounded)."""
        return (any(o.height_m is not None for o in self.obstacles)
                or any(p.z_m is not None for p in self.pois))

    @property
    def poi_ids(self) -> tuple[str, ...]:
        return tuple(p.id for p in self.pois)

    @property
    def poi_radii_m(self) -> np.ndarray:
        return np.array([p.radius_m for p in self.pois], dtype=float)


def check_placement(scenario: Scenario) -> None:
    """Raise ``ScenarioError`` if start, end or a POI is outside the bounds or closer than
    ``vehicle.safety_distance_m`` to an obstacle (or at an undefined, NaN, distance from one).
    ``from_dict`` runs it; it is public for scenarios built in code."""
    _Parser(scenario.source).placement(scenario)


class _Parser:
    """Walks the JSON object, recording the field path for messages."""

    def __init__(self, source: str):
        self.src = source

    def fail(self, path: str, value: Any, problem: str) -> ScenarioError:
        return ScenarioError.at(self.src, path, value, problem)

    # --- primitive checks --------------------------------------------------------------------
    def obj(self, value: Any, path: str, required: tuple[str, ...], optional: tuple[str, ...]
            ) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(path or "(top level)", value, "must be an object")
        for key in value:
            if key not in required and key not in optional:
                allowed = ", ".join(required + optional)
                raise self.fail(_join(path, key), value[key], f"unknown field (allowed: {allowed})")
        for key in required:
            if key not in value:
                raise ScenarioError.at(self.src, "", None,
                                       f"{_join(path, key)}: missing required field")
        return value

    def number(self, value: Any, path: str, *, gt: float | None = None, ge: float | None = None,
               le: float | None = None) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(path, value, "must be a number")
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise self.fail(path, value, "must be finite")
        if gt is not None and not x > gt:
            raise self.fail(path, value, f"must be > {_num(gt)}")
        if ge is not None and not x >= ge:
            raise self.fail(path, value, f"must be >= {_num(ge)}")
        if le is not None and not x <= le:
            raise self.fail(path, value, f"must be <= {_num(le)}")
        return x

    def integer(self, value: Any, path: str, *, ge: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(path, value, "must be an integer")
        if ge is not None and value < ge:
            raise self.fail(path, value, f"must be >= {ge}")
        return int(value)

    def ranged(self, value: Any, path: str, key: str | None = None, *,
               integer: bool = False) -> float:
        """A number (or integer) inside ``RANGES[key or path]``."""
        lo, hi, lo_in = RANGES[key or path]
        x: float = self.integer(value, path) if integer else self.number(value, path)
        span = f"{'[' if lo_in else '('}{_num(lo)}, {_num(hi)}]"
        if not (x >= lo if lo_in else x > lo):
            raise self.fail(path, value, f"must be {'>=' if lo_in else '>'} {_num(lo)} "
                                         f"(range {span})")
        if not x <= hi:
            raise self.fail(path, value, f"must be <= {_num(hi)} (range {span})")
        return x

    def string(self, value: Any, path: str, choices: tuple[str, ...] | None = None) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(path, value, "must be a non-empty string")
        if choices is not None and value not in choices:
            raise self.fail(path, value, f"must be one of {', '.join(choices)}")
        return value

    # --- structure ---------------------------------------------------------------------------
    def scenario(self, data: Any) -> Scenario:
        d = self.obj(data, "", ("name", "origin", "bounds", "altitude_m", "start", "pois"),
                     ("description", "end", "coverage_radius_m", "obstacles", "vehicle", "planner",
                      "min_altitude_m", "max_altitude_m"))
        name = self.string(d["name"], "name")
        if "description" in d and not isinstance(d["description"], str):
            raise self.fail("description", d["description"], "must be a string")
        origin = self.origin(d["origin"])
        bounds = self.bounds(d["bounds"])
        altitude = self.ranged(d["altitude_m"], "altitude_m")
        band = self.band(d, altitude)
        coverage = self.ranged(d.get("coverage_radius_m", 3.0), "coverage_radius_m")
        vehicle = self.vehicle(d.get("vehicle", {}))
        planner = self.planner(d.get("planner", {}))
        start = self.point(d["start"], "start", origin)
        closed = "end" not in d
        end = start if closed else self.point(d["end"], "end", origin)
        pois = self.pois(d["pois"], origin, coverage, band)
        obstacles = self.obstacles(d.get("obstacles", []), origin)
        sc = Scenario(name=name, origin=origin, bounds=bounds, altitude_m=altitude, start_m=start,
                      end_m=end, closed=closed, coverage_radius_m=coverage, pois=pois,
                      obstacles=obstacles, vehicle=vehicle, planner=planner, source=self.src,
                      min_altitude_m=band[0], max_altitude_m=band[1])
        check_placement(sc)
        return sc

    def band(self, d: dict[str, Any], altitude: float) -> tuple[float, float]:
        """(min_altitude_m, max_altitude_m), checked 0 < min <= altitude_m <= max. A violation
        names the field the file gave (``altitude_m`` when the bound is a default)."""
        lo = self.ranged(d.get("min_altitude_m", DEFAULT_MIN_ALTITUDE_M), "min_altitude_m")
        hi = self.ranged(d.get("max_altitude_m", DEFAULT_MAX_ALTITUDE_M), "max_altitude_m")
        if not lo <= altitude:
            if "min_altitude_m" in d:
                raise self.fail("min_altitude_m", d["min_altitude_m"],
                                f"must be <= altitude_m ({_num(altitude)})")
            raise self.fail("altitude_m", d["altitude_m"],
                            f"must be >= min_altitude_m ({_num(lo)}, the default)")
        if not altitude <= hi:
            if "max_altitude_m" in d:
                raise self.fail("max_altitude_m", d["max_altitude_m"],
                                f"must be >= altitude_m ({_num(altitude)})")
            raise self.fail("altitude_m", d["altitude_m"],
                            f"must be <= max_altitude_m ({_num(hi)}, the default)")
        return lo, hi

    def origin(self, value: Any) -> GeoOrigin:
        d = self.obj(value, "origin", ("lat_deg", "lon_deg"), ("alt_amsl_m",))
        return GeoOrigin(self.number(d["lat_deg"], "origin.lat_deg", ge=-90.0, le=90.0),
                         self.number(d["lon_deg"], "origin.lon_deg", ge=-180.0, le=180.0),
                         self.ranged(d.get("alt_amsl_m", 0.0), "origin.alt_amsl_m"))

    def bounds(self, value: Any) -> Bounds:
        keys = ("x_min_m", "x_max_m", "y_min_m", "y_max_m")
        d = self.obj(value, "bounds", keys, ())
        b = Bounds(*(self.number(d[k], f"bounds.{k}") for k in keys))
        for k, v in zip(keys, (b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m), strict=True):
            if abs(v) > MAX_COORD_M:
                raise self.fail(f"bounds.{k}", d[k], f"must be within +-{_num(MAX_COORD_M)} m "
                                                     "of the origin")
        if b.x_max_m <= b.x_min_m:
            raise self.fail("bounds.x_max_m", d["x_max_m"],
                            f"must be > bounds.x_min_m ({_num(b.x_min_m)})")
        if b.y_max_m <= b.y_min_m:
            raise self.fail("bounds.y_max_m", d["y_max_m"],
                            f"must be > bounds.y_min_m ({_num(b.y_min_m)})")
        for k, size, what in (("x_max_m", b.width_m, "wide"), ("y_max_m", b.height_m, "high")):
            if size > MAX_SITE_M:
                raise self.fail(f"bounds.{k}", d[k], f"the site is {size:.0f} m {what} (limit "
                                                     f"{_num(MAX_SITE_M)} m)")
        return b

    def point(self, value: Any, path: str, origin: GeoOrigin, extra: tuple[str, ...] = ()
              ) -> tuple[float, float]:
        if not isinstance(value, dict):
            raise self.fail(path, value, "must be an object")
        local = "x_m" in value or "y_m" in value
        geo = "lat_deg" in value or "lon_deg" in value
        if local and geo:
            raise self.fail(path, value, "give either x_m/y_m or lat_deg/lon_deg, not both")
        if geo:
            d = self.obj(value, path, ("lat_deg", "lon_deg"), extra)
            lat = self.number(d["lat_deg"], f"{path}.lat_deg", ge=-90.0, le=90.0)
            lon = self.number(d["lon_deg"], f"{path}.lon_deg", ge=-180.0, le=180.0)
            enu = origin.to_enu(lat, lon)
            # the whole ENU vector: the far side of the Earth lies near the origin horizontally
            # (the antipode of the origin at (0, 0), 12,700 km down)
            if not float(np.linalg.norm(enu)) <= MAX_LOCAL_M:
                raise self.fail(path, value, TOO_FAR)
            return (float(enu[0]), float(enu[1]))
        d = self.obj(value, path, ("x_m", "y_m"), extra)
        xy = (self.number(d["x_m"], f"{path}.x_m"), self.number(d["y_m"], f"{path}.y_m"))
        for k, x in zip(("x_m", "y_m"), xy, strict=True):
            if abs(x) > MAX_LOCAL_M:
                raise self.fail(f"{path}.{k}", d[k], TOO_FAR)
        return xy

    def pois(self, value: Any, origin: GeoOrigin, coverage: float, band: tuple[float, float]
             ) -> tuple[Poi, ...]:
        if not isinstance(value, list):
            raise self.fail("pois", value, "must be a list")
        if not value:
            raise self.fail("pois", value, "must list at least one POI")
        if len(value) > MAX_POIS:
            n = len(value)
            raise ScenarioError.at(self.src, "", None, f"pois: {n:,} POIs: the ordering would "
                                   f"need {_bytes(8 * n * n)} per distance matrix (limit "
                                   f"{MAX_POIS:,} POIs)")
        out = []
        seen: dict[str, str] = {}
        for i, item in enumerate(value):
            path = f"pois[{i}]"
            if not isinstance(item, dict):
                raise self.fail(path, item, "must be an object")
            if "id" not in item:
                raise ScenarioError.at(self.src, "", None, f"{path}.id: missing required field")
            pid = self.string(item["id"], f"{path}.id")
            if pid in seen:
                raise self.fail(f"{path}.id", pid, f"duplicate id (also {seen[pid]})")
            seen[pid] = path
            rest = {k: v for k, v in item.items() if k not in ("id", "radius_m", "z_m")}
            xy = self.point(rest, path, origin)
            radius = self.ranged(item.get("radius_m", coverage), f"{path}.radius_m",
                                 "pois[].radius_m")
            z = None
            if "z_m" in item:
                z = self.ranged(item["z_m"], f"{path}.z_m", "pois[].z_m")
                if not band[0] <= z <= band[1]:
                    raise self.fail(f"{path}.z_m", item["z_m"],
                                    f"outside the altitude band [{_num(band[0])}, "
                                    f"{_num(band[1])}] m (min_altitude_m, max_altitude_m)")
            out.append(Poi(pid, xy, radius, z))
        return tuple(out)

    def obstacles(self, value: Any, origin: GeoOrigin) -> tuple[Obstacle, ...]:
        if not isinstance(value, list):
            raise self.fail("obstacles", value, "must be a list")
        out: list[Obstacle] = []
        seen: dict[str, str] = {}
        for i, item in enumerate(value):
            path = f"obstacles[{i}]"
            if not isinstance(item, dict):
                raise self.fail(path, item, "must be an object")
            for key in ("id", "type"):
                if key not in item:
                    raise ScenarioError.at(self.src, "", None,
                                           f"{path}.{key}: missing required field")
            oid = self.string(item["id"], f"{path}.id")
            if oid in seen:
                raise self.fail(f"{path}.id", oid, f"duplicate id (also {seen[oid]})")
            seen[oid] = path
            kind = self.string(item["type"], f"{path}.type", ("circle", "polygon"))
            if kind == "circle":
                rest = {k: v for k, v in item.items()
                        if k not in ("id", "type", "radius_m", "height_m")}
                if "radius_m" not in item:
                    raise ScenarioError.at(self.src, "", None,
                                           f"{path}.radius_m: missing required field")
                center = self.point(rest, path, origin)
                r = self.ranged(item["radius_m"], f"{path}.radius_m", "obstacles[].radius_m")
                out.append(Circle(oid, center, r, self.height(item, path)))
            else:
                d = self.obj(item, path, ("id", "type", "vertices_m"), ("height_m",))
                out.append(Polygon(oid, self.vertices(d["vertices_m"], f"{path}.vertices_m"),
                                   self.height(item, path)))
        return tuple(out)

    def height(self, item: dict[str, Any], path: str) -> float | None:
        """An obstacle's ``height_m``; None (unbounded) when omitted."""
        if "height_m" not in item:
            return None
        return self.ranged(item["height_m"], f"{path}.height_m", "obstacles[].height_m")

    def vertices(self, value: Any, path: str) -> tuple[tuple[float, float], ...]:
        if not isinstance(value, list) or len(value) < 3:
            raise self.fail(path, value, "must be a list of at least 3 [x, y] pairs")
        verts = []
        for j, v in enumerate(value):
            if not isinstance(v, list) or len(v) != 2:
                raise self.fail(f"{path}[{j}]", v, "must be an [x, y] pair")
            verts.append((self.number(v[0], f"{path}[{j}][0]"),
                          self.number(v[1], f"{path}[{j}][1]")))
        bad = polygon_problem(verts)
        if bad is not None:
            if bad.vertex is None:
                raise self.fail(path, value, bad.message)
            raise self.fail(f"{path}[{bad.vertex}]", value[bad.vertex], bad.message)
        return tuple(verts)

    def vehicle(self, value: Any) -> VehicleLimits:
        names = ("max_speed_m_s", "max_accel_m_s2", "max_jerk_m_s3", "max_yaw_rate_deg_s",
                 "safety_distance_m", "max_climb_rate_m_s", "max_descent_rate_m_s",
                 "max_tilt_deg", "drag_per_mass_1_s", "mav_sys_id")
        d = self.obj(value, "vehicle", (), names)
        defaults = VehicleLimits()
        kw: dict[str, Any] = {}
        for k in names:
            path = f"vehicle.{k}"
            if k == "max_yaw_rate_deg_s":
                deg = self.ranged(d.get(k, math.degrees(defaults.max_yaw_rate_rad_s)), path)
                kw["max_yaw_rate_rad_s"] = math.radians(deg)
            elif k == "safety_distance_m":
                x = self.number(d.get(k, defaults.safety_distance_m), path)
                if not x >= AIRFRAME_RADIUS_M:
                    raise self.fail(path, d.get(k),
                                    f"must be >= {_num(AIRFRAME_RADIUS_M)}, the airframe's radius "
                                    "(clearance is measured from the vehicle's centre)")
                kw[k] = self.ranged(x, path)
            elif k == "mav_sys_id":
                kw[k] = int(self.ranged(d.get(k, defaults.mav_sys_id), path, integer=True))
            else:
                kw[k] = self.ranged(d.get(k, getattr(defaults, k)), path)
        return VehicleLimits(**kw)

    def planner(self, value: Any) -> PlannerConfig:
        names = tuple(f.name for f in fields(PlannerConfig))
        d = self.obj(value, "planner", (), names)
        defaults = PlannerConfig()
        kw: dict[str, Any] = {}
        for k in names:
            default = getattr(defaults, k)
            v = d.get(k, default)
            path = f"planner.{k}"
            if k == "solver":
                kw[k] = self.string(v, path, SOLVERS)
            elif k == "metric":
                kw[k] = self.string(v, path, METRICS)
            elif k == "ga_selection":
                kw[k] = self.string(v, path, SELECTIONS)
            elif isinstance(default, int):
                kw[k] = int(self.ranged(v, path, integer=True))
            else:
                kw[k] = self.ranged(v, path)
        work = kw["ga_population"] * kw["ga_generations"]
        if work > MAX_GA_WORK:
            raise self.fail("planner.ga_generations", kw["ga_generations"],
                            f"ga_population x ga_generations = {work:,} (limit {MAX_GA_WORK:,}: "
                            "about 2 minutes of the GA on a small site)")
        if kw["energy_factor"] + kw["time_factor"] <= 0:
            raise self.fail("planner.time_factor", kw["time_factor"],
                            "energy_factor + time_factor must be > 0")
        return PlannerConfig(**kw)

    # --- geometry checks ---------------------------------------------------------------------
    def placement(self, sc: Scenario) -> None:
        named: list[tuple[str, tuple[float, float]]] = [("start", sc.start_m)]
        if not sc.closed:
            named.append(("end", sc.end_m))
        named += [(f"pois[{i}] ({p.id})", p.xy_m) for i, p in enumerate(sc.pois)]
        pts = np.array([xy for _, xy in named], dtype=float)
        inside = sc.bounds.contains(pts)
        for (label, xy), ok in zip(named, inside, strict=True):
            if not ok:
                b = sc.bounds
                raise self.fail(label, _xy(xy),
                                f"outside bounds x {_num(b.x_min_m)}..{_num(b.x_max_m)}, "
                                f"y {_num(b.y_min_m)}..{_num(b.y_max_m)}")
        band = (sc.min_altitude_m, sc.max_altitude_m)
        if not 0 < band[0] <= sc.altitude_m <= band[1]:
            raise self.fail("altitude_m", sc.altitude_m, f"must be inside the altitude band "
                            f"[{_num(band[0])}, {_num(band[1])}] m (min_altitude_m, "
                            "max_altitude_m), which must be > 0")
        for i, p in enumerate(sc.pois):
            if p.z_m is not None and not band[0] <= p.z_m <= band[1]:
                raise self.fail(f"pois[{i}].z_m", p.z_m, f"outside the altitude band "
                                f"[{_num(band[0])}, {_num(band[1])}] m (min_altitude_m, "
                                "max_altitude_m)")
        if not sc.obstacles:
            return
        # start and end are on the ground, under their takeoff and landing columns: the
        # footprint distance is the prism distance there. POIs at their own heights (prisms).
        n_ends = len(named) - len(sc.pois)
        dist = clearance(sc.obstacles, pts[:n_ends])
        at_poi = prism_clearance(sc.obstacles, sc.poi_xyz_m)
        shown: list[tuple[float, ...]] = [_xy(xy) for _, xy in named[:n_ends]]
        shown += ([_xyz(p) for p in sc.poi_xyz_m] if sc.is_3d
                  else [_xy(xy) for _, xy in named[n_ends:]])
        safety = sc.vehicle.safety_distance_m
        for (label, _), value, dist_m, k in zip(
                named, shown, np.concatenate([dist.distance_m, at_poi.distance_m]),
                np.concatenate([dist.obstacle_index, at_poi.obstacle_index]), strict=True):
            if not dist_m >= safety:  # NaN (an undefined distance) fails too
                oid = sc.obstacles[int(k)].id
                if math.isnan(dist_m):
                    raise self.fail(label, value, f"its distance to obstacle {oid!r} is "
                                                  "undefined (NaN: a degenerate obstacle)")
                where = "inside" if dist_m < 0 else f"{dist_m:.2f} m from"
                raise self.fail(label, value,
                                f"{where} obstacle {oid!r}; needs >= {_num(safety)} m "
                                f"(vehicle.safety_distance_m)")


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else f"{x:g}"


def _bytes(n: float) -> str:
    """``26.3 GiB``: a size for a message."""
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{n / 2**10:.1f} KiB"


def _xy(xy: tuple[float, float]) -> tuple[float, float]:
    return (round(xy[0], 2), round(xy[1], 2))


def _xyz(p: np.ndarray) -> tuple[float, float, float]:
    return (round(float(p[0]), 2), round(float(p[1]), 2), round(float(p[2]), 2))
