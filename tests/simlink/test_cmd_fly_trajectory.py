"""``simlink fly-trajectory``: exit 0 only for a completed flight, 1 crash, 2 user error."""

from __future__ import annotations

import json

from simlink.cli import main
from simlink.trajectories import hops, takeoff_circle_land


def test_completed_flight_writes_log_json_and_figure(tmp_path, capsys):
    traj = tmp_path / "trajectory.csv"
    takeoff_circle_land((5.0, 5.0, 0.0), speed_m_s=3.0, radius_m=4.0).to_csv(traj, 50)
    log = tmp_path / "flight.csv"
    rc = main(["fly-trajectory", str(traj), "--scenario", "missions/substation.json",
               "--log", str(log), "--figure", str(tmp_path / "states.png"),
               "--wind-m-s", "3", "--gusts", "--seed", "2"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert out.startswith("COMPLETED")
    assert log.exists() and (tmp_path / "states.png").exists()
    res = json.loads((tmp_path / "flight.json").read_text())
    assert res["outcome"] == "COMPLETED" and res["pos_rmse_m"] < 0.15


def test_crash_exits_1(tmp_path, capsys):
    traj = tmp_path / "trajectory.csv"
    # from the substation start straight across the site: through buildings
    hops([(5, 5, 0), (5, 5, 5), (110, 60, 5)], [3.0, 25.0]).to_csv(traj, 50)
    log = tmp_path / "flight.csv"
    rc = main(["fly-trajectory", str(traj), "--scenario", "missions/substation.json",
               "--log", str(log)])
    assert rc == 1
    assert capsys.readouterr().out.startswith("CRASHED")
    assert json.loads((tmp_path / "flight.json").read_text())["outcome"] == "CRASHED"


def test_user_errors_exit_2_without_output(tmp_path, capsys):
    bad = tmp_path / "trajectory.csv"
    bad.write_text("t_s,x_m\n0,1\n")
    log = tmp_path / "flight.csv"
    assert main(["fly-trajectory", str(bad), "--log", str(log)]) == 2
    err = capsys.readouterr().err
    assert "trajectory.csv" in err and "header" in err and "Traceback" not in err
    assert main(["fly-trajectory", str(tmp_path / "missing.csv"), "--log", str(log)]) == 2
    good = tmp_path / "good.csv"
    hops([(0, 0, 0), (0, 0, 2)], [2.0]).to_csv(good, 50)
    assert main(["fly-trajectory", str(good), "--scenario", str(tmp_path / "nope.json"),
                 "--log", str(log)]) == 2
    assert main(["fly-trajectory", str(good), "--wind-m-s", "-3"]) == 2
    assert main(["fly-trajectory", str(good), "--physics-hz", "100"]) == 2
    assert not log.exists() and not (tmp_path / "flight.json").exists()


def test_unwritable_log_exits_2(tmp_path, capsys):
    good = tmp_path / "good.csv"
    hops([(0, 0, 0), (0, 0, 2)], [2.0]).to_csv(good, 50)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rc = main(["fly-trajectory", str(good), "--log", str(blocker / "flight.csv")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "cannot write" in err and "Traceback" not in err
