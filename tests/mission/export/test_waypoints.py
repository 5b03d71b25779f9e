"""Waypoint thinning: straight legs keep the safety distance on the exact geometry, POIs stay
covered, acceptance radii respect clearance and coverage, few waypoints."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from qgc_paths import bundled, dense_path

from mission.core.errors import PlanningError, ScenarioError
from mission.core.geometry import Circle, Polygon, segment_samples, signed_distance
from mission.core.prisms import prism_distance
from mission.export.waypoints import (
    MAX_ACCEPTANCE_M,
    MIN_ACCEPTANCE_M,
    POI_MIN_ACCEPTANCE_M,
    _Legs,
    leg_clearance_m,
    thin_path,
)
from mission.scenario.model import Scenario
from mission.scenario.sitegen import random_site, random_site_3d
from mission.smooth.verify import verify_path


def _exact_min_m(sc: Scenario, a, b, spacing_m: float = 0.01) -> float:
    """Least clearance of segment a-b on 1 cm samples (obstacles more than 5 m from the
    segment's box skipped: they cannot be the nearest within the safety distance)."""
    lo, hi = np.minimum(a, b) - 5.0, np.maximum(a, b) + 5.0
    near = [o for o in sc.obstacles
            if (bb := o.bbox_m())[0] <= hi[0] and bb[2] >= lo[0] and bb[1] <= hi[1]
            and bb[3] >= lo[1]]
    if not near:
        return np.inf
    if len(a) == 3:  # a 3-D leg: against the prisms
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / spacing_m)) + 1)
        return float(prism_distance(near, a + np.linspace(0, 1, n)[:, None] * (b - a)).min())
    return float(signed_distance(near, segment_samples(a, b, spacing_m)).min())


def _route_points(sc: Scenario, route) -> np.ndarray:
    """The waypoints (K, 2), or (K, 3) with their heights on a 3-D route."""
    if sc.is_3d and route.waypoints[0].z_m is not None:
        return np.array([[*w.xy_m, w.z_m] for w in route.waypoints])
    return route.xy_m


def _check_route(sc: Scenario, xy: np.ndarray) -> None:
    route = thin_path(sc, xy)
    wps = _route_points(sc, route)
    safety = sc.vehicle.safety_distance_m
    # every straight leg, on 1 cm samples of the exact geometry
    for a, b in zip(wps[:-1], wps[1:], strict=True):
        assert _exact_min_m(sc, a, b) >= safety
    # corner cuts (from one acceptance radius before a waypoint to the next): safe too
    for k in range(1, len(wps) - 1):
        r = route.waypoints[k].acceptance_radius_m
        u = wps[k] - wps[k - 1]
        q = wps[k] - u / np.linalg.norm(u) * min(r, np.linalg.norm(u))
        cut = _exact_min_m(sc, q, wps[k + 1], 0.05)
        assert cut >= route.corner_clearance_m - 0.03
        assert cut >= safety
    assert route.corner_clearance_m >= safety
    # the straight-leg route as a whole passes the pipeline's own verification
    ver = verify_path(sc, wps)
    assert ver.ok, ver.failures
    assert np.allclose(wps[0, :2], sc.start_m) and np.allclose(wps[-1, :2], sc.end_m)
    # a waypoint at each POI's closest approach, acceptance radius inside the coverage disc
    seen = [pid for w in route.waypoints for pid in w.poi_ids]
    assert sorted(seen) == sorted(sc.poi_ids)
    for w in route.waypoints:
        least = POI_MIN_ACCEPTANCE_M if w.poi_ids else MIN_ACCEPTANCE_M
        assert least <= w.acceptance_radius_m <= MAX_ACCEPTANCE_M
        for pid in w.poi_ids:
            poi = next(p for p in sc.pois if p.id == pid)
            d = float(np.hypot(*(np.asarray(w.xy_m) - poi.xy_m)))
            if w.z_m is not None:  # the coverage sphere in 3-D
                d = float(np.hypot(d, w.z_m - sc.poi_z_m[sc.poi_ids.index(pid)]))
            assert d <= poi.radius_m
            if poi.radius_m - d > POI_MIN_ACCEPTANCE_M + 0.1:
                assert d + w.acceptance_radius_m <= poi.radius_m
    # thinning really thins
    assert len(route.waypoints) < len(xy) / 20
    assert route.min_leg_clearance_m >= safety


@pytest.mark.parametrize("name", ["small.json", "substation.json", "large.json"])
def test_bundled_scenarios_straight_legs_clear_and_cover(name):
    sc, xy = bundled(name)
    _check_route(sc, xy)


def test_no_obstacles_is_start_pois_end():
    d = random_site(4, seed=3, n_obstacles=0)
    sc = Scenario.from_dict(d)
    route = thin_path(sc, dense_path(sc))
    # with nothing in the way only the forced points remain (start, one per POI and one
    # approach point before it, end)
    assert len(route.waypoints) <= 2 * len(sc.pois) + 2
    assert all(w.acceptance_radius_m >= MIN_ACCEPTANCE_M for w in route.waypoints
               if not w.poi_ids)


@given(seed=st.integers(0, 10_000), n=st.integers(2, 6))
def test_random_sites_straight_legs_keep_safety(seed, n):
    sc = Scenario.from_dict(random_site(n, seed=seed))
    _check_route(sc, dense_path(sc))


def test_acceptance_radius_is_tight_near_obstacles():
    sc, xy = bundled("substation.json")
    route = thin_path(sc, xy)
    for w in route.waypoints:
        room = w.clearance_m - sc.vehicle.safety_distance_m
        if w.poi_ids:
            assert w.acceptance_radius_m <= max(room, POI_MIN_ACCEPTANCE_M)
        elif room < MIN_ACCEPTANCE_M:
            assert w.acceptance_radius_m == MIN_ACCEPTANCE_M
        else:
            assert w.acceptance_radius_m <= room


def test_uncovered_poi_is_a_planning_error():
    sc, xy = bundled("small.json")
    with pytest.raises(PlanningError, match=r"pois\[.*radius_m"):
        thin_path(sc, np.vstack([xy[0], xy[0] + [0.0, 0.5]]))


def test_bad_path_shape_is_a_scenario_error():
    sc, _ = bundled("small.json")
    with pytest.raises(ScenarioError, match="path_xy_m"):
        thin_path(sc, np.zeros((5, 3)))
    with pytest.raises(ScenarioError, match="path_xy_m"):
        thin_path(sc, np.array([[0.0, 0.0], [np.nan, 1.0]]))


@given(seed=st.integers(0, 10_000), dim=st.sampled_from([2, 3]))
def test_leg_clearance_is_the_least_core_distance(seed, dim):
    # the same number as the minimum of the exact geometry's per-point nearest distance
    # (geometry.signed_distance on a 2-D leg, prisms.prism_distance on a 3-D one)
    sc = Scenario.from_dict(random_site_3d(seed) if dim == 3 else random_site(4, seed=seed))
    rng = np.random.default_rng(seed)
    b = sc.bounds
    lo, hi = [b.x_min_m, b.y_min_m, 0.0][:dim], [b.x_max_m, b.y_max_m, 12.0][:dim]
    for _ in range(5):
        a_m, b_m = rng.uniform(lo, hi), rng.uniform(lo, hi)
        pts = (a_m + np.linspace(0, 1, max(2, int(np.ceil(np.linalg.norm(b_m - a_m) / 0.05))
                                           + 1))[:, None] * (b_m - a_m)) if dim == 3 else (
            segment_samples(a_m, b_m, 0.05))
        core = prism_distance if dim == 3 else signed_distance
        want = float(core(sc.obstacles, pts).min())
        assert leg_clearance_m(sc.obstacles, a_m, b_m) == want
    # an undefined distance is never clear, whichever obstacle gives it
    bad = (Circle("ok", (0.0, 0.0), 1.0), Polygon("nan", ((0.0, 0.0), (1.0, np.nan), (2.0, 0.0))))
    ends = (np.zeros(dim), np.full(dim, 3.0))
    assert leg_clearance_m(bad, *ends) == -np.inf
    assert leg_clearance_m(bad[::-1], *ends) == -np.inf


@given(seed=st.integers(0, 10_000), dim=st.sampled_from([2, 3]))
def test_prefetched_legs_are_measured_as_one_at_a_time(seed, dim):
    sc = Scenario.from_dict(random_site_3d(seed) if dim == 3 else random_site(4, seed=seed))
    rng = np.random.default_rng(seed)
    b = sc.bounds
    lo, hi = [b.x_min_m, b.y_min_m, 0.0][:dim], [b.x_max_m, b.y_max_m, 12.0][:dim]
    legs = [(rng.uniform(lo, hi), rng.uniform(lo, hi)) for _ in range(12)]
    legs += [(a, a + rng.normal(size=dim)) for a, _ in legs[:4]]   # short ones
    far = np.array([b.x_max_m + 50.0, b.y_max_m + 50.0, 5.0][:dim])
    legs += [(far, far + 1.0), legs[0]]   # one near nothing, one twice
    for obstacles in (sc.obstacles, (*sc.obstacles,
                                     Polygon("nan", ((0.0, 0.0), (1.0, np.nan), (2.0, 0.0))))):
        together = _Legs(obstacles, 5.2, 0.05)
        together.prefetch(legs)
        alone = _Legs(obstacles, 5.2, 0.05)
        for a, b_ in legs:
            assert together.clearance(a, b_) == alone.clearance(a, b_)
        assert len(together._known) == len(alone._known)   # nothing measured again
