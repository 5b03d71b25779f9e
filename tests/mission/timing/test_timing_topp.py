"""Timing v2 (``TimingConfig(method="topp")``): reachability pass + one jerk LP, on the CSV."""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from timing_cases import figure_eight, scenario

from mission.smooth.bspline import BSpline
from mission.smooth.path import ArcLengthPath
from mission.timing.jerk_limited import TimingConfig, time_flight
from mission.timing.profile1d import Profile1D
from mission.timing.timecheck import check_trajectory_csv
from mission.timing.topp import ChainProfile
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
    # the exact rest-to-rest optimum at the LP's own shares (0.98 a, 0.95 j of the margined),
    # plus the 6 sigma the jerk smoothing adds to a rest-to-rest piece
    v, a, j = 4.95, 0.98 * 2.97, 0.95 * 9.9
    optimum = 100 / v + v / a + a / j + 6 * TOPP.topp_jerk_smoothing_s
    got = flight.legs[1].profile.duration_s
    assert optimum <= got <= 1.01 * optimum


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
