"""``mission fly --sim`` on a 3-D site reports clearance and coverage as flown in 3-D: the small
site with heights on its obstacles (planned as today, at ``altitude_m``), flown over MAVLink in
lockstep; the flight report measures the prisms (``at_m`` [x, y, z]) and the POI spheres."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mission.cli.main import main
from mission.core.prisms import prism_clearance
from mission.scenario.model import Scenario

ROOT = Path(__file__).resolve().parents[2]
HEIGHTS_M = {"C1": 2.0, "C2": 12.0, "B3": 3.5}  # C2 taller than the flight: a wall at 5 m

pytestmark = pytest.mark.slow  # one lockstep flight: ~17 s on the loaded machine


def test_fly_sim_reports_prism_clearance_and_sphere_coverage(tmp_path):
    site = json.loads((ROOT / "missions" / "small.json").read_text())
    for obs in site["obstacles"]:
        obs["height_m"] = HEIGHTS_M[obs["id"]]
    path = tmp_path / "small3d.json"
    path.write_text(json.dumps(site))
    sc = Scenario.from_file(path)
    assert sc.is_3d
    out = tmp_path / "out"
    assert main(["fly", str(path), "--sim", "--out", str(out), "--quiet"]) == 0
    rep = json.loads((out / "flight" / "flight.json").read_text())
    plan = json.loads((out / "report.json").read_text())
    assert rep["outcome"] == "completed", rep["reason"]
    clear = rep["min_clearance"]
    assert len(clear["at_m"]) == 3 and not clear["collision"]
    # the distance reported is the prism distance at the point reported (to the mm rounding)
    at = np.array(clear["at_m"])
    assert prism_clearance(sc.obstacles, at[None]).distance_m[0] == pytest.approx(
        clear["distance_m"], abs=0.01)
    # prisms are never nearer than their footprints: at least the planned (planar) clearance
    # less the tracking error flown
    assert clear["distance_m"] >= plan["min_clearance_m"] - rep["tracking"]["max_m"] - 0.01
    cov = rep["coverage"]
    assert cov["all_covered"], cov
    for poi, xyz in zip(sc.pois, sc.poi_xyz_m, strict=True):
        got = cov["pois"][poi.id]
        assert len(got["at_m"]) == 3
        assert np.linalg.norm(np.array(got["at_m"]) - xyz) == pytest.approx(got["closest_m"],
                                                                            abs=0.01)
