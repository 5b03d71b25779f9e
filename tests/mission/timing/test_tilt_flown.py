"""Tilt by default (issue 15): random sites planned with default vehicle settings fly within
the paper's 20 deg in process (``simlink fly-trajectory``'s path), with no per-site tuning.
The 20-site measurement, over MAVLink too, is ``bench/tilt.py``."""

from __future__ import annotations

import pytest

from mission.pipeline.run import plan
from mission.scenario.model import Scenario
from mission.scenario.sitegen import random_site
from simlink.vehicle.flight import fly_trajectory
from simlink.vehicle.sim import Simulation

pytestmark = pytest.mark.slow  # a plan and a closed-loop flight per site, ~10 s each


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_site_flies_within_20_deg_by_default(seed):
    sc = Scenario.from_dict(random_site(6, seed=seed), source=f"random6-{seed}")
    assert sc.vehicle.max_tilt_deg == 20.0
    traj = plan(sc).trajectory
    r = fly_trajectory(Simulation.from_scenario(sc), traj)
    assert r.ok, r.message
    assert r.max_tilt_deg <= 20.0
    assert r.pos_rmse_m <= 0.1
