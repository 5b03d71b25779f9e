"""The site's safety net set before arming (mission.fly.sitesetup): what goes up, in which order,
and, end to end over MAVLink against the in-process simlink vehicle (127.0.0.1, lockstep), that
an OFFBOARD flight leaves on the vehicle the plan's parameters (read back by PARAM_REQUEST_READ)
and its geofence and rally items (downloaded back), set before it armed."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from mission.export.paramsfile import REAL32, Param
from mission.export.qgcplan import FencePolygon
from mission.fly.mission_client import MissionClient
from mission.fly.missioncompare import compare
from mission.fly.offboard import FlyConfig, OffboardFlight, Outcome, PreflightError
from mission.fly.session import _site_params
from mission.fly.sitesetup import ALL_TYPES, FILE_SOURCE, SAFETY_TYPES, SITE_SOURCE, SiteSetup
from mission.fly.vehicle import VehicleLink, open_connection
from mission.mavlink.vocabulary import MavCmd, MavMissionType
from mission.pipeline.run import plan
from mission.scenario.model import Scenario
from simlink.harness.inprocess import SimVehicle

MISSIONS = Path(__file__).resolve().parents[3] / "missions"
FENCE, RALLY = MavMissionType.FENCE, MavMissionType.RALLY


@pytest.fixture(scope="module")
def small():
    sc = Scenario.from_file(MISSIONS / "small.json")
    res = plan(sc)
    # a rally point 3 m east of the start, 5 m up: the plan's own rally list is empty
    lat, lon = (float(v) for v in sc.origin.to_geodetic([sc.start_m[0] + 3.0, sc.start_m[1]])[:2])
    doc = dataclasses.replace(res.qgc_plan, rally_deg=((lat, lon, 5.0),))
    return sc, res, doc


def test_offboard_uploads_the_fence_and_rally_points_only_mission_mode_the_mission_too(small):
    _sc, _res, doc = small
    off, mis = SiteSetup(doc, SAFETY_TYPES).items(), SiteSetup(doc, ALL_TYPES).items()
    assert sorted(off) == [FENCE, RALLY] and sorted(mis) == [0, FENCE, RALLY]
    assert off[FENCE] == doc.fence_items() and off[RALLY] == doc.rally_items()
    assert len(off[FENCE]) == 10 and len(off[RALLY]) == 1  # small: bounds + 3 obstacles
    assert SiteSetup(None).items() == {}  # no .plan: nothing to upload


def test_the_vehicle_params_file_overrides_the_sites_and_the_report_says_so(small):
    _sc, res, doc = small
    site = _site_params(res)
    assert [p.name for p in site] == ["GF_MAX_VER_DIST", "RTL_RETURN_ALT"]
    mine = [Param("RTL_RETURN_ALT", 12.0, REAL32), Param("MPC_XY_VEL_P_ACC", 2.0, REAL32)]
    s = SiteSetup(doc, SAFETY_TYPES, site, mine)
    assert [p.name for p in s.params] == ["GF_MAX_VER_DIST", "RTL_RETURN_ALT", "RTL_RETURN_ALT",
                                          "MPC_XY_VEL_P_ACC"]  # set in this order: the last wins
    d = s.to_dict()
    assert d["params"] == {"GF_MAX_VER_DIST": site[0].value, "RTL_RETURN_ALT": 12.0,
                           "MPC_XY_VEL_P_ACC": 2.0}
    assert d["params_from"] == {"GF_MAX_VER_DIST": SITE_SOURCE, "RTL_RETURN_ALT": FILE_SOURCE,
                                "MPC_XY_VEL_P_ACC": FILE_SOURCE}
    assert d["uploaded"] == {} and d["verified"] == ""  # nothing went up yet


class _Rig:
    """A lockstep simlink vehicle and a client link to it."""

    def __init__(self, scenario):
        self.sim = SimVehicle(scenario, None)
        self.conn = open_connection(self.sim.url)
        self.link = VehicleLink(self.conn)

    def read_param(self, name: str) -> float | None:
        """PARAM_REQUEST_READ ``name``; the vehicle's PARAM_VALUE (None: no answer in 3 s)."""
        self.link.param_values.pop(name, None)
        self.conn.mav.param_request_read_send(self.link.target_system, 1, name.encode(), -1)
        clock = self.sim.clock
        end = clock.now_s() + 3.0
        while clock.now_s() < end and name not in self.link.param_values:
            clock.sleep_until(clock.now_s() + 0.05)
            self.link.pump(clock.now_s())
        return self.link.param_values.get(name)

    def download(self, mission_type: int):
        client = MissionClient(self.conn, target_system=self.link.target_system)
        with self.sim.clock.running():
            return client.download(mission_type)

    def close(self):
        self.conn.close()
        self.sim.close()


@pytest.fixture
def rig(small):
    r = _Rig(small[0])
    yield r
    r.close()


def _fly_to_the_path(rig, sc, res, setup) -> tuple:
    """OFFBOARD with ``setup``, stopped by Ctrl-C once the timed path begins (Hold)."""
    def stop(info):
        if info.phase == "fly":
            raise KeyboardInterrupt

    flight = OffboardFlight(rig.link, sc, res.trajectory, rig.sim.clock, FlyConfig(), stop)
    flight.setup = setup
    return flight, flight.run()


def test_offboard_flight_sets_the_plans_params_and_fence_before_arming(rig, small):
    sc, res, doc = small
    site = _site_params(res)
    mine = [Param("RTL_RETURN_ALT", 12.0, REAL32)]  # --vehicle-params: overrides the site's
    assert site[1].value != 12.0
    srv = rig.sim.server
    assert srv.ap.missions.items(FENCE) == () and srv.ap.missions.items(RALLY) == ()
    _f, rec = _fly_to_the_path(rig, sc, res, SiteSetup(doc, SAFETY_TYPES, site, mine))
    assert rec.outcome is Outcome.ABORTED and "interrupted" in rec.reason  # Ctrl-C: Hold
    phases = [p for _t, p in rec.phases]
    assert phases.index("params") < phases.index("upload") < phases.index("arm")
    # what the vehicle holds, asked for over MAVLink
    assert rig.read_param("GF_MAX_VER_DIST") == pytest.approx(site[0].value)
    assert rig.read_param("RTL_RETURN_ALT") == pytest.approx(12.0)
    fence, rally = rig.download(FENCE), rig.download(RALLY)
    assert compare(doc.fence_items(), fence, FENCE) == []
    assert compare(doc.rally_items(), rally, RALLY) == []
    assert [(it.command, it.x, it.y) for it in fence] == [
        (it.command, it.x, it.y) for it in doc.fence_items()]
    assert rig.download(MavMissionType.MISSION) == []  # OFFBOARD stores no mission
    assert rec.vehicle_setup["uploaded"] == {"fence": 10, "rally": 1}
    assert rec.vehicle_setup["params"] == {"GF_MAX_VER_DIST": site[0].value,
                                           "RTL_RETURN_ALT": 12.0}
    assert rec.vehicle_setup["fence"] == "10 fence items (the plan's fence)"


def test_a_vehicle_without_room_for_the_obstacles_gets_the_inclusion_fence(rig, small):
    sc, res, doc = small
    rig.sim.server.ap.missions.capacity = 6  # the bounds (4) fit, the obstacles' shapes not
    _f, rec = _fly_to_the_path(rig, sc, res, SiteSetup(doc, SAFETY_TYPES))
    assert "interrupted" in rec.reason, rec.reason
    fence = rig.download(FENCE)
    assert [it.command for it in fence] == [MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION] * 4
    assert rec.vehicle_setup["uploaded"] == {"fence": 4, "rally": 1}
    assert "inclusion fence only" in rec.vehicle_setup["fence"]
    assert "MAV_MISSION_NO_SPACE" in rec.vehicle_setup["fence"] and "10" in \
        rec.vehicle_setup["fence"]
    assert rec.vehicle_setup["params"] == {}  # none given


def test_a_refused_fence_aborts_before_arming(rig, small):
    sc, res, doc = small
    rig.sim.server.ap.missions.capacity = 2  # not even the bounds fit
    _f, rec = _fly_to_the_path(rig, sc, res, SiteSetup(doc, SAFETY_TYPES))
    assert rec.outcome is Outcome.ABORTED
    assert rec.reason.startswith("fence and rally upload failed:"), rec.reason
    assert "MAV_MISSION_NO_SPACE" in rec.reason
    assert "arm" not in [p for _t, p in rec.phases] and not rig.sim.server.sim.armed


def _edge_distance_m(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance [m] of points ``p`` (N, 2) to the closed polygon ``poly`` (M, 2)'s edges."""
    d = np.full(len(p), np.inf)
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        ab = b - a
        t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
        d = np.minimum(d, np.linalg.norm(p - (a + t[:, None] * ab), axis=1))
    return d


def _inside(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd ray casting: which points ``p`` (N, 2) lie inside ``poly`` (M, 2)."""
    x, y = p[:, 0], p[:, 1]
    out = np.zeros(len(p), dtype=bool)
    for (x1, y1), (x2, y2) in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        crosses = (y1 > y) != (y2 > y)
        if y1 == y2:
            continue
        out ^= crosses & (x < x1 + (y - y1) * (x2 - x1) / (y2 - y1))
    return out


FENCE_MARGIN_M = 1.0
"""How far inside the inclusion fence and outside the exclusion shapes a plan stays at least [m]:
PX4 flew 1.0-1.6 m max off the timed trajectory in OFFBOARD (docs/px4.md) and breaches a fence
by the position it predicts, so the bundled plans keep more than this (measured: 3.3 m)."""


@pytest.mark.parametrize("name", ["small", "substation",
                                  pytest.param("large", marks=pytest.mark.slow)])
def test_a_bundled_plan_flies_inside_its_own_fence_from_takeoff_to_landing(name):
    """The fence goes up before arming in either mode, so the plan (takeoff at t = 0, the path,
    the landing at its end) must lie inside the inclusion polygon, outside every exclusion
    shape and under the ceiling GF_MAX_VER_DIST, or the vehicle breaches its own fence."""
    sc = Scenario.from_file(MISSIONS / f"{name}.json")
    res = plan(sc)
    traj, doc = res.trajectory, res.qgc_plan
    t = np.append(np.arange(0.0, float(traj.duration_s), 0.05), float(traj.duration_s))
    pos = np.asarray(traj.sample_many(t).pos_enu_m, dtype=float)
    xy = pos[:, :2]

    def enu(lat_lon):
        return np.array([sc.origin.to_enu(lat, lon)[:2] for lat, lon in lat_lon], dtype=float)

    inclusions = [p for p in doc.polygons if p.inclusion]
    assert len(inclusions) == 1
    bounds = enu(inclusions[0].vertices_deg)
    assert _inside(xy, bounds).all()
    assert _edge_distance_m(xy, bounds).min() >= FENCE_MARGIN_M
    for poly in (p for p in doc.polygons if not p.inclusion):
        v = enu(poly.vertices_deg)
        assert not _inside(xy, v).any()
        assert _edge_distance_m(xy, v).min() >= FENCE_MARGIN_M
    for c in doc.circles:
        assert not c.inclusion
        centre = enu([c.center_deg])[0]
        assert (np.linalg.norm(xy - centre, axis=1) - c.radius_m).min() >= FENCE_MARGIN_M
    ceiling = _site_params(res)[0]
    assert ceiling.name == "GF_MAX_VER_DIST"
    assert pos[:, 2].max() <= ceiling.value - FENCE_MARGIN_M
    assert pos[0, 2] == pytest.approx(0.0, abs=0.05) and pos[-1, 2] == pytest.approx(0.0, abs=0.05)


# ------------------------------------------------------------------ a plan outside its own fence
def _path(res):
    traj = res.trajectory
    t = np.append(np.arange(0.0, float(traj.duration_s), 0.05), float(traj.duration_s))
    return t, np.asarray(traj.sample_many(t).pos_enu_m, dtype=float)


def _square(sc, x0, y0, x1, y1):
    return tuple(tuple(float(v) for v in sc.origin.to_geodetic([x, y])[:2])
                 for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


def test_a_plan_inside_its_fence_passes_the_check(small):
    sc, res, doc = small
    SiteSetup(doc, SAFETY_TYPES, _site_params(res)).check_inside(sc.origin, *_path(res))
    SiteSetup(None).check_inside(sc.origin, *_path(res))  # no fence: nothing to breach


def test_a_plan_leaving_its_inclusion_fence_is_refused_naming_where(small):
    sc, res, doc = small
    t, pos = _path(res)
    cut = dataclasses.replace(doc, polygons=(FencePolygon(_square(sc, 0, 0, 15, 30), True),),
                              circles=())
    with pytest.raises(PreflightError, match=r"is outside the inclusion fence "
                       r"geoFence.polygons\[0\] \(the fence it uploads\)") as e:
        SiteSetup(cut, SAFETY_TYPES).check_inside(sc.origin, t, pos)
    assert pos[:, 0].max() > 15.0
    k = int(np.argmax(pos[:, 0] >= 15.0))  # the first sample past x = 15 m
    assert f"the plan at t = {t[k]:.1f} s ({pos[k, 0]:.1f}," in str(e.value)


def test_a_plan_through_an_exclusion_shape_or_over_the_ceiling_is_refused(small):
    sc, res, doc = small
    t, pos = _path(res)
    x, y = pos[len(pos) // 2, :2]  # mid-path
    block = dataclasses.replace(doc, polygons=(
        *doc.polygons, FencePolygon(_square(sc, x - 0.5, y - 0.5, x + 0.5, y + 0.5), False)))
    n = len(doc.polygons)
    where = rf"inside the exclusion shape geoFence.polygons\[{n}\]"
    with pytest.raises(PreflightError, match=where):
        SiteSetup(block, SAFETY_TYPES).check_inside(sc.origin, t, pos)
    low = [Param("GF_MAX_VER_DIST", 4.0, REAL32)]  # under the 5 m path
    with pytest.raises(PreflightError, match="above the fence ceiling GF_MAX_VER_DIST = 4 m"):
        SiteSetup(doc, SAFETY_TYPES, [], low).check_inside(sc.origin, t, pos)
    SiteSetup(doc, SAFETY_TYPES).check_inside(sc.origin, t, pos)  # --no-params: no ceiling set
    with pytest.raises(PreflightError, match="GF_MAX_VER_DIST = 4 m"):  # the file's value wins
        SiteSetup(doc, SAFETY_TYPES, _site_params(res), low).check_inside(sc.origin, t, pos)


def test_mission_fly_refuses_a_plan_outside_its_fence_before_connecting(small, tmp_path):
    from mission.fly.session import fly_config, fly_plan

    sc, res, doc = small
    cut = dataclasses.replace(doc, polygons=(FencePolygon(_square(sc, 0, 0, 15, 30), True),))
    out = tmp_path / "out"
    with pytest.raises(PreflightError, match="outside the inclusion fence"):
        fly_plan(sc, dataclasses.replace(res, qgc_plan=cut), out,
                 fly_config(sc, sim=True, speed=None), connect="udpin:127.0.0.1:9")
    assert not (out / "flight").exists()  # nothing written, nothing connected
