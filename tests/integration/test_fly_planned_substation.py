"""End to end: plan the bundled substation scenario, fly its trajectory in closed loop.

The issue's tracking targets: position RMSE <= 0.10 m, max error <= 0.3 m, no collision, lands
within 0.2 m; and in a 3 m/s wind with gusts still no collision. Max tilt: the paper's 20 deg,
or what the plan itself demands plus 3 deg where the plan asks for more (its acceleration at leg
junctions); and nowhere more than 3 deg (calm) over what the plan asks for within 1 s.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mission.pipeline.run import plan
from mission.scenario.model import Scenario
from simlink.airframe.params import PAPER_QUAD
from simlink.airframe.wind import WindConfig
from simlink.vehicle.flight import TrajectoryOutcome, fly_trajectory, tilt_over_plan_deg
from simlink.vehicle.sim import Simulation

pytestmark = pytest.mark.slow  # loopback flights: 6 s each + 6 s setup

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def planned():
    sc = Scenario.from_file(ROOT / "missions" / "substation.json")
    return sc, plan(sc).trajectory


def _plan_tilt_deg(traj) -> float:
    t = np.arange(0.0, traj.duration_s, 0.004)
    smp = traj.sample_many(t)
    a = np.asarray(smp.acc_enu_m_s2)
    v = np.asarray(smp.vel_enu_m_s)
    k = PAPER_QUAD.drag_xy_n_s_m / PAPER_QUAD.mass_kg
    h = np.hypot(a[:, 0] + k * v[:, 0], a[:, 1] + k * v[:, 1])
    return float(np.degrees(np.max(np.arctan2(h, PAPER_QUAD.gravity_m_s2 + a[:, 2]))))


def test_substation_tracked_to_the_targets(planned):
    sc, traj = planned
    r = fly_trajectory(Simulation.from_scenario(sc), traj)
    assert r.outcome is TrajectoryOutcome.COMPLETED, r.message
    assert r.crash is None
    assert r.pos_rmse_m <= 0.10
    assert r.pos_max_err_m <= 0.30
    assert r.landing_error_m <= 0.20
    assert r.max_tilt_deg <= max(20.0, _plan_tilt_deg(traj) + 3.0)
    assert r.max_tilt_deg <= 20.0  # the paper's claim: the default budget less the allowance
    assert tilt_over_plan_deg(r, PAPER_QUAD) <= 3.0
    assert math.isclose(r.trajectory_duration_s, traj.duration_s, abs_tol=0.01)


def test_substation_in_wind_and_gusts_no_collision(planned):
    sc, traj = planned
    wind = WindConfig.from_speed(3.0, 270.0, gusts=True)
    r = fly_trajectory(Simulation.from_scenario(sc, wind=wind, seed=1), traj)
    assert r.outcome is TrajectoryOutcome.COMPLETED, r.message
    assert r.crash is None
    assert r.pos_rmse_m <= 0.15 and r.pos_max_err_m <= 0.4
    assert tilt_over_plan_deg(r, PAPER_QUAD) <= 6.0  # gusts need tilt the plan cannot know
