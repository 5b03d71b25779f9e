"""Moving-setpoint primitives: jerk-limited legs, braking, landing descent, yaw slew."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from simlink.autopilot.motion import (
    Brake,
    Descent,
    Leg,
    Limits,
    YawSlew,
    corner_speed_m_s,
    leg_between,
    max_speed_to_stop_m_s,
    speed_change_distance_m,
)
from simlink.autopilot.params_px4 import ParamStore

LIMITS = Limits.from_params(ParamStore())


def _samples(leg: Leg, n: int = 400):
    t = np.linspace(leg.t0_s, leg.t_end_s, n)
    s = [leg.sample(x) for x in t]
    pos = np.array([x.pos_ned_m for x in s])
    vel = np.array([x.vel_ned_m_s for x in s])
    acc = np.array([x.acc_ned_m_s2 for x in s])
    return t, pos, vel, acc


legs = st.tuples(
    st.tuples(*[st.floats(-50, 50)] * 3), st.tuples(*[st.floats(-50, 50)] * 3),
    st.floats(0.5, 8.0), st.floats(1.0, 5.0), st.floats(0.0, 8.0), st.floats(0.0, 8.0),
    st.sampled_from([math.inf, 2.0, 4.0, 20.0]))


@settings(max_examples=60, deadline=None)
@given(legs)
def test_leg_respects_limits_and_ends(spec) -> None:
    a, b, vmax, amax, v0, v1, jerk = spec
    leg = Leg(a, b, 10.0, vmax, amax, min(v0, vmax), v1, jerk)
    start, end = leg.sample(10.0), leg.sample(leg.t_end_s + 1.0)
    np.testing.assert_allclose(start.pos_ned_m, a, atol=1e-6)
    np.testing.assert_allclose(end.pos_ned_m, b, atol=1e-9)
    assume(leg.length_m >= 1e-3)
    t, pos, vel, acc = _samples(leg)
    speed = np.linalg.norm(vel, axis=1)
    assert speed.max() <= max(vmax, v0) * (1 + 1e-5) + 1e-6
    assert np.linalg.norm(acc, axis=1).max() <= amax * (1 + 1e-6) + 1e-6
    along = (pos - np.asarray(a)) @ leg.direction
    assert np.all(np.diff(along) >= -1e-9)                    # never goes backwards
    assert along.max() <= leg.length_m + 1e-9
    assert speed[-1] == pytest.approx(leg.v_end_m_s, abs=1e-6)
    assert leg.v_end_m_s <= max(v1, min(v0, vmax)) + 1e-9


@settings(max_examples=30, deadline=None)
@given(legs)
def test_leg_velocity_is_the_derivative_of_position(spec) -> None:
    a, b, vmax, amax, v0, v1, jerk = spec
    leg = Leg(a, b, 0.0, vmax, amax, min(v0, vmax), v1, jerk)
    assume(leg.length_m >= 0.5 and leg.duration_s >= 0.1)
    t, pos, vel, _ = _samples(leg, 2000)
    fd = np.diff(pos, axis=0) / np.diff(t)[:, None]
    mid = 0.5 * (vel[1:] + vel[:-1])
    assert np.abs(fd - mid).max() < 0.05 * max(vmax, v0) + 1e-6


def test_leg_between_uses_vertical_limits() -> None:
    up = leg_between((0, 0, 0), (0, 0, -30), 0.0, LIMITS)
    t, _, vel, _ = _samples(up)
    assert np.abs(vel[:, 2]).max() == pytest.approx(LIMITS.z_up_m_s, rel=1e-3)
    level = leg_between((0, 0, -5), (100, 0, -5), 0.0, LIMITS, speed_xy_m_s=3.0)
    t, _, vel, _ = _samples(level)
    assert np.abs(vel[:, 0]).max() == pytest.approx(3.0, rel=1e-3)


def test_brake_stops_ahead_and_holds() -> None:
    b = Brake((0, 0, -5), (4.0, 0.0, 0.0), 0.0, LIMITS)
    assert 2.0 < b.stop_ned_m[0] < 6.0
    late = b.sample(20.0)
    np.testing.assert_allclose(late.pos_ned_m, b.stop_ned_m)
    assert np.linalg.norm(late.vel_ned_m_s) == 0.0
    first = b.sample(0.0)
    np.testing.assert_allclose(first.vel_ned_m_s, [4.0, 0.0, 0.0])
    still = Brake((1, 2, -3), (0, 0, 0), 0.0, LIMITS)
    np.testing.assert_allclose(still.sample(1.0).pos_ned_m, (1, 2, -3))


def test_descent_slows_near_the_ground() -> None:
    d = Descent((0, 0, -30), 0.0, 0.0, LIMITS)
    speeds = {}
    t = 0.0
    while t < 120:
        t += 0.02
        s = d.sample(t)
        h = -s.pos_ned_m[2]
        for mark in (20.0, 7.5, 2.0):
            if mark not in speeds and h <= mark:
                speeds[mark] = s.vel_ned_m_s[2]
        if h < 0:
            break
    assert speeds[20.0] == pytest.approx(LIMITS.z_down_m_s, abs=1e-6)
    assert LIMITS.land_m_s < speeds[7.5] < LIMITS.z_down_m_s
    assert speeds[2.0] == pytest.approx(LIMITS.land_m_s, abs=1e-6)


@given(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi))
def test_yaw_slew_rate_limited_and_arrives(start: float, goal: float) -> None:
    slew = YawSlew(start, 0.0, math.radians(45))
    prev = start
    for k in range(1, 500):
        yaw, rate = slew.update(k * 0.02, goal)
        step = abs(math.remainder(yaw - prev, 2 * math.pi))
        assert step <= math.radians(45) * 0.02 + 1e-9
        assert abs(rate) <= math.radians(45) + 1e-12
        prev = yaw
    assert abs(math.remainder(prev - goal, 2 * math.pi)) < 1e-9


def test_corner_speed() -> None:
    x, y = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    assert corner_speed_m_s(x, x, 5.0, 0.3) == 5.0
    assert corner_speed_m_s(x, -x, 5.0, 0.3) == pytest.approx(0.15)
    right = corner_speed_m_s(x, y, 5.0, 0.3)
    slight = corner_speed_m_s(x, (x + 0.1 * y) / np.linalg.norm(x + 0.1 * y), 5.0, 0.3)
    assert right < slight <= 5.0


@given(st.floats(0.0, 50.0), st.floats(0.0, 5.0))
def test_stop_speed_inverts_stop_distance(dist: float, v_next: float) -> None:
    v = max_speed_to_stop_m_s(dist, 3.0, 4.0, v_next)
    assert v >= v_next
    assert speed_change_distance_m(v, v_next, 3.0, 4.0) <= dist + 1e-6
