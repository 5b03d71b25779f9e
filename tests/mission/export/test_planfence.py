"""A .plan's geofence decided as PX4 decides it: the shapes ANDed, the ceiling strict, home inside,
and ``mission upload`` refusing (exit 2, before any link) a plan PX4 would take and not fly."""

from __future__ import annotations

import dataclasses

import numpy as np

from mission.cli.main import main
from mission.core.geodesy import GeoOrigin
from mission.export.planfence import FenceLimits, fence_breach, plan_fence_problem
from mission.export.qgcplan import FenceCircle, FencePolygon, PlanItem, QgcPlan
from mission.fly.vehicleparams import Param
from mission.mavlink.vocabulary import MavCmd, MavFrame

ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)
REAL32 = 9


def _deg(x: float, y: float) -> tuple[float, float]:
    lat, lon, _alt = ORIGIN.to_geodetic([x, y])
    return float(lat), float(lon)


def _square(x0: float, y0: float, x1: float, y1: float, inclusion: bool = True) -> FencePolygon:
    return FencePolygon(tuple(_deg(x, y) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))),
                        inclusion)


def _item(command: int, x: float, y: float, z: float,
          frame: int = int(MavFrame.GLOBAL_RELATIVE_ALT)) -> PlanItem:
    lat, lon = _deg(x, y)
    return PlanItem(command=command, frame=frame,
                    params=(0.0, 0.0, 0.0, float("nan"), lat, lon, z), autocontinue=True)


def _plan(items, polygons=(), circles=()) -> QgcPlan:
    return QgcPlan(home_deg=(ORIGIN.lat_deg, ORIGIN.lon_deg, ORIGIN.alt_amsl_m),
                   items=tuple(items), polygons=tuple(polygons), circles=tuple(circles))


WP, ROI = int(MavCmd.NAV_WAYPOINT), int(MavCmd.DO_SET_ROI_LOCATION)


def test_the_inclusion_shapes_are_anded_as_px4_does():
    # two overlapping squares: PX4 (geofence.cpp isInsidePolygonOrCircle, checksPass &= ...)
    # allows only their intersection, x in [5, 10]
    plan = _plan([], [_square(-10, -10, 10, 10), _square(5, -10, 30, 10)])
    pts = [(7.0, 0.0, 5.0), (0.0, 0.0, 5.0), (20.0, 0.0, 5.0)]
    assert fence_breach(plan, ORIGIN, pts[:1]) is None
    hit = fence_breach(plan, ORIGIN, pts)
    assert hit is not None and hit.index == 1
    assert hit.what == "outside the inclusion fence geoFence.polygons[1]"
    assert fence_breach(plan, ORIGIN, pts[2:]).what.endswith("geoFence.polygons[0]")


def test_exclusion_shapes_circles_and_the_limits():
    plan = _plan([], [_square(-50, -50, 50, 50), _square(10, 10, 20, 20, inclusion=False)],
                 [FenceCircle(_deg(-20, -20), 5.0, False)])
    assert fence_breach(plan, ORIGIN, [(15.0, 15.0, 3.0)]).what == \
        "inside the exclusion shape geoFence.polygons[1]"
    assert fence_breach(plan, ORIGIN, [(-21.0, -19.0, 3.0)]).what == \
        "inside the exclusion shape geoFence.circles[0]"
    assert fence_breach(plan, ORIGIN, [(-26.0, -20.0, 3.0)]) is None
    # the ceiling is strict (PX4: height above home < GF_MAX_VER_DIST), 0 means none
    at = [(0.0, 0.0, 30.0)]
    assert "GF_MAX_VER_DIST = 30 m" in fence_breach(plan, ORIGIN, at, FenceLimits(30.0)).what
    assert fence_breach(plan, ORIGIN, [(0.0, 0.0, 29.9)], FenceLimits(30.0)) is None
    assert fence_breach(plan, ORIGIN, at, FenceLimits(0.0)) is None
    far = FenceLimits(0.0, 40.0)
    assert "GF_MAX_HOR_DIST = 40 m" in fence_breach(plan, ORIGIN, [(30.0, 30.0, 3.0)], far).what
    assert fence_breach(plan, ORIGIN, [(30.0, 20.0, 3.0)], far) is None
    # the last value set is the one the vehicle keeps (--vehicle-params after the site's)
    lim = FenceLimits.of([Param("GF_MAX_VER_DIST", 30.0, REAL32),
                          Param("RTL_RETURN_ALT", 12.0, REAL32),
                          Param("GF_MAX_VER_DIST", 8.0, REAL32)])
    assert lim == FenceLimits(8.0, 0.0)


def test_the_plans_own_items_are_checked_as_px4s_feasibility_check_does():
    fence = [_square(-30, -30, 30, 30)]
    ok = [_item(int(MavCmd.NAV_TAKEOFF), 0, 0, 5), _item(WP, 20, 0, 5),
          _item(ROI, 80, 0, 0),                         # an ROI may point outside
          _item(int(MavCmd.NAV_LAND), 0, 0, 0)]
    assert plan_fence_problem(_plan(ok, fence), FenceLimits(30.0)) is None
    out = [*ok[:2], _item(WP, 40, 0, 5), *ok[2:]]
    msg = plan_fence_problem(_plan(out, fence))
    assert msg is not None and msg.startswith("mission.items[2] (NAV_WAYPOINT at ")
    assert "outside the inclusion fence geoFence.polygons[0]" in msg
    assert '"Geofence violation for waypoint 3"' in msg  # PX4 counts from 1
    high = [*ok[:2], _item(WP, 10, 0, 30.0), *ok[2:]]
    assert "GF_MAX_VER_DIST = 30 m" in plan_fence_problem(_plan(high, fence), FenceLimits(30.0))
    # an AMSL waypoint is its altitude less home's
    amsl = [_item(WP, 10, 0, ORIGIN.alt_amsl_m + 31.0, frame=int(MavFrame.GLOBAL))]
    assert "GF_MAX_VER_DIST" in plan_fence_problem(_plan(amsl, fence), FenceLimits(30.0))
    # over terrain the height above home is unknown: the shapes only
    terrain = [_item(WP, 10, 0, 99.0, frame=int(MavFrame.GLOBAL_TERRAIN_ALT))]
    assert plan_fence_problem(_plan(terrain, fence), FenceLimits(30.0)) is None
    # latitude and longitude 0: PX4's "here", not a point off Africa
    here = dataclasses.replace(_item(WP, 0, 0, 5), params=(0, 0, 0, 0, 0.0, 0.0, 5.0))
    assert plan_fence_problem(_plan([here], fence)) is None


def test_a_fence_that_leaves_out_home_is_refused():
    plan = _plan([_item(WP, 20, 0, 5)], [_square(10, -10, 30, 10)])
    msg = plan_fence_problem(plan)
    assert msg is not None and msg.startswith("the planned home (plannedHomePosition) is outside "
                                              "the inclusion fence geoFence.polygons[0]")
    assert "Geofence invalid, doesn't contain Home position" in msg
    # an exclusion shape over home is dropped by PX4 just the same
    over = _plan([_item(WP, 20, 0, 5)], [_square(-5, -5, 5, 5, inclusion=False)])
    assert "inside the exclusion shape geoFence.polygons[0]" in plan_fence_problem(over)


def test_the_bundled_plans_pass(tmp_path, missions_dir):
    out = tmp_path / "small"
    assert main(["plan", str(missions_dir / "small.json"), "--out", str(out), "--quiet",
                 "--no-figures"]) == 0
    plan = QgcPlan.read(out / "mission.plan")
    assert plan.polygons and plan.circles  # the site and its obstacles: a real fence
    assert plan_fence_problem(plan, FenceLimits(30.0)) is None


def test_mission_upload_refuses_a_waypoint_outside_the_fence_before_any_link(tmp_path, capsys,
                                                                            missions_dir):
    out = tmp_path / "small"
    assert main(["plan", str(missions_dir / "small.json"), "--out", str(out), "--quiet",
                 "--no-figures"]) == 0
    plan = QgcPlan.read(out / "mission.plan")
    k = next(i for i, it in enumerate(plan.items) if it.command == WP)
    lat, lon = plan.items[k].params[4:6]
    moved = list(plan.items)
    p = list(moved[k].params)
    p[4] = lat + 0.01  # ~1.1 km north of the site
    moved[k] = dataclasses.replace(moved[k], params=tuple(p))
    bad = tmp_path / "bad.plan"
    dataclasses.replace(plan, items=tuple(moved)).write(bad)
    capsys.readouterr()
    # --check, and a real upload to a port nothing listens on: refused before connecting
    for argv in (["--check"], ["--connect", "udpout:127.0.0.1:9", "--timeout-s", "30"]):
        assert main(["upload", str(bad), "--no-params", *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err
        assert f"mission.items[{k}] (NAV_WAYPOINT" in err and "outside the inclusion fence" in err
        assert f"Geofence violation for waypoint {k + 1}" in err
    # --no-fence uploads no fence: the same plan is PX4's to fly
    assert main(["upload", str(bad), "--no-params", "--no-fence", "--check"]) == 0
    assert np.isfinite(lat)
