"""Every geometric judge agrees in 3-D: placement, verification, the flown clearance and simlink's
collision check all measure obstacle prisms, against a closed-form box oracle (the world map is the
planner's, judged elsewhere). Thresholds as in ``test_judges``: the airframe radius, used as the
safety distance."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.core.errors import ScenarioError
from mission.core.frames import enu_to_ned
from mission.core.geometry import Polygon
from mission.fly.flyreport import _coverage, flown_clearance
from mission.scenario.model import Poi, Scenario, check_placement
from mission.scenario.ranges import AIRFRAME_RADIUS_M
from mission.smooth.verify import verify_path
from simlink.airframe.collision import CollisionChecker

T = AIRFRAME_RADIUS_M


def _site(**top) -> dict:
    d = {"name": "judges3d", "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
         "bounds": {"x_min_m": 0, "x_max_m": 40, "y_min_m": 0, "y_max_m": 30},
         "altitude_m": 5, "start": {"x_m": 1, "y_m": 1}, "end": {"x_m": 39, "y_m": 1},
         "pois": [{"id": "P", "x_m": 38, "y_m": 28}], "vehicle": {"safety_distance_m": T},
         "obstacles": [{"id": "O", "type": "polygon", "height_m": 4.0,
                        "vertices_m": [[18, 13], [22, 13], [22, 17], [18, 17]]}]}
    d.update(top)
    return d


BASE = Scenario.from_dict(_site(), source="site.json")


def _box_oracle(lo: np.ndarray, hi: np.ndarray, q: np.ndarray) -> float:
    c = np.clip(q, lo, hi)
    if np.any(c != q):
        return float(np.linalg.norm(q - c))
    return -float(min(np.min(q - lo), np.min(hi - q)))


@settings(max_examples=80, deadline=None)
@given(x0=st.floats(15, 20), y0=st.floats(10, 15), w=st.floats(0.5, 6), h=st.floats(0.5, 6),
       top=st.floats(1.0, 10.0),
       probes=st.lists(st.tuples(st.floats(12, 28), st.floats(7, 23), st.floats(2, 12)),
                       min_size=1, max_size=5))
def test_every_judge_agrees_on_random_box_prisms(x0, y0, w, h, top, probes) -> None:
    box = Polygon("O", ((x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)), height_m=top)
    sc = dataclasses.replace(BASE, obstacles=(box,))
    assert sc.is_3d
    lo, hi = np.array([x0, y0, -np.inf]), np.array([x0 + w, y0 + h, top])
    checker = CollisionChecker((box,), T)
    for qx, qy, qz in probes:
        q = np.array([qx, qy, qz])
        ref = _box_oracle(lo, hi, q)
        if abs(ref - T) < 1e-6:
            continue  # a tie at the threshold
        close = ref < T
        try:
            check_placement(dataclasses.replace(sc, pois=(Poi("Q", (qx, qy), 3.0, qz),)))
            placed = True
        except ScenarioError as e:
            assert "pois[0] (Q)" in str(e)
            placed = False
        ver = verify_path(sc, [q, q])
        flown = flown_clearance(sc, q[None])
        n_m, e_m, d_m = enu_to_ned(q)
        hit = checker.obstacle_hit(float(n_m), float(e_m), float(d_m)) is not None
        verdicts = {"placement": not placed,
                    "verification": any(i.kind == "clearance" for i in ver.issues),
                    "flown clearance": flown["collision"], "simlink collision": hit}
        assert verdicts == dict.fromkeys(verdicts, close), (box, q, ref)
        assert ver.min_clearance_m == pytest.approx(ref, abs=1e-9)
        assert flown["distance_m"] == pytest.approx(ref, abs=1e-3)  # rounded to mm


def test_flown_clearance_is_3d_over_a_low_box_and_planar_without_heights():
    track = np.array([[10.0, 15.0, 5.0], [30.0, 15.0, 5.0]])  # straight over the 4 m box at 5 m
    rep = flown_clearance(BASE, track)
    assert rep["distance_m"] == pytest.approx(1.0) and rep["collision"] is False
    assert rep["obstacle"] == "O" and len(rep["at_m"]) == 3 and rep["at_m"][2] == 5.0
    flat = Scenario.from_dict(_site(obstacles=[{k: v for k, v in _site()["obstacles"][0].items()
                                                if k != "height_m"}]))
    rep = flown_clearance(flat, track)
    assert rep["distance_m"] == pytest.approx(-2.0) and rep["collision"] is True
    assert len(rep["at_m"]) == 2  # the 2-D report, as before


def test_flown_coverage_is_a_sphere_in_3d_and_a_disc_in_2d():
    sc = Scenario.from_dict(_site(pois=[{"id": "HI", "x_m": 10, "y_m": 25, "z_m": 9.0},
                                        {"id": "LO", "x_m": 30, "y_m": 25, "z_m": 4.0}]))
    track = np.array([[5.0, 25.0, 6.0], [35.0, 25.0, 6.0]])
    cov = _coverage(sc, track)
    assert cov["pois"]["HI"]["closest_m"] == pytest.approx(3.0)
    assert cov["pois"]["HI"]["covered"] is True  # 3 m below, radius 3 m
    assert cov["pois"]["LO"]["closest_m"] == pytest.approx(2.0)
    high = _coverage(sc, track + [0.0, 0.0, 6.5])  # 12.5 m: 3.5 m above HI, 8.5 m above LO
    assert high["covered"] == 0 and high["pois"]["HI"]["closest_m"] == pytest.approx(3.5)
    flat = Scenario.from_dict(_site(pois=[{"id": "HI", "x_m": 10, "y_m": 25}],
                                    obstacles=[]))
    assert _coverage(flat, track + [0.0, 0.0, 6.5])["pois"]["HI"]["closest_m"] == 0.0
    assert math.isclose(_coverage(flat, track)["pois"]["HI"]["at_m"][0], 10.0)
