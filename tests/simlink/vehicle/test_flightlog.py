"""Flight log CSV (header, ENU, control rate) and the outcome JSON beside it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from simlink.errors import TrajectoryFileError
from simlink.vehicle.flight import fly_trajectory
from simlink.vehicle.flightlog import COLUMNS, outcome_path, read_flight_log, write_flight_log
from simlink.vehicle.sim import Simulation
from simlink.vehicle.trajectories import hops


def test_write_and_read_back(tmp_path):
    tr = hops([(2, 3, 0), (2, 3, 3), (6, 3, 3), (6, 3, 0)], [3.0, 4.0, 3.0])
    r = fly_trajectory(Simulation(start_ned_m=(3.0, 2.0, 0.0)), tr)
    path = tmp_path / "out" / "flight.csv"
    jpath = write_flight_log(path, r)
    assert jpath == outcome_path(path) == tmp_path / "out" / "flight.json"
    header = path.read_text().splitlines()[0]
    assert header.startswith("t_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,roll_rad,pitch_rad,yaw_rad")
    assert tuple(header.split(",")) == COLUMNS
    fl = read_flight_log(path)
    assert len(fl.t_s) == len(r.log.t_s)
    assert np.allclose(fl.pos_enu_m, r.log.pos_enu_m, atol=1e-4)
    assert fl.pos_enu_m[0] == pytest.approx([2, 3, 0])  # ENU: x east 2, y north 3
    assert np.max(fl.pos_enu_m[:, 2]) == pytest.approx(3.0, abs=0.1)  # z up
    assert np.allclose(np.diff(fl.t_s), 0.004, atol=1e-4)
    out = json.loads(jpath.read_text())
    assert out["outcome"] == "COMPLETED" and out["pos_rmse_m"] == pytest.approx(r.pos_rmse_m,
                                                                                 abs=1e-4)
    assert not list(tmp_path.glob("out/.*"))  # no temporary files left


def test_read_rejects_other_files(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("a,b\n1,2\n")
    with pytest.raises(TrajectoryFileError, match="header"):
        read_flight_log(p)
    with pytest.raises(TrajectoryFileError, match="cannot read"):
        read_flight_log(tmp_path / "missing.csv")
