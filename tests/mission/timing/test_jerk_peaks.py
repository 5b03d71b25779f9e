"""Smoothness of the timed flight: local maxima of the jerk norm (issue 15's measure) and the
slowing clock of the straight legs (``profile1d.WarpedProfile``)."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from timing_cases import figure_eight, scenario

from mission.smooth.path import ArcLengthPath
from mission.timing.config import TimingConfig
from mission.timing.jerk_limited import time_flight
from mission.timing.profile1d import WarpedProfile, ruckig_segment
from mission.timing.timelaw import SmoothedProfile
from mission.timing.trajectory import Trajectory


def csv_jerk(flight) -> tuple[np.ndarray, np.ndarray]:
    """``(t_s, |j|)`` by finite differences of the 50 Hz CSV's acceleration columns."""
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "trajectory.csv"
        flight.trajectory.to_csv(out, 50.0)
        tr = Trajectory.from_csv(out)
    j = np.linalg.norm(np.diff(tr.acc_enu_m_s2, axis=0), axis=1) / np.diff(tr.t_s)
    return tr.t_s[1:], j


def peak_times(t, j) -> np.ndarray:
    """Times of the local maxima of ``j`` above 1 m/s^3 (as bench/timing.py counts them)."""
    peak = (j[1:-1] > j[:-2]) & (j[1:-1] >= j[2:]) & (j[1:-1] > 1.0)
    return t[1:-1][peak]


def test_warped_profile_starts_and_ends_at_rest_within_the_part():
    part = ruckig_segment(0.0, 0.0, 8.0, 0.0, max_velocity=2.97, max_acceleration=2.97,
                          max_jerk=9.9)
    warped = WarpedProfile(part, 0.005)
    assert warped.duration_s == pytest.approx(part.duration_s / (1 - 0.0025))
    t = np.linspace(0.0, warped.duration_s, 20_001)
    s, v, a, j = warped.evaluate(t)
    assert (s[0], v[0], a[0]) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    assert (s[-1], v[-1], a[-1]) == pytest.approx((8.0, 0.0, 0.0), abs=1e-9)
    assert np.all(np.diff(s) >= -1e-12)
    _, pv, pa, pj = part.evaluate(np.linspace(0.0, part.duration_s, 20_001))
    assert v.max() <= pv.max() + 1e-12
    assert np.abs(a).max() <= np.abs(pa).max() + 1e-9
    assert np.abs(j).max() <= np.abs(pj).max() + 1e-9
    # the derivatives are those of s (central differences)
    h = t[1] - t[0]
    assert np.allclose(np.gradient(s, h)[1:-1], v[1:-1], atol=1e-6)
    assert np.allclose(np.gradient(v, h)[1:-1], a[1:-1], atol=2e-3)


def test_takeoff_and_landing_have_one_jerk_maximum_a_pulse():
    # ruckig's rest-to-rest legs have constant-jerk phases; on the slowing clock each pulse has
    # one local maximum of |j| at 50 Hz (a flat top sampled with the CSV's rounding had 5-15)
    sc = scenario()
    flight = time_flight(sc, ArcLengthPath.from_polyline([[0, 0, 8], [30, 0, 8]]))
    t, j = csv_jerk(flight)
    peaks = peak_times(t, j)
    ends = flight.trajectory.phase_end_s
    for leg, t0 in zip(flight.legs[::2], (0.0, ends[1]), strict=True):
        warped = leg.profile
        assert isinstance(warped, WarpedProfile)
        part = warped.part
        # each constant-jerk phase of ruckig's profile, on the warped clock: phi(t) = t0_s
        c = warped.delta / warped.duration_s
        bounds = np.append(part.t0_s, part.duration_s)
        start = t0 + (1 - np.sqrt(1 - 2 * c * bounds)) / c
        for k in np.flatnonzero(np.abs(part.j) > 0.0):
            inside = peaks[(peaks >= start[k] - 0.021) & (peaks <= start[k + 1] + 0.021)]
            assert len(inside) <= 1
    flat = time_flight(sc, ArcLengthPath.from_polyline([[0, 0, 8], [30, 0, 8]]),
                       config=TimingConfig(line_warp=0.0))
    t, j = csv_jerk(flat)
    flat_peaks = peak_times(t, j)
    # (ruckig's flat tops as they are: many maxima in the takeoff alone)
    assert (len(flat_peaks[flat_peaks < flat.trajectory.phase_end_s[0]])
            > 2 * len(peaks[peaks < ends[0]]))


def test_curved_path_has_a_fraction_of_the_chains_jerk_peaks():
    # the figure-eight at 25 m: the same path timed by the ruckig chain (the reference) and by
    # TOPP; the chain measured 3.5 peaks/s, TOPP 0.6
    sc = scenario()
    path = ArcLengthPath.from_curve(figure_eight(25.0), 0.0, 1.0, z_m=8.0)
    rates = {}
    for method in ("chain", "topp"):
        flight = time_flight(sc, path, config=TimingConfig(method=method))
        t, j = csv_jerk(flight)
        rates[method] = len(peak_times(t, j)) / flight.trajectory.duration_s
    assert rates["topp"] <= 0.3 * rates["chain"]
    assert rates["topp"] <= 1.0


def _csv_and_exact_jerk(flight) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t_s, |j| from the CSV, |j| from the unrounded samples at the CSV's times)``."""
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "trajectory.csv"
        flight.trajectory.to_csv(out, 50.0)
        tr = Trajectory.from_csv(out)
    exact = flight.trajectory.sample_many(tr.t_s).acc_enu_m_s2
    dt = np.diff(tr.t_s)
    return (tr.t_s[1:], np.linalg.norm(np.diff(tr.acc_enu_m_s2, axis=0), axis=1) / dt,
            np.linalg.norm(np.diff(exact, axis=0), axis=1) / dt)


def test_the_csvs_rounding_neither_makes_nor_hides_a_jerk_peak():
    # the CSV writes 6 decimals: an acceleration component is off by <= 5e-7 m/s^2, so a
    # 50 Hz difference by <= 5e-5 m/s^3 and the norm by <= sqrt(3) 5e-5. Every counted maximum
    # rises further than that above the 1 m/s^3 threshold and above its surroundings, and the
    # count from the unrounded samples at the same times is the same: the measure counts the
    # profile, not its printout
    sc = scenario()
    path = ArcLengthPath.from_curve(figure_eight(25.0), 0.0, 1.0, z_m=8.0)
    flight = time_flight(sc, path)
    t, j_csv, j_exact = _csv_and_exact_jerk(flight)
    resolution = math.sqrt(3.0) * 5e-5
    assert np.max(np.abs(j_csv - j_exact)) <= resolution * (1 + 1e-6)
    peaks = np.flatnonzero((j_csv[1:-1] > j_csv[:-2]) & (j_csv[1:-1] >= j_csv[2:])
                           & (j_csv[1:-1] > 1.0)) + 1
    assert len(peaks) > 0
    assert np.array_equal(peak_times(t, j_csv), peak_times(t, j_exact))
    assert np.min(j_csv[peaks] - 1.0) > 2 * resolution
    # the rise over the lower of the two neighbours: a maximum that survives a 2-resolution
    # change of any sample
    rise = j_csv[peaks] - np.maximum(j_csv[peaks - 1], j_csv[peaks + 1])
    assert np.all(rise >= 0.0)
    assert np.all((rise > 2 * resolution) | (j_csv[peaks] == j_csv[peaks + 1]))


def test_the_smoothing_rounds_pulses_and_keeps_the_pieces_time():
    # the Gaussian on the time law (topp_jerk_smoothing_s), centred and fading to zero width
    # over the last second of each end of a piece (topp_smoothing_ramp_s): the piece takes
    # the LP time law's own time, starts and ends at rest where it did, and leaves fewer
    # maxima of |j| than the time law as it is; the trailing kernel of before (ramp 0) spent
    # 6 sigma a piece
    sc = scenario()
    path = ArcLengthPath.from_curve(figure_eight(25.0), 0.0, 1.0, z_m=8.0)
    counts, legs = {}, {}
    for name, cfg in (("ramped", TimingConfig()),
                      ("trailing", TimingConfig(topp_smoothing_ramp_s=0.0)),
                      ("off", TimingConfig(topp_jerk_smoothing_s=0.0))):
        flight = time_flight(sc, path, config=cfg)
        t, j = csv_jerk(flight)
        counts[name] = len(peak_times(t, j))
        legs[name] = next(leg for leg in flight.legs if leg.name == "path")
    for name in ("ramped", "trailing"):
        assert any(isinstance(p, SmoothedProfile) for p in legs[name].profile.parts)
    ramped = [p for p in legs["ramped"].profile.parts if isinstance(p, SmoothedProfile)]
    assert all(p.ramp_s > 0.0 and p.sigma_s > 0.0 for p in ramped)
    assert legs["ramped"].profile.duration_s == pytest.approx(legs["off"].profile.duration_s,
                                                              abs=1e-9)
    extra = sum(6.0 * p.sigma_s for p in legs["trailing"].profile.parts
                if isinstance(p, SmoothedProfile))
    assert legs["trailing"].profile.duration_s == pytest.approx(
        legs["off"].profile.duration_s + extra, abs=1e-9)
    assert counts["ramped"] < counts["off"]
    assert counts["trailing"] < counts["off"]
    for p in ramped:
        # the ends are the part's own: at rest at 0 and at the part's duration, and the same
        # states as the unsmoothed part there
        end = p.duration_s
        s, v, a, _ = p.evaluate(np.array([0.0, end]))
        s0, v0, a0, _ = p.part.evaluate(np.array([0.0, end]))
        assert np.allclose(s, s0, atol=1e-12) and np.allclose(v, v0, atol=1e-12)
        assert np.allclose(a, a0, atol=1e-9)
        # the ramp's chain rule: the derivatives are those of s (central differences across
        # the ramp and into the full width), as closely as the part's own are (its Hermite
        # cells and the spline of b agree to ~1e-3 only); a term in sigma', sigma'' or
        # sigma''' left out is off by ~0.04 m/s^2 in the acceleration here
        h = 1e-4
        tt = np.linspace(0.05, 2.0 * p.ramp_s, 4001)
        errs = []
        for prof in (p.part, p):
            s, v, a, j = prof.evaluate(tt)
            sp, vp, ap, _ = prof.evaluate(tt + h)
            sm, vm, am, _ = prof.evaluate(tt - h)
            errs.append([np.max(np.abs(d)) for d in ((sp - sm) / (2 * h) - v,
                                                     (vp - vm) / (2 * h) - a,
                                                     (ap - am) / (2 * h) - j)])
        for own, mine, tol in zip(*errs, (1e-5, 1e-4, 2e-2), strict=True):
            assert mine <= own + tol
