"""Geodesic shortest paths: exact collision checks, known lengths, reachability errors."""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from mission.core.errors import ScenarioError
from mission.core.geometry import clearance, segment_samples
from mission.scenario.model import Scenario
from mission.scenario.sitegen import random_site
from mission.world.geodesic import MARGIN_M, check_reachable, shortest_paths
from mission.world.lattice import MapSamples, undirected_rows
from mission.world.worldmap import WorldMap

MISSIONS = Path(__file__).parents[3] / "missions"


def _scenario(obstacles: list[dict], pois: list[dict], *, start=(2.0, 20.0), end=None,
              width: float = 60.0, height: float = 40.0, safety: float = 1.0) -> Scenario:
    d = {
        "name": "t",
        "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
        "bounds": {"x_min_m": 0, "x_max_m": width, "y_min_m": 0, "y_max_m": height},
        "altitude_m": 5.0,
        "start": {"x_m": start[0], "y_m": start[1]},
        "pois": pois,
        "obstacles": obstacles,
        "vehicle": {"safety_distance_m": safety},
    }
    if end is not None:
        d["end"] = {"x_m": end[0], "y_m": end[1]}
    return Scenario.from_dict(d, source="t.json")


def _min_clearance(sc: Scenario, poly: np.ndarray) -> float:
    """Exact clearance of a polyline sampled every 5 cm."""
    if len(poly) == 1:
        return float(clearance(sc.obstacles, poly).distance_m.min())
    s = np.vstack([segment_samples(a, b, 0.05) for a, b in zip(poly[:-1], poly[1:], strict=True)])
    return float(clearance(sc.obstacles, s).distance_m.min())


def _points(sc: Scenario) -> np.ndarray:
    return np.vstack([sc.start_m, sc.poi_xy_m, sc.end_m])


def test_no_obstacles_is_straight_lines_without_a_grid() -> None:
    sc = _scenario([], [{"id": "A", "x_m": 50, "y_m": 30}, {"id": "B", "x_m": 10, "y_m": 35}])
    ps = shortest_paths(sc, _points(sc))
    pts = _points(sc)
    euclid = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
    np.testing.assert_allclose(ps.dist_m, euclid)
    assert ps.lattice_step_m == 0.0
    np.testing.assert_allclose(ps.path(0, 1), pts[[0, 1]])


def test_straight_line_when_nothing_is_in_the_way() -> None:
    obstacles = [{"id": "C", "type": "circle", "x_m": 30, "y_m": 5, "radius_m": 3}]
    sc = _scenario(obstacles, [{"id": "A", "x_m": 55, "y_m": 25}], start=(5.0, 25.0))
    ps = shortest_paths(sc, _points(sc))
    p = ps.path(0, 1)
    assert len(p) == 2
    assert ps.dist_m[0, 1] == pytest.approx(50.0)
    assert ps.length_m(0, 1) == pytest.approx(50.0)


@pytest.mark.parametrize(("r", "half_gap"), [(5.0, 20.0), (2.0, 15.0), (8.0, 12.0)])
def test_around_one_circle_is_tangent_arc_tangent(r: float, half_gap: float) -> None:
    obstacles = [{"id": "C", "type": "circle", "x_m": 30, "y_m": 20, "radius_m": r}]
    sc = _scenario(obstacles, [{"id": "A", "x_m": 30 + half_gap, "y_m": 20}],
                   start=(30 - half_gap, 20.0))
    ps = shortest_paths(sc, _points(sc))
    big = r + sc.vehicle.safety_distance_m + MARGIN_M  # the path keeps safety + margin
    geodesic = (2 * math.sqrt(half_gap ** 2 - big ** 2)
                + big * (math.pi - 2 * math.acos(big / half_gap)))
    assert geodesic <= ps.length_m(0, 1) <= 1.025 * geodesic
    assert ps.length_m(0, 1) <= ps.dist_m[0, 1] + 1e-9 <= 1.06 * geodesic
    assert _min_clearance(sc, ps.path(0, 1)) >= sc.vehicle.safety_distance_m + MARGIN_M - 0.05


def test_paths_are_symmetric_and_end_at_their_points() -> None:
    sc = Scenario.from_file(MISSIONS / "substation.json")
    pts = _points(sc)
    ps = shortest_paths(sc, pts)
    n = len(pts)
    assert ps.dist_m.shape == (n, n)
    np.testing.assert_allclose(ps.dist_m, ps.dist_m.T)
    np.testing.assert_array_equal(np.diag(ps.dist_m), 0.0)
    euclid = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
    assert np.all(ps.dist_m >= euclid - 1e-9)
    for i, j in [(0, n - 1), (3, 11), (7, 2)]:
        p = ps.path(i, j)
        np.testing.assert_allclose(p[0], pts[i])
        np.testing.assert_allclose(p[-1], pts[j])
        np.testing.assert_allclose(ps.path(j, i), p[::-1])
    with pytest.raises(IndexError):
        ps.path(0, n)


def test_substation_paths_are_collision_free_exactly() -> None:
    sc = Scenario.from_file(MISSIONS / "substation.json")
    pts = _points(sc)
    ps = shortest_paths(sc, pts)
    n = len(pts)
    worst = min(_min_clearance(sc, ps.path(i, j)) for i in range(n) for j in range(i + 1, n)
                if (i + j) % 3 == 0)
    assert worst >= sc.vehicle.safety_distance_m
    lengths = np.array([ps.length_m(i, i + 1) for i in range(n - 1)])
    est = np.array([ps.dist_m[i, i + 1] for i in range(n - 1)])
    assert np.all(lengths <= est * 1.001 + 1e-9)
    assert np.all(est <= lengths * 1.05)


def test_large_mission_full_matrix() -> None:
    sc = Scenario.from_file(MISSIONS / "large.json")
    pts = _points(sc)
    ps = shortest_paths(sc, pts)
    assert ps.dist_m.shape == (len(pts), len(pts))
    assert np.all(np.isfinite(ps.dist_m))
    for i, j in [(0, len(pts) - 1), (10, 150), (77, 78)]:
        assert _min_clearance(sc, ps.path(i, j)) >= sc.vehicle.safety_distance_m


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000))
def test_random_sites_paths_clear_and_consistent(seed: int) -> None:
    sc = Scenario.from_dict(random_site(6, seed=seed), source=f"random-{seed}")
    pts = _points(sc)
    ps = shortest_paths(sc, pts)
    n = len(pts)
    assert np.all(np.isfinite(ps.dist_m))
    for i in range(n - 1):
        p = ps.path(i, i + 1)
        assert _min_clearance(sc, p) >= sc.vehicle.safety_distance_m
        assert ps.length_m(i, i + 1) >= np.hypot(*(pts[i] - pts[i + 1])) - 1e-9


def _box(cx: float, cy: float, inner: float, wall: float, prefix: str) -> list[dict]:
    """Four rectangles walling in the square of half-side ``inner`` around (cx, cy)."""
    a, b = inner, inner + wall
    rects = [(-b, -b, b, -a), (-b, a, b, b), (-b, -a, -a, a), (a, -a, b, a)]
    return [{"id": f"{prefix}{k}", "type": "polygon",
             "vertices_m": [[cx + x0, cy + y0], [cx + x1, cy + y0], [cx + x1, cy + y1],
                            [cx + x0, cy + y1]]}
            for k, (x0, y0, x1, y1) in enumerate(rects)]


def test_walled_in_poi_is_named() -> None:
    pois = [{"id": "T1", "x_m": 50, "y_m": 30}, {"id": "T2", "x_m": 40, "y_m": 10},
            {"id": "T3", "x_m": 10, "y_m": 10}, {"id": "T4", "x_m": 20, "y_m": 30}]
    sc = _scenario(_box(20.0, 30.0, 3.0, 1.0, "W"), pois, end=(58.0, 38.0))
    with pytest.raises(ScenarioError) as e:
        check_reachable(sc)
    assert str(e.value) == ("t.json: pois[3] (T4) = (20.0, 30.0): cannot be reached from start "
                            "(enclosed by obstacles inflated by vehicle.safety_distance_m = 1 and "
                            "the site bounds)")
    assert e.value.field == "pois[3] (T4)"
    with pytest.raises(ScenarioError, match=r"pois\[3\] \(T4\)"):
        shortest_paths(sc, _points(sc))


def test_walled_in_end_is_named() -> None:
    sc = _scenario(_box(50.0, 20.0, 3.0, 1.0, "W"), [{"id": "T1", "x_m": 20, "y_m": 30}],
                   end=(50.0, 20.0))
    with pytest.raises(ScenarioError, match=r"^t\.json: end = \(50\.0, 20\.0\): cannot be reached"):
        check_reachable(sc)


def test_gap_narrower_than_the_inflation_encloses() -> None:
    # a 1.5 m door in the wall: open for a point robot, closed at safety 1 m (needs 2 m)
    walls = _box(20.0, 30.0, 4.0, 1.0, "W")
    walls[3] = {"id": "W3a", "type": "polygon", "vertices_m": [[24, 26], [25, 26], [25, 29.25],
                                                              [24, 29.25]]}
    walls.append({"id": "W3b", "type": "polygon",
                  "vertices_m": [[24, 30.75], [25, 30.75], [25, 34], [24, 34]]})
    poi = [{"id": "T1", "x_m": 20, "y_m": 30}]
    with pytest.raises(ScenarioError, match="cannot be reached"):
        check_reachable(_scenario(walls, poi))
    check_reachable(_scenario(walls, poi, safety=0.5))  # 1.5 m > 2 x 0.5 m: reachable


def _wall_across(gap: float) -> list[dict]:
    """A 2 m wall from the bottom bound to the top one (y 0..40) at x 29..31, with a door."""
    lo, hi = 20.0 - gap / 2, 20.0 + gap / 2
    return [{"id": "S", "type": "polygon", "vertices_m": [[29, 0], [31, 0], [31, lo], [29, lo]]},
            {"id": "N", "type": "polygon", "vertices_m": [[29, hi], [31, hi], [31, 40], [29, 40]]}]


def test_a_door_in_a_wall_that_meets_the_bounds_names_the_poi() -> None:
    """A 3 m door at safety 2 m (needs 4 m): the map's padding outside the bounds used to count as
    a way round, so the error blamed the lattice instead of naming the POI (issue 12)."""
    pois = [{"id": "A", "x_m": 10, "y_m": 10}, {"id": "B", "x_m": 50, "y_m": 30}]
    sc = _scenario(_wall_across(3.0), pois, safety=2.0, end=(55.0, 20.0))
    want = (r"^t\.json: pois\[1\] \(B\) = \(50\.0, 30\.0\): cannot be reached from start "
            r"\(enclosed by obstacles inflated by vehicle\.safety_distance_m = 2 and the site "
            r"bounds\)$")
    with pytest.raises(ScenarioError, match=want):
        check_reachable(sc)
    with pytest.raises(ScenarioError, match=want):
        shortest_paths(sc, _points(sc))
    # a 5 m door is open at 2 m (5 > 4): reachable, and the path keeps the safety distance
    wide = _scenario(_wall_across(5.0), pois, safety=2.0, end=(55.0, 20.0))
    check_reachable(wide)
    ps = shortest_paths(wide, _points(wide))
    assert _min_clearance(wide, ps.path(0, 2)) >= 2.0


def test_narrow_passage_falls_back_to_a_finer_lattice(caplog: pytest.LogCaptureFixture) -> None:
    # the only way in is a 2.6 m door: 0.6 m free beyond the 2 x 1 m inflation; the big site
    # makes the first lattice coarser (~0.5 m), too coarse for the door with its margin
    walls = _box(20.0, 30.0, 4.0, 1.0, "W")
    walls[3] = {"id": "W3a", "type": "polygon", "vertices_m": [[24, 26], [25, 26], [25, 28.5],
                                                              [24, 28.7]]}
    walls.append({"id": "W3b", "type": "polygon",
                  "vertices_m": [[24, 31.3], [25, 31.3], [25, 34], [24, 34]]})
    sc = _scenario(walls, [{"id": "T1", "x_m": 20, "y_m": 30}], start=(50.0, 30.0),
                   width=120.0, height=90.0)
    check_reachable(sc)
    with caplog.at_level(logging.INFO, logger="mission.world.geodesic"):
        ps = shortest_paths(sc, _points(sc))
    assert "retrying" in caplog.text
    assert ps.lattice_step_m == pytest.approx(sc.planner.grid_step_m)
    p = ps.path(0, 1)
    assert _min_clearance(sc, p) >= sc.vehicle.safety_distance_m
    assert ps.dist_m[0, 1] == pytest.approx(30.0, rel=0.05)


def test_closed_tour_duplicate_points_and_a_single_point() -> None:
    sc = Scenario.from_file(MISSIONS / "substation.json")
    ps = shortest_paths(sc, [sc.start_m, sc.poi_xy_m[0], sc.start_m])
    assert ps.dist_m[0, 2] == 0.0
    assert ps.dist_m[0, 1] == pytest.approx(ps.dist_m[2, 1])
    np.testing.assert_allclose(ps.path(2, 1), ps.path(0, 1))
    one = shortest_paths(sc, [sc.start_m])
    np.testing.assert_array_equal(one.dist_m, [[0.0]])
    np.testing.assert_allclose(one.path(0, 0), [sc.start_m])


@settings(max_examples=12, deadline=None)
@given(st.floats(0.6, 4.0), st.floats(0.3, 1.5))
def test_door_opens_exactly_when_wider_than_twice_the_safety(door: float, safety: float) -> None:
    need = 2 * safety
    assume(abs(door - need) >= 0.6)  # within the grid's resolution either answer is fine
    walls = _box(20.0, 20.0, 4.0, 1.0, "W")
    lo, hi = 20.0 - door / 2, 20.0 + door / 2
    walls[3] = {"id": "Wa", "type": "polygon", "vertices_m": [[24, 16], [25, 16], [25, lo],
                                                             [24, lo]]}
    walls.append({"id": "Wb", "type": "polygon",
                  "vertices_m": [[24, hi], [25, hi], [25, 24], [24, 24]]})
    sc = _scenario(walls, [{"id": "T1", "x_m": 20, "y_m": 20}], start=(40.0, 20.0),
                   safety=safety)
    if door > need:
        check_reachable(sc)
    else:
        with pytest.raises(ScenarioError, match=r"pois\[0\] \(T1\)"):
            check_reachable(sc)


def test_cli_order_reports_a_walled_in_poi(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from mission.cli.main import main
    site = {
        "name": "walled", "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
        "bounds": {"x_min_m": 0, "x_max_m": 60, "y_min_m": 0, "y_max_m": 40},
        "altitude_m": 5.0, "start": {"x_m": 2, "y_m": 20},
        "pois": [{"id": "A", "x_m": 50, "y_m": 30}, {"id": "T4", "x_m": 20, "y_m": 30}],
        "obstacles": _box(20.0, 30.0, 3.0, 1.0, "W"),
    }
    path = tmp_path / "walled.json"
    path.write_text(json.dumps(site))
    assert main(["order", str(path)]) == 2
    err = capsys.readouterr().err
    assert "walled.json: pois[1] (T4) = (20.0, 30.0): cannot be reached from start" in err
    assert "Traceback" not in err


_SUB = Scenario.from_file(MISSIONS / "substation.json")


@settings(max_examples=60, deadline=None)
@given(st.tuples(st.floats(0, 120), st.floats(0, 90)), st.floats(0.0, 2 * math.pi),
       st.floats(0.0, 30.0))
def test_closed_form_segment_distance_matches_dense_sampling(a: tuple[float, float],
                                                             ang: float, length: float) -> None:
    from mission.world.geodesic import _Exact
    pa = np.array(a)
    pb = pa + length * np.array([math.cos(ang), math.sin(ang)])
    exact = _Exact(_SUB.obstacles)
    d = exact.distance_m(pa[None], pb[None], reach_m=1e9)[0]
    sampled = clearance(_SUB.obstacles, segment_samples(pa, pb, 0.01)).distance_m
    want = max(0.0, float(sampled.min()))
    assert d <= want + 1e-9
    assert d >= want - 0.005 - 1e-9  # samples 1 cm apart miss at most half of that
    assert exact.clear(pa, pb, d - 1e-6) and not exact.clear(pa, pb, d + 1e-3)


def test_thin_wall_is_walked_around_not_through() -> None:
    wall = [{"id": "W", "type": "polygon",
             "vertices_m": [[29.975, 2.0], [30.025, 2.0], [30.025, 35.0], [29.975, 35.0]]}]
    sc = _scenario(wall, [{"id": "B", "x_m": 50, "y_m": 20}], start=(10.0, 20.0))
    ps = shortest_paths(sc, _points(sc))
    p = ps.path(0, 1)
    assert _min_clearance(sc, p) >= sc.vehicle.safety_distance_m
    assert p[:, 1].max() > 35.0  # over the top end (the bottom end is 2 m from the edge)
    # tangent-arc-tangent around the wall's top end inflated by safety + margin
    big = sc.vehicle.safety_distance_m + MARGIN_M
    d = math.hypot(20.0, 15.0)
    arc = 2 * math.pi - 2 * math.atan2(20.0, 15.0) - 2 * math.acos(big / d)
    geodesic = 2 * math.sqrt(d * d - big * big) + big * arc
    assert geodesic - 0.1 <= ps.length_m(0, 1) <= 1.025 * geodesic


def test_bad_points_are_rejected() -> None:
    with pytest.raises(ScenarioError, match=r"points_m = \(3,\): must have shape \(n, 2\)"):
        shortest_paths(_SUB, [1.0, 2.0, 3.0])
    with pytest.raises(ScenarioError, match="must be finite"):
        shortest_paths(_SUB, [[1.0, 2.0], [math.nan, 3.0]])


def test_walled_in_poi_is_a_scenario_error_even_without_margin() -> None:
    pois = [{"id": "A", "x_m": 50, "y_m": 30}, {"id": "T4", "x_m": 20, "y_m": 30}]
    sc = _scenario(_box(20.0, 30.0, 3.0, 1.0, "W"), pois)
    with pytest.raises(ScenarioError, match=r"pois\[1\] \(T4\)"):
        shortest_paths(sc, _points(sc), margin_m=0.0)


def test_a_point_inside_an_obstacle_is_a_planning_error() -> None:
    from mission.core.errors import PlanningError
    sc = _scenario([{"id": "C", "type": "circle", "x_m": 30, "y_m": 20, "radius_m": 3}],
                   [{"id": "A", "x_m": 50, "y_m": 30}])
    with pytest.raises(PlanningError, match=r"point 1 \(30\.0, 20\.0\)"):
        shortest_paths(sc, [[5.0, 5.0], [30.0, 20.0]])


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 100_000), st.sampled_from([0.0, 0.3, 1.0]), st.booleans())
def test_map_samples_answer_as_the_bilinear_lookup(seed: int, thr: float, odd: bool) -> None:
    # random fields (some cells inf or NaN with ``odd``), segments on and partly off the grid,
    # thresholds at corner values (the bound's edge): the same per-segment answer as sampling
    # WorldMap.distance_m
    rng = np.random.default_rng(seed)
    ny, nx = rng.integers(2, 12, size=2)
    sdf = np.round(rng.normal(1.0, 1.0, size=(ny, nx)), 1)
    if odd:
        sdf.ravel()[rng.integers(0, sdf.size, size=3)] = rng.choice([np.inf, np.nan, -np.inf])
    world = WorldMap._frozen(0.5, -1.0, 2.0, sdf <= 0, sdf, 100.0, True)
    lo = np.array([world.x0_m - 0.7, world.y0_m - 0.7])
    hi = np.array([world.x0_m + 0.5 * (nx - 1) + 0.7, world.y0_m + 0.5 * (ny - 1) + 0.7])
    a = rng.uniform(lo, hi, size=(40, 2))
    b = rng.uniform(lo, hi, size=(40, 2))
    if seed % 2:  # inside the grid only (the lattice's case)
        a = np.clip(a, lo + 0.7, hi - 0.7)
        b = np.clip(b, lo + 0.7, hi - 0.7)
    a[:5] = np.column_stack([world.x0_m + 0.5 * rng.integers(0, nx, 5),
                             world.y0_m + 0.5 * rng.integers(0, ny, 5)])  # on cell centres
    t = np.arange(1, 7) / 7
    with np.errstate(invalid="ignore"):  # inf times a zero weight: NaN, as in the lookup
        want = np.array([world.distance_m(p + t[:, None] * (q - p)).min() >= thr
                         for p, q in zip(a, b, strict=True)])
        got = MapSamples(world).clear(a, b, t, thr)
    assert np.array_equal(got, want)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 100_000))
def test_undirected_rows_search_as_the_undirected_dijkstra(seed: int) -> None:
    # integer weights on a random graph: many equal-length paths, so predecessors show any
    # difference in the order the search scans the edges
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 60))
    m = int(rng.integers(1, 4 * n))
    rows, cols = rng.integers(0, n, m), rng.integers(0, n, m)
    keep = rows != cols
    g = sp.coo_matrix((rng.integers(1, 4, m)[keep].astype(float), (rows[keep], cols[keep])),
                      shape=(n, n)).tocsr()
    src = rng.choice(n, size=min(n, 5), replace=False)
    limit = float(rng.choice([np.inf, 3.0]))
    d0, p0 = dijkstra(g, directed=False, indices=src, return_predecessors=True, limit=limit)
    d1, p1 = dijkstra(undirected_rows(g), indices=src, return_predecessors=True, limit=limit)
    assert np.array_equal(d0, d1)
    assert np.array_equal(p0, p1)
