"""order_pois on scenarios: fixed ends, closed tours, legs, cost (eq. 2), metrics, errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mission.core.errors import ScenarioError
from mission.ordering import MemeticConfig, order_pois, resolve_metric
from mission.scenario.model import Scenario

FAST = MemeticConfig(population=2, generations=1, init_kicks_per_node=1,
                     child_kicks_per_node=1, best_kicks_per_node=1)


def _site(n: int, seed: int, closed: bool, obstacles: bool = False) -> Scenario:
    rng = np.random.default_rng(seed)
    pois = [{"id": f"T{i}", "x_m": float(x), "y_m": float(y)}
            for i, (x, y) in enumerate(rng.uniform(5, 295, (n, 2)))]
    d = {"name": "t", "origin": {"lat_deg": 22.5, "lon_deg": 114.0, "alt_amsl_m": 0.0},
         "bounds": {"x_min_m": 0, "x_max_m": 300, "y_min_m": 0, "y_max_m": 300},
         "altitude_m": 5.0, "start": {"x_m": 1, "y_m": 1}, "coverage_radius_m": 2.0,
         "pois": pois, "obstacles": [],
         "planner": {"seed": seed, "ga_population": 8, "ga_generations": 5}}
    if not closed:
        d["end"] = {"x_m": 299, "y_m": 299}
    return Scenario.from_dict(d, source="t.json")


@settings(suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 30), seed=st.integers(0, 500), closed=st.booleans(),
       solver=st.sampled_from(["memetic", "paper-ga"]))
def test_order_is_a_permutation_with_fixed_ends(n: int, seed: int, closed: bool,
                                                solver: str) -> None:
    sc = _site(n, seed, closed)
    r = order_pois(sc, solver=solver, memetic=FAST)
    assert sorted(r.poi_index_order.tolist()) == list(range(n))
    assert list(r.order_ids) == [sc.pois[i].id for i in r.poi_index_order]
    assert r.node_path[0] == 0
    assert r.node_path[-1] == (0 if closed else n + 1)
    assert len(r.legs) == n + 1
    assert np.allclose(r.legs[0][0], sc.start_m)
    assert np.allclose(r.legs[-1][-1], sc.start_m if closed else sc.end_m)
    for leg, i in zip(r.legs[:-1], r.poi_index_order, strict=False):
        assert np.allclose(leg[-1], sc.pois[i].xy_m)
    seg = sum(float(np.hypot(*np.diff(leg, axis=0).T).sum()) for leg in r.legs)
    assert r.tour_length_m == pytest.approx(seg)
    assert r.metric == "euclidean" and r.solver == solver


def test_cost_is_eq2_and_memetic_beats_the_paper_ga() -> None:
    sc = _site(60, 1, closed=False)
    sc = dataclasses.replace(sc, planner=dataclasses.replace(sc.planner, energy_factor=2.0,
                                                             time_factor=0.5))
    m = order_pois(sc)
    g = order_pois(sc, solver="paper-ga")
    assert m.cost == pytest.approx(m.tour_length_m * 2.5)
    assert m.tour_length_m < g.tour_length_m


def test_deterministic_per_seed() -> None:
    sc = _site(50, 3, closed=True)
    a, b = order_pois(sc), order_pois(sc)
    assert a.order_ids == b.order_ids and a.tour_length_m == b.tour_length_m


def test_auto_metric_is_geodesic_only_with_obstacles(missions_dir) -> None:
    sub = Scenario.from_file(missions_dir / "substation.json")
    assert resolve_metric(sub) == "geodesic"
    assert resolve_metric(_site(3, 0, True)) == "euclidean"
    assert resolve_metric(sub, "euclidean") == "euclidean"


def test_geodesic_legs_avoid_the_obstacles(missions_dir) -> None:
    from mission.core.geometry import signed_distance

    sc = Scenario.from_file(missions_dir / "substation.json")
    r = order_pois(sc, metric="geodesic", memetic=FAST)
    assert r.metric == "geodesic"
    assert sorted(r.poi_index_order.tolist()) == list(range(len(sc.pois)))
    straight = order_pois(sc, metric="euclidean", memetic=FAST)
    assert r.tour_length_m >= straight.tour_length_m - 1e-6
    pts = np.vstack([leg for leg in r.legs])
    assert signed_distance(list(sc.obstacles), pts).min() > 0


def test_bad_solver_and_metric_name_the_field() -> None:
    sc = _site(3, 0, True)
    with pytest.raises(ScenarioError, match="planner.solver = 'tabu'"):
        order_pois(sc, solver="tabu")
    with pytest.raises(ScenarioError, match="planner.metric = 'manhattan'"):
        order_pois(sc, metric="manhattan")


def test_large_obstacle_free_site_orders_without_a_grid(monkeypatch) -> None:
    """A 3000 m site with TSPLIB-like spacing and no obstacles never builds a world map."""
    import mission.world.worldmap as wm

    def boom(*_a, **_k):
        raise AssertionError("a grid was built")

    monkeypatch.setattr(wm.WorldMap, "build", boom)
    rng = np.random.default_rng(0)
    pois = [{"id": f"P{i}", "x_m": float(x), "y_m": float(y)}
            for i, (x, y) in enumerate(rng.uniform(10, 2990, (300, 2)))]
    sc = Scenario.from_dict({
        "name": "big", "origin": {"lat_deg": 22.5, "lon_deg": 114.0, "alt_amsl_m": 0.0},
        "bounds": {"x_min_m": 0, "x_max_m": 3000, "y_min_m": 0, "y_max_m": 3000},
        "altitude_m": 5.0, "start": {"x_m": 1, "y_m": 1}, "coverage_radius_m": 2.0,
        "pois": pois, "obstacles": [], "planner": {"grid_step_m": 0.25}}, source="big.json")
    r = order_pois(sc)
    assert r.metric == "euclidean" and len(r.order_ids) == 300


@pytest.mark.parametrize("closed", [False, True])
def test_route_node_count_is_the_route_points(closed: bool) -> None:
    """``Scenario.n_route_nodes`` (what the command sizes the kernel host by, before any
    import of the ordering) is the number of nodes the ordering solves, open or closed."""
    from mission.ordering.order import route_points_m

    sc = _site(29, 4, closed)
    assert sc.n_route_nodes == len(route_points_m(sc)) == (30 if closed else 31)
