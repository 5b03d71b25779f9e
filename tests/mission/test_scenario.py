"""Scenario format: the issue's example parses; every kind of bad input gets a clear error."""

from __future__ import annotations

import copy
import json
import math

import pytest

from mission.errors import ScenarioError
from mission.scenario import Scenario

EXAMPLE = {
    "name": "substation-demo",
    "origin": {"lat_deg": 22.5431, "lon_deg": 114.0579, "alt_amsl_m": 12.0},
    "bounds": {"x_min_m": 0, "x_max_m": 120, "y_min_m": 0, "y_max_m": 90},
    "altitude_m": 5.0,
    "start": {"x_m": 5, "y_m": 5},
    "end": {"x_m": 115, "y_m": 85},
    "coverage_radius_m": 3.0,
    "pois": [{"id": "T1", "x_m": 20, "y_m": 30, "radius_m": 4.0},
             {"id": "T2", "lat_deg": 22.5434, "lon_deg": 114.0581}],
    "obstacles": [{"id": "X1", "type": "circle", "x_m": 40, "y_m": 40, "radius_m": 3.0},
                  {"id": "B1", "type": "polygon",
                   "vertices_m": [[60, 10], [70, 10], [70, 25], [60, 25]]}],
    "vehicle": {"max_speed_m_s": 5.0, "max_accel_m_s2": 3.0, "max_jerk_m_s3": 10.0,
                "max_yaw_rate_deg_s": 90.0, "safety_distance_m": 1.0},
    "planner": {"grid_step_m": 0.25, "energy_factor": 1.0, "time_factor": 1.0, "seed": 0},
}


def example():
    return copy.deepcopy(EXAMPLE)


def test_issue_example_parses_with_geodetic_poi():
    sc = Scenario.from_dict(example(), source="ex.json")
    assert sc.poi_ids == ("T1", "T2")
    assert sc.pois[0].radius_m == 4.0
    assert sc.pois[1].radius_m == 3.0  # coverage_radius_m default applies
    # T2 is 0.0003 deg north (~33 m) and 0.0002 deg east (~20.6 m at 22.5 deg N)
    x, y = sc.pois[1].xy_m
    assert x == pytest.approx(20.56, abs=0.1)
    assert y == pytest.approx(33.2, abs=0.1)
    assert not sc.closed and sc.end_m == (115.0, 85.0)
    assert math.degrees(sc.vehicle.max_yaw_rate_rad_s) == pytest.approx(90.0)


def test_end_omitted_means_closed_tour():
    d = example()
    del d["end"]
    sc = Scenario.from_dict(d)
    assert sc.closed and sc.end_m == sc.start_m


def test_defaults_apply_when_vehicle_and_planner_omitted():
    d = example()
    del d["vehicle"], d["planner"]
    sc = Scenario.from_dict(d)
    assert sc.vehicle.max_speed_m_s == 5.0 and sc.planner.grid_step_m == 0.25


def test_bundled_scenarios_load(missions_dir):
    files = sorted(missions_dir.glob("*.json"))
    assert len(files) >= 3
    counts = {f.stem: len(Scenario.from_file(f).pois) for f in files}
    assert 15 <= counts["substation"] <= 25
    assert counts["large"] >= 200


def _err(mutate, source="site.json") -> str:
    d = example()
    mutate(d)
    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict(d, source=source)
    return str(e.value)


@pytest.mark.parametrize("mutate, expected", [
    (lambda d: d["pois"][0].update(radius_m=-2), "site.json: pois[0].radius_m = -2: must be > 0"),
    (lambda d: d["pois"].append({"id": "T1", "x_m": 50, "y_m": 60}),
     "pois[2].id = 'T1': duplicate id"),
    (lambda d: d.update(pois=[]), "pois = []: must list at least one POI"),
    (lambda d: d.pop("bounds"), "bounds: missing required field"),
    (lambda d: d.update(colour="red"), "colour = 'red': unknown field"),
    (lambda d: d["vehicle"].update(max_speed="fast"), "vehicle.max_speed = 'fast': unknown field"),
    (lambda d: d["vehicle"].update(max_speed_m_s="fast"),
     "vehicle.max_speed_m_s = 'fast': must be a number"),
    (lambda d: d.update(altitude_m=float("nan")), "altitude_m = nan: must be finite"),
    (lambda d: d["pois"][0].update(x_m=500), "pois[0] (T1) = (500.0, 30.0): outside bounds"),
    (lambda d: d["pois"][0].update(x_m=40, y_m=40), "inside obstacle 'X1'"),
    (lambda d: d["pois"][0].update(x_m=43.5, y_m=40), "0.50 m from obstacle 'X1'"),
    (lambda d: d["start"].update(x_m=65, y_m=15), "start = (65.0, 15.0): inside obstacle 'B1'"),
    (lambda d: d["obstacles"][1].update(vertices_m=[[0, 0], [1, 1], [2, 2]]), "zero area"),
    (lambda d: d["obstacles"][1].update(vertices_m=[[60, 10], [70, 25], [70, 10], [60, 25]]),
     "touches or crosses edge"),
    (lambda d: d["obstacles"][0].update(type="blob"), "obstacles[0].type = 'blob': must be one of"),
    (lambda d: d["planner"].update(solver="magic"), "planner.solver = 'magic': must be one of"),
    (lambda d: d["bounds"].update(x_max_m=-5), "bounds.x_max_m = -5: must be > bounds.x_min_m"),
    (lambda d: d["pois"][0].update(lat_deg=22.5), "either x_m/y_m or lat_deg/lon_deg"),
    (lambda d: d["pois"][1].update(lat_deg=95), "pois[1].lat_deg = 95: must be <= 90"),
    (lambda d: d["planner"].update(seed=1.5), "planner.seed = 1.5: must be an integer"),
    (lambda d: d.update(altitude_m=True), "altitude_m = True: must be a number"),
])
def test_bad_input_names_field_and_value(mutate, expected):
    assert expected in _err(mutate)


def test_malformed_json_gives_line_and_column(write_scenario):
    p = write_scenario('{"name": "x",\n  "origin": {,}\n}')
    with pytest.raises(ScenarioError, match=r"site.json: malformed JSON at line 2 column 14"):
        Scenario.from_file(p)


def test_nan_literal_in_file_rejected(write_scenario):
    text = json.dumps(example()).replace('"altitude_m": 5.0', '"altitude_m": NaN')
    with pytest.raises(ScenarioError, match="NaN"):
        Scenario.from_file(write_scenario(text))


def test_missing_file():
    with pytest.raises(ScenarioError, match="no such file"):
        Scenario.from_file("/nonexistent/site.json")


def test_scenario_error_is_a_value_error():
    with pytest.raises(ValueError):
        Scenario.from_dict({"name": 3})
