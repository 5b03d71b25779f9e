"""mission.fly.swingcomp: the setpoint shift splits the plan's acceleration across / along travel."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.fly.flighttypes import FlyConfig, FlyConfigError
from mission.fly.swingcomp import MIN_SPEED_M_S, swing_offset_enu_m, swing_shift

finite = st.floats(-20, 20, allow_nan=False)


def test_a_turn_shifts_the_setpoint_towards_its_centre_by_the_lateral_gain():
    # flying east at 5 m/s, turning left: the acceleration points north (the centre)
    d = swing_offset_enu_m([5.0, 0.0, 0.0], [0.0, 2.0, 0.0], 0.24, 0.11)
    np.testing.assert_allclose(d, [0.0, 0.48, 0.0], atol=1e-12)


def test_braking_shifts_the_setpoint_back_by_the_along_gain():
    d = swing_offset_enu_m([0.0, 4.0, 0.0], [0.0, -3.0, 1.0], 0.24, 0.11)
    np.testing.assert_allclose(d, [0.0, -0.33, 0.0], atol=1e-12)


def test_without_a_direction_of_travel_all_horizontal_acceleration_is_along():
    d = swing_offset_enu_m([0.5 * MIN_SPEED_M_S, 0.0, 0.0], [1.0, 1.0, 0.0], 0.24, 0.11)
    np.testing.assert_allclose(d, [0.11, 0.11, 0.0], atol=1e-12)


@given(finite, finite, finite, finite, finite, finite)
def test_equal_gains_shift_by_k_times_the_horizontal_acceleration(vx, vy, vz, ax, ay, az):
    d = swing_offset_enu_m([vx, vy, vz], [ax, ay, az], 0.2, 0.2)
    np.testing.assert_allclose(d, [0.2 * ax, 0.2 * ay, 0.0], atol=1e-9)


@pytest.mark.parametrize("bad", [(0.3,), (-0.1, 0.0), (0.2, 1.5), [0.2, 0.1], (0.2, "x")])
def test_fly_config_refuses_bad_swing_gains(bad):
    with pytest.raises(FlyConfigError, match="swing_comp_s2"):
        FlyConfig(swing_comp_s2=bad)


def test_the_velocity_gets_the_rate_of_the_shift():
    # a plan whose lateral acceleration ramps up at 2 m/s^3 while flying east at 5 m/s
    from types import SimpleNamespace

    def sample(t):
        return SimpleNamespace(vel_enu_m_s=np.array([5.0, 0.0, 0.0]),
                               acc_enu_m_s2=np.array([0.0, 2.0 * t, 0.0]))

    d_pos, d_vel = swing_shift(sample, 1.0, 10.0, 0.24, 0.11)
    np.testing.assert_allclose(d_pos, [0.0, 0.48, 0.0], atol=1e-12)
    np.testing.assert_allclose(d_vel, [0.0, 0.48, 0.0], atol=1e-9)
    _, at_end = swing_shift(sample, 10.0, 10.0, 0.24, 0.11)  # one-sided at the end
    np.testing.assert_allclose(at_end, [0.0, 0.48, 0.0], atol=1e-9)
