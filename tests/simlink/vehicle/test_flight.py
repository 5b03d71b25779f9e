"""fly_trajectory: tracking targets, wind, a trajectory through an obstacle is CRASHED, timeouts."""

from __future__ import annotations

import numpy as np
import pytest

from mission.core.geometry import Circle
from mission.scenario.model import Scenario
from simlink.airframe.wind import WindConfig
from simlink.errors import ParameterError
from simlink.vehicle.flight import TrajectoryOutcome, fly_trajectory
from simlink.vehicle.sim import Simulation
from simlink.vehicle.trajectories import hops, takeoff_circle_land

# 4 m/s on a 6 m circle: 2.7 m/s^2 centripetal, like the planner's 3 m/s^2 limit
CIRCLE = takeoff_circle_land(speed_m_s=4.0, radius_m=6.0, yaw="travel")


def test_tracks_to_the_targets():
    r = fly_trajectory(Simulation(), CIRCLE)
    assert r.outcome is TrajectoryOutcome.COMPLETED and r.ok and r.crash is None
    assert r.pos_rmse_m <= 0.10
    assert r.pos_max_err_m <= 0.30
    assert r.max_tilt_deg <= 20.0
    assert r.landing_error_m <= 0.2
    assert r.flight_time_s >= r.trajectory_duration_s
    # the log covers the flight at the control rate and ends landed
    fl = r.log
    assert np.allclose(np.diff(fl.t_s), 0.004)
    assert fl.pos_enu_m[-1, 2] == 0.0
    assert abs(fl.euler_rad[len(fl.t_s) // 2, 2]) <= np.pi


def test_wind_and_gusts_still_completes():
    wind = WindConfig.from_speed(3.0, 200.0, gusts=True)
    r = fly_trajectory(Simulation(wind=wind, seed=3), CIRCLE)
    assert r.outcome is TrajectoryOutcome.COMPLETED
    assert r.pos_rmse_m <= 0.15 and r.pos_max_err_m <= 0.4
    d = r.to_dict()
    assert d["outcome"] == "COMPLETED" and d["crash"] is None


def test_through_an_obstacle_is_crashed_never_success():
    pole = Circle("pole", (10.0, 0.0), 1.0)  # ENU, on the straight line east
    tr = hops([(0, 0, 0), (0, 0, 3), (20, 0, 3), (20, 0, 0)], [3.0, 8.0, 3.0])
    r = fly_trajectory(Simulation(obstacles=(pole,)), tr)
    assert r.outcome is TrajectoryOutcome.CRASHED and not r.ok
    assert "obstacle pole" in r.crash.what
    # it hit the pole's west side: ~ x = 10 - 1 - 0.25 east, y = 0
    assert r.crash.pos_ned_m[1] == pytest.approx(8.75, abs=0.1)
    assert "crashed" in r.message and "pole" in r.to_dict()["crash"]["what"]
    assert r.log.t_s[-1] < r.trajectory_duration_s


def test_through_a_substation_building_is_crashed():
    sc = Scenario.from_file("missions/substation.json")
    sim = Simulation.from_scenario(sc)
    start = np.array([*sc.start_m, 0.0])
    # straight east-north-east across the site at 5 m: buildings stand in the way
    far = np.array([110.0, 60.0, 5.0])
    tr = hops([start, start + [0, 0, 5], far], [3.0, 25.0])
    r = fly_trajectory(sim, tr)
    assert r.outcome is TrajectoryOutcome.CRASHED
    assert r.crash.what.startswith("obstacle ")


def test_hover_end_settles_and_samples_input():
    tr = hops([(0, 0, 0), (0, 0, 4), (3, 2, 4)], [3.0, 4.0])
    r = fly_trajectory(Simulation(), tr)
    assert r.outcome is TrajectoryOutcome.COMPLETED
    assert r.log.pos_enu_m[-1] == pytest.approx([3, 2, 4], abs=0.2)
    # the same as a plain table of samples (TrajectorySamples-like)
    smp = tr.sample_many(np.linspace(0, tr.duration_s, 351))
    r2 = fly_trajectory(Simulation(), smp)
    assert r2.outcome is TrajectoryOutcome.COMPLETED
    assert r2.pos_rmse_m == pytest.approx(r.pos_rmse_m, abs=0.02)


def test_timeout_when_it_cannot_settle():
    # no time allowed to settle at a hover end: the vehicle is still moving when time is up
    tr = hops([(0, 0, 0), (0, 0, 4), (3, 0, 4)], [2.0, 1.0])
    r = fly_trajectory(Simulation(), tr, settle_timeout_s=0.0)
    assert r.outcome is TrajectoryOutcome.TIMEOUT
    assert r.outcome.value.startswith("timeout")


def test_refuses_a_far_away_start_and_bad_options():
    tr = hops([(50, 0, 0), (50, 0, 4)], [3.0])
    with pytest.raises(ParameterError, match="from the vehicle"):
        fly_trajectory(Simulation(), tr)
    with pytest.raises(ParameterError, match="land_speed_m_s"):
        fly_trajectory(Simulation(), CIRCLE, land_speed_m_s=0)


def test_jerk_feed_forward_removes_most_of_the_lag():
    from simlink.control import Gains

    without = fly_trajectory(Simulation(gains=Gains(jerk_ff=0.0)), CIRCLE)
    with_ff = fly_trajectory(Simulation(), CIRCLE)
    assert with_ff.pos_rmse_m < 0.5 * without.pos_rmse_m
    assert with_ff.pos_max_err_m < 0.5 * without.pos_max_err_m


def test_tilt_over_plan_is_small_on_a_clean_trajectory():
    from simlink.airframe.params import PAPER_QUAD
    from simlink.vehicle.flight import tilt_over_plan_deg

    r = fly_trajectory(Simulation(), CIRCLE)
    over = tilt_over_plan_deg(r, PAPER_QUAD)
    assert -1.0 < over <= 1.5


def test_crash_log_ends_where_it_crashed():
    pole = Circle("pole", (10.0, 0.0), 1.0)
    tr = hops([(0, 0, 0), (0, 0, 3), (20, 0, 3)], [3.0, 8.0])
    r = fly_trajectory(Simulation(obstacles=(pole,)), tr)
    assert r.outcome is TrajectoryOutcome.CRASHED
    last = r.log.pos_enu_m[-1]
    assert last[0] == pytest.approx(r.crash.pos_ned_m[1]) and last[1] == pytest.approx(0, abs=0.1)
