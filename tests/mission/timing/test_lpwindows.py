"""The jerk LP in windows (``mission.timing.lpwindows``): the same values as in one piece."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import linprog
from timing_cases import figure_eight, scenario

import mission.timing.topp as topp
from mission.smooth.path import ArcLengthPath
from mission.timing.jerk_limited import time_flight
from mission.timing.lpwindows import solve_windowed
from mission.timing.timecheck import check_trajectory_csv


def band_lp(cap: np.ndarray, step: float):
    """max sum b, |b[i+1] - b[i]| <= step, 0 <= b <= cap, over windows: ``solve(lo, hi, fixed)``.
    Its optimum is the greatest feasible b, min_j cap_j + step |i - j| (closed form)."""
    def solve(lo, hi, fixed):
        n = hi - lo
        d = sp.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
        a = sp.vstack([d, -d])
        bounds = np.column_stack([np.zeros(n), cap[lo:hi]])
        bounds[:len(fixed), 0] = bounds[:len(fixed), 1] = fixed
        res = linprog(-np.ones(n), A_ub=a, b_ub=np.full(2 * (n - 1), step), bounds=bounds,
                      method="highs")
        return res.x if res.status == 0 else None
    return solve


def greatest(cap: np.ndarray, step: float) -> np.ndarray:
    i = np.arange(len(cap))
    return np.min(cap[None, :] + step * np.abs(i[:, None] - i[None, :]), axis=1)


@pytest.mark.parametrize(("window", "overlap"), [(7, 25), (40, 30), (100, 21)])
def test_windows_give_the_lp_optimum_when_the_overlap_sees_far_enough(window, overlap):
    rng = np.random.default_rng(window)
    cap = rng.uniform(0.0, 1.0, 300)
    step = 0.05   # a cap reaches 1 / 0.05 = 20 nodes: any overlap past that sees all of it
    whole = solve_windowed(300, band_lp(cap, step), window=1000, overlap=0)
    got = solve_windowed(300, band_lp(cap, step), window=window, overlap=overlap)
    assert got is not None and whole is not None
    np.testing.assert_allclose(whole, greatest(cap, step), atol=1e-9)
    np.testing.assert_allclose(got, whole, atol=1e-9)


def test_a_window_without_solution_is_reported_not_patched():
    cap = np.ones(50)
    cap[20] = 0.0   # a stop right after a window's kept end, unseen without overlap
    got = solve_windowed(50, band_lp(cap, 0.05), window=19, overlap=0)
    assert got is None
    with pytest.raises(ValueError, match="window = 2"):
        solve_windowed(50, band_lp(cap, 0.05), window=2, overlap=0)


def test_jerk_lp_in_windows_times_a_path_as_in_one_piece(monkeypatch):
    """The figure-eight (curvature everywhere, 2 700 nodes) timed with windows of 300 + 120
    nodes: within the limits (the 5 ms check, the CSV check) and as fast as in one piece."""
    sc = scenario(max_speed_m_s=6.0)
    path = ArcLengthPath.from_curve(figure_eight(20.0), z_m=8.0)
    one = time_flight(sc, path)
    monkeypatch.setattr(topp, "LP_WHOLE_NODES", 500)
    monkeypatch.setattr(topp, "LP_WINDOW_NODES", 300)
    monkeypatch.setattr(topp, "LP_OVERLAP_NODES", 120)
    calls = []
    real = topp.solve_windowed
    monkeypatch.setattr(topp, "solve_windowed", lambda *a, **k: calls.append(k) or real(*a, **k))
    win = time_flight(sc, path)   # refused (PlanningError) were any limit broken
    assert calls and calls[0]["window"] == 300
    assert win.summary.duration_s == pytest.approx(one.summary.duration_s, rel=2e-4)
    assert win.summary.max_jerk_m_s3 <= sc.vehicle.max_jerk_m_s3
    assert win.summary.max_accel_m_s2 <= sc.vehicle.max_accel_m_s2


def test_a_failed_window_falls_back_to_one_piece(monkeypatch):
    sc = scenario()
    path = ArcLengthPath.from_curve(figure_eight(15.0), z_m=8.0)
    one = time_flight(sc, path)
    monkeypatch.setattr(topp, "LP_WHOLE_NODES", 100)
    monkeypatch.setattr(topp, "solve_windowed", lambda *a, **k: None)
    again = time_flight(sc, path)
    assert again.summary.duration_s == one.summary.duration_s


def test_windowed_trajectory_passes_the_csv_check(monkeypatch, tmp_path):
    sc = scenario()
    path = ArcLengthPath.from_curve(figure_eight(15.0), z_m=8.0)
    monkeypatch.setattr(topp, "LP_WHOLE_NODES", 400)
    monkeypatch.setattr(topp, "LP_WINDOW_NODES", 250)
    monkeypatch.setattr(topp, "LP_OVERLAP_NODES", 100)
    flight = time_flight(sc, path)
    out = tmp_path / "trajectory.csv"
    flight.trajectory.to_csv(out, 50.0)
    ref = np.vstack([leg.path.sample(0.005)[1] for leg in flight.legs])
    chk = check_trajectory_csv(out, sc, ref)
    assert chk.ok, chk.failures
