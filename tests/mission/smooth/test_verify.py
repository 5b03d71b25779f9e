"""Exact verification: clearance, bounds, coverage, order flown, messages with id and shortfall."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.core.errors import PlanningError
from mission.core.geometry import clearance
from mission.scenario.model import Scenario
from mission.smooth.verify import MAX_SPACING_M, densify, verify_path


def _scenario(obstacles=(), pois=None, start=(2.0, 10.0), end=(38.0, 10.0), safety=1.0,
              radius=3.0) -> Scenario:
    if pois is None:
        pois = [{"id": "P1", "x_m": 20.0, "y_m": 12.0}]
    return Scenario.from_dict({
        "name": "t", "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
        "bounds": {"x_min_m": 0, "x_max_m": 40, "y_min_m": 0, "y_max_m": 30},
        "altitude_m": 5, "start": {"x_m": start[0], "y_m": start[1]},
        "end": {"x_m": end[0], "y_m": end[1]}, "coverage_radius_m": radius,
        "pois": pois, "obstacles": list(obstacles),
        "vehicle": {"safety_distance_m": safety}}, source="t.json")


CIRCLE = {"id": "tank", "type": "circle", "x_m": 30.0, "y_m": 10.5, "radius_m": 1.0}


def test_straight_line_through_a_circle_names_it_with_position_and_shortfall():
    sc = _scenario([CIRCLE])
    v = verify_path(sc, np.array([sc.start_m, sc.end_m]))
    assert not v.ok
    assert v.min_clearance_obstacle == "tank"
    assert v.min_clearance_m == pytest.approx(-0.5, abs=1e-6)
    assert v.min_clearance_at_m == pytest.approx((30.0, 10.0), abs=0.03)
    (msg,) = [f for f in v.failures if "tank" in f]
    assert "'tank'" in msg and "0.50 m inside it" in msg and "(30.00, 10.00)" in msg
    assert "short by 1.50 m" in msg
    issue = [i for i in v.issues if i.kind == "clearance"][0]
    assert issue.shortfall_m == pytest.approx(1.5, abs=1e-6)
    assert issue.s_m == pytest.approx(28.0, abs=0.03)


def test_clear_path_passes_and_reports_coverage_order_length():
    sc = _scenario([CIRCLE], pois=[{"id": "A", "x_m": 10, "y_m": 11}, {"id": "B", "x_m": 5,
                                                                        "y_m": 9}])
    path = np.array([sc.start_m, (20.0, 10.0), (30.0, 14.0), sc.end_m])
    v = verify_path(sc, path)
    assert v.ok, v.failures
    assert v.coverage["A"] == pytest.approx((1.0, 8.0), abs=1e-6)
    assert v.coverage["B"] == pytest.approx((1.0, 3.0), abs=1e-6)
    assert v.order_flown == ("B", "A")  # B's disc is entered first although listed second
    expected = 18.0 + np.hypot(10, 4) + np.hypot(8, 4)
    assert v.path_length_m == pytest.approx(expected, rel=1e-9)
    assert v.min_clearance_obstacle == "tank"
    assert v.min_clearance_m >= 1.0
    assert v.n_samples >= expected / MAX_SPACING_M


def test_uncovered_poi_is_named_with_shortfall():
    sc = _scenario(pois=[{"id": "mast", "x_m": 20.0, "y_m": 15.0}])
    v = verify_path(sc, np.array([sc.start_m, sc.end_m]))
    assert not v.ok
    assert v.coverage["mast"] == pytest.approx((5.0, 18.0), abs=1e-6)
    (msg,) = v.failures
    assert "POI 'mast'" in msg and "5.00 m" in msg and "short by 2.00 m" in msg
    assert v.order_flown == ()


def test_leaving_bounds_and_wrong_endpoints_fail():
    sc = _scenario()
    v = verify_path(sc, np.array([sc.start_m, (20.0, 12.0), (20.0, 31.0), (37.0, 10.0)]))
    kinds = {i.kind for i in v.issues}
    assert kinds == {"bounds", "endpoint"}
    bounds = [i for i in v.issues if i.kind == "bounds"][0]
    assert bounds.shortfall_m == pytest.approx(1.0, abs=1e-6)
    assert any(f.startswith("end:") for f in v.failures)


def test_polygon_corner_cut_between_samples_is_caught():
    # the only two path points are far from the square; the segment between them cuts its corner
    square = {"id": "B1", "type": "polygon",
              "vertices_m": [[18, 8], [22, 8], [22, 12], [18, 12]]}
    sc = _scenario([square], pois=[{"id": "P1", "x_m": 10, "y_m": 14}], start=(5, 14),
                   end=(35, 3))
    path = np.array([sc.start_m, (10.0, 14.0), sc.end_m])
    v = verify_path(sc, path)
    assert not v.ok
    assert v.min_clearance_obstacle == "B1"
    assert any("'B1'" in f and "inside" in f for f in v.failures)


def test_bad_input_is_a_planning_error():
    sc = _scenario(pois=[{"id": "P1", "x_m": 20.0, "y_m": 15.0}])
    with pytest.raises(PlanningError, match="shape"):
        verify_path(sc, np.zeros((1, 2)))
    with pytest.raises(PlanningError, match="non-finite"):
        verify_path(sc, np.array([[0.0, 0.0], [np.nan, 1.0]]))
    v = verify_path(sc, np.array([sc.start_m, sc.end_m]))
    with pytest.raises(PlanningError, match="POI 'P1'"):
        v.raise_if_failed()


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 40), st.floats(0, 30)), min_size=2, max_size=8))
def test_densify_keeps_points_and_spacing(points):
    pts = np.array(points)
    dense = densify(pts)
    steps = np.hypot(*np.diff(dense, axis=0).T)
    assert np.all(steps <= MAX_SPACING_M + 1e-9)
    # every input point is kept, in order
    idx = [int(np.argmin(np.hypot(*(dense - p).T))) for p in pts]
    assert all(np.allclose(dense[i], p) for i, p in zip(idx, pts, strict=True))
    assert np.allclose(dense[0], pts[0]) and np.allclose(dense[-1], pts[-1])


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_min_clearance_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    obstacles = []
    for k in range(int(rng.integers(1, 5))):
        cx, cy = rng.uniform(5, 35), rng.uniform(5, 25)
        if rng.random() < 0.5:
            obstacles.append({"id": f"C{k}", "type": "circle", "x_m": cx, "y_m": cy,
                              "radius_m": float(rng.uniform(0.5, 3))})
        else:
            w, h = rng.uniform(1, 5, size=2)
            obstacles.append({"id": f"B{k}", "type": "polygon", "vertices_m": [
                [cx - w, cy - h], [cx + w, cy - h], [cx + w, cy + h], [cx - w, cy + h]]})
    sc = Scenario.from_dict({
        "name": "r", "origin": {"lat_deg": 0, "lon_deg": 0},
        "bounds": {"x_min_m": -10, "x_max_m": 50, "y_min_m": -10, "y_max_m": 40},
        "altitude_m": 5, "start": {"x_m": -9, "y_m": -9}, "end": {"x_m": 49, "y_m": 39},
        "pois": [{"id": "P", "x_m": -9, "y_m": 39}], "obstacles": obstacles,
        "vehicle": {"safety_distance_m": 0.25}})
    path = np.vstack([sc.start_m, rng.uniform([-9, -9], [49, 39], size=(4, 2)), sc.end_m])
    v = verify_path(sc, path)
    brute = clearance(sc.obstacles, densify(path))
    k = int(np.argmin(brute.distance_m))
    assert v.min_clearance_m == pytest.approx(float(brute.distance_m[k]), abs=1e-9)
    assert v.min_clearance_obstacle == sc.obstacles[int(brute.obstacle_index[k])].id
    assert (v.min_clearance_m < 0.25) == any(i.kind == "clearance" for i in v.issues)
