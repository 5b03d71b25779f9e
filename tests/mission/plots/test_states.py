"""The states figure's planned attitude: flatness with a linear drag, and the figure itself."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.plots.states import STANDARD_GRAVITY_M_S2, Flown, planned_roll_pitch, states_figure
from mission.timing.trajectory import TrajectorySamples


def _samples(acc_enu, vel_enu=None, yaw_enu=0.0) -> TrajectorySamples:
    acc = np.atleast_2d(np.asarray(acc_enu, dtype=float))
    n = len(acc)
    vel = np.zeros((n, 3)) if vel_enu is None else np.atleast_2d(np.asarray(vel_enu, float))
    return TrajectorySamples(np.arange(n) * 0.1, np.zeros((n, 3)), vel, acc,
                             np.full(n, yaw_enu), np.zeros(n))


@given(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0), st.floats(0.0, 0.5), st.floats(-8.0, 8.0),
       st.floats(-8.0, 8.0))
def test_tilt_is_the_angle_of_the_thrust_against_acceleration_and_drag(ax, ay, k, vx, vy):
    # heading east: pitch tilts along east, roll along north; the thrust cancels gravity and
    # gives a + k v horizontally
    rp = planned_roll_pitch(_samples([ax, ay, 0.0], [vx, vy, 0.0]), (k, k, 0.0))[0]
    fe, fn = ax + k * vx, ay + k * vy
    g = STANDARD_GRAVITY_M_S2
    tilt = math.atan2(math.hypot(fe, fn), g)
    assert math.cos(rp[0]) * math.cos(rp[1]) == pytest.approx(math.cos(tilt), abs=1e-9)
    assert math.tan(-rp[1]) == pytest.approx(fe / g, abs=1e-9)  # nose down to go east


def test_zero_drag_is_the_papers_model_and_the_vertical_drag_counts():
    acc = [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    vel = [[0.0, 0.0, 0.0], [0.0, 0.0, 2.0]]
    no_drag = planned_roll_pitch(_samples(acc, vel))
    assert np.allclose(no_drag[0], no_drag[1])  # climbing changes nothing without drag
    with_z = planned_roll_pitch(_samples(acc, vel), (0.0, 0.0, 0.5))
    assert abs(with_z[1, 1]) < abs(with_z[0, 1])  # drag while climbing: more thrust, less tilt


def test_states_figure_has_nine_axes_planned_and_flown():
    n = 5
    t = np.arange(n) * 0.2
    flown = Flown(t, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)))
    fig = states_figure(flown, _samples(np.zeros((n, 3))), "x")
    assert len(fig.axes) == 9 and all(len(ax.get_lines()) == 2 for ax in fig.axes)
    assert len(states_figure(flown, None).axes[0].get_lines()) == 1
