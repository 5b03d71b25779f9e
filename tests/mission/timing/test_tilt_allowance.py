"""The tracking allowance of the tilt budget (``mission.timing.tilt_allowance``): the linearised
cascade, checked against simlink's own controller flying the same reference."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from timing_cases import scenario

from mission.smooth.path import ArcLengthPath
from mission.timing.config import TimingConfig
from mission.timing.jerk_limited import time_flight
from mission.timing.tilt_allowance import TrackingModel, flown_acceleration, tilt_overshoot_m_s2
from simlink.airframe.params import PAPER_QUAD
from simlink.control.gains import DEFAULT_GAINS
from simlink.vehicle.flight import fly_trajectory
from simlink.vehicle.sim import Simulation


def test_model_defaults_are_simlinks_cascade():
    m, g, p = TrackingModel(), DEFAULT_GAINS, PAPER_QUAD
    assert (m.pos_p_1_s, m.vel_p_1_s, m.vel_i_1_s2) == (g.pos_p_xy_1_s, g.vel_p_xy_1_s,
                                                        g.vel_i_xy_1_s2)
    assert (m.att_p_1_s, m.rate_p_1_s) == (g.att_p_roll_1_s, g.rate_p_rp_1_s)
    assert m.motor_time_constant_s == p.motor_time_constant_s
    assert m.gravity_m_s2 == p.gravity_m_s2
    assert m.control_rate_hz == 250.0 and m.setpoint_rate_hz == 50.0   # mission fly's stream
    assert not m.jerk_feedforward   # over MAVLink: SET_POSITION_TARGET_LOCAL_NED has no jerk


def test_overshoot_grows_with_the_jerk_and_shrinks_with_jerk_feedforward():
    m = TrackingModel()
    assert tilt_overshoot_m_s2(m, 0.0, 3.0) == 0.0
    low, high = tilt_overshoot_m_s2(m, 4.0, 3.0), tilt_overshoot_m_s2(m, 9.9, 3.0)
    assert 0.0 < low < high
    assert tilt_overshoot_m_s2(replace(m, jerk_feedforward=True), 9.9, 3.0) < 0.5 * high


@pytest.mark.parametrize("jerk_ff", [False, True])
def test_model_predicts_simlinks_flown_tilt(jerk_ff):
    # a straight 60 m leg at full jerk and a 45 deg budget (no allowance): simlink flies it in
    # closed loop; the model, fed the plan's acceleration, predicts the flown tilt's peak
    sc = scenario(max_tilt_deg=45.0)
    path = ArcLengthPath.from_polyline([[0, 0, 8], [60, 0, 8]])
    traj = time_flight(sc, path, config=TimingConfig(tracking=None)).trajectory
    sim = Simulation.from_scenario(sc, gains=replace(DEFAULT_GAINS, jerk_ff=float(jerk_ff)))
    r = fly_trajectory(sim, traj)
    assert r.ok, r.message
    dt = 5e-4
    t = np.arange(0.0, traj.duration_s, dt)
    ax = np.asarray(traj.sample_many(t).acc_enu_m_s2)[:, 0]
    model = TrackingModel(setpoint_rate_hz=250.0, jerk_feedforward=jerk_ff)
    acc, vel = flown_acceleration(model, np.gradient(ax, dt), dt)
    k = PAPER_QUAD.drag_xy_n_s_m / PAPER_QUAD.mass_kg
    predicted = math.degrees(float(np.max(np.arctan((acc + k * vel) / 9.81))))
    assert r.max_tilt_deg == pytest.approx(predicted, abs=0.3)


def test_default_plan_leaves_the_allowance_under_20_deg():
    from mission.timing.limits import tracking_allowance_m_s2
    sc = scenario()
    assert sc.vehicle.max_tilt_deg == 20.0
    d = tracking_allowance_m_s2(sc.vehicle, TimingConfig())
    assert 0.5 < d < 1.5   # ~1.15 m/s^2 at 9.9 m/s^3 over MAVLink
    assert tracking_allowance_m_s2(sc.vehicle, TimingConfig(tracking=None)) == 0.0
