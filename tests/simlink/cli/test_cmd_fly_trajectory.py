"""``simlink fly-trajectory``: exit 0 only for a completed flight, 1 crash, 2 user error."""

from __future__ import annotations

import json

import pytest

from simlink.cli.main import main
from simlink.vehicle.trajectories import hops, takeoff_circle_land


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


# --------------------------------------------------------------- hostile trajectories (issue 12)
def _csv_with(tmp_path, row: int, col: str, value: str) -> str:
    good = tmp_path / "good.csv"
    hops([(0, 0, 0), (0, 0, 2)], [2.0]).to_csv(good, 50)
    lines = good.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[row].split(",")
    cells[header.index(col)] = value
    lines[row] = ",".join(cells)
    bad = tmp_path / "trajectory.csv"
    bad.write_text("\n".join(lines) + "\n")
    return str(bad)


@pytest.mark.parametrize(("col", "value", "needle"), [
    ("x_m", "1e308", "line 11: column x_m = 1e308: must be within +-100000"),
    ("vz_m_s", "-5e3", "column vz_m_s = -5e3: must be within +-100"),
    ("yaw_rad", "1e20", "column yaw_rad = 1e20: must be within +-10"),
    ("t_s", "1e9", "column t_s = 1e+09: the trajectory would last 1e+09 s (limit 14400 s)"),
    ("x_m", "nan", "column x_m = 'nan': must be a finite number"),
])
def test_out_of_range_setpoints_are_one_line_exit_2(tmp_path, capsys, col, value, needle):
    bad = _csv_with(tmp_path, 10, col, value)
    if col == "t_s":  # the rows after it must still increase: keep only up to it
        text = (tmp_path / "trajectory.csv").read_text().splitlines()[:11]
        (tmp_path / "trajectory.csv").write_text("\n".join(text) + "\n")
    log = tmp_path / "flight.csv"
    assert main(["fly-trajectory", bad, "--log", str(log)]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    err = cap.err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("simlink: error: trajectory.csv: ")
    assert needle in err
    assert not log.exists() and not (tmp_path / "flight.json").exists()


def test_a_nan_metric_is_never_completed():
    import dataclasses

    import numpy as np

    from simlink.vehicle.flight import TrajectoryOutcome, _result, fly_trajectory
    from simlink.vehicle.sim import Simulation

    sim = Simulation(start_ned_m=(0.0, 0.0, 0.0))
    r = fly_trajectory(sim, hops([(0, 0, 0), (0, 0, 2)], [2.0]))
    assert r.outcome is TrajectoryOutcome.COMPLETED
    pos = r.log.pos_enu_m.copy()
    pos[3, 0] = np.nan
    bad = _result(TrajectoryOutcome.COMPLETED, sim, r.planned,
                  dataclasses.replace(r.log, pos_enu_m=pos), r.flight_time_s, r.wall_time_s)
    assert bad.outcome is TrajectoryOutcome.INVALID and not bad.ok
