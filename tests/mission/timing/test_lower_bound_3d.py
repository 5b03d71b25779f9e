"""The lower bound of a path whose height changes honours the tilt (``limits._TiltGeometry``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from timing_cases import scenario

from mission.smooth.path import ArcLengthPath
from mission.timing.config import TimingConfig
from mission.timing.jerk_limited import time_flight
from mission.timing.limits import G_M_S2, _TiltGeometry, cone_tilt, lower_bound_s

CFG = TimingConfig()


def helix(radius_m: float, turns: float, rise_m: float):
    """A helix of ``turns`` turns rising ``rise_m``, as ``f(u, order)``."""
    w = 2 * np.pi * turns

    def f(u, k):
        u = np.asarray(u, dtype=float)
        c = [np.cos, lambda x: -np.sin(x), lambda x: -np.cos(x), np.sin][k]
        s = [np.sin, np.cos, lambda x: -np.sin(x), lambda x: -np.cos(x)][k]
        z = 5.0 + rise_m * u if k == 0 else (np.full(len(u), rise_m) if k == 1
                                              else np.zeros(len(u)))
        return np.column_stack([radius_m * w**k * c(w * u), radius_m * w**k * s(w * u), z])
    return f


@settings(max_examples=60, deadline=None)
@given(slope=st.floats(-0.6, 0.6), bend=st.floats(0.0, 0.5), zpp=st.floats(-0.3, 0.3),
       b=st.floats(0.0, 30.0), tilt_deg=st.floats(10.0, 30.0), drag=st.floats(0.0, 0.3))
def test_cone_interval_is_the_set_a_scan_finds(slope, bend, zpp, b, tilt_deg, drag):
    # the tangential accelerations u with |a_h + k v_h| <= tan (g + a_z + k max(v_z, 0)) - D,
    # a = q'' b + q' u, against a brute-force scan of u
    t = np.array([np.sqrt(1 - slope**2), 0.0, slope])
    d2 = np.array([0.0, bend, zpp])
    tan, allowance, v = np.tan(np.radians(tilt_deg)), 0.4, np.sqrt(b)
    geo = _TiltGeometry.of(t[None, :], d2[None, :], tan, allowance, drag)
    lo, hi = geo.interval(0, b, v)
    u = np.linspace(-40.0, 40.0, 800_001)
    a = d2[None, :] * b + t[None, :] * u[:, None]
    f_h = np.linalg.norm(a[:, :2] + drag * v * t[None, :2], axis=1)
    ok = f_h <= tan * (G_M_S2 + a[:, 2] + drag * max(slope, 0.0) * v) - allowance
    if not ok.any():
        assert lo > hi
    else:
        assert lo == pytest.approx(u[ok].min(), abs=2e-4)
        assert hi == pytest.approx(u[ok].max(), abs=2e-4)
        lo_v, hi_v = geo.intervals(np.array([b]), np.array([v]))
        assert (lo_v[0], hi_v[0]) == pytest.approx((lo, hi), abs=1e-9)


def test_climbing_path_bound_honours_the_tilt_and_stays_a_bound():
    # a helix of radius 6 m climbing 0.25 m/m: with a 12 deg budget the tilt binds in the
    # curve (g tan 12 deg = 2.08 m/s^2 < a_max 3), so the bound with the cone is higher than
    # without it, and still below the planned duration of the same leg (which the planner's
    # conservative 3-D budget, topp.tilt_budget_along, keeps within 15 % of it here)
    sc = scenario(max_tilt_deg=12.0)
    f = helix(6.0, 2.0, 0.25 * 2 * np.pi * 6.0 * 2.0)
    path = ArcLengthPath.from_curve(f, 0.0, 1.0)
    lim = sc.vehicle
    vz = (lim.max_climb_rate_m_s, lim.max_descent_rate_m_s)
    blind = lower_bound_s(path, lim.max_speed_m_s, lim.max_accel_m_s2, vz=vz)
    honest = lower_bound_s(path, lim.max_speed_m_s, lim.max_accel_m_s2, vz=vz,
                           tilt_3d=cone_tilt(lim, CFG))
    assert honest > 1.05 * blind
    flight = time_flight(sc, path, config=replace(CFG, topp_jerk_smoothing_s=0.0))
    path_leg = next(leg for leg in flight.legs if leg.name == "path")
    assert path_leg.lower_bound_s == pytest.approx(honest, rel=1e-9)
    assert honest < path_leg.profile.duration_s < 1.15 * honest
