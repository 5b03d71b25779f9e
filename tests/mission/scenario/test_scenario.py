"""Scenario format: the issue's example parses; every kind of bad input gets a clear error."""

from __future__ import annotations

import copy
import json
import math

import pytest

from mission.core.errors import ScenarioError
from mission.scenario.model import Scenario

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
    (lambda d: d["vehicle"].update(mav_sys_id=251), "vehicle.mav_sys_id = 251: must be"),
    (lambda d: d["vehicle"].update(mav_sys_id=1.5), "vehicle.mav_sys_id = 1.5: must be an integer"),
    # a circle's centre is bounded as a polygon's vertices are (1e308 overflowed the raster)
    (lambda d: d["obstacles"][0].update(x_m=1e308),
     "obstacles[0].x_m = 1e+308: must be within 1e+07 m of the origin"),
    (lambda d: d["obstacles"][0].update(y_m=-2e7), "obstacles[0].y_m = -20000000: must be within"),
    # near the origin's antipode: (-4.3 km, 35 km) east and north, but 12,700 km down
    (lambda d: d["pois"][1].update(lat_deg=-22.5, lon_deg=-65.9),
     "pois[1] = {'lat_deg': -22.5, 'lon_deg': -65.9}: must be within 1e+07 m of the origin"),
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


# ------------------------------------------------- hostile inputs (issue 12): ranges, strict JSON
def _file_err(tmp_path, text: str) -> str:
    p = tmp_path / "site.json"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as e:
        Scenario.from_file(p)
    msg = str(e.value)
    assert msg.startswith("site.json: ") and "\n" not in msg
    return msg


@pytest.mark.parametrize(("section", "key", "value", "expected"), [
    ("vehicle", "max_speed_m_s", 0.01, "vehicle.max_speed_m_s = 0.01: must be >= 0.5"),
    ("vehicle", "max_speed_m_s", 1e6, "vehicle.max_speed_m_s = 1000000: must be <= 30"),
    ("vehicle", "max_accel_m_s2", 1e-9, "vehicle.max_accel_m_s2 = 1e-09: must be >= 0.1"),
    ("vehicle", "max_yaw_rate_deg_s", 1e5, "must be <= 1000"),
    ("vehicle", "max_tilt_deg", 90, "vehicle.max_tilt_deg = 90: must be <= 89"),
    ("vehicle", "safety_distance_m", 1e9, "vehicle.safety_distance_m = 1000000000: must be <="),
    ("planner", "spline_degree", 50, "planner.spline_degree = 50: must be <= 9"),
    ("planner", "control_spacing_m", 1e-3, "planner.control_spacing_m = 0.001: must be >= 0.05"),
    ("planner", "max_grid_cells", 2, "planner.max_grid_cells = 2: must be >= 10000"),
    ("planner", "ga_generations", 10**9, "planner.ga_generations = 1000000000: must be <= 100000"),
    ("planner", "ga_population", 1, "planner.ga_population = 1: must be >= 2"),
    ("planner", "grid_step_m", 1e-6, "planner.grid_step_m = 1e-06: must be >= 0.01"),
    ("planner", "seed", 2**40, "planner.seed = 1099511627776: must be <="),
    ("planner", "w_jerk", 1e300, "planner.w_jerk = 1e+300: must be <="),
    ("planner", "coverage_margin", 1.0, "planner.coverage_margin = 1: must be <= 0.9"),
    ("", "altitude_m", 1e308, "altitude_m = 1e+308: must be <= 1000"),
    ("", "coverage_radius_m", 1e9, "coverage_radius_m = 1000000000: must be <= 1000"),
])
def test_out_of_range_limits_name_field_value_and_range(section, key, value, expected):
    d = example()
    (d.setdefault(section, {}) if section else d)[key] = value
    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict(d, source="site.json")
    assert expected in str(e.value) and "range" in str(e.value)


def test_huge_bounds_blame_the_bounds_not_the_grid_step():
    d = example()
    d["bounds"] = {"x_min_m": -1e300, "x_max_m": 1e300, "y_min_m": 0, "y_max_m": 90}
    with pytest.raises(ScenarioError, match=r"bounds.x_min_m = -1e\+300: must be within"):
        Scenario.from_dict(d, source="site.json")
    d["bounds"] = {"x_min_m": -50_000, "x_max_m": 50_000, "y_min_m": 0, "y_max_m": 90}
    with pytest.raises(ScenarioError, match=r"bounds.x_max_m = 50000: the site is 100000 m wide"):
        Scenario.from_dict(d, source="site.json")


def test_700k_pois_are_refused_with_the_estimate_before_parsing_them():
    d = example()
    d["pois"] = [{"id": f"P{i}", "x_m": 20, "y_m": 30} for i in range(700_000)]
    with pytest.raises(ScenarioError, match=r"pois: 700,000 POIs: the ordering would need "
                                            r"3\.6 TiB per distance matrix"):
        Scenario.from_dict(d, source="site.json")


def test_duplicate_keys_are_refused_naming_key_and_path(tmp_path):
    text = json.dumps(example()).replace('"max_speed_m_s": 5.0',
                                         '"max_speed_m_s": 5.0, "max_speed_m_s": 50.0')
    assert _file_err(tmp_path, text) == ("site.json: vehicle.max_speed_m_s: duplicate key (the "
                                         "object lists it more than once)")
    text = json.dumps(example()).replace('"id": "X1"', '"id": "X1", "id": "X9"')
    assert "obstacles[0].id: duplicate key" in _file_err(tmp_path, text)
    assert "name: duplicate key" in _file_err(tmp_path, '{"name": "a", "name": "b"}')


@pytest.mark.parametrize(("depth", "needle"), [
    (100, "description = [[[[[[[["), (600, "description = [[[[[[[["),
    (5000, "nested too deeply"), (200_000, "nested too deeply")])
def test_deeply_nested_json_is_one_clear_error(tmp_path, depth, needle):
    d = json.dumps(example())
    text = d[:-1] + ', "description": ' + "[" * depth + "]" * depth + "}"
    assert needle in _file_err(tmp_path, text)


def test_a_value_too_deep_for_repr_is_still_one_line():
    from mission.core.errors import ScenarioError as E

    deep: list = []
    for _ in range(100_000):
        deep = [deep]
    assert "<a deeply nested list>: bad" in str(E.at("x.json", "f", deep, "bad"))


def test_400_digit_integer_is_a_field_error_not_an_overflow(tmp_path):
    text = json.dumps(example()).replace('"altitude_m": 5.0', '"altitude_m": ' + "9" * 400)
    assert "altitude_m = inf: must be finite" in _file_err(tmp_path, text)
    text = json.dumps(example()).replace('"seed": 0', '"seed": ' + "9" * 5000)
    assert "planner.seed = inf: must be an integer" in _file_err(tmp_path, text)
    with pytest.raises(ScenarioError, match="altitude_m = .*must be finite"):
        d = example()
        d["altitude_m"] = 10**400
        Scenario.from_dict(d, source="site.json")


def test_the_ga_work_is_bounded_as_a_product():
    d = example()
    d["planner"].update(ga_population=10_000, ga_generations=100_000)  # each in range
    with pytest.raises(ScenarioError, match=r"planner.ga_generations = 100000: ga_population x "
                                            r"ga_generations = 1,000,000,000 \(limit 10,000,000"):
        Scenario.from_dict(d, source="site.json")
