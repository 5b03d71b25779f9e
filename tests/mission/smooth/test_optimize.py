"""B-spline path optimisation: Jacobian, initial guess, repair loop, bundled and random sites."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize._numdiff import approx_derivative

from mission.core.errors import MissionError, PlanningError
from mission.core.geometry import clearance
from mission.core.prisms import prism_clearance
from mission.ordering import order_pois
from mission.ordering.greedy import nearest_neighbour_route
from mission.scenario.model import Scenario
from mission.scenario.sitegen import random_site
from mission.smooth.bspline import BSpline
from mission.smooth.optimize import _RepairState, initial_spline, optimize_path, sample_curve
from mission.smooth.residuals import (
    MIN_PARAM_SPEED,
    PathProblem,
    Weights,
    _smoothness_operator,
    speed_target,
)
from mission.smooth.verify import densify, verify_path
from mission.world.prismfield import distance_field
from mission.world.worldmap import WorldMap

MISSIONS = Path(__file__).resolve().parents[3] / "missions"


def _scenario(obstacles, pois, planner=None, safety=1.0) -> Scenario:
    return Scenario.from_dict({
        "name": "cut", "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
        "bounds": {"x_min_m": 0, "x_max_m": 40, "y_min_m": 0, "y_max_m": 25}, "altitude_m": 5,
        "start": {"x_m": 2, "y_m": 10}, "end": {"x_m": 38, "y_m": 10}, "pois": pois,
        "obstacles": obstacles, "vehicle": {"safety_distance_m": safety},
        "planner": planner or {}}, source="cut.json")


def _assert_really_good(sc: Scenario, result) -> None:
    """Independent of mission.smooth.verify: dense exact clearance, bounds, coverage, endpoints
    (against the prisms and the POIs' spheres when the scenario is 3-D)."""
    s_m, pts = result.sample(0.05)
    assert np.all(np.diff(s_m) <= 0.05 + 1e-9)
    dense = densify(pts, 0.05)
    xy = dense[:, :2]
    if sc.obstacles:
        d = (prism_clearance(sc.obstacles, dense) if dense.shape[1] == 3
             else clearance(sc.obstacles, dense)).distance_m
        assert d.min() >= sc.vehicle.safety_distance_m
    assert np.all(sc.bounds.contains(xy))
    centres = sc.poi_xyz_m if dense.shape[1] == 3 else np.asarray(sc.poi_xy_m)
    for poi, c in zip(sc.pois, centres, strict=True):
        assert np.linalg.norm(dense - c, axis=1).min() <= poi.radius_m, poi.id
    assert np.allclose(xy[0], sc.start_m) and np.allclose(xy[-1], sc.end_m)
    assert result.verification.ok


# --- the residuals -------------------------------------------------------------------------
def test_jacobian_matches_finite_differences_with_every_block_active():
    sc = _scenario([{"id": "C1", "type": "circle", "x_m": 20, "y_m": 10, "radius_m": 2.0}],
                   [{"id": "P1", "x_m": 10, "y_m": 18}, {"id": "P2", "x_m": 30, "y_m": 3}])
    world = WorldMap.build(sc)
    rng = np.random.default_rng(3)
    ctrl = np.column_stack([np.linspace(2, 38, 14), 10 + rng.normal(0, 3, 14)])
    ctrl[3:6, 1] = 28.0  # beyond the top bound: bounds hinge active
    ctrl[8:12] = ctrl[8]  # bunched control points: parameter-speed hinge active
    spline = BSpline(ctrl, 5).with_control_points(ctrl)
    state = _RepairState.fresh(sc, spline)
    problem = PathProblem(sc, world, spline, state.targets(spline), Weights(), 40.0)
    x = problem.pack(ctrl, 11.0)
    blocks = problem.blocks(x)
    for name in ("obstacle", "poi", "bounds", "smooth_j", "boundary", "param_speed"):
        assert np.any(blocks[name] != 0), name
    jac = problem.jacobian(x).toarray()
    num = approx_derivative(problem.residuals, x, method="3-point")
    scale = np.abs(num).max()
    # kinks of the hinges and the bilinear cells: compare where finite differences are smooth
    close = np.isclose(jac, num, atol=1e-5 * scale, rtol=1e-4)
    assert close.mean() > 0.999
    assert np.allclose(jac[:, -1], num[:, -1], atol=1e-5 * scale)


def _max_curvature_and_min_speed(spline: BSpline) -> tuple[float, float]:
    """Max curvature (1/m) and min |q'(u)| / length away from the ends (0.5 m at rest)."""
    u = np.linspace(0, 1, 200_001)
    d1, d2, xy = spline(u, 1), spline(u, 2), spline(u)
    speed = np.hypot(*d1.T)
    kappa = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.maximum(speed, 1e-12) ** 3
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    mid = (s > 0.5) & (s < s[-1] - 0.5)
    return float(kappa[mid].max()), float(speed[mid].min() / s[-1])


def test_out_and_back_leg_has_no_near_cusp():
    # a POI at the end of a dead end: the legs go out and come back the same way. Without the
    # parameter-speed hinge the smoothness terms bunch the control points at the tip (the curve
    # stops and reverses: |q'| -> 0.4 % of L, a kink of curvature 1.6e4 1/m); with it the curve
    # turns round on a radius the timing stage can fly.
    sc = _scenario([], [{"id": "far", "x_m": 30, "y_m": 12, "radius_m": 0.5}])
    sc = dataclasses.replace(sc, end_m=(4.0, 10.0))
    result = optimize_path(sc, WorldMap.build(sc), nearest_neighbour_route(sc))
    _assert_really_good(sc, result)
    kappa_max, speed_min = _max_curvature_and_min_speed(result.spline)
    assert kappa_max < 10.0
    assert speed_min > 0.2


def test_parameter_speed_target_ramps_to_zero_at_the_rest_ends():
    spline = BSpline(np.column_stack([np.linspace(0, 30, 20), np.zeros(20)]), 5)
    tgt = speed_target(spline, np.array([0.0, 0.01, 0.5, 0.99, 1.0]))
    assert tgt[0] == 0.0 and tgt[-1] == 0.0
    assert 0.0 < tgt[1] < MIN_PARAM_SPEED and 0.0 < tgt[3] < MIN_PARAM_SPEED
    assert tgt[2] == MIN_PARAM_SPEED


def test_smoothness_operator_is_the_exact_integral():
    rng = np.random.default_rng(0)
    spline = BSpline(rng.uniform(-5, 5, size=(15, 2)), 5).insert_knot(0.123)
    u = np.linspace(0, 1, 200_001)
    for order in (1, 2, 3):
        op = _smoothness_operator(spline, order)
        exact = float(np.sum((op @ spline.control_points) ** 2))
        vals = np.sum(spline(u, order) ** 2, axis=1)
        numeric = float(np.sum((vals[1:] + vals[:-1]) / 2) * (u[1] - u[0]))
        assert exact == pytest.approx(numeric, rel=1e-6)


# --- the initial guess ---------------------------------------------------------------------
def test_initial_guess_follows_the_legs_around_obstacles():
    sc = _scenario([{"id": "W", "type": "polygon", "vertices_m": [[18, 2], [22, 2], [22, 18],
                                                                  [18, 18]]}],
                   [{"id": "P1", "x_m": 30, "y_m": 10}])
    order = nearest_neighbour_route(sc)
    spline = initial_spline(sc, order.legs)
    legs = np.vstack(order.legs)
    # every control point lies on the obstacle-aware legs (none on the straight line through W)
    dense = densify(legs, 0.01)
    for p in spline.control_points:
        assert np.hypot(*(dense - p).T).min() < 0.02
    assert clearance(sc.obstacles, spline.control_points).distance_m.min() >= 1.0
    spacing = np.hypot(*np.diff(spline.control_points[2:-2], axis=0).T)
    assert spacing.max() <= sc.planner.control_spacing_m + 1e-6
    assert np.allclose(spline.control_points[:2], sc.start_m)
    assert np.allclose(spline.control_points[-2:], sc.end_m)


# --- caught and repaired ---------------------------------------------------------------------
def test_curve_cutting_an_obstacle_between_control_points_is_caught_and_repaired():
    sc = _scenario([{"id": "C1", "type": "circle", "x_m": 20, "y_m": 10, "radius_m": 1.5}],
                   [{"id": "P1", "x_m": 10, "y_m": 12}])
    ctrl = np.array([(2, 10), (2, 10), (8, 10), (14, 10), (17, 13), (23, 7), (26, 10),
                     (32, 10), (38, 10), (38, 10)], dtype=float)
    cutting = BSpline(ctrl, 5)
    # every control point is well clear, on either side of C1 ...
    assert clearance(sc.obstacles, ctrl).distance_m.min() > 2.0
    # ... but the curve between them goes through it: verification catches that
    _, xy, _ = sample_curve(cutting, 0.05)
    before = verify_path(sc, xy)
    assert not before.ok
    assert any("obstacle 'C1'" in f and "inside it" in f for f in before.failures)
    result = optimize_path(sc, WorldMap.build(sc), None, initial=cutting)
    _assert_really_good(sc, result)


def test_repair_loop_fixes_what_the_distance_map_got_wrong():
    # the optimiser is given a map of a smaller tank than the real one (a grid error, made big):
    # its first answer fails the exact check, the repair raises the margin there and re-solves
    true = _scenario([{"id": "C1", "type": "circle", "x_m": 20, "y_m": 10, "radius_m": 1.5}],
                     [{"id": "P1", "x_m": 10, "y_m": 12}])
    lying = _scenario([{"id": "C1", "type": "circle", "x_m": 20, "y_m": 10, "radius_m": 1.1}],
                      [{"id": "P1", "x_m": 10, "y_m": 12}])
    start = BSpline(np.array([(2, 10), (2, 10), (8, 10), (14, 10), (17, 13), (23, 7), (26, 10),
                              (32, 10), (38, 10), (38, 10)], dtype=float), 5)
    result = optimize_path(true, WorldMap.build(lying), None, initial=start)
    assert result.stats.n_repairs >= 1
    assert result.spline.n_control > start.n_control  # control points added locally
    assert any("'C1'" in r for r in result.repairs)
    _assert_really_good(true, result)


def test_coverage_repair_raises_the_poi_weight():
    sc = _scenario([], [{"id": "mast", "x_m": 20, "y_m": 17}], planner={"w_poi": 0.01})
    straight = BSpline(np.column_stack([np.linspace(2, 38, 12), np.full(12, 10.0)]), 5)
    result = optimize_path(sc, WorldMap.build(sc), None, initial=straight)
    assert result.stats.n_repairs >= 1
    assert any("POI 'mast'" in r for r in result.repairs)
    _assert_really_good(sc, result)


def test_walled_in_poi_raises_planning_error_naming_it():
    walls = [  # a closed fence around (20, 12); the POI is 2.5 m inside, but its disc is 1 m
        {"id": "fence-s", "type": "polygon", "vertices_m": [[16, 8], [24, 8], [24, 8.5],
                                                            [16, 8.5]]},
        {"id": "fence-n", "type": "polygon", "vertices_m": [[16, 15.5], [24, 15.5], [24, 16],
                                                            [16, 16]]},
        {"id": "fence-w", "type": "polygon", "vertices_m": [[16, 8], [16.5, 8], [16.5, 16],
                                                            [16, 16]]},
        {"id": "fence-e", "type": "polygon", "vertices_m": [[23.5, 8], [24, 8], [24, 16],
                                                            [23.5, 16]]}]
    sc = _scenario(walls, [{"id": "caged", "x_m": 20, "y_m": 12, "radius_m": 1.0}],
                   planner={"repair_tries": 2})
    legs = [np.array([sc.start_m, (20.0, 12.0)]), np.array([(20.0, 12.0), sc.end_m])]
    with pytest.raises(PlanningError) as err:
        optimize_path(sc, WorldMap.build(sc), SimpleNamespace(legs=legs))
    msg = str(err.value)
    assert isinstance(err.value, MissionError) and isinstance(err.value, RuntimeError)
    assert "cut.json" in msg and "after 2 repair tries" in msg
    assert "'caged'" in msg or "'fence-" in msg
    assert "short by" in msg


# --- bundled scenarios and random sites ------------------------------------------------------
@pytest.mark.parametrize("name", ["small.json", "substation.json"])
def test_bundled_scenarios_are_covered_with_clearance(name):
    sc = Scenario.from_file(MISSIONS / name)
    order = order_pois(sc)
    result = optimize_path(sc, distance_field(sc), order)   # the substation is 3-D
    _assert_really_good(sc, result)
    ver = result.verification
    assert set(ver.order_flown) == set(sc.poi_ids)
    tour = sum(float(np.sum(np.linalg.norm(np.diff(leg, axis=0), axis=1))) for leg in order.legs)
    assert ver.path_length_m < 1.05 * tour  # smoothing does not lengthen the geodesic tour
    assert result.time_scale_s > 0


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(min_value=3, max_value=6), st.integers(min_value=0, max_value=10_000))
def test_every_path_reported_good_really_is(n_pois, seed):
    sc = Scenario.from_dict(random_site(n_pois, seed=seed), source=f"random-{seed}")
    order = order_pois(sc) if seed % 2 else nearest_neighbour_route(sc)
    try:
        result = optimize_path(sc, WorldMap.build(sc), order)
    except PlanningError as e:  # allowed, but it must say why
        assert "short by" in str(e)
        return
    _assert_really_good(sc, result)


def test_sample_is_on_the_curve_with_bounded_spacing():
    rng = np.random.default_rng(5)
    spline = BSpline(rng.uniform(0, 30, size=(20, 2)), 5)
    s_m, xy, u = sample_curve(spline, 0.2)
    assert np.allclose(xy, spline(u))
    assert np.all(np.diff(s_m) <= 0.2 + 1e-9) and np.all(np.diff(s_m) > 0.15)
    assert s_m[-1] == pytest.approx(spline.length_m(200_000), rel=1e-3)  # chords vs arc


def test_single_threaded_blas_restores_the_thread_count():
    from mission.smooth.optimize import _openblas_thread_controls, single_threaded_blas

    controls = _openblas_thread_controls()
    before = [get() for get, _ in controls]
    with single_threaded_blas():
        assert all(get() == 1 for get, _ in controls)
    assert [get() for get, _ in controls] == before


@pytest.mark.parametrize("degree", [3, 4, 7])
def test_other_degrees_plan_too(degree):
    raw = {**_raw(MISSIONS / "small.json"), "planner": {"spline_degree": degree}}
    sc = Scenario.from_dict(raw, source="small.json")
    result = optimize_path(sc, WorldMap.build(sc), nearest_neighbour_route(sc))
    assert result.spline.degree == degree
    _assert_really_good(sc, result)


def test_coverage_margin_out_of_range_is_a_scenario_error():
    raw = {**_raw(MISSIONS / "small.json"), "planner": {"coverage_margin": 1.5}}
    with pytest.raises(ValueError, match=r"small.json: planner.coverage_margin = 1.5: must be <="):
        Scenario.from_dict(raw, source="small.json")  # the parser refuses it (range (0, 0.9])
    from dataclasses import replace

    sc = Scenario.from_dict(_raw(MISSIONS / "small.json"), source="small.json")
    sc = replace(sc, planner=replace(sc.planner, coverage_margin=1.5))  # built in code
    with pytest.raises(ValueError, match=r"small.json: planner.coverage_margin = 1.5"):
        optimize_path(sc, WorldMap.build(sc), nearest_neighbour_route(sc))


def test_a_route_too_long_for_the_control_spacing_is_refused_with_the_estimate():
    from dataclasses import replace

    from mission.core.errors import ScenarioError

    sc = Scenario.from_dict(_raw(MISSIONS / "small.json"), source="small.json")
    sc = replace(sc, planner=replace(sc.planner, control_spacing_m=1e-3))  # below the range
    legs = nearest_neighbour_route(sc).legs
    with pytest.raises(ScenarioError, match=r"small.json: planner.control_spacing_m = 0.001: "
                                            r"the 0.0\d+ km route would need [\d,]+ control "
                                            r"points \(limit 20,000\)"):
        optimize_path(sc, WorldMap.build(sc), type("O", (), {"legs": legs})())


def _raw(path: Path) -> dict:
    import json

    return json.loads(path.read_text())


def test_the_smooth_path_is_a_path_like_its_spline():
    # issue 14's Path protocol: BSpline, ArcLengthPath and SmoothPath are evaluated alike
    from mission.smooth.path import ArcLengthPath

    sc = Scenario.from_file(MISSIONS / "small.json")
    result = optimize_path(sc, WorldMap.build(sc), order_pois(sc))
    u = np.linspace(0.0, 1.0, 7)
    for order in range(4):
        assert np.array_equal(result(u, order), result.spline(u, order))
    arc = ArcLengthPath.from_curve(result, 0.0, 1.0)
    assert arc.length_m == pytest.approx(result.length_m, rel=2e-3)
    assert np.allclose(arc(np.array([0.0, arc.length_m]))[:, :2], [sc.start_m, sc.end_m])


def test_sample_at_the_verified_spacing_is_the_verified_samples_as_copies():
    from mission.smooth.optimize import VERIFY_SPACING_M

    sc = Scenario.from_file(MISSIONS / "small.json")
    result = optimize_path(sc, WorldMap.build(sc), order_pois(sc))
    s_m, xy = result.sample(VERIFY_SPACING_M)
    s_new, xy_new, _ = sample_curve(result.spline, VERIFY_SPACING_M)
    assert np.array_equal(s_m, s_new) and np.array_equal(xy, xy_new)
    assert verify_path(sc, xy) == result.verification  # the samples it verified
    xy[:] = 0.0  # a caller's edit does not reach the next caller
    assert np.array_equal(result.sample(VERIFY_SPACING_M)[1], xy_new)
    s_coarse, _ = result.sample(0.5)
    assert len(s_coarse) < len(s_m)
