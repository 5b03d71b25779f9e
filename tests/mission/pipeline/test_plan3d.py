"""A 3-D site end to end: plan -> verified 3-D path -> .plan with each waypoint at its height."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sites3d import low_box

from mission.core.prisms import prism_distance
from mission.export.qgcplan import DO_SET_ROI_LOCATION, NAV_WAYPOINT
from mission.pipeline.run import plan, write_outputs


@pytest.fixture(scope="module")
def low_plan():
    return plan(low_box(4.0))


def test_3d_plan_end_to_end_flies_over_the_low_box(low_plan, tmp_path):
    r = low_plan
    sc = r.scenario
    assert r.verification.ok
    enu = r.path_enu_m
    assert enu.shape[1] == 3 and np.ptp(enu[:, 2]) > 0.2  # the height varies along the path
    assert float(np.min(prism_distance(sc.obstacles, enu))) >= sc.vehicle.safety_distance_m
    write_outputs(r, tmp_path / "out", figures=True)
    assert (tmp_path / "out" / "elevation.png").stat().st_size > 1000
    doc = json.loads((tmp_path / "out" / "mission.plan").read_text())
    items = doc["mission"]["items"]
    wps = [it["params"] for it in items if it["command"] == NAV_WAYPOINT]
    assert len({round(p[6], 2) for p in wps}) > 1  # waypoints at their own altitudes
    # the waypoints above the box's footprint (x 25..35 m, y 5..35 m) clear its 4 m top
    enu_wp = sc.origin.to_enu([p[4] for p in wps], [p[5] for p in wps])
    above = (enu_wp[:, 0] > 25) & (enu_wp[:, 0] < 35) & (enu_wp[:, 1] > 5) & (enu_wp[:, 1] < 35)
    over = [p for p, a in zip(wps, above, strict=True) if a]
    assert over and min(p[6] for p in over) >= 4.0 + sc.vehicle.safety_distance_m
    rois = [it["params"][6] for it in items if it["command"] == DO_SET_ROI_LOCATION]
    assert rois == [3.0, 3.0]  # the gimbal aims at each POI's real height
    # the low box is overflown: no exclusion fence for it, only the inclusion polygon
    fence = doc["geoFence"]
    assert [p["inclusion"] for p in fence["polygons"]] == [True] and fence["circles"] == []
    csv = (tmp_path / "out" / "path.csv").read_text().splitlines()
    z = np.array([float(line.split(",")[3]) for line in csv[1:]])
    np.testing.assert_allclose(z, enu[:, 2], atol=1e-4)


def test_a_tall_obstacle_keeps_its_exclusion_fence():
    r = plan(low_box(60.0))  # above max_altitude_m = 20: a wall and a fence
    fence = r.qgc_plan.polygons
    assert [p.inclusion for p in fence] == [True, False]
    y = r.path_xy_m[(r.path_xy_m[:, 0] > 24) & (r.path_xy_m[:, 0] < 36), 1]
    assert np.all((y > 35) | (y < 5))
