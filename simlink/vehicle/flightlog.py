"""The flight log: a CSV at the control rate (ENU) and the outcome as JSON beside it.

``flight.csv`` columns::

    t_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,roll_rad,pitch_rad,yaw_rad,
    p_rad_s,q_rad_s,r_rad_s,rpm_1,rpm_2,rpm_3,rpm_4,sp_x_m,sp_y_m,sp_z_m

Positions and velocities local ENU metres about the scenario origin; roll and pitch aerospace
(right wing down, nose up positive); yaw ENU (0 = east, counter-clockwise); body rates FRD;
rotor speeds in PX4 quad-X motor order; the setpoint position of the same instant (after the
trajectory's end: its last point). ``flight.json`` (same stem) holds ``FlightResult.to_dict()``.
Both are written atomically (temporary file, then rename).
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from mission.core.atomic import write_text_atomic
from simlink.errors import TrajectoryFileError
from simlink.vehicle.flight import FlightResult, TrajectoryLog

COLUMNS = ("t_s", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "roll_rad", "pitch_rad",
           "yaw_rad", "p_rad_s", "q_rad_s", "r_rad_s", "rpm_1", "rpm_2", "rpm_3", "rpm_4",
           "sp_x_m", "sp_y_m", "sp_z_m")


def outcome_path(csv_path: str | Path) -> Path:
    """Where the outcome JSON of the log ``csv_path`` goes: same name, ``.json``."""
    return Path(csv_path).with_suffix(".json")


def write_flight_log(csv_path: str | Path, result: FlightResult) -> Path:
    """Write the log CSV and the outcome JSON beside it; returns the JSON's path."""
    fl = result.log
    table = np.column_stack([fl.t_s, fl.pos_enu_m, fl.vel_enu_m_s, fl.euler_rad,
                             fl.rates_body_rad_s, fl.motor_rpm, fl.sp_pos_enu_m])
    buf = io.StringIO()
    fmt = ["%.4f"] + ["%.4f"] * 6 + ["%.5f"] * 6 + ["%.1f"] * 4 + ["%.4f"] * 3
    np.savetxt(buf, table, fmt=fmt, delimiter=",", header=",".join(COLUMNS), comments="")
    write_text_atomic(csv_path, buf.getvalue())
    jpath = outcome_path(csv_path)
    write_text_atomic(jpath, json.dumps(result.to_dict(), indent=1) + "\n")
    return jpath


def read_flight_log(csv_path: str | Path) -> TrajectoryLog:
    """Read a log written by :func:`write_flight_log` (``sp_valid`` is all True)."""
    p = Path(csv_path)
    try:
        with p.open(encoding="utf-8") as f:
            header = f.readline().strip()
            if tuple(header.split(",")) != COLUMNS:
                raise TrajectoryFileError(f"{p.name}: line 1: header {header!r}: expected "
                                          f"{','.join(COLUMNS)}")
            a = np.loadtxt(f, delimiter=",", ndmin=2)
    except OSError as e:
        raise TrajectoryFileError(f"{p.name}: cannot read: {e}") from e
    except ValueError as e:
        raise TrajectoryFileError(f"{p.name}: malformed row: {e}") from e
    if a.shape[1] != len(COLUMNS):
        raise TrajectoryFileError(f"{p.name}: {a.shape[1]} columns, expected {len(COLUMNS)}")
    return TrajectoryLog(a[:, 0], a[:, 1:4], a[:, 4:7], a[:, 7:10], a[:, 10:13], a[:, 13:17],
                     a[:, 17:20], np.ones(len(a), dtype=bool))
