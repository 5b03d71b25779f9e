"""``mission fly SCENARIO --mode mission`` on real PX4 SITL: the plan goes up (mission, fence,
rally; verified by download), PX4 flies it in Mission mode to the end (every item, one photo per
POI as PX4's camera feedback reports it), returns, lands and disarms - and the flown track keeps
the safety distance - 0.3 m (issue 11) on the small site and on the substation's tight passages
(planned with ``--tracking-allowance-m auto``, PX4's measured allowance)."""

from __future__ import annotations

import json
from pathlib import Path

from conftest import SPEED_FACTOR

from mission.cli.main import main
from mission.export.paramsfile import read_params
from mission.scenario.model import Scenario

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "missions" / "small.json"
SUBSTATION = ROOT / "missions" / "substation.json"


def test_small_flown_in_mission_mode_to_the_end(px4_factory, tmp_path, capsys):
    _fly_to_the_end(SMALL, px4_factory, tmp_path, capsys)


def test_substation_flown_in_mission_mode_keeps_its_clearance(px4_factory, tmp_path, capsys):
    # 20 POIs, legs between buildings with 1.07-1.2 m to spare as planned without the
    # allowance: PX4 flew 0.51-0.94 m from them then (docs/px4.md)
    _fly_to_the_end(SUBSTATION, px4_factory, tmp_path, capsys)


def test_a_landing_px4_does_not_detect_is_recommanded_once_then_reported_not_held(
        px4_factory, tmp_path):
    # small.json's final RTL with PX4's land detector unable to confirm (LNDMC_Z_VEL_MAX 1 mm/s:
    # "vertical movement" always), as the CI substation NAV_LAND on the ground: NAV_LAND sent
    # once when overdue, then reported; never DO_SET_MODE (Hold); PX4 left landing, armed
    from pymavlink import mavutil

    sc = Scenario.from_file(SMALL)
    lat, lon, alt = (float(v) for v in sc.origin.to_geodetic([*sc.start_m, 0.0]))
    sitl = px4_factory(lat, lon, alt, params={"LNDMC_Z_VEL_MAX": 0.001})
    out = tmp_path / "out"
    rc = main(["fly", str(SMALL), "--mode", "mission", "--connect", sitl.api_url,
               "--speed", str(SPEED_FACTOR), "--out", str(out), "--quiet"])
    rep = json.loads((out / "flight" / "flight.json").read_text())
    assert rc != 0 and rep["outcome"] == "aborted", rep["reason"]
    assert rep["reason"].startswith("landing not detected"), rep["reason"]
    assert "NAV_LAND re-sent" in rep["reason"] and "landed_state 4" in rep["reason"]
    assert rep["mission"]["items_done"] == rep["mission"]["items"]  # all flown, then stuck
    assert rep["phases"][-1]["phase"] == "landing not detected"
    assert rep["vehicle_after"]["final_mode"] == "LAND" and rep["vehicle_after"]["armed"]
    tlog = mavutil.mavlink_connection(str(out / "flight" / "session.tlog"))
    ours = []
    while (m := tlog.recv_match(type="COMMAND_LONG")) is not None:
        if m.get_srcSystem() != sitl.instance + 1:  # PX4's own COMMAND_LONGs (camera) aside
            ours.append(int(m.command))
    assert ours.count(21) == 1 and 176 not in ours, ours  # NAV_LAND once, no DO_SET_MODE


def _fly_to_the_end(path, px4_factory, tmp_path, capsys):
    sc = Scenario.from_file(path)
    lat, lon, alt = (float(v) for v in sc.origin.to_geodetic([*sc.start_m, 0.0]))
    # TRIG_MODE 1: PX4's camera trigger on (SITL's TRIG_INTERFACE 3 = MAVLink), so PX4 reports
    # each photo with CAMERA_TRIGGER + CAMERA_IMAGE_CAPTURED
    sitl = px4_factory(lat, lon, alt, params={"TRIG_MODE": 1})
    out = tmp_path / "out"
    rc = main(["fly", str(path), "--mode", "mission", "--connect", sitl.api_url,
               "--speed", str(SPEED_FACTOR), "--out", str(out)])
    text = capsys.readouterr().out
    rep = json.loads((out / "flight" / "flight.json").read_text())
    texts = [t["text"] for t in rep["status_texts"]]
    # PX4's own words (its status texts and console), for a failure seen only in CI
    assert rc == 0, (rep["reason"], texts, sitl.console()[-3000:])
    assert rep["outcome"] == "completed" and rep["mode"] == "mission", rep["reason"]
    m = rep["mission"]
    plan = json.loads((out / "mission.plan").read_text())
    assert m["items"] == len(plan["mission"]["items"]) == m["items_done"]
    assert m["waypoints"] == m["waypoints_done"] > 0
    assert max(rep["mission_items_reached"]) == m["items"] - 1
    # the plan's mission.params went up first (PX4 echoed each value) and did not stop it
    want = read_params(out / "mission.params")
    setup = rep["vehicle_setup"]
    assert setup["params"] == {p.name: p.value for p in want}
    assert setup["params"]["GF_MAX_VER_DIST"] == sc.max_altitude_m
    photos = m["photos"]
    assert photos["source"] == "CAMERA_IMAGE_CAPTURED"
    assert rep["photos"] == photos["count"] == m["photo_items"] == len(sc.pois)
    assert photos["pois_photographed"] == len(sc.pois)  # one photo inside each POI's disc
    assert all(p["inside"] for p in photos["photos"])
    assert any("Landing detected" in t for t in texts)
    # disarmed as PX4's HEARTBEAT says (its "Disarmed by landing" text can come after the
    # client has seen the disarm and stopped listening)
    after = rep["vehicle_after"]
    assert after["armed"] is False and after["landed"], after
    # PX4 lands by itself here (NAV_LAND, or RTL on a closed tour), with PX4's own precision
    # (measured 0.20 m on the substation), not our 0.5 m. Return lands at home, which is
    # PX4's own estimate of the start (0.4-2.0 m off it on SITL, GNSS noise at boot): small's
    # landing is judged against home, the substation's NAV_LAND against the plan's end
    land, home = rep["landing"], rep["home"]
    if plan["mission"]["items"][-1]["command"] == 20:  # NAV_RETURN_TO_LAUNCH
        assert land["distance_to_home_m"] <= 2.0, (land, home)
        assert land["distance_to_end_m"] <= 2.0 + home["from_start_m"], (land, home)
    else:
        assert land["distance_to_end_m"] <= 2.0, (land, home)
    assert rep["final_mode"] != "UNKNOWN"
    assert rep["coverage"]["all_covered"], rep["coverage"]
    assert not rep["min_clearance"]["collision"]
    # issue 11's target for Mission mode: flown clearance >= safety distance - 0.3 m
    assert rep["min_clearance"]["distance_m"] >= sc.vehicle.safety_distance_m - 0.3
    assert f"mission items reached {m['items']} of {m['items']}" in text
