"""The 3-D geodesic metric: over a low box when shorter, around a tall wall, exact 3-D legs."""

from __future__ import annotations

import copy
import sys

import numpy as np
import pytest
from forked_stages import MISSIONS, forked_stage, ringed
from sites3d import LOW_BOX_SITE, low_box

from mission.core.prisms import prism_distance
from mission.ordering.order import route_points_m
from mission.scenario.model import Scenario
from mission.world.geodesic import check_reachable
from mission.world.geodesic3d import shortest_paths_3d
from mission.world.segmentjudge import SegmentJudge


def _site(height_m: float | None) -> Scenario:
    return low_box(height_m)


def _leg_clearance(sc: Scenario, leg: np.ndarray) -> float:
    seg = np.diff(leg, axis=0)
    n = np.maximum(2, np.ceil(np.linalg.norm(seg, axis=1) / 0.02).astype(int))
    pts = np.vstack([a + np.linspace(0, 1, k)[:, None] * d
                     for a, d, k in zip(leg[:-1], seg, n, strict=True)])
    return float(prism_distance(sc.obstacles, pts).min())


def test_low_box_is_overflown_and_shorter_than_the_unbounded_site():
    low, wall = _site(4.0), _site(None)
    p_low = shortest_paths_3d(low, route_points_m(low))
    p_wall = shortest_paths_3d(wall, route_points_m(wall))
    # A (1) -> B (2): straight over the box (30 m and the climb) vs round its 30 m length
    assert p_low.dist_m[1, 2] < 0.75 * p_wall.dist_m[1, 2]
    leg = p_low.path(1, 2)
    assert leg.shape[1] == 3
    over = (leg[:, 0] > 25) & (leg[:, 0] < 35)
    assert np.all(np.abs(leg[:, 1] - 20.0) < 1.0)  # no detour sideways
    assert leg[:, 2].max() >= 4.0 + low.vehicle.safety_distance_m - 1e-6 or not over.any()
    assert _leg_clearance(low, leg) >= low.vehicle.safety_distance_m - 1e-6
    assert p_low.length_m(1, 2) <= p_low.dist_m[1, 2] + 1e-6


def test_tall_wall_is_gone_around():
    tall = _site(19.0)  # 19 m + safety reaches above the 20 m band: a wall
    paths = shortest_paths_3d(tall, route_points_m(tall))
    leg = paths.path(1, 2)
    inside = (leg[:, 0] > 24) & (leg[:, 0] < 36)
    assert np.all(leg[inside, 1] > 35 + 1.0) or np.all(leg[inside, 1] < 5 - 1.0)
    assert leg[:, 2].max() <= 20.0
    assert _leg_clearance(tall, leg) >= tall.vehicle.safety_distance_m - 1e-6


def test_a_poi_walled_in_only_by_low_boxes_is_reachable():
    d = copy.deepcopy(LOW_BOX_SITE)
    ring = [[[10, 15], [20, 15], [20, 16], [10, 16]], [[10, 24], [20, 24], [20, 25], [10, 25]],
            [[10, 16], [11, 16], [11, 24], [10, 24]], [[19, 16], [20, 16], [20, 24], [19, 24]]]
    d["obstacles"] = [{"id": f"r{k}", "type": "polygon", "vertices_m": v, "height_m": 3.0}
                      for k, v in enumerate(ring)]
    d["pois"][0]["z_m"] = 6.0
    sc = Scenario.from_dict(d)
    check_reachable(sc)  # no error: the ring is overflown
    paths = shortest_paths_3d(sc, route_points_m(sc))
    assert np.isfinite(paths.dist_m).all()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_segment_judge_agrees_with_dense_sampling(seed):
    sc = _site(4.0)
    judge = SegmentJudge(sc)
    rng = np.random.default_rng(seed)
    a = np.column_stack([rng.uniform(0, 60, 300), rng.uniform(0, 40, 300), rng.uniform(0, 10, 300)])
    b = a + rng.normal(0, 8, (300, 3))
    b[:, 2] = np.clip(b[:, 2], 0.5, 12)
    req = 1.0
    ok = judge.clear(a, b, req)
    t = np.linspace(0, 1, 2001)
    for k in range(len(a)):
        d = prism_distance(sc.obstacles, a[k] + t[:, None] * (b[k] - a[k])).min()
        if ok[k]:
            assert d >= req - 1e-9
        else:
            assert d < req + 0.03  # fails only within the judge's tolerance of the limit


def test_levels_are_cruise_then_overflight_heights_merged_upwards():
    from mission.world.geodesic3d import levels_m

    inf = float("inf")
    levels = levels_m(5.0, (2.0, 4.0, 4.4, 8.0, 18.5, inf), 1.5, 19.5)
    assert levels == (5.0, 5.9, 9.5)  # 2 + 1.5 is below cruise; 18.5 + 1.5 is above the band
    assert levels_m(5.0, (inf,), 1.5, 19.5) == (5.0,)


def test_a_poi_on_top_of_a_box_merged_into_a_taller_height_class_is_joined():
    """Ten box tops, eight height classes: the 1.0 m box (POI 1.1 m above its top + safety)
    shares a class with the 1.3 m one, which the POI is nearer than the safety distance. The
    judge used to refuse every segment from the POI by the class's top: 'no collision-free 3-D
    path' on a valid site (random_site_3d(5, 25)); now the members' own prisms decide."""
    d = copy.deepcopy(LOW_BOX_SITE)
    tops = [1.0, 1.3, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5]
    d["obstacles"] = [{"id": f"b{k}", "type": "polygon", "height_m": t,
                       "vertices_m": [[8 + 5 * k, 2], [11 + 5 * k, 2], [11 + 5 * k, 5],
                                      [8 + 5 * k, 5]]} for k, t in enumerate(tops)]
    safety = 1.0
    d["pois"][0].update({"x_m": 9.5, "y_m": 3.5, "z_m": 1.0 + safety + 0.1})  # over b0
    sc = Scenario.from_dict(d)
    poi = sc.poi_xyz_m[0]
    assert prism_distance(sc.obstacles, poi[None])[0] == pytest.approx(1.1)
    judge = SegmentJudge(sc)
    up = np.array([poi[0], poi[1], 6.0])
    # straight up from it: clear by the members' own prisms; the class's top (1.3 m) refuses
    assert judge.clear(poi, up, safety, exact=True)[0]
    assert not judge.clear(poi, up, safety)[0]
    # still refused where the lower member is really too close: down towards b0's top
    assert not judge.clear(poi, poi - [0.0, 0.0, 0.3], safety, exact=True)[0]
    # and over b1 (1.3 m) at the POI's height: 0.8 m above b1's top
    over_b1 = np.array([14.5, 3.5, poi[2]])
    assert not judge.clear(over_b1 + [0.0, 0.0, 0.01], over_b1, safety, exact=True)[0]
    paths = shortest_paths_3d(sc, route_points_m(sc))
    assert np.isfinite(paths.dist_m).all()
    leg = paths.path(0, 1)
    assert _leg_clearance(sc, leg) >= safety - 1e-6


def _walls(d: dict) -> dict:
    w = copy.deepcopy(d)
    for o in w["obstacles"]:
        o.pop("height_m", None)
    return w


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_metric_is_never_longer_than_the_same_site_with_every_obstacle_unbounded(seed):
    from mission.scenario.sitegen import random_site

    d = random_site(15, seed=seed, heights=True)
    s3, sw = Scenario.from_dict(d, "3d.json"), Scenario.from_dict(_walls(d), "walls.json")
    p3 = shortest_paths_3d(s3, route_points_m(s3))
    pw = shortest_paths_3d(sw, route_points_m(sw))
    assert np.all(p3.dist_m <= pw.dist_m + 1e-9)
    # every leg the metric returns clears the prisms and is as long as its distance says
    for i, j in [(0, 1), (3, 7), (5, 11), (2, 14)]:
        leg = p3.path(i, j)
        assert _leg_clearance(s3, leg) >= s3.vehicle.safety_distance_m - 1e-6
        assert p3.length_m(i, j) <= p3.dist_m[i, j] + 1e-6


def _high_pair(z_a: float, z_b: float) -> Scenario:
    """A wall across the way (unbounded), a low box in a corner (so something can be
    overflown), A and B on either side of the wall at z_a and z_b."""
    d = copy.deepcopy(LOW_BOX_SITE)
    del d["obstacles"][0]["height_m"]
    d["obstacles"].append({"id": "low", "type": "polygon", "height_m": 2.0,
                           "vertices_m": [[48, 2], [58, 2], [58, 8], [48, 8]]})
    d["pois"][0]["z_m"], d["pois"][1]["z_m"] = z_a, z_b
    return Scenario.from_dict(d, "pair.json")


def test_two_high_pois_out_of_sight_are_joined_at_their_height_not_via_cruise():
    high, cruise = _high_pair(12.0, 12.0), _high_pair(5.0, 5.0)  # cruise altitude_m = 5
    p_high = shortest_paths_3d(high, route_points_m(high))
    p_cruise = shortest_paths_3d(cruise, route_points_m(cruise))
    # the planar route around the wall at 12 m is as long as at cruise: no 2 x 7 m down and up
    assert p_high.dist_m[1, 2] == pytest.approx(p_cruise.dist_m[1, 2], abs=1e-6)
    leg = p_high.path(1, 2)
    assert np.allclose(leg[:, 2], 12.0)
    assert np.abs(leg[:, 1] - 20.0).max() > 15.0  # round the wall's end
    assert _leg_clearance(high, leg) >= high.vehicle.safety_distance_m - 1e-6
    # different heights: the height changes along the planar route
    mixed = _high_pair(3.0, 12.0)
    p_mixed = shortest_paths_3d(mixed, route_points_m(mixed))
    assert p_mixed.dist_m[1, 2] == pytest.approx(np.hypot(p_cruise.dist_m[1, 2], 9.0), abs=1e-6)
    leg = p_mixed.path(1, 2)
    assert leg[0, 2] == pytest.approx(3.0) and leg[-1, 2] == pytest.approx(12.0)
    assert np.all(np.diff(leg[:, 2]) >= -1e-12)


def test_members_check_skips_only_prisms_beyond_reach():
    """The exact members check measures only the obstacles whose bounding box is within reach
    of a point: below the reach the distance is the one to every member, above it both are."""
    from mission.scenario.sitegen import random_site
    from mission.world.segmentjudge import _members_distance
    sc = Scenario.from_dict(random_site(60, seed=3, heights=True), source="t")
    obs = tuple(sc.obstacles)
    box = np.array([o.bbox_m() for o in obs], dtype=float)
    rng = np.random.default_rng(5)
    b = sc.bounds
    pts = np.column_stack([rng.uniform(b.x_min_m, b.x_max_m, 300),
                           rng.uniform(b.y_min_m, b.y_max_m, 300), rng.uniform(0.5, 16.0, 300)])
    reach = rng.uniform(0.5, 4.0, 300)
    full = prism_distance(obs, pts)
    got = _members_distance((obs, box), pts, reach)
    within = full <= reach
    assert within.any() and (~within).any()
    np.testing.assert_array_equal(got[within], full[within])
    assert np.all(got[~within] > reach[~within])
    assert np.all(got >= full)


def test_every_pair_of_a_site_with_a_ringed_poi_has_a_clear_path():
    """A POI ringed by low walls, far from a tight cluster: the layered lattice's near-only pass
    stops short, the rows the planar route leaves unjoined are searched again; a pair whose
    distance came from the other point's second search walks that point's tree (it used to
    raise "no path from point 0 ... to point 2")."""
    sc = ringed()
    paths = shortest_paths_3d(sc, route_points_m(sc))
    assert np.isfinite(paths.dist_m).all()
    n = len(paths.points_m)
    for i, j in [(0, 1), (0, 2), (1, 2), (1, n - 1), (2, n - 2), (0, n - 1)]:
        leg = paths.path(i, j)
        assert np.allclose(leg[0], paths.points_m[i]) and np.allclose(leg[-1], paths.points_m[j])
        assert _leg_clearance(sc, leg) >= sc.vehicle.safety_distance_m - 1e-6
        assert paths.length_m(i, j) <= paths.dist_m[i, j] + 1e-6


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forks on Linux only")
@pytest.mark.parametrize("site", ["substation", "ringed"])
def test_the_planar_route_from_a_forked_child_gives_the_inline_numbers(site):
    """shortest_paths_3d computes the planar route in a forked child (mission.core.forkcall)
    while it builds the layered lattice: every distance and every pair's path are the inline
    ones, bit for bit (run in a fresh process: this one may run threads, and then it is
    inline by design)."""
    arg = "ringed" if site == "ringed" else str(MISSIONS / f"{site}.json")
    got = forked_stage("geodesic", arg)
    assert got["hows"] == ["child"]
    assert got["forked"] == got["inline"]
