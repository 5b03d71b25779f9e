"""Regenerate mission/scenario.schema.json from the parser's dataclasses.

Run after changing scenario fields:

    .venv/bin/python scripts/make_schema.py
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import fields
from pathlib import Path

from mission.scenario.model import (
    DEFAULT_MAX_ALTITUDE_M,
    DEFAULT_MIN_ALTITUDE_M,
    MAX_COORD_M,
    MAX_POIS,
    RANGES,
    PlannerConfig,
    VehicleLimits,
)

NUM = {"type": "number"}


def n(desc: str, **kw) -> dict:
    return {"type": "number", "description": desc, **kw}


POINT_LOCAL = {"type": "object", "required": ["x_m", "y_m"], "additionalProperties": False,
               "properties": {"x_m": n("east of origin, m"), "y_m": n("north of origin, m")}}
POINT_GEO = {"type": "object", "required": ["lat_deg", "lon_deg"], "additionalProperties": False,
             "properties": {"lat_deg": n("WGS84 latitude, degrees", minimum=-90, maximum=90),
                            "lon_deg": n("WGS84 longitude, degrees", minimum=-180, maximum=180)}}


def located(extra: dict, required: list[str]) -> dict:
    out = []
    for p in (POINT_LOCAL, POINT_GEO):
        q = copy.deepcopy(p)
        q["properties"].update(extra)
        q["required"] = q["required"] + required
        out.append(q)
    return {"oneOf": out}


def schema() -> dict:
    poi = located({"id": {"type": "string", "minLength": 1, "description": "unique POI id"},
                   "radius_m": n("coverage radius of this POI (overrides coverage_radius_m)",
                                 exclusiveMinimum=0),
                   "z_m": n("height of the POI above the ground, m, inside [min_altitude_m, "
                            "max_altitude_m]; omitted: altitude_m", exclusiveMinimum=0)},
                  ["id"])
    height = n("the obstacle is the prism from the ground to this height, m; omitted: unbounded "
               "(never overflown)", exclusiveMinimum=0)
    circle = located({"id": {"type": "string", "minLength": 1}, "type": {"const": "circle"},
                      "radius_m": n("radius, m", exclusiveMinimum=0), "height_m": height},
                     ["id", "type", "radius_m"])
    polygon = {"type": "object", "required": ["id", "type", "vertices_m"],
               "additionalProperties": False, "properties": {
                   "id": {"type": "string", "minLength": 1}, "type": {"const": "polygon"},
                   "vertices_m": {"type": "array", "minItems": 3,
                                  "items": {"type": "array", "minItems": 2, "maxItems": 2,
                                            "items": NUM},
                                  "description": "simple polygon, [x_m, y_m] ENU vertices, "
                                                 "either winding, not closed"},
                   "height_m": height}}
    vd = VehicleLimits()
    vehicle = {
        "max_speed_m_s": n("speed norm limit", default=vd.max_speed_m_s, exclusiveMinimum=0),
        "max_accel_m_s2": n("acceleration norm limit", default=vd.max_accel_m_s2,
                            exclusiveMinimum=0),
        "max_jerk_m_s3": n("jerk norm limit", default=vd.max_jerk_m_s3, exclusiveMinimum=0),
        "max_yaw_rate_deg_s": n("yaw rate limit, degrees/s",
                                default=round(math.degrees(vd.max_yaw_rate_rad_s), 9),
                                exclusiveMinimum=0),
        "safety_distance_m": n("least clearance from every obstacle, measured from the vehicle's "
                               "centre: at least the airframe's radius (0.25 m, simlink's "
                               "collision sphere)",
                               default=vd.safety_distance_m, minimum=0),
        "max_climb_rate_m_s": n("takeoff climb rate limit", default=vd.max_climb_rate_m_s,
                                exclusiveMinimum=0),
        "max_descent_rate_m_s": n("landing descent rate limit", default=vd.max_descent_rate_m_s,
                                  exclusiveMinimum=0),
        "max_tilt_deg": n("tilt budget of the flown thrust direction, degrees: the plan keeps "
                          "|a_h + drag_per_mass_1_s v_h| <= g tan(max_tilt_deg) less the "
                          "tracking allowance (docs/tilt.md)",
                          default=vd.max_tilt_deg, exclusiveMinimum=0, exclusiveMaximum=90),
        "drag_per_mass_1_s": n("horizontal linear drag / mass the tilt budget allows for, 1/s",
                               default=vd.drag_per_mass_1_s, minimum=0),
        "mav_sys_id": {"type": "integer", "default": vd.mav_sys_id,
                       "description": "the vehicle's MAVLink system id (PX4's MAV_SYS_ID): "
                                      "mission.params' Vehicle-Id column, which QGroundControl "
                                      "loads into that vehicle only"}}
    planner = {}
    for f in fields(PlannerConfig):
        d = getattr(PlannerConfig(), f.name)
        t = "integer" if isinstance(d, int) else ("string" if isinstance(d, str) else "number")
        planner[f.name] = {"type": t, "default": d}
    planner["solver"]["enum"] = ["memetic", "paper-ga"]
    planner["metric"]["enum"] = ["auto", "euclidean", "geodesic"]
    planner["ga_selection"]["enum"] = ["truncation", "roulette"]
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "smoothcover scenario", "type": "object",
        "required": ["name", "origin", "bounds", "altitude_m", "start", "pois"],
        "additionalProperties": False,
        "properties": {
            "name": {"type": "string", "minLength": 1}, "description": {"type": "string"},
            "origin": {"type": "object", "required": ["lat_deg", "lon_deg"],
                       "additionalProperties": False, "properties": {
                           "lat_deg": n("origin latitude", minimum=-90, maximum=90),
                           "lon_deg": n("origin longitude", minimum=-180, maximum=180),
                           "alt_amsl_m": n("origin altitude AMSL, m", default=0.0)}},
            "bounds": {"type": "object", "required": ["x_min_m", "x_max_m", "y_min_m", "y_max_m"],
                       "additionalProperties": False,
                       "properties": {k: NUM for k in
                                      ("x_min_m", "x_max_m", "y_min_m", "y_max_m")}},
            "altitude_m": n("cruise altitude above the ground, m (where nothing asks for "
                            "another), inside [min_altitude_m, max_altitude_m]",
                            exclusiveMinimum=0),
            "min_altitude_m": n("lowest altitude of the path above the ground, m (takeoff and "
                                "landing legs aside)", default=DEFAULT_MIN_ALTITUDE_M,
                                exclusiveMinimum=0),
            "max_altitude_m": n("highest altitude of the path above the ground, m",
                                default=DEFAULT_MAX_ALTITUDE_M, exclusiveMinimum=0),
            "start": {"oneOf": [POINT_LOCAL, POINT_GEO]},
            "end": {"oneOf": [POINT_LOCAL, POINT_GEO],
                    "description": "omitted: the route returns to start (closed tour)"},
            "coverage_radius_m": n("default POI coverage radius", default=3.0, exclusiveMinimum=0),
            "pois": {"type": "array", "minItems": 1, "items": poi},
            "obstacles": {"type": "array", "items": {"oneOf": [circle, polygon]}, "default": []},
            "vehicle": {"type": "object", "additionalProperties": False, "properties": vehicle},
            "planner": {"type": "object", "additionalProperties": False, "properties": planner}}}


def with_ranges(s: dict) -> dict:
    """The parser's accepted ranges (``mission.scenario.ranges.RANGES``) as minimum/maximum."""
    s = copy.deepcopy(s)
    props = s["properties"]

    def specs(key: str) -> list[dict]:
        if key.startswith("pois[]."):
            return [o["properties"][key[7:]] for o in props["pois"]["items"]["oneOf"]]
        if key == "obstacles[].radius_m":
            return [o["properties"]["radius_m"]
                    for o in props["obstacles"]["items"]["oneOf"][0]["oneOf"]]
        if key == "obstacles[].height_m":
            circle, polygon = props["obstacles"]["items"]["oneOf"]
            return [o["properties"]["height_m"] for o in circle["oneOf"] + [polygon]]
        parts = key.split(".")
        node = props[parts[0]]
        for q in parts[1:]:
            node = node["properties"][q]
        return [node]

    for key, (lo, hi, lo_in) in RANGES.items():
        for spec in specs(key):
            for k in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
                spec.pop(k, None)
            spec["minimum" if lo_in else "exclusiveMinimum"] = lo
            spec["maximum"] = hi
    props["pois"]["maxItems"] = MAX_POIS
    props["bounds"]["properties"] = {
        k: {"type": "number", "minimum": -MAX_COORD_M, "maximum": MAX_COORD_M}
        for k in ("x_min_m", "x_max_m", "y_min_m", "y_max_m")}
    return s


if __name__ == "__main__":
    out = Path(__file__).resolve().parent.parent / "mission" / "scenario.schema.json"
    out.write_text(json.dumps(with_ranges(schema()), indent=1) + "\n")
    print(f"wrote {out}")
