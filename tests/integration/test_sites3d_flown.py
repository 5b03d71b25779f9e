"""Hidden-style 3-D sites (issue 16: tall walls, low boxes, POIs from 1 to 15 m,
``mission.scenario.sitegen.random_site_3d``), planned, verified in 3-D and flown on simlink.

Each plan is judged again here against the exact prisms and POI spheres (not only through its own
``Verification``), then flown in process (``simlink fly-trajectory``'s machinery:
``simlink.vehicle.flight.fly_trajectory``) and judged as flown with the flight report's own
judges (``mission.fly.flyreport``): clearance >= safety distance less the tracking tolerance the
plan promises (``mission.timing.tracking_error``), every POI inside its sphere, the band kept on
the path leg, no collision. One site is also flown with ``mission fly --sim`` (the 50 Hz offboard
stream over MAVLink) and must report the plan's clearance and coverage.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from mission.cli.main import main
from mission.core.prisms import prism_clearance
from mission.fly.flyreport import _coverage, flown_clearance
from mission.pipeline.run import plan
from mission.scenario.model import Scenario
from mission.scenario.sitegen import random_site_3d
from mission.smooth.verify import densify
from mission.timing.tracking_error import tracking_tolerance_m
from simlink.vehicle.flight import TrajectoryOutcome, fly_trajectory
from simlink.vehicle.sim import Simulation

pytestmark = pytest.mark.slow  # four plans and flights: ~20 s; the MAVLink flight ~12 s more

SEEDS = (0, 1, 2, 3)
N_POIS = 8


@pytest.fixture(scope="module")
def flown():
    """seed -> (scenario, plan result, in-process flight result)."""
    out = {}
    for seed in SEEDS:
        sc = Scenario.from_dict(random_site_3d(seed, N_POIS), source=f"site3d-{seed}.json")
        res = plan(sc)
        out[seed] = (sc, res, fly_trajectory(Simulation.from_scenario(sc), res.trajectory))
    return out


def test_the_sites_are_hidden_style(flown):
    tops = np.array([o.top_m for sc, _, _ in flown.values() for o in sc.obstacles])
    z = np.concatenate([sc.poi_z_m for sc, _, _ in flown.values()])
    assert np.isinf(tops).any() and (tops > 20).any() and (tops <= 6).any()
    assert z.min() < 2.5 and z.max() > 13.0


@pytest.mark.parametrize("seed", SEEDS)
def test_plan_is_verified_in_3d_against_the_prisms_spheres_and_band(flown, seed):
    sc, res, _ = flown[seed]
    v = res.verification
    assert v.ok, v.failures
    path = res.path_enu_m
    assert path.shape[1] == 3
    dense = densify(path, 0.05)
    # judged again with the exact prisms, not the planner's map
    clear = prism_clearance(sc.obstacles, dense).distance_m
    assert clear.min() >= sc.vehicle.safety_distance_m
    assert clear.min() == pytest.approx(v.min_clearance_m, abs=0.01)
    assert sc.min_altitude_m <= dense[:, 2].min() and dense[:, 2].max() <= sc.max_altitude_m
    cov = _coverage(sc, dense)
    assert cov["all_covered"], cov
    # the plan's coverage margin covers the tracking tolerance: covered as flown too
    tol = tracking_tolerance_m(sc.vehicle)
    for p in sc.pois:
        assert cov["pois"][p.id]["closest_m"] <= p.radius_m - tol, p.id


def test_some_plan_climbs_over_a_low_box(flown):
    """Somewhere the 3-D path passes above a low box's footprint (over its top), which a
    walls-only plan never does."""
    over = 0
    for sc, res, _ in flown.values():
        dense = densify(res.path_enu_m, 0.05)
        for o in sc.obstacles:
            if o.height_m is not None and o.height_m <= 6.0:
                inside = o.signed_distance(dense[:, :2]) < 0
                if inside.any():
                    assert dense[inside, 2].min() >= o.height_m + sc.vehicle.safety_distance_m
                    over += 1
    assert over > 0


@pytest.mark.parametrize("seed", SEEDS)
def test_flown_in_process_as_planned(flown, seed):
    sc, res, r = flown[seed]
    assert r.outcome is TrajectoryOutcome.COMPLETED, r.message
    assert r.crash is None
    tol = tracking_tolerance_m(sc.vehicle)
    assert r.pos_max_err_m <= tol  # the cascade keeps the promise
    pos = r.log.pos_enu_m
    fc = flown_clearance(sc, pos)
    assert fc["collision"] is False and len(fc["at_m"]) == 3
    assert fc["distance_m"] >= sc.vehicle.safety_distance_m - tol
    assert fc["distance_m"] == pytest.approx(res.verification.min_clearance_m, abs=tol)
    cov = _coverage(sc, pos)
    assert cov["all_covered"], {k: p for k, p in cov["pois"].items() if not p["covered"]}
    # the band, as flown on the path leg (takeoff and landing legs aside)
    names, ends = res.trajectory.phase_names, res.trajectory.phase_end_s
    t0, t1 = ends[names.index("takeoff")], ends[names.index("path")]
    leg = (r.log.t_s >= t0) & (r.log.t_s <= t1)
    assert leg.sum() > 100
    z = pos[leg, 2]
    assert z.min() >= sc.min_altitude_m - tol and z.max() <= sc.max_altitude_m + tol
    assert r.max_tilt_deg <= sc.vehicle.max_tilt_deg


def test_mission_fly_sim_reports_the_plans_clearance_and_coverage(flown, tmp_path):
    seed = SEEDS[0]
    sc, res, _ = flown[seed]
    src = tmp_path / "site.json"
    src.write_text(json.dumps(random_site_3d(seed, N_POIS)))
    out = tmp_path / "out"
    assert main(["fly", str(src), "--sim", "--out", str(out), "--quiet"]) == 0
    rep = json.loads((out / "flight" / "flight.json").read_text())
    planned = json.loads((out / "report.json").read_text())
    assert rep["outcome"] == "completed", rep["reason"]
    tol = tracking_tolerance_m(sc.vehicle)
    # the CLI planned the same site as the API
    assert planned["min_clearance_m"] == pytest.approx(res.verification.min_clearance_m,
                                                       abs=1e-6)
    assert rep["tracking"]["max_m"] <= tol
    clear = rep["min_clearance"]
    assert not clear["collision"] and len(clear["at_m"]) == 3
    assert clear["distance_m"] >= sc.vehicle.safety_distance_m - tol
    assert clear["distance_m"] == pytest.approx(planned["min_clearance_m"], abs=tol)
    cov = rep["coverage"]
    assert cov["all_covered"] and cov["total"] == len(sc.pois) == len(planned["coverage"])
    for p in sc.pois:
        assert cov["pois"][p.id]["closest_m"] == pytest.approx(planned["coverage"][p.id],
                                                               abs=tol)


def test_pois_on_boxes_merged_into_taller_height_classes_plan_and_fly():
    """random_site_3d(5, 25): 24 box heights in 8 height classes, five POIs on top of boxes;
    one of them is nearer its class's top than the safety distance. It used to end in
    'no collision-free 3-D path' (mission.world.geodesic3d's joins measured the class's top)."""
    sc = Scenario.from_dict(random_site_3d(5, 25), source="site3d-5.json")
    assert sum(p.id.endswith("top") for p in sc.pois) >= 3
    res = plan(sc)
    assert res.verification.ok, res.verification.failures
    r = fly_trajectory(Simulation.from_scenario(sc), res.trajectory)
    assert r.outcome is TrajectoryOutcome.COMPLETED, r.message
    tol = tracking_tolerance_m(sc.vehicle)
    assert flown_clearance(sc, r.log.pos_enu_m)["distance_m"] >= sc.vehicle.safety_distance_m - tol
    assert _coverage(sc, r.log.pos_enu_m)["all_covered"]
