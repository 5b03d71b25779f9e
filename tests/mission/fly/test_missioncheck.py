"""The uploader's guard (``mission.fly.missioncheck``): every item checked before anything is sent.

Each hostile value of issue 12 is refused with the item and field named; the bundled plan and
PX4's own conventions (NaN params, NaN param7 of a frame-2 item) pass."""

from __future__ import annotations

import json
import math
import socket
from dataclasses import replace

import pytest
from qgc_paths import bundled

import mission.cli.main as cli
from mission.export.planbuild import PlanOptions, export_plan
from mission.export.qgcplan import QgcPlan
from mission.fly.missioncheck import MissionItemError, check_items, check_plan
from mission.mavlink.missionitem import MissionItem

LAT, LON = 225431452, 1140579486


@pytest.fixture(scope="module")
def plan() -> QgcPlan:
    sc, xy = bundled("small.json")
    return export_plan(sc, xy, options=PlanOptions(rally_xy_m=(sc.start_m,))).plan


def wp(**kw) -> MissionItem:
    base = MissionItem(0, 3, 16, 0.0, 0.5, 0.0, math.nan, LAT, LON, 5.0)
    return replace(base, **kw)


def test_bundled_plan_passes(plan):
    plans = plan.items_by_type()
    assert all(len(v) for v in plans.values())
    check_plan(plans)


@pytest.mark.parametrize("bad, field, words", [
    (wp(x=950_000_000), "x", "latitude 95 deg outside [-90, 90]"),
    (wp(x=-900_000_001), "x", "latitude"),
    (wp(x=2 ** 31 - 1), "x", "latitude"),  # PX4 ACKs this one (measured)
    (wp(x=10 ** 17), "x", "latitude 1e+10 deg"),
    (wp(y=1_800_000_001), "y", "longitude"),
    (wp(z=math.nan), "z", "altitude must be finite"),
    (wp(z=math.inf), "z", "altitude must be finite"),
    (wp(z=1e40), "z", "float32"),
    (wp(frame=1000), "frame", "not a MAV_FRAME"),
    (wp(frame=-1), "frame", "not a MAV_FRAME"),
    (wp(command=9999), "command", "not a MAV_CMD"),
    (wp(command=70000), "command", "not a MAV_CMD"),
    (wp(param2=math.inf), "param2", "must be finite"),
    (wp(param1=1e39), "param1", "float32"),
    (wp(current=2), "current", "0 or 1"),
    (wp(autocontinue=2), "autocontinue", "0 or 1"),  # PX4 would store 0 (measured)
    (MissionItem(0, 2, 2000, x=2 ** 31), "x", "int32"),
    (MissionItem(0, 2, 178, z=1e39), "z", "float32"),
])
def test_hostile_item_is_named_with_its_field(bad, field, words):
    items = [wp(command=22), wp(), bad]
    with pytest.raises(MissionItemError) as e:
        check_items(items, 0)
    msg = str(e.value)
    assert msg.startswith("mission item 2 (")
    assert f"{field} = " in msg and words in msg


def test_nan_params_and_frame2_param7_pass():
    check_items([wp(param1=math.nan, param4=math.nan),
                 MissionItem(1, 2, 2000, 0.0, 0.0, 1.0, math.nan, 0, 0, math.nan)], 0)


def test_fence_items_need_fence_commands_and_global_frames():
    good = MissionItem(0, 0, 5003, 5.0, x=LAT, y=LON, autocontinue=0, mission_type=1)
    check_items([good], 1)
    with pytest.raises(MissionItemError, match=r"fence item 0 \(NAV_WAYPOINT\): command = 16"):
        check_items([replace(good, command=16)], 1)
    with pytest.raises(MissionItemError, match=r"fence item 0 .*frame = 2: a fence item"):
        check_items([replace(good, frame=2)], 1)


def test_count_limit_and_unknown_type():
    with pytest.raises(MissionItemError, match="66000 items: MISSION_COUNT holds at most 65535"):
        check_items([wp()] * 66_000, 0)
    with pytest.raises(MissionItemError, match="mission_type = 7"):
        check_items([wp()], 7)


def _plan_file(plan: QgcPlan, tmp_path, edit) -> str:
    d = plan.to_dict()
    edit(d)
    path = tmp_path / "hostile.plan"
    path.write_text(json.dumps(d))
    return str(path)


def _wp_index(d) -> int:
    return next(k for k, it in enumerate(d["mission"]["items"]) if it["command"] == 16)


@pytest.mark.parametrize("name, edit, words", [
    ("lat 95", lambda d: d["mission"]["items"][_wp_index(d)]["params"].__setitem__(4, 95.0),
     ("latitude 95 deg", "= 95: latitude")),
    ("lat 1e10", lambda d: d["mission"]["items"][_wp_index(d)]["params"].__setitem__(4, 1e10),
     ("latitude 1e+10 deg", "= 10000000000: latitude")),
    ("alt 1e40", lambda d: d["mission"]["items"][_wp_index(d)]["params"].__setitem__(6, 1e40),
     ("z = 1e+40", "= 1e+40")),
    ("frame 1000", lambda d: d["mission"]["items"][_wp_index(d)].__setitem__("frame", 1000),
     ("frame = 1000",)),
])
def test_cli_refuses_before_sending_anything(plan, tmp_path, capsys, name, edit, words):
    path = _plan_file(plan, tmp_path, edit)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.3)
    try:
        rc = cli.main(["upload", path, "--connect", f"udpout:127.0.0.1:{sock.getsockname()[1]}",
                       "--timeout-s", "1"])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2
        # the .plan reader or the item guard, whichever sees it first: one line naming the item
        assert len(err) == 1 and "hostile.plan: mission.items[" in err[0]
        assert any(w in err[0] for w in words), err[0]
        with pytest.raises(TimeoutError):
            sock.recvfrom(4096)  # not one packet: not even a heartbeat
    finally:
        sock.close()


def test_cli_names_the_fence_field(plan, tmp_path, capsys):
    def edit(d):
        d["geoFence"]["circles"][0]["circle"]["radius"] = 1e39
    rc = cli.main(["upload", _plan_file(plan, tmp_path, edit), "--connect",
                   "udpout:127.0.0.1:9", "--timeout-s", "0.2"])
    err = capsys.readouterr().err
    assert rc == 2 and "hostile.plan: geoFence.circles[0]" in err and "1e+39" in err
    assert len(err.strip().splitlines()) == 1
