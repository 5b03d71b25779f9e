"""Timing: jerk-limited 1-DoF profiles along the path, checked on the written CSV."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import ruckig
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from timing_cases import figure_eight, scenario

from mission.core.errors import MissionError, PlanningError, ScenarioError
from mission.ordering.greedy import nearest_neighbour_route
from mission.scenario.model import Scenario
from mission.smooth.bspline import BSpline
from mission.smooth.path import ArcLengthPath
from mission.timing.config import TimingConfig
from mission.timing.jerk_limited import time_flight, time_path
from mission.timing.limits import lower_bound_s
from mission.timing.profile1d import max_reachable_m_s, min_distance_m, ruckig_segment
from mission.timing.timecheck import check_trajectory_csv
from mission.timing.trajectory import Trajectory

MISSIONS = Path(__file__).resolve().parents[3] / "missions"


def reference(flight) -> np.ndarray:
    return np.vstack([leg.path.sample(0.005)[1] for leg in flight.legs])


def check_csv(tmp_path: Path, sc: Scenario, flight, rate_hz: float = 50.0):
    out = tmp_path / "trajectory.csv"
    flight.trajectory.to_csv(out, rate_hz)
    chk = check_trajectory_csv(out, sc, reference(flight))
    assert chk.ok, chk.failures
    return chk, Trajectory.from_csv(out)


def test_straight_line_matches_the_analytic_profile(tmp_path):
    # the chain (TimingConfig(method="chain")): one ruckig segment, a budget that does not bind
    sc = scenario(max_tilt_deg=45.0)
    path = ArcLengthPath.from_polyline([[0, 0, 8], [100, 0, 8]])
    flight = time_flight(sc, path, config=TimingConfig(method="chain"))
    chk, back = check_csv(tmp_path, sc, flight)
    leg = flight.legs[1]
    # rest to rest, 100 m at 4.95 m/s, a 2.97 * 0.9, j 9.9 * 0.6 (cruise reached)
    v, a, j = 4.95, 0.9 * 2.97, 0.6 * 9.9
    expected = 100 / v + v / a + a / j
    assert leg.profile.duration_s == pytest.approx(expected, rel=1e-6)
    assert leg.lower_bound_s == pytest.approx(100 / 5 + 5 / 3, rel=1e-3)
    assert chk.max_speed_m_s <= 5.0 * 1.01
    # the file: takeoff from the ground, vertical, at the start; landing at the end
    np.testing.assert_allclose(back.pos_enu_m[0], [0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(back.pos_enu_m[-1], [100, 0, 0], atol=1e-6)
    up = back.t_s <= flight.trajectory.phase_end_s[0]
    np.testing.assert_allclose(back.pos_enu_m[up, :2], 0.0, atol=1e-6)
    assert np.max(back.vel_enu_m_s[:, 2]) <= sc.vehicle.max_climb_rate_m_s * 1.01
    assert -np.min(back.vel_enu_m_s[:, 2]) <= sc.vehicle.max_descent_rate_m_s * 1.01


@pytest.mark.parametrize("yaw", ["travel", "poi"])
def test_figure_eight_within_norm_limits_on_the_csv(tmp_path, yaw):
    sc = scenario(max_speed_m_s=6.0, max_accel_m_s2=2.5, max_jerk_m_s3=6.0)
    flight = time_flight(sc, figure_eight(30.0), yaw=yaw)
    chk, back = check_csv(tmp_path, sc, flight)
    # finite differences on the file, recomputed here: norms within 1 %
    dt = np.diff(back.t_s)[:, None]
    assert np.max(np.linalg.norm(np.diff(back.acc_enu_m_s2, axis=0) / dt, axis=1)) <= 6.0 * 1.01
    assert np.max(np.linalg.norm(np.diff(back.vel_enu_m_s, axis=0) / dt, axis=1)) <= 2.5 * 1.01
    assert np.max(np.linalg.norm(np.diff(back.pos_enu_m, axis=0) / dt, axis=1)) <= 6.0 * 1.01
    assert chk.max_deviation_m <= 0.01
    s = flight.summary
    assert s.lower_bound_s < s.duration_s
    assert s.ratio == pytest.approx(s.duration_s / s.lower_bound_s)
    assert s.max_jerk_m_s3 <= 6.0 and s.max_accel_m_s2 <= 2.5


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 10_000))
def test_random_splines_respect_limits(seed):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-60, 60, size=(5, 2))
    ctrl = np.vstack([a + (b - a) * np.linspace(0, 1, max(2, int(np.linalg.norm(b - a) / 2)),
                                                endpoint=False)[:, None]
                      for a, b in zip(pts[:-1], pts[1:], strict=True)] + [pts[-1:]])
    spline = BSpline(ctrl, 5)
    # Only curves the pipeline can produce: its optimiser keeps the parameter speed |q'(u)| at
    # >= 0.25 L (the hinge of docs/optimisation.md, "Near-cusps"; measured >= 0.24). A control
    # polygon that turns back on itself (seed 4225: 179.6 deg) gives 0.0045 L and a true cusp,
    # |q'''| up to 2e9 1/m^2, which the chain cannot time (it fails after 25 norm repairs,
    # docs/timing.md, limits); TOPP, the default, stops there
    # (test_timing_topp.py::test_near_cusp_spline_that_broke_the_repair_loop_plans).
    u = np.linspace(0.02, 0.98, 20001)
    assume(np.min(np.linalg.norm(spline(u, 1), axis=1)) >= 0.01 * spline.length_m())
    sc = scenario()
    flight = time_flight(sc, spline)
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        check_csv(Path(d), sc, flight)


def test_exact_travel_yaw_caps_the_speed_in_turns(tmp_path):
    sc = scenario(max_yaw_rate_deg_s=30.0)
    flight = time_flight(sc, figure_eight(12.0), config=TimingConfig(travel_yaw_exact=True))
    chk, back = check_csv(tmp_path, sc, flight)
    path_rows = (back.t_s > flight.trajectory.phase_end_s[0] + 0.5) & (
        back.t_s < flight.trajectory.phase_end_s[1] - 0.5)
    v = back.vel_enu_m_s[path_rows]
    moving = np.linalg.norm(v[:, :2], axis=1) > 0.2
    heading = np.arctan2(v[moving, 1], v[moving, 0])
    err = np.angle(np.exp(1j * (back.yaw_unwrapped_rad[path_rows][moving] - heading)))
    assert np.max(np.abs(err)) < 1e-3  # the nose points exactly along the velocity
    assert chk.max_yaw_rate_rad_s <= np.radians(30.0) * 1.01


def test_polyline_corner_is_a_stop(tmp_path):
    sc = scenario()
    path = ArcLengthPath.from_polyline([[0, 0, 8], [20, 0, 8], [20, 15, 8]])
    flight = time_flight(sc, path)
    check_csv(tmp_path, sc, flight)
    leg = flight.legs[1]
    t = np.linspace(0, leg.profile.duration_s, 20001)
    s, v, _, _ = leg.profile.evaluate(t)
    assert np.min(v[np.abs(s - 20.0) < 1e-3]) < 1e-6


def test_lower_bound_trapezoid_and_triangle():
    path = ArcLengthPath.from_polyline([[0, 0, 0], [50, 0, 0]])
    assert lower_bound_s(path, 5.0, 2.0) == pytest.approx(50 / 5 + 5 / 2, rel=1e-3)
    path = ArcLengthPath.from_polyline([[0, 0, 0], [2, 0, 0]])  # triangle, no cruise
    assert lower_bound_s(path, 5.0, 2.0) == pytest.approx(2 * np.sqrt(2 * 1 / 2), rel=1e-3)


def test_lower_bound_limits_the_acceleration_norm_on_curves():
    """On a circle the friction-circle bound lies between the per-component relaxation and a
    feasible profile (tangential a/sqrt(2) up to lateral a/sqrt(2), cruise, brake)."""
    r, a = 2.0, 2.0
    circle = ArcLengthPath.from_curve(
        lambda u, k: r * np.column_stack([
            (2 * np.pi) ** k * [np.cos, lambda x: -np.sin(x), lambda x: -np.cos(x),
                                np.sin][k](2 * np.pi * np.asarray(u)),
            (2 * np.pi) ** k * [np.sin, np.cos, lambda x: -np.sin(x),
                                lambda x: -np.cos(x)][k](2 * np.pi * np.asarray(u))]),
        0.0, 1.0, z_m=5.0)
    relaxed = lower_bound_s(circle, 10.0, a, norm=False)
    bound = lower_bound_s(circle, 10.0, a)
    assert relaxed == pytest.approx(2 * np.pi * r / np.sqrt(a * r) + np.sqrt(a * r) / a,
                                    rel=2e-3)
    v1 = np.sqrt(a * r / np.sqrt(2))
    feasible = 2 * np.pi * r / v1 + v1 / (a / np.sqrt(2))
    assert relaxed * 1.002 < bound < feasible
    line = ArcLengthPath.from_polyline([[0, 0, 0], [50, 0, 0]])
    assert lower_bound_s(line, 5.0, 2.0) == pytest.approx(lower_bound_s(line, 5.0, 2.0,
                                                                         norm=False))


def test_never_sets_intermediate_positions(monkeypatch):
    """The community ruckig computes intermediate waypoints on a remote server: never use them."""
    real = ruckig.InputParameter
    calls = []

    class Guarded:
        def __init__(self, dofs):
            object.__setattr__(self, "_inp", real(dofs))

        def __setattr__(self, name, value):
            if name.startswith("intermediate") or name.startswith("per_section"):
                raise AssertionError(f"planner set InputParameter.{name}")
            calls.append(name)
            setattr(self._inp, name, value)

        def __getattr__(self, name):
            return getattr(self._inp, name)

    class GuardedRuckig(ruckig.Ruckig):
        def calculate(self, inp, traj):
            assert not list(inp._inp.intermediate_positions)
            return super().calculate(inp._inp, traj)

    monkeypatch.setattr(ruckig, "InputParameter", Guarded)
    monkeypatch.setattr(ruckig, "Ruckig", GuardedRuckig)
    flight = time_flight(scenario(), figure_eight(20.0))
    assert flight.trajectory.duration_s > 0
    assert "max_jerk" in calls  # the planner really went through the guarded class


def test_jerk_limited_distances():
    assert min_distance_m(1.0, 1.0, 3.0, 10.0) == 0.0
    # dv = 4 >= a^2/j = 0.9: T = 4/3 + 0.3, distance = mean speed * T
    assert min_distance_m(1.0, 5.0, 3.0, 10.0) == pytest.approx(3.0 * (4 / 3 + 0.3))
    v = max_reachable_m_s(1.0, 3.0 * (4 / 3 + 0.3), 3.0, 10.0, 9.0)
    assert v == pytest.approx(5.0, abs=1e-9)
    prof = ruckig_segment(0.0, 1.0, 3.0 * (4 / 3 + 0.3), 5.0, max_velocity=5.0,
                          max_acceleration=3.0, max_jerk=10.0)
    assert prof.duration_s == pytest.approx(4 / 3 + 0.3, rel=1e-6)
    s, sd, sdd, _ = prof.evaluate(np.array([prof.duration_s]))
    assert sd[0] == pytest.approx(5.0) and sdd[0] == pytest.approx(0.0, abs=1e-9)


def test_impossible_segment_is_a_planning_error():
    with pytest.raises(PlanningError, match="ruckig"):
        ruckig_segment(0.0, 5.0, 0.01, 0.0, max_velocity=5.0, max_acceleration=3.0,
                       max_jerk=10.0)


def test_bad_yaw_mode():
    with pytest.raises(ScenarioError, match="yaw = 'sideways'"):
        time_path(scenario(), figure_eight(10.0), yaw="sideways")


def test_summary_to_dict_is_json(tmp_path):
    sc = scenario()
    flight = time_flight(sc, figure_eight(15.0))
    d = flight.summary.to_dict(sc.vehicle)
    json.dumps(d, allow_nan=False)
    assert d["limits"]["max_jerk_m_s3"] == sc.vehicle.max_jerk_m_s3
    assert d["ratio_to_lower_bound"] >= 1.0
    assert d["achieved"]["max_speed_m_s"] <= sc.vehicle.max_speed_m_s


@pytest.mark.parametrize("name", ["small", "substation"])
def test_bundled_scenarios_pass_the_csv_checks(tmp_path, name):
    from mission.smooth.optimize import optimize_path
    from mission.world.prismfield import distance_field

    sc = Scenario.from_file(MISSIONS / f"{name}.json")
    smooth = optimize_path(sc, distance_field(sc), nearest_neighbour_route(sc))
    for yaw in ("travel", "poi"):
        flight = time_flight(sc, smooth, yaw=yaw)
        chk, back = check_csv(tmp_path, sc, flight)
        assert chk.min_clearance_m >= sc.vehicle.safety_distance_m
        assert back.pos_enu_m[0, 2] == pytest.approx(0.0, abs=1e-6)
        np.testing.assert_allclose(back.pos_enu_m[0, :2], sc.start_m, atol=1e-3)
        np.testing.assert_allclose(back.pos_enu_m[-1, :2], sc.end_m, atol=1e-3)
        assert flight.summary.ratio < 1.25  # measured 1.11-1.13 (docs/timing.md)


def test_errors_are_mission_errors():
    assert issubclass(PlanningError, MissionError)
    with pytest.raises(MissionError):
        time_flight(scenario(), np.zeros((3, 2)))


def test_ruckig_rejection_is_one_short_line_not_its_input_dump():
    """altitude_m = 1e308 once printed ruckig's 14-line dump of its inputs (issue 12)."""
    from mission.core.errors import PlanningError
    from mission.timing.profile1d import ruckig_segment

    with pytest.raises(PlanningError) as e:
        ruckig_segment(0.0, 0.0, 1e308, 0.0, max_velocity=5.0, max_acceleration=3.0,
                       max_jerk=10.0)
    msg = str(e.value)
    assert "\n" not in msg and len(msg) < 200 and "1e+308" in msg
