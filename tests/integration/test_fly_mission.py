"""``mission fly --sim --mode mission``: the .plan goes up with the project's uploader and the
substation is flown in PX4 Mission mode, watched through MISSION_ITEM_REACHED, to the landing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mission.cli.main import main

pytestmark = pytest.mark.slow  # loopback flights: 48 s and 27 s

ROOT = Path(__file__).resolve().parents[2]


def test_substation_in_mission_mode(tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["fly", str(ROOT / "missions" / "substation.json"), "--sim", "--mode", "mission",
               "--out", str(out)])
    text = capsys.readouterr().out
    rep = json.loads((out / "flight" / "flight.json").read_text())
    assert rc == 0, rep["reason"]
    assert rep["outcome"] == "completed" and rep["mode"] == "mission"
    n_items = len(json.loads((out / "mission.plan").read_text())["mission"]["items"])
    assert sorted(set(rep["mission_items_reached"])) == list(range(n_items))
    assert rep["coverage"]["all_covered"], rep["coverage"]
    assert not rep["min_clearance"]["collision"] and rep["min_clearance"]["distance_m"] > 0.5
    assert rep["photos"] >= 1
    assert rep["tracking"]["measure"].startswith("distance to the planned path")
    assert rep["tracking"]["max_m"] < 3.0
    assert rep["vehicle_after"]["armed"] is False and rep["vehicle_after"]["crash"] is None
    assert "mission items reached" in text
    # the plan's fence ceiling and return height went up before arming (simlink echoed them)
    assert rep["vehicle_setup"]["params"] == {"GF_MAX_VER_DIST": 30.0, "RTL_RETURN_ALT": 16.0}


def test_ctrl_c_in_mission_mode_leaves_hold(tmp_path, monkeypatch):
    import mission.cli.cmd_fly as cmd_fly
    from mission.cli.main import build_parser
    from simlink.harness import inprocess

    out = tmp_path / "out"
    args = build_parser().parse_args(["fly", str(ROOT / "missions" / "small.json"), "--sim",
                                      "--mode", "mission", "--out", str(out), "--quiet"])

    def ctrl_c(_vehicle, info):
        if info.phase == "mission" and info.t_s >= 8.0:
            raise KeyboardInterrupt

    real = inprocess.SimVehicle
    monkeypatch.setattr(inprocess, "SimVehicle",
                        lambda sc, speed: real(sc, speed, during_flight=ctrl_c))
    assert cmd_fly.run(args) == 1
    rep = json.loads((out / "flight" / "flight.json").read_text())
    assert rep["outcome"] == "aborted" and "Ctrl-C" in rep["reason"]
    assert rep["vehicle_after"]["final_mode"] == "HOLD" and rep["vehicle_after"]["armed"]
    assert rep["mission_items_reached"]  # it was under way
