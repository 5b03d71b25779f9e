"""The .plan export: QGC's fields, frames and altitude trio, WGS84 round trip, read/write round
trip, item conversion, and MAVSDK's importer accepting every bundled scenario's plan."""

from __future__ import annotations

import json
import math
import os
import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from qgc_paths import bundled

from mission.core.errors import ScenarioError
from mission.export.planbuild import (
    POI_YAW_RATE_RAD_S,
    TIGHT_MARGIN_M,
    TIGHT_SPEED_M_S,
    PlanOptions,
    export_plan,
)
from mission.export.qgcplan import (
    DO_CHANGE_SPEED,
    DO_SET_ROI_LOCATION,
    DO_SET_ROI_NONE,
    IMAGE_START_CAPTURE,
    NAV_LAND,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    QgcPlan,
)

BUNDLED = ["small.json", "substation.json", "large.json"]


@pytest.fixture(scope="module")
def exports():
    out = {}
    for name in BUNDLED:
        sc, xy = bundled(name)
        out[name] = (sc, export_plan(sc, xy, options=PlanOptions(rally_xy_m=(sc.start_m,))))
    return out


@pytest.mark.parametrize("name", BUNDLED)
def test_plan_structure(exports, name):
    sc, ex = exports[name]
    d = json.loads(ex.plan.to_json())
    assert d["fileType"] == "Plan" and d["version"] == 1
    m = d["mission"]
    assert (m["version"], m["firmwareType"], m["vehicleType"]) == (2, 12, 2)
    assert m["cruiseSpeed"] > 0 and m["hoverSpeed"] > 0
    home = sc.origin.to_enu(*m["plannedHomePosition"])
    assert np.allclose(home[:2], sc.start_m, atol=0.01)
    assert m["plannedHomePosition"][2] == pytest.approx(sc.origin.alt_amsl_m, abs=0.01)
    items = m["items"]
    cmds = [it["command"] for it in items]
    assert cmds[0] == NAV_TAKEOFF and items[0]["params"][6] == sc.altitude_m
    assert cmds[1] == DO_CHANGE_SPEED
    assert cmds[-1] == (NAV_RETURN_TO_LAUNCH if sc.closed else NAV_LAND)
    assert 115 not in cmds  # no CONDITION_YAW
    for n, it in enumerate(items, start=1):
        assert it["type"] == "SimpleItem" and it["doJumpId"] == n
        assert len(it["params"]) == 7 and isinstance(it["autoContinue"], bool)
        if it["frame"] == 3:
            assert it["AltitudeMode"] == 1 and it["Altitude"] == it["params"][6]
            assert it["AMSLAltAboveTerrain"] is None
        else:
            assert it["frame"] == 2 and "Altitude" not in it
    # one ROI before and one photo after each POI's waypoint; ROI_NONE after each POI
    # waypoint's photos: the ROI is active only on the leg into its waypoint
    n_poi_wp = sum(bool(w.poi_ids) for w in ex.route.waypoints)
    assert cmds.count(DO_SET_ROI_LOCATION) == len(sc.pois)
    assert cmds.count(IMAGE_START_CAPTURE) == len(sc.pois)
    assert cmds.count(DO_SET_ROI_NONE) == n_poi_wp
    active = False
    for k, c in enumerate(cmds):
        if c == DO_SET_ROI_LOCATION:
            active = True
        elif c == DO_SET_ROI_NONE:
            assert active and cmds[k - 1] == IMAGE_START_CAPTURE
            active = False
        elif c == NAV_WAYPOINT and active:
            assert IMAGE_START_CAPTURE in cmds[k + 1:k + 2]  # only a POI waypoint under a ROI
    assert not active
    # the speed in force on each leg: slower into a POI's waypoint (bearing rate <= half PX4's
    # yaw rate), TIGHT_SPEED_M_S on a leg keeping less than safety + TIGHT_MARGIN_M, else cruise
    cruise = items[1]["params"][1]
    safety = sc.vehicle.safety_distance_m
    speed, n_wp, roi_xy = cruise, 0, None
    wps = ex.route.waypoints
    first = 0 if wps[0].poi_ids else 1
    for it in items[2:]:
        if it["command"] == DO_CHANGE_SPEED:
            assert it["params"][1] != speed  # only where the speed changes
            speed = it["params"][1]
        elif it["command"] == DO_SET_ROI_LOCATION:
            roi_xy = sc.origin.to_enu(it["params"][4], it["params"][5])[:2]
        elif it["command"] == NAV_WAYPOINT:
            w = first + n_wp
            n_wp += 1
            if w == 0:
                continue
            if wps[w].poi_ids:
                dist = np.hypot(*(np.asarray(wps[w].xy_m) - roi_xy))
                assert 0.5 <= speed <= max(0.5, POI_YAW_RATE_RAD_S * dist + 0.01)
            elif ex.route.leg_clearance_m[w - 1] < safety + TIGHT_MARGIN_M:
                assert speed == min(cruise, TIGHT_SPEED_M_S)
            else:
                assert speed == cruise
    assert n_wp == len(wps) - first
    # photos are taken inside the POI's coverage disc (waypoint + acceptance radius)
    roi_poi = None
    for k, it in enumerate(items):
        if it["command"] == DO_SET_ROI_LOCATION:
            roi_poi = sc.origin.to_enu(it["params"][4], it["params"][5])[:2]
        if it["command"] == IMAGE_START_CAPTURE:
            wp = next(items[j] for j in range(k, 0, -1) if items[j]["command"] == NAV_WAYPOINT)
            xy = sc.origin.to_enu(wp["params"][4], wp["params"][5])[:2]
            poi = min(sc.pois, key=lambda p: np.hypot(*(np.asarray(p.xy_m) - roi_poi)))
            assert np.hypot(*(xy - poi.xy_m)) <= poi.radius_m
    # geofence: bounds inclusion polygon, one exclusion shape per obstacle (in 3-D per obstacle
    # reaching above max_altitude_m: the others are overflown)
    f = d["geoFence"]
    assert f["version"] == 2
    assert [p["inclusion"] for p in f["polygons"]][:1] == [True]
    walls = [o for o in sc.obstacles if not sc.is_3d or o.top_m >= sc.max_altitude_m]
    assert len(f["polygons"]) - 1 + len(f["circles"]) == len(walls)
    assert not any(c["inclusion"] for c in f["circles"])
    assert d["rallyPoints"]["version"] == 2 and len(d["rallyPoints"]["points"]) == 1


def test_waypoints_wgs84_round_trip_under_1cm(exports):
    sc, ex = exports["substation.json"]
    route = ex.route.xy_m
    wps = [it for it in ex.plan.items if it.command == NAV_WAYPOINT]
    enu = np.array([sc.origin.to_enu(it.params[4], it.params[5])[:2] for it in wps])
    assert np.abs(enu - route[1:]).max() < 0.01
    # the int-e7 MAVLink items too (e7 quantisation ~1.1 cm per unit, rounded)
    mi = [it for it in ex.plan.mission_items() if it.command == NAV_WAYPOINT]
    enu7 = np.array([sc.origin.to_enu(it.x * 1e-7, it.y * 1e-7)[:2] for it in mi])
    assert np.hypot(*(enu7 - route[1:]).T).max() < 0.01


@given(x=st.floats(-2000, 2000), y=st.floats(-2000, 2000))
def test_geodesy_round_trip_property(x, y):
    sc, _ = bundled("small.json")
    lat, lon, alt = sc.origin.to_geodetic(np.array([x, y, 0.0]))
    back = sc.origin.to_enu(lat, lon, alt)
    assert np.hypot(back[0] - x, back[1] - y) < 0.01


@pytest.mark.parametrize("name", BUNDLED)
def test_write_read_round_trip(exports, tmp_path, name):
    _, ex = exports[name]
    path = tmp_path / "mission.plan"
    ex.plan.write(path)
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    back = QgcPlan.read(path)
    assert back == ex.plan
    again = QgcPlan.from_items(back.home_deg, back.mission_items(), back.fence_items(),
                               back.rally_items(), cruise_speed_m_s=back.cruise_speed_m_s,
                               hover_speed_m_s=back.hover_speed_m_s)
    for a, b in zip(again.mission_items(), back.mission_items(), strict=True):
        assert a.same_as(b)
    for t in (1, 2):
        assert all(a.same_as(b) for a, b in zip(again.items_by_type()[t],
                                                back.items_by_type()[t], strict=True))


def test_flags_turn_actions_off():
    sc, xy = bundled("small.json")
    ex = export_plan(sc, xy, options=PlanOptions(roi=False, photos=False, change_speed=False,
                                                 fence=False))
    cmds = {it.command for it in ex.plan.items}
    assert cmds <= {NAV_TAKEOFF, NAV_WAYPOINT, NAV_LAND, NAV_RETURN_TO_LAUNCH}
    assert not ex.plan.polygons and not ex.plan.circles
    assert "geoFence" in ex.plan.to_dict()


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d.pop("geoFence"), "geoFence"),
    (lambda d: d.__setitem__("version", 1.5), "version"),
    (lambda d: d["mission"].__setitem__("version", 1), "mission.version"),
    (lambda d: d["mission"]["items"][0].__setitem__("params", [0] * 6), "items[0].params"),
    (lambda d: d["mission"]["items"][1].__setitem__("autoContinue", 1), "autoContinue"),
    (lambda d: d["mission"]["items"][0].__setitem__("type", "ComplexItem"), "items[0].type"),
    (lambda d: d["mission"]["items"][0].pop("Altitude"), "items[0]"),
    (lambda d: d["geoFence"]["circles"].append({"circle": {"center": [1, 2], "radius": 3}}),
     "inclusion"),
])
def test_reader_names_the_bad_field(exports, mutate, field):
    _, ex = exports["small.json"]
    d = ex.plan.to_dict()
    mutate(d)
    with pytest.raises(ScenarioError, match=field.replace("[", r"\[").replace("]", r"\]")):
        QgcPlan.from_dict(d, source="x.plan")
    with pytest.raises(ScenarioError, match="NaN"):
        QgcPlan.from_json('{"version": NaN}', source="x.plan")


# ------------------------------------------------------------------------- MAVSDK importer
@pytest.fixture(scope="module")
def mission_raw():
    os.environ.setdefault("MAVLINK20", "1")
    pytest.importorskip("mavsdk", reason="MAVSDK interop tests need mavsdk (pip install '.[test]')")
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw.mission_raw import MissionRaw
    from pymavlink.dialects.v20 import common as m2

    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    sdk.add_any_connection("raw://")
    mav = m2.MAVLink(None, srcSystem=1, srcComponent=1)
    hb = mav.heartbeat_encode(m2.MAV_TYPE_QUADROTOR, m2.MAV_AUTOPILOT_PX4, 0, 0,
                              m2.MAV_STATE_STANDBY).pack(mav)
    deadline = time.monotonic() + 10.0
    while sdk.system_count() == 0 and time.monotonic() < deadline:
        sdk.pass_received_raw_bytes(hb)
        time.sleep(0.1)
    system = sdk.first_autopilot(2.0)
    assert system is not None, "MAVSDK did not see the fed heartbeat"
    yield MissionRaw(system)
    sdk.destroy()


def _same(theirs, ours) -> None:
    assert len(theirs) == len(ours)
    for a, b in zip(theirs, ours, strict=True):
        assert (a.seq, a.frame, a.command, a.current, a.autocontinue, a.x, a.y,
                a.mission_type) == (b.seq, b.frame, b.command, b.current, b.autocontinue,
                                    b.x, b.y, b.mission_type)
        for pa, pb in ((a.param1, b.param1), (a.param2, b.param2), (a.param3, b.param3),
                       (a.param4, b.param4), (a.z, b.z)):
            assert (math.isnan(pa) and math.isnan(pb)) or pa == pytest.approx(pb, abs=1e-4)


@pytest.mark.parametrize("name", BUNDLED)
def test_mavsdk_imports_every_bundled_plan(exports, mission_raw, name):
    sc, ex = exports[name]
    data = mission_raw.import_qgroundcontrol_mission_from_string(ex.plan.to_json())
    ours = ex.plan.items_by_type()
    _same(data.mission_items, ours[0])
    _same(data.geofence_items, ours[1])
    _same(data.rally_items, ours[2])
    n_wp = len(ex.route.waypoints) - 1 + bool(ex.route.waypoints[0].poi_ids)
    n_poi_wp = sum(bool(w.poi_ids) for w in ex.route.waypoints)
    n_speed = sum(it.command == DO_CHANGE_SPEED for it in ex.plan.items)
    assert len(data.mission_items) == 1 + n_wp + 2 * len(sc.pois) + n_poi_wp + n_speed + 1
    wps = [it for it in data.mission_items if it.command == NAV_WAYPOINT]
    enu = np.array([sc.origin.to_enu(it.x * 1e-7, it.y * 1e-7)[:2] for it in wps])
    assert np.hypot(*(enu - ex.route.xy_m[-len(wps):]).T).max() < 0.01


# ------------------------------------------------------------------------- export-plan CLI
def _plan_dir(tmp_path, name="small.json"):
    sc, xy = bundled(name)
    d = tmp_path / "plan"
    d.mkdir()
    rows = ["s_m,x_m,y_m,z_m"] + [f"0,{x:.4f},{y:.4f},{sc.altitude_m}" for x, y in xy]
    (d / "path.csv").write_text("\n".join(rows) + "\n")
    return sc, d


def test_cli_export_plan(tmp_path, capsys, missions_dir):
    import mission.cli.main as cli

    sc, d = _plan_dir(tmp_path)
    rc = cli.main(["export-plan", str(d), "--scenario", str(missions_dir / "small.json"),
                   "--no-photos"])
    assert rc == 0
    plan = QgcPlan.read(d / "mission.plan")
    cmds = [it.command for it in plan.items]
    assert IMAGE_START_CAPTURE not in cmds and DO_SET_ROI_LOCATION in cmds
    assert "mission items" in capsys.readouterr().out


def test_cli_export_plan_bad_input_exit_2_no_file(tmp_path, capsys, missions_dir):
    import mission.cli.main as cli

    sc, d = _plan_dir(tmp_path)
    (d / "path.csv").write_text("s_m,x_m,y_m,z_m\n0,1,2,3\n")
    rc = cli.main(["export-plan", str(d), "--scenario", str(missions_dir / "small.json")])
    assert rc == 2
    assert "path.csv" in capsys.readouterr().err
    assert not (d / "mission.plan").exists()
    rc = cli.main(["export-plan", str(tmp_path / "nope"), "--scenario",
                   str(missions_dir / "small.json")])
    assert rc == 2
    capsys.readouterr()
    for text, needle in (("s_m,x_m,y_m,z_m\n", "need >= 2 finite rows"),  # loadtxt warned
                         ("s_m,x_m,y_m,z_m\n0,1e308,2,3\n1,1,2,3\n", "within +-100000 m"),
                         ("s_m,x_m,y_m,z_m\n0,1,2,3\n1,x,2,3\n", "cannot read")):
        (d / "path.csv").write_text(text)
        rc = cli.main(["export-plan", str(d), "--scenario", str(missions_dir / "small.json")])
        err = capsys.readouterr().err
        assert rc == 2 and len(err.splitlines()) == 1 and "path.csv" in err and needle in err
        assert not (d / "mission.plan").exists()


_deg = st.floats(-89.0, 89.0, allow_nan=False)
_num = st.floats(-1e6, 1e6, allow_nan=False, width=32)
_alt = st.floats(-1e4, 1e4, allow_nan=False, width=32)  # the reader's altitude range


@st.composite
def _plans(draw):
    from mission.export.qgcplan import FenceCircle, FencePolygon, PlanItem

    items = []
    for _ in range(draw(st.integers(0, 6))):
        positional = draw(st.booleans())
        p = [draw(_num | st.just(math.nan)) for _ in range(4)]
        if positional:
            p += [draw(_deg), draw(_deg), draw(_alt)]
            items.append(PlanItem(draw(st.sampled_from([16, 21, 22, 195])), 3, tuple(p)))
        else:
            p += [0.0, 0.0, 0.0]
            items.append(PlanItem(draw(st.sampled_from([20, 178, 197, 2000])), 2, tuple(p),
                                  draw(st.booleans())))
    polys = [FencePolygon(tuple((draw(_deg), draw(_deg)) for _ in range(draw(st.integers(3, 5)))),
                          draw(st.booleans())) for _ in range(draw(st.integers(0, 2)))]
    circles = [FenceCircle((draw(_deg), draw(_deg)), draw(st.floats(0.1, 1e4)),
                           draw(st.booleans())) for _ in range(draw(st.integers(0, 2)))]
    rally = [(draw(_deg), draw(_deg), draw(_alt)) for _ in range(draw(st.integers(0, 2)))]
    return QgcPlan(home_deg=(draw(_deg), draw(_deg), draw(_alt)), items=tuple(items),
                   polygons=tuple(polys), circles=tuple(circles), rally_deg=tuple(rally))


def _eq_nan(a, b):
    return all((math.isnan(x) and math.isnan(y)) or x == y for x, y in zip(a, b, strict=True))


@given(plan=_plans())
def test_plan_json_round_trip_property(plan):
    back = QgcPlan.from_json(plan.to_json())
    assert back.home_deg == plan.home_deg
    assert (back.polygons, back.circles, back.rally_deg) == (plan.polygons, plan.circles,
                                                              plan.rally_deg)
    assert len(back.items) == len(plan.items)
    for a, b in zip(back.items, plan.items, strict=True):
        assert (a.command, a.frame, a.autocontinue) == (b.command, b.frame, b.autocontinue)
        assert _eq_nan(a.params, b.params)
    # and through MAVLink items: fence and rally groups are rebuilt exactly (to e7)
    again = QgcPlan.from_items(back.home_deg, back.mission_items(), back.fence_items(),
                               back.rally_items())
    for t in (0, 1, 2):
        ours, theirs = again.items_by_type()[t], back.items_by_type()[t]
        assert all(a.same_as(b) for a, b in zip(ours, theirs, strict=True))
        assert len(ours) == len(theirs)


def test_pipeline_writes_a_mavsdk_importable_plan(tmp_path, mission_raw, missions_dir):
    """End to end: `plan` + `write_outputs` on the real optimiser's path -> mission.plan."""
    from mission.pipeline.run import plan, write_outputs
    from mission.scenario.model import Scenario
    from mission.smooth.verify import verify_path

    sc = Scenario.from_file(missions_dir / "small.json")
    result = plan(sc)
    write_outputs(result, tmp_path, figures=False)
    doc = QgcPlan.read(tmp_path / "mission.plan")
    data = mission_raw.import_qgroundcontrol_mission_from_string(
        (tmp_path / "mission.plan").read_text())
    _same(data.mission_items, doc.mission_items())
    _same(data.geofence_items, doc.fence_items())
    wps = [it for it in doc.items if it.command in (NAV_TAKEOFF, NAV_WAYPOINT)]
    route = np.array([sc.origin.to_enu(it.params[4], it.params[5])[:2] for it in wps])
    if sc.closed:
        route = np.vstack([route, sc.start_m])
    ver = verify_path(sc, route)  # the straight-leg route itself: clear, covering, in bounds
    assert ver.ok, ver.failures


# ------------------------------------------------- hostile .plan files (issue 12): upload --check
def _check(tmp_path, capsys, text: str) -> tuple[int, str, str]:
    from mission.cli.main import main

    p = tmp_path / "bad.plan"
    p.write_text(text, encoding="utf-8")
    rc = main(["upload", str(p), "--check"])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err.strip()


def test_upload_check_prints_what_would_be_uploaded_without_a_link(exports, tmp_path, capsys):
    _, ex = exports["small.json"]
    rc, out, err = _check(tmp_path, capsys, ex.plan.to_json())
    assert rc == 0 and err == ""
    n_fence = sum(len(p.vertices_deg) for p in ex.plan.polygons) + len(ex.plan.circles)
    assert out.splitlines()[0] == (f"bad.plan: valid; would upload {len(ex.plan.items)} mission, "
                                   f"{n_fence} fence, {len(ex.plan.rally_deg)} rally items "
                                   "(no link: --check)")
    assert len(out.splitlines()) == 2 + len(ex.plan.items) + n_fence + len(ex.plan.rally_deg)


def _item_field(k: int, key: str, value):
    return lambda d: d["mission"]["items"][k].__setitem__(key, value)


def _param(k: int, j: int, value):
    return lambda d: d["mission"]["items"][k]["params"].__setitem__(j, value)


@pytest.mark.parametrize(("mutate", "needle"), [
    (_param(2, 4, 95.0), "mission.items[2].params[4] = 95: latitude must be in [-90, 90]"),
    (_param(2, 5, 214.0), "mission.items[2].params[5] = 214: longitude must be in [-180, 180]"),
    (_param(2, 6, 1e40), "mission.items[2].params[6] = 1e+40: does not fit a MAVLink float"),
    (_param(2, 6, 5e4), "mission.items[2].params[6] = 50000: altitude must be within +-10000"),
    (_param(1, 4, 1e10), "mission.items[1].params[4] = 10000000000: does not fit MAVLink's int32"),
    (_param(0, 0, "x"), "mission.items[0].params[0] = 'x': must be a number or null"),
    (_item_field(0, "frame", 1000), "mission.items[0].frame = 1000: must be an integer in [0, 21]"),
    (_item_field(0, "command", 70000), "mission.items[0].command = 70000: must be an integer in"),
    (_item_field(0, "command", "16"), "mission.items[0].command = '16': must be an integer"),
    (lambda d: d["mission"]["plannedHomePosition"].__setitem__(0, -91),
     "mission.plannedHomePosition[0] = -91: latitude"),
    (lambda d: d["mission"].__setitem__("cruiseSpeed", 1e9), "mission.cruiseSpeed = 1000000000"),
    (lambda d: d["mission"].__setitem__("items", [d["mission"]["items"][1]] * 66_000),
     "mission.items: 66,000 items (MAVLink carries at most 65,535)"),
    (lambda d: d.__setitem__("mission", []), "mission = []: must be an object"),
    (lambda d: d.__setitem__("geoFence", {"version": 2, "polygons": 5, "circles": []}),
     "geoFence.polygons = 5: must be an array"),
    # QGroundControl's own altitude fields (SimpleMissionItem::load refuses non-numbers; it shows
    # Altitude while params[6] is what it sends)
    (_item_field(2, "Altitude", "5"), "mission.items[2].Altitude = '5': must be a number or null"),
    (_item_field(2, "AltitudeMode", None),
     "mission.items[2].AltitudeMode = None: must be a number"),
    (_item_field(2, "Altitude", 50.0), "mission.items[2].Altitude = 50: QGroundControl shows this "
                                       "altitude but params[6] = "),
])
def test_hostile_plan_fields_are_one_line_exit_2(exports, tmp_path, capsys, mutate, needle):
    _, ex = exports["small.json"]
    d = ex.plan.to_dict()
    mutate(d)
    rc, out, err = _check(tmp_path, capsys, json.dumps(d))
    assert rc == 2 and out == ""
    assert len(err.splitlines()) == 1 and err.startswith("mission: error: bad.plan: ")
    assert needle in err


def test_qgcs_altitude_fields_agreeing_or_unset_are_read(exports, tmp_path, capsys):
    _, ex = exports["small.json"]
    d = ex.plan.to_dict()
    it = d["mission"]["items"][2]
    assert it["AltitudeMode"] == 1 and it["Altitude"] == it["params"][6]
    it["Altitude"] = None  # QGC writes NaN as null
    d["mission"]["items"][0]["AltitudeMode"] = 3  # calculated above terrain: params[6] is AMSL
    d["mission"]["items"][0]["Altitude"] = 123.0
    rc, out, err = _check(tmp_path, capsys, json.dumps(d))
    assert rc == 0, err


@pytest.mark.parametrize(("text", "needle"), [
    ("[" * 20_000 + "]" * 20_000, "nested too deeply"),
    ('{"a": ' * 900 + "1" + "}" * 900, "fileType: missing required field"),
    ('{"fileType": "Plan", "fileType": "Plan"}', "fileType: duplicate key"),
    ("{", "malformed JSON at line 1"),
    ('{"version": NaN}', "NaN is not a number JSON allows"),
    ("\udcff", "cannot read"),
    ("", "malformed JSON"),
])
def test_malformed_plan_json_is_one_line_exit_2(tmp_path, capsys, text, needle):
    from mission.cli.main import main

    p = tmp_path / "bad.plan"
    p.write_bytes(text.encode("utf-8", "surrogateescape"))
    rc = main(["upload", str(p), "--check"])
    cap = capsys.readouterr()
    err = cap.err.strip()
    assert rc == 2 and cap.out == ""
    assert len(err.splitlines()) == 1 and err.startswith("mission: error: bad.plan: "), err
    assert needle in err


@pytest.mark.parametrize(("literal", "needle"), [
    ("7" * 400, "mission.items[2].params[6] = inf: must be a finite number or null"),
    ("1e999", "mission.items[2].params[6] = inf: must be a finite number or null"),
    ("-" + "9" * 5000, "mission.items[2].params[6] = -inf: must be a finite number"),
])
def test_overlong_number_literals_name_the_field(exports, tmp_path, capsys, literal, needle):
    _, ex = exports["small.json"]
    d = ex.plan.to_dict()
    d["mission"]["items"][2]["params"][6] = 123456.75  # a marker replaced by the literal
    rc, out, err = _check(tmp_path, capsys, json.dumps(d).replace("123456.75", literal))
    assert rc == 2 and out == "" and len(err.splitlines()) == 1
    assert needle in err


def test_upload_needs_a_link_or_check(exports, tmp_path, capsys):
    from mission.cli.main import main

    _, ex = exports["small.json"]
    p = tmp_path / "m.plan"
    ex.plan.write(p)
    for argv, needle in ((["upload", str(p)], "--connect URL is required (or --check"),
                         (["upload", str(p), "--check", "--start"], "--start needs a link")):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err
