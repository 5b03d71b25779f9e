"""The clearance a plan guarantees includes the airframe (issue 12).

Clearances are measured from the vehicle's centre; ``vehicle.safety_distance_m`` must be at least
the airframe's radius (``AIRFRAME_RADIUS_M``, simlink's collision sphere). ``safety_distance_m: 0``
used to give a "verified" plan with 0.00 m clearance that crashed on simlink; now it is refused,
and a plan at the least allowed safety distance, through a slalom that makes it pass close, flies
on simlink without touching anything.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mission.cli.main import main
from mission.fly.flyreport import flown_clearance
from mission.pipeline.run import plan
from mission.scenario.model import Scenario
from mission.scenario.ranges import AIRFRAME_RADIUS_M
from simlink.airframe.params import PAPER_QUAD
from simlink.vehicle.flight import TrajectoryOutcome, fly_trajectory
from simlink.vehicle.sim import Simulation


def _slalom(safety: float) -> dict:
    """Four poles in a row, POIs on alternate sides of them, tight radii: the path weaves."""
    return {"name": "slalom", "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
            "bounds": {"x_min_m": 0, "x_max_m": 40, "y_min_m": 0, "y_max_m": 30},
            "altitude_m": 5, "start": {"x_m": 3, "y_m": 15}, "end": {"x_m": 37, "y_m": 15},
            "pois": [{"id": "A", "x_m": 14, "y_m": 12.5, "radius_m": 0.5},
                     {"id": "B", "x_m": 22, "y_m": 17.5, "radius_m": 0.5},
                     {"id": "C", "x_m": 30, "y_m": 12.5, "radius_m": 0.5}],
            "vehicle": {"safety_distance_m": safety},
            "obstacles": [{"id": f"P{i}", "type": "circle", "x_m": x, "y_m": 15, "radius_m": 1.5}
                          for i, x in enumerate([10, 18, 26, 34])]
            + [{"id": "W", "type": "polygon",
                "vertices_m": [[13, 13.2], [15, 13.2], [15, 14], [13, 14]]}]}


def test_simlink_collision_sphere_is_the_airframe_radius() -> None:
    assert PAPER_QUAD.collision_radius_m == AIRFRAME_RADIUS_M


@pytest.mark.parametrize("safety", [0, 0.1, 0.2499])
def test_a_safety_distance_below_the_airframe_is_refused(tmp_path, capsys, write_scenario,
                                                         safety) -> None:
    src = write_scenario(_slalom(safety), "site.json")
    out = tmp_path / "out"
    assert main(["plan", str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert (f"site.json: vehicle.safety_distance_m = {safety:g}: must be >= 0.25, the airframe's "
            "radius") in err
    assert not out.exists()


@pytest.fixture(scope="module")
def slalom_at_least_safety():
    sc = Scenario.from_dict(_slalom(AIRFRAME_RADIUS_M), source="slalom.json")
    return sc, plan(sc)


def test_least_safety_plan_flies_on_simlink_without_collision(slalom_at_least_safety) -> None:
    sc, res = slalom_at_least_safety
    v = res.verification
    assert v.ok and v.min_clearance_m >= AIRFRAME_RADIUS_M
    r = fly_trajectory(Simulation.from_scenario(sc), res.trajectory)
    assert r.outcome is TrajectoryOutcome.COMPLETED, r.message
    assert r.crash is None
    flown = flown_clearance(sc, r.log.pos_enu_m)
    assert flown["collision"] is False
    assert flown["distance_m"] >= AIRFRAME_RADIUS_M
    # the check is live: a vehicle wider than the flown clearance crashes on the same flight
    wide = dataclasses.replace(PAPER_QUAD, collision_radius_m=float(flown["distance_m"]) + 0.05)
    r2 = fly_trajectory(Simulation.from_scenario(sc, params=wide), res.trajectory)
    assert r2.outcome is TrajectoryOutcome.CRASHED and r2.crash is not None
    assert np.isfinite(r2.crash.t_s)
