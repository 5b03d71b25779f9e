"""The tracking tolerance a plan promises (mission.timing.tracking_error): the linearised cascade's
peak position error at the vehicle's limits; flights compare it in tests/integration/
test_sites3d_flown.py."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from mission.scenario.model import VehicleLimits
from mission.timing.tilt_allowance import TrackingModel
from mission.timing.tracking_error import axis_error_m, tracking_tolerance_m

M = TrackingModel()


def test_no_motion_no_error():
    assert axis_error_m(M, 0.0, 3.0, 5.0) == 0.0
    assert axis_error_m(M, 10.0, 0.0, 5.0) == 0.0
    assert axis_error_m(M, 10.0, 3.0, -1.0) == 0.0


def test_the_error_grows_with_the_limits_and_the_loops_lag():
    base = axis_error_m(M, 10.0, 3.0, 5.0)
    assert 0.01 < base < 0.5
    assert axis_error_m(M, 20.0, 3.0, 5.0) > base > axis_error_m(M, 2.0, 3.0, 5.0)
    assert axis_error_m(M, 10.0, 5.0, 5.0) > base > axis_error_m(M, 10.0, 1.0, 5.0)
    slow = replace(M, att_p_1_s=5.0)
    fast = replace(M, att_p_1_s=20.0, rate_p_1_s=70.0)
    assert axis_error_m(slow, 10.0, 3.0, 5.0) > 2 * base
    assert axis_error_m(fast, 10.0, 3.0, 5.0) < base


def test_tolerance_is_the_3d_bound_of_the_worse_feed_forward():
    v = VehicleLimits()
    worst = max(axis_error_m(replace(M, jerk_feedforward=ff), v.max_jerk_m_s3,
                             v.max_accel_m_s2, v.max_speed_m_s) for ff in (False, True))
    assert tracking_tolerance_m(v) == pytest.approx(math.sqrt(3.0) * worst)
    gentle = replace(v, max_jerk_m_s3=2.0, max_accel_m_s2=1.0)
    assert tracking_tolerance_m(gentle) < tracking_tolerance_m(v)
