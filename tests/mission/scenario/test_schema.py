"""The shipped JSON Schema lists exactly the fields the parser accepts, with the same defaults."""

from __future__ import annotations

import json
import math
from dataclasses import fields
from importlib import resources

from mission.scenario.model import PlannerConfig, VehicleLimits


def _schema() -> dict:
    return json.loads(resources.files("mission").joinpath("scenario.schema.json").read_text())


def test_planner_fields_and_defaults_match():
    props = _schema()["properties"]["planner"]["properties"]
    assert set(props) == {f.name for f in fields(PlannerConfig)}
    for f in fields(PlannerConfig):
        assert props[f.name]["default"] == getattr(PlannerConfig(), f.name), f.name


def test_vehicle_fields_and_defaults_match():
    props = _schema()["properties"]["vehicle"]["properties"]
    d = VehicleLimits()
    for name, spec in props.items():
        if name == "max_yaw_rate_deg_s":
            assert math.radians(spec["default"]) == d.max_yaw_rate_rad_s
        else:
            assert spec["default"] == getattr(d, name), name
    assert len(props) == len(fields(VehicleLimits))


def test_schema_ranges_match_the_parser():
    from mission.scenario.ranges import RANGES

    props = _schema()["properties"]
    for key, (lo, hi, lo_in) in RANGES.items():
        if "[]" in key:
            continue
        node = props
        parts = key.split(".")
        spec = node[parts[0]]
        for q in parts[1:]:
            spec = spec["properties"][q]
        assert spec["maximum"] == hi, key
        assert spec["minimum" if lo_in else "exclusiveMinimum"] == lo, key
