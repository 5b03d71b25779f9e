"""Timing v2 (``TimingConfig(method="topp")``): reachability pass + one jerk LP, on the CSV."""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from timing_cases import figure_eight, scenario

from mission.smooth.bspline import BSpline
from mission.smooth.path import ArcLengthPath
from mission.timing.config import TimingConfig
from mission.timing.jerk_limited import time_flight
from mission.timing.pathgeometry import row_max, row_min
from mission.timing.profile1d import Profile1D
from mission.timing.timecheck import check_trajectory_csv
from mission.timing.timelaw import ChainProfile
from mission.timing.trajectory import Trajectory

TOPP = TimingConfig(method="topp")
CHAIN = TimingConfig(method="chain")
G = 9.80665


def checked(sc, flight):
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "trajectory.csv"
        flight.trajectory.to_csv(out, 50.0)
        ref = np.vstack([leg.path.sample(0.005)[1] for leg in flight.legs])
        chk = check_trajectory_csv(out, sc, ref)
        back = Trajectory.from_csv(out)
    assert chk.ok, chk.failures
    return chk, back


def random_spline(seed: int) -> BSpline:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-60, 60, size=(5, 2))
    ctrl = np.vstack([a + (b - a) * np.linspace(0, 1, max(2, int(np.linalg.norm(b - a) / 2)),
                                                endpoint=False)[:, None]
                      for a, b in zip(pts[:-1], pts[1:], strict=True)] + [pts[-1:]])
    return BSpline(ctrl, 5)


def jerk_peaks_per_s(traj: Trajectory) -> float:
    j = np.linalg.norm(np.diff(traj.acc_enu_m_s2, axis=0), axis=1) / np.diff(traj.t_s)
    peak = (j[1:-1] > j[:-2]) & (j[1:-1] >= j[2:]) & (j[1:-1] > 1.0)
    return float(np.sum(peak) / traj.duration_s)


def test_topp_is_the_default_and_the_chain_selectable():
    assert TimingConfig().method == "topp"
    sc = scenario()
    path = ArcLengthPath.from_polyline([[0, 0, 8], [30, 0, 8]])
    assert isinstance(time_flight(sc, path, config=CHAIN).legs[1].profile, Profile1D)
    assert isinstance(time_flight(sc, path).legs[1].profile, ChainProfile)
    with pytest.raises(ValueError, match="method = 'fast'"):
        time_flight(sc, path, config=TimingConfig(method="fast"))


def test_straight_line_is_near_the_jerk_limited_optimum():
    sc = scenario(max_tilt_deg=45.0)   # a budget that does not bind: the a/j limits alone
    path = ArcLengthPath.from_polyline([[0, 0, 8], [100, 0, 8]])
    flight = time_flight(sc, path, config=TOPP)
    checked(sc, flight)
    # the exact rest-to-rest optimum at the LP's own shares (0.995 a, 0.97 j of the margined),
    # plus the 6 sigma the jerk smoothing adds to a rest-to-rest piece (at most
    # topp_smoothing_share of it)
    v, a, j = 4.95, 0.995 * 2.97, 0.97 * 9.9
    optimum = 100 / v + v / a + a / j
    got = flight.legs[1].profile.duration_s
    assert optimum <= got <= 1.01 * optimum * (1 + TOPP.topp_smoothing_share)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_splines_within_limits_and_smoother_than_the_chain(seed):
    sc = scenario()
    spline = random_spline(seed)
    new = time_flight(sc, spline, config=TOPP)
    old = time_flight(sc, spline, config=CHAIN)
    _, back_new = checked(sc, new)
    _, back_old = checked(sc, old)
    assert new.summary.ratio <= 1.07
    assert jerk_peaks_per_s(back_new) < jerk_peaks_per_s(back_old)


def test_figure_eight_keeps_the_tilt_budget():
    path = ArcLengthPath.from_curve(figure_eight(25.0), 0.0, 1.0, z_m=8.0)
    sc = scenario(max_tilt_deg=14.0, drag_per_mass_1_s=0.3)
    flight = time_flight(sc, path, config=replace(TOPP, tracking=None))
    checked(sc, flight)
    tr = flight.trajectory
    f_h = tr.acc_enu_m_s2[:, :2] + 0.3 * tr.vel_enu_m_s[:, :2]
    tilt = np.degrees(np.arctan2(np.linalg.norm(f_h, axis=1), G + tr.acc_enu_m_s2[:, 2]))
    assert tilt.max() <= 14.0 + 1e-3
    free = time_flight(scenario(max_tilt_deg=45.0), path, config=TOPP)
    assert flight.trajectory.duration_s > free.trajectory.duration_s


def test_near_cusp_spline_that_broke_the_repair_loop_plans():
    # seed 4225: the chain's norm repair gave up after 25 rounds (curvature 4e4 1/m over
    # 0.1 mm at s = 67.04 m); timing v2 finds the spike, stops there, and holds every limit
    sc = scenario()
    flight = time_flight(sc, random_spline(4225), config=TOPP)
    checked(sc, flight)
    assert len(flight.legs[1].profile.parts) >= 2   # the hairpin is a stop


def climb_and_dive(length_m: float, rise_m: float):
    """An S in plan (8 m wide over ``length_m``) whose height, about 12 m, rises by ``rise_m``
    and falls ``rise_m`` below: ``f(u, order)`` (3 columns) for ``ArcLengthPath.from_curve``."""
    def f(u, k):
        u = np.asarray(u, dtype=float)
        w = 2 * np.pi
        wave = [np.sin, np.cos, lambda x: -np.sin(x), lambda x: -np.cos(x)][k](w * u) * w**k
        x = [length_m * u, np.full(len(u), length_m), np.zeros(len(u)), np.zeros(len(u))][k]
        return np.column_stack([x, 8.0 * wave, (12.0 if k == 0 else 0.0) + rise_m * wave])
    return f


def test_climbing_and_descending_path_keeps_the_vertical_rates_and_the_tilt():
    # issue 16: the path's height changes; v dz/ds within the climb and descent rates (both
    # bind: the slope reaches 0.6, at 5 m/s that is 3 m/s), the norms and the tilt as on a level
    # path (the tilt of the thrust a - g + k v, vertical component included)
    sc = scenario(max_tilt_deg=20.0)
    path = ArcLengthPath.from_curve(climb_and_dive(60.0, 6.0), 0.0, 1.0)
    assert np.ptp(path(np.linspace(0, path.length_m, 50))[:, 2]) > 10.0
    cfg = replace(TOPP, tracking=None)
    flight = time_flight(sc, path, config=cfg)
    chk, _ = checked(sc, flight)   # includes the climb and descent rates on the CSV
    lim = sc.vehicle
    assert chk.max_climb_m_s <= lim.max_climb_rate_m_s
    assert chk.max_descent_m_s <= lim.max_descent_rate_m_s
    tr = flight.trajectory
    start, end = flight.trajectory.phase_end_s[0], flight.trajectory.phase_end_s[1]
    on = (tr.t_s > start) & (tr.t_s < end)
    vz = tr.vel_enu_m_s[on, 2]
    assert vz.max() >= 0.9 * lim.max_climb_rate_m_s       # the climb rate binds
    assert -vz.min() >= 0.9 * lim.max_descent_rate_m_s    # and the descent rate
    f = tr.acc_enu_m_s2 + lim.drag_per_mass_1_s * np.column_stack(
        [tr.vel_enu_m_s[:, :2], np.zeros(len(tr.t_s))])
    tilt = np.degrees(np.arctan2(np.linalg.norm(f[:, :2], axis=1), G + f[:, 2]))
    assert tilt[on].max() <= 20.0 + 1e-3


def test_a_level_path_in_three_columns_times_as_the_planar_one():
    # a 3-column curve at constant height is the level case: the same profile, to the bit
    sc = scenario()
    f2 = figure_eight(25.0)

    def f3(u, k):
        xy = f2(u, k)
        return np.column_stack([xy, np.full(len(xy), 8.0 if k == 0 else 0.0)])

    flat = time_flight(sc, ArcLengthPath.from_curve(f2, 0.0, 1.0, z_m=8.0))
    lifted = time_flight(sc, ArcLengthPath.from_curve(f3, 0.0, 1.0))
    assert lifted.trajectory.duration_s == flat.trajectory.duration_s
    assert lifted.summary.lower_bound_s == flat.summary.lower_bound_s


def test_small_site_planned_for_px4_stays_within_its_limits():
    # the PX4 allowances (tilt 20 - 3 deg, safety + 0.5 m) on small.json: the stop cells broke
    # the tilt budget (the first cell averaged the full acceleration from a = 0, and the LP's
    # central differences let the acceleration zigzag between nodes); a plan over its limits
    # is now refused, so planning at all shows the exact norms held every 5 ms
    from mission.fly.session import planned_scenario
    from mission.pipeline.run import plan
    from mission.scenario.model import Scenario

    root = Path(__file__).resolve().parents[3]
    sc = planned_scenario(Scenario.from_file(root / "missions" / "small.json"), sim=False)
    assert sc.vehicle.max_tilt_deg == 17.0
    result = plan(sc)
    path = ArcLengthPath.from_curve(result.smooth.spline, 0.0, 1.0, z_m=sc.altitude_m)
    ends = path(np.array([0.0, path.length_m]))
    ref = np.vstack([ends[:1] * [1, 1, 0], path.sample(0.005)[1], ends[1:] * [1, 1, 0]])
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "trajectory.csv"
        result.trajectory.to_csv(out, 50.0)
        chk = check_trajectory_csv(out, sc, ref)
    assert chk.ok, chk.failures


def test_a_profile_over_the_limits_is_refused(monkeypatch):
    # the jerk LP skipped (its reachability input, which ignores jerk, used as the profile):
    # the exact norms along the result break |j|, and the timing refuses with a PlanningError
    # naming the excess instead of writing it
    import mission.timing.topp as topp
    from mission.core.errors import PlanningError

    monkeypatch.setattr(topp, "jerk_limited_b", lambda b_ref, *a, **k: b_ref)
    sc = scenario()
    with pytest.raises(PlanningError, match=r"exceeds the vehicle limits .*\|j\| .* x its limit"):
        time_flight(sc, random_spline(1), config=TOPP)


@pytest.mark.parametrize(("seed", "spike_s_m"), [(200, 93.31), (23, 198.86)])
def test_near_cusp_too_sharp_for_its_jerk_is_a_stop(seed, spike_s_m):
    # seed 200: kappa 558 1/m (not sharp by kappa (5 cm/s)^2 > a) but |q'''| 4e5 1/m^2, 1.8 cm
    # past the nearest grid node: the profile crept through it at 3 cm/s with 1.06 x the jerk
    # limit; seed 23: kappa 977 1/m over less than a cell, 0.01 1/m on the nodes either side,
    # not seen by the stop search at all (flown at 10 cm/s, 150 x the jerk limit). Both were
    # logged before the refusal and refused after it; now each is a stop (the curvature jerk at
    # the stop speed; the cells searched at 6 samples), and the plan holds every limit
    sc = scenario()
    flight = time_flight(sc, random_spline(seed), config=TOPP)
    checked(sc, flight)
    ends = np.cumsum([p.duration_s for p in flight.legs[1].profile.parts])
    s_end = flight.legs[1].profile.evaluate(ends[:-1] - 1e-9)[0]
    assert np.any(np.abs(s_end - spike_s_m) < 0.01)   # a piece ends at the spike


@pytest.mark.parametrize("tilt_deg", [20.0, 45.0])
def test_rows_the_box_implies_leave_the_lp_optimum_unchanged(monkeypatch, tilt_deg):
    # the LP leaves out an acceleration or tilt row that the other of its sign implies for
    # every b in [0, b_ref]: the same feasible set, so the same optimum as with every row (at
    # 20 deg the tilt rows imply the acceleration ones, at 45 deg the other way round)
    import mission.timing.topp as topp

    sc = scenario(max_tilt_deg=tilt_deg)
    path = random_spline(4)
    pruned = time_flight(sc, path, config=TOPP)
    dropped = []
    real = topp._implied

    def spy(*args):
        out = real(*args)
        dropped.append(int(out.sum()))
        return out
    monkeypatch.setattr(topp, "_implied", spy)
    time_flight(sc, path, config=TOPP)
    assert sum(dropped) > 0   # rows were left out
    monkeypatch.setattr(topp, "_implied", lambda c1, *a: np.zeros(len(c1), dtype=bool))
    every = time_flight(sc, path, config=TOPP)
    assert pruned.summary.duration_s == pytest.approx(every.summary.duration_s, rel=1e-9)
    t = np.linspace(0.0, pruned.trajectory.duration_s, 2000)
    np.testing.assert_allclose(pruned.trajectory.sample_many(t).vel_enu_m_s,
                               every.trajectory.sample_many(t).vel_enu_m_s, atol=1e-7)


@settings(max_examples=200, deadline=None)
@given(c1=st.floats(-5, 5), h1=st.floats(-5, 5), c2=st.floats(-5, 5), h2=st.floats(-5, 5),
       top=st.floats(0, 30))
def test_an_implied_row_holds_wherever_the_other_does(c1, h1, c2, h2, top):
    import mission.timing.topp as topp

    one = np.array
    if not topp._implied(one([c1]), one([h1]), one([c2]), one([h2]), one([top]))[0]:
        return
    b = np.linspace(0.0, top, 101)
    # every y the second row allows (y <= h2 - c2 b) the first allows too
    assert np.all(h2 - c2 * b <= h1 - c1 * b + 1e-9)


def plain_reachable_b(cap2, ds, kappa, tilt_a, lim):
    """TOPP's reachability pass one grid point at a time (the recurrence ``reachable_b`` is)."""
    import math

    b = cap2.tolist()
    a2, k = (lim.accel_share * lim.a_max) ** 2, lim.drag
    t2 = ((lim.accel_share * tilt_a) ** 2).tolist()
    for i in range(len(b) - 1):
        lat = kappa[i] * b[i]
        room = min(math.sqrt(max(a2 - lat * lat, 0.0)),
                   math.sqrt(max(t2[i] - lat * lat, 0.0)) - k * math.sqrt(b[i]))
        b[i + 1] = min(b[i + 1], b[i] + 2.0 * ds * max(room, 0.0))
    for i in range(len(b) - 1, 0, -1):
        lat = kappa[i] * b[i]
        room = min(math.sqrt(max(a2 - lat * lat, 0.0)),
                   math.sqrt(max(t2[i] - lat * lat, 0.0)) + k * math.sqrt(b[i]))
        b[i - 1] = min(b[i - 1], b[i] + 2.0 * ds * room)
    return np.array(b)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), drag=st.floats(0.0, 0.4), n=st.integers(2, 300))
def test_reachability_is_the_plain_forward_backward_pass(seed, drag, n):
    import mission.timing.topp as topp

    rng = np.random.default_rng(seed)
    lim = topp.ToppLimits(v_max=5.0, a_max=3.0, j_max=10.0, tilt_a=3.2, drag=drag)
    cap2 = np.minimum(rng.random(n) * 40.0, 25.0)
    cap2[rng.random(n) < 0.5] = 25.0
    cap2[[0, -1]] = 0.0
    kappa = np.abs(rng.normal(scale=0.2, size=n)) * (rng.random(n) < 0.5)
    tilt_a = 3.2 - rng.random(n) * 0.5
    got = topp.reachable_b(cap2, 0.05, kappa, tilt_a, lim)
    np.testing.assert_array_equal(got, plain_reachable_b(cap2, 0.05, kappa, tilt_a, lim))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 100_000), st.integers(1, 7))
def test_row_extremes_are_the_row_reductions(seed, m):
    # path_geometry's running min / max over the columns: the values of min / max along each
    # row, NaN and infinities included
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(200, m))
    a[rng.random(a.shape) < 0.03] = np.nan
    a[rng.random(a.shape) < 0.03] = np.inf
    a[rng.random(a.shape) < 0.03] = -np.inf
    np.testing.assert_array_equal(row_min(a), a.min(axis=1))
    np.testing.assert_array_equal(row_max(a), a.max(axis=1))
