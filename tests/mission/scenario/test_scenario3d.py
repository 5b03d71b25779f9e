"""The 3-D scenario fields: obstacle heights, POI heights, the altitude band, and their errors."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from mission.cli.main import main
from mission.core.errors import ScenarioError
from mission.scenario.model import Scenario
from mission.scenario.sitegen import random_site

BASE = {
    "name": "box-site",
    "origin": {"lat_deg": 22.5431, "lon_deg": 114.0579},
    "bounds": {"x_min_m": 0, "x_max_m": 60, "y_min_m": 0, "y_max_m": 40},
    "altitude_m": 5.0,
    "start": {"x_m": 5, "y_m": 5},
    "end": {"x_m": 55, "y_m": 35},
    "pois": [{"id": "P1", "x_m": 30, "y_m": 30}],
    "obstacles": [{"id": "BOX", "type": "polygon", "height_m": 4.0,
                   "vertices_m": [[20, 10], [30, 10], [30, 20], [20, 20]]},
                  {"id": "POLE", "type": "circle", "x_m": 45, "y_m": 10, "radius_m": 1.0}],
}


def site(**top) -> dict:
    d = copy.deepcopy(BASE)
    d.update(top)
    return d


def _err(d: dict) -> str:
    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict(d, source="site.json")
    return str(e.value)


def test_heights_and_poi_heights_parse_and_resolve():
    d = site()
    d["pois"].append({"id": "TOP", "x_m": 25, "y_m": 15, "z_m": 6.5, "radius_m": 2.0})
    sc = Scenario.from_dict(d)
    assert sc.obstacles[0].height_m == 4.0 and sc.obstacles[0].top_m == 4.0
    assert sc.obstacles[1].height_m is None and sc.obstacles[1].top_m == np.inf
    assert sc.pois[0].z_m is None and sc.pois[1].z_m == 6.5
    np.testing.assert_array_equal(sc.poi_xyz_m, [[30, 30, 5.0], [25, 15, 6.5]])
    assert sc.is_3d
    assert (sc.min_altitude_m, sc.max_altitude_m) == (2.0, 50.0)


def test_without_heights_or_z_the_site_is_2d():
    d = site()
    del d["obstacles"][0]["height_m"]
    sc = Scenario.from_dict(d)
    assert not sc.is_3d
    np.testing.assert_array_equal(sc.poi_xyz_m, [[30, 30, 5.0]])
    assert not Scenario.from_dict(site(obstacles=[])).is_3d
    only_z = site(obstacles=[], pois=[{"id": "P1", "x_m": 30, "y_m": 30, "z_m": 5.0}])
    assert Scenario.from_dict(only_z).is_3d  # a z_m alone makes it 3-D


def test_poi_inside_a_box_is_rejected_but_above_its_top_plus_safety_is_fine():
    inside = site(pois=[{"id": "IN", "x_m": 25, "y_m": 15, "z_m": 3.0}])
    assert _err(inside) == ("site.json: pois[0] (IN) = (25.0, 15.0, 3.0): inside obstacle 'BOX'; "
                            "needs >= 1 m (vehicle.safety_distance_m)")
    close = site(pois=[{"id": "LOW", "x_m": 25, "y_m": 15, "z_m": 4.5}])
    assert "pois[0] (LOW) = (25.0, 15.0, 4.5): 0.50 m from obstacle 'BOX'" in _err(close)
    above = site(pois=[{"id": "UP", "x_m": 25, "y_m": 15, "z_m": 5.0}])
    assert Scenario.from_dict(above).pois[0].z_m == 5.0  # 1 m above a 4 m box: clear by 1 m
    # an unbounded obstacle is never overflown, whatever the POI's height
    pole = site(pois=[{"id": "P", "x_m": 45, "y_m": 10.5, "z_m": 40.0}])
    assert "pois[0] (P) = (45.0, 10.5, 40.0): inside obstacle 'POLE'" in _err(pole)


def test_poi_beside_a_low_box_is_judged_in_3d():
    # 0.8 m east of the box's edge: too close at 3 m, clear at 4.8 m (hypot(0.8, 0.8) > ...)
    d = site(pois=[{"id": "S", "x_m": 30.8, "y_m": 15, "z_m": 3.0}])
    assert "0.80 m from obstacle 'BOX'" in _err(d)
    d = site(pois=[{"id": "S", "x_m": 30.8, "y_m": 15, "z_m": 4.8}])
    Scenario.from_dict(d)  # hypot(0.8, 0.8) = 1.13 m >= 1 m


@pytest.mark.parametrize("top, expected", [
    ({"min_altitude_m": 6.0}, "site.json: min_altitude_m = 6: must be <= altitude_m (5)"),
    ({"max_altitude_m": 4.0}, "site.json: max_altitude_m = 4: must be >= altitude_m (5)"),
    ({"altitude_m": 60.0}, "site.json: altitude_m = 60: must be <= max_altitude_m (50, the "
                           "default)"),
    ({"altitude_m": 1.5}, "site.json: altitude_m = 1.5: must be >= min_altitude_m (2, the "
                          "default)"),
    ({"min_altitude_m": 0}, "site.json: min_altitude_m = 0: must be > 0 (range (0, 1000])"),
    ({"max_altitude_m": -3}, "site.json: max_altitude_m = -3: must be > 0 (range (0, 1000])"),
    ({"max_altitude_m": "high"}, "site.json: max_altitude_m = 'high': must be a number"),
])
def test_band_violations_name_the_field(top, expected):
    assert _err(site(**top)) == expected


def test_poi_z_outside_the_band_names_the_poi_field():
    d = site(max_altitude_m=12.0)
    d["pois"].append({"id": "HIGH", "x_m": 10, "y_m": 30, "z_m": 13.0})
    assert _err(d) == ("site.json: pois[1].z_m = 13: outside the altitude band [2, 12] m "
                       "(min_altitude_m, max_altitude_m)")
    d = site(pois=[{"id": "LOW", "x_m": 10, "y_m": 30, "z_m": 1.0}])
    assert "pois[0].z_m = 1: outside the altitude band [2, 50] m" in _err(d)
    d = site(pois=[{"id": "Z", "x_m": 10, "y_m": 30, "z_m": 0}])
    assert "pois[0].z_m = 0: must be > 0" in _err(d)


def test_bad_heights_name_the_field():
    d = site()
    d["obstacles"][0]["height_m"] = -1
    assert "obstacles[0].height_m = -1: must be > 0" in _err(d)
    d = site()
    d["obstacles"][1]["height_m"] = float("nan")
    assert "obstacles[1].height_m = nan: must be finite" in _err(d)
    d = site()
    d["obstacles"][1]["height_m"] = True
    assert "obstacles[1].height_m = True: must be a number" in _err(d)


def test_cli_exits_2_with_one_line_for_a_band_error(tmp_path, capsys):
    path = tmp_path / "site.json"
    path.write_text(json.dumps(site(min_altitude_m=6.0)))
    out = tmp_path / "out"
    assert main(["plan", str(path), "--out", str(out), "--no-figures"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "min_altitude_m = 6: must be <= altitude_m (5)" in err[0]
    assert not out.exists() or not any(out.iterdir())


def test_random_site_heights_keep_the_2d_layout_and_default_off():
    flat = random_site(20, seed=7)
    assert flat == random_site(20, seed=7, heights=False)
    assert not Scenario.from_dict(flat).is_3d
    tall = random_site(20, seed=7, heights=True)
    sc = Scenario.from_dict(tall)
    assert sc.is_3d
    flat_sc = Scenario.from_dict(flat)
    np.testing.assert_array_equal(sc.poi_xy_m, flat_sc.poi_xy_m)
    assert [o.id for o in sc.obstacles] == [o.id for o in flat_sc.obstacles]
    tops = np.array([o.top_m for o in sc.obstacles])
    assert np.isinf(tops).any() and (tops < 6.5).any() and (tops >= 12).any()
    assert np.all((sc.poi_z_m >= 1.0) & (sc.poi_z_m <= 15.0))
    assert tall == random_site(20, seed=7, heights=True)


def test_the_readme_example_parses_with_its_heights():
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[3] / "README.md").read_text()
    block = re.search(r"## Scenario format.*?```json\n(.*?)```", readme, flags=re.S)
    assert block is not None
    sc = Scenario.from_dict(json.loads(block.group(1)), source="README.md")
    assert sc.is_3d and sc.pois[0].z_m == 7.5 and sc.obstacles[1].height_m == 6.0
    assert sc.obstacles[0].height_m is None and (sc.min_altitude_m, sc.max_altitude_m) == (2, 30)
