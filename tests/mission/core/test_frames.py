"""ENU <-> NED: involution, known axes, yaw conventions."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from mission.core.frames import enu_to_ned, ned_to_enu, wrap_pi, yaw_enu_to_ned, yaw_ned_to_enu

f = st.floats(-1e4, 1e4, allow_nan=False)


@given(f, f, f)
def test_enu_ned_involution(x, y, z):
    v = np.array([x, y, z])
    np.testing.assert_array_equal(ned_to_enu(enu_to_ned(v)), v)


def test_axes():
    np.testing.assert_array_equal(enu_to_ned([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0])  # east
    np.testing.assert_array_equal(enu_to_ned([0.0, 1.0, 0.0]), [1.0, 0.0, 0.0])  # north
    np.testing.assert_array_equal(enu_to_ned([0.0, 0.0, 1.0]), [0.0, 0.0, -1.0])  # up
    np.testing.assert_array_equal(enu_to_ned(np.ones((5, 3))).shape, (5, 3))


def test_yaw_conventions():
    assert yaw_enu_to_ned(0.0) == np.pi / 2  # facing east
    assert abs(yaw_enu_to_ned(np.pi / 2)) < 1e-12  # facing north
    assert abs(yaw_ned_to_enu(np.pi / 2)) < 1e-12


@given(st.floats(-50, 50, allow_nan=False))
def test_yaw_round_trip_and_wrap(a):
    back = yaw_ned_to_enu(yaw_enu_to_ned(a))
    assert abs(wrap_pi(back - a)) < 1e-9
    w = wrap_pi(a)
    assert -np.pi < w <= np.pi
