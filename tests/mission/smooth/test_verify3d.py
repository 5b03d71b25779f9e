"""Exact verification in 3-D: prisms, POI spheres and the altitude band; the 2-D case unchanged."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.core.errors import PlanningError
from mission.core.prisms import prism_clearance
from mission.scenario.model import Scenario
from mission.smooth.verify import densify, verify_path

BOX = {"id": "box", "type": "polygon", "height_m": 4.0,
       "vertices_m": [[15, 5], [25, 5], [25, 15], [15, 15]]}


def _scenario(obstacles=(BOX,), pois=None, **top) -> Scenario:
    if pois is None:
        pois = [{"id": "P1", "x_m": 20.0, "y_m": 10.0, "z_m": 7.0}]
    d = {"name": "t3", "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
         "bounds": {"x_min_m": 0, "x_max_m": 40, "y_min_m": 0, "y_max_m": 30},
         "altitude_m": 5, "start": {"x_m": 2, "y_m": 10}, "end": {"x_m": 38, "y_m": 10},
         "coverage_radius_m": 3.0, "pois": pois, "obstacles": list(obstacles),
         "vehicle": {"safety_distance_m": 1.0}}
    d.update(top)
    return Scenario.from_dict(d, source="t3.json")


def _over(z: float) -> np.ndarray:
    """Start -> climb to z before the box -> over it -> down to 5 m -> end."""
    return np.array([[2, 10, 5.0], [10, 10, z], [30, 10, z], [38, 10, 5.0]])


def test_overflying_a_low_box_above_its_top_plus_safety_passes():
    sc = _scenario()
    v = verify_path(sc, _over(6.0))
    assert v.ok, v.failures
    assert v.min_clearance_obstacle == "box"
    assert v.min_clearance_m == pytest.approx(2.0, abs=1e-9)  # 6 m over a 4 m top
    assert v.min_clearance_z_m == pytest.approx(6.0)
    assert v.coverage["P1"][0] == pytest.approx(1.0, abs=1e-9)  # POI at 7 m, path at 6 m
    assert v.altitude_range_m == (5.0, 6.0)
    assert v.path_length_m == pytest.approx(20 + 2 * np.hypot(8, 1), rel=1e-12)


def test_half_a_metre_over_the_top_is_short_by_half_a_metre_and_named_in_3d():
    sc = _scenario(pois=[{"id": "P1", "x_m": 20.0, "y_m": 10.0, "z_m": 6.0}])
    v = verify_path(sc, _over(4.5))
    assert not v.ok
    (issue,) = [i for i in v.issues if i.kind == "clearance"]
    assert issue.id == "box" and issue.shortfall_m == pytest.approx(0.5, abs=1e-9)
    assert issue.z_m == pytest.approx(4.5)
    assert "path passes 0.50 m from it at (15.00, 10.00, 4.50)" in issue.message
    with pytest.raises(PlanningError, match="obstacle 'box': path passes 0.50 m from it"):
        v.raise_if_failed()


def test_the_same_path_hits_the_box_when_it_is_unbounded():
    sc = _scenario([{k: v for k, v in BOX.items() if k != "height_m"}],
                   pois=[{"id": "P1", "x_m": 20.0, "y_m": 20.0}])
    v = verify_path(sc, _over(30.0))
    assert any(i.kind == "clearance" and "5.00 m inside it" in i.message for i in v.issues)


def test_coverage_is_a_sphere_about_the_poi_height():
    sc = _scenario(pois=[{"id": "HI", "x_m": 20.0, "y_m": 10.0, "z_m": 10.0}])
    below = verify_path(sc, _over(6.0))  # 4 m under the POI: outside its 3 m sphere
    (issue,) = [i for i in below.issues if i.kind == "coverage"]
    assert issue.shortfall_m == pytest.approx(1.0, abs=1e-9)
    assert "POI 'HI' at (20.00, 10.00, 10.00): path passes 4.00 m" in issue.message
    assert below.order_flown == ()
    near = verify_path(sc, _over(8.0))
    assert near.ok and near.order_flown == ("HI",)


def test_the_band_is_checked_and_named():
    sc = _scenario(max_altitude_m=8.0)
    v = verify_path(sc, _over(9.0))
    (issue,) = [i for i in v.issues if i.kind == "altitude"]
    assert issue.id == "max_altitude_m" and issue.shortfall_m == pytest.approx(1.0)
    assert "path flies at 9.00 m" in issue.message and "1.00 m above max_altitude_m 8" \
        in issue.message
    low = verify_path(_scenario(obstacles=(), pois=[{"id": "P", "x_m": 20, "y_m": 10}]),
                      np.array([[2, 10, 5.0], [20, 10, 1.5], [38, 10, 5.0]]))
    (issue,) = [i for i in low.issues if i.kind == "altitude"]
    assert issue.id == "min_altitude_m" and issue.shortfall_m == pytest.approx(0.5)
    assert issue.xy_m == pytest.approx((20.0, 10.0))


def test_non_finite_heights_are_refused():
    path = _over(6.0)
    path[1, 2] = np.nan
    with pytest.raises(PlanningError, match="non-finite"):
        verify_path(_scenario(), path)
    with pytest.raises(PlanningError, match=r"need \(N >= 2, 2 or 3\)"):
        verify_path(_scenario(), np.zeros((3, 4)))


def test_a_2d_path_is_the_3d_path_at_cruise_altitude_bit_for_bit():
    flat = [{"id": "tank", "type": "circle", "x_m": 30.0, "y_m": 10.5, "radius_m": 1.0}]
    sc = _scenario(flat, pois=[{"id": "A", "x_m": 10, "y_m": 11}, {"id": "B", "x_m": 35,
                                                                    "y_m": 25}])
    assert not sc.is_3d
    xy = np.array([[2, 10], [20, 10], [30, 14], [36, 20], [38, 10.0]])
    a = verify_path(sc, xy)
    b = verify_path(sc, np.column_stack([xy, np.full(len(xy), 5.0)]))
    assert dataclasses.replace(a, issues=()) == dataclasses.replace(b, issues=())
    assert a.failures == b.failures and not a.ok  # B is missed: same message both ways
    assert "POI 'B' at (35.00, 25.00): path passes" in a.failures[0]


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(1, 39), st.floats(1, 29), st.floats(2, 12)), min_size=1,
                max_size=5))
def test_min_clearance_is_the_brute_force_minimum_over_the_densified_path(mid):
    sc = _scenario([BOX, {"id": "pole", "type": "circle", "x_m": 30, "y_m": 20,
                          "radius_m": 1.0, "height_m": 8.0}],
                   pois=[{"id": "P", "x_m": 5, "y_m": 25, "z_m": 3.0}])
    path = np.array([[2, 10, 5.0], *mid, [38, 10, 5.0]])
    v = verify_path(sc, path)
    brute = prism_clearance(sc.obstacles, densify(path))
    assert v.min_clearance_m == np.min(brute.distance_m)
