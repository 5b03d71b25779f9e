"""The uploaded fence over MAVLink: a served simlink, the fence uploaded with the project's own
mission client (MISSION_TYPE_FENCE), then OFFBOARD out of it: PX4's texts and its Hold; landed
out there, arming is refused. The numbers are PX4's, measured (docs/simlink-autopilot.md)."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as m2

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "integration"))
from simlink_fixtures import serve, wait_for  # noqa: E402
from test_pymavlink_flight import _command, _connect  # noqa: E402

from mission.fly.mission_client import MissionClient  # noqa: E402
from mission.mavlink.missionitem import MissionItem  # noqa: E402
from mission.mavlink.vocabulary import MavCmd, MavFrame, MavMissionType  # noqa: E402

pytestmark = pytest.mark.slow  # a loopback flight: ~8 s

POSITION_ONLY = 4088


def _fence_square(origin, centre_en, half_m: float) -> list[MissionItem]:
    """An inclusion square about ``centre_en`` (east, north m of the scenario origin)."""
    ce, cn = centre_en
    corners = [(ce - half_m, cn - half_m), (ce + half_m, cn - half_m),
               (ce + half_m, cn + half_m), (ce - half_m, cn + half_m)]
    out = []
    for k, (e, n) in enumerate(corners):
        lat, lon, _ = origin.to_geodetic(np.array([e, n, 0.0]))
        out.append(MissionItem(k, int(MavFrame.GLOBAL),
                               int(MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION), 4.0,
                               x=int(round(lat * 1e7)), y=int(round(lon * 1e7)),
                               autocontinue=0, mission_type=int(MavMissionType.FENCE)))
    return out


def test_offboard_out_of_the_uploaded_fence_holds_with_pxs_texts():
    srv, sc = serve("small.json", speed=4.0)
    conn = _connect(srv.ports[0])
    texts: list[str] = []
    modes: list[int] = []

    def pump(duration_s: float) -> None:
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            m = conn.recv_match(type=["STATUSTEXT", "HEARTBEAT"], blocking=True, timeout=0.05)
            if m is None or m.get_srcSystem() != 1:
                continue
            if m.get_type() == "STATUSTEXT":
                texts.append(m.text)
            elif not modes or modes[-1] != m.custom_mode:
                modes.append(m.custom_mode)

    try:
        start = srv.sim.pos_ned_m.copy()             # NED; home (the fence is about it)
        home_en = (float(start[1]), float(start[0]))
        MissionClient(conn, 1).upload(_fence_square(srv.ap.origin, home_en, 10.0),
                                      MavMissionType.FENCE)
        assert _command(conn, 400, 1, *[math.nan] * 6).result == 0
        assert _command(conn, 22, *[math.nan] * 7).result == 0    # takeoff (MIS_TAKEOFF_ALT)
        wait_for(lambda: -srv.sim.pos_ned_m[2] > 2.0, 15.0, what="takeoff")
        t0 = time.monotonic()
        entered = False
        while time.monotonic() - t0 < 12.0:          # east at 3 m/s of vehicle time, to 25 m
            east = start[1] + min(25.0, 3.0 * 4.0 * (time.monotonic() - t0))
            conn.mav.set_position_target_local_ned_send(
                0, 1, 1, m2.MAV_FRAME_LOCAL_NED, POSITION_ONLY, start[0], east, -3.0,
                0, 0, 0, 0, 0, 0, 0, 0)
            pump(0.05)
            if not entered and time.monotonic() - t0 > 0.4:
                ack = _command(conn, 176, 1, 6, 0, *[math.nan] * 4)      # OFFBOARD
                assert ack is not None and ack.result == 0
                entered = True
            if entered and modes and modes[-1] != 6 << 16 and len(modes) > 1:
                break
        pump(1.5)
        assert modes[-1] == 50593792, modes          # AUTO.LOITER: Hold (GF_ACTION 2)
        i = texts.index("Geofence: approaching or outside geofence")
        assert texts[i + 1] == "Failsafe activated"
        east_m = float(srv.sim.pos_ned_m[1] - start[1])
        # braked past the 10 m edge (PX4, a 20 m edge at 3 m/s: at most 3.6 m past, held 1.6 m
        # past); the wall-clock stream here lets the setpoint lead by more than PX4's did
        assert 10.0 < east_m < 16.0, east_m
        # land out there; arming is refused outside the fence (PX4's health check)
        assert _command(conn, 21, *[math.nan] * 7).result == 0
        wait_for(lambda: not srv.sim.armed, 30.0, what="landed and disarmed")
        assert _command(conn, 176, 1, 4, 3, *[math.nan] * 4).result == 0  # Hold
        ack = _command(conn, 400, 1, *[math.nan] * 6)
        assert ack.result == m2.MAV_RESULT_TEMPORARILY_REJECTED
        status = conn.recv_match(type="SYS_STATUS", blocking=True, timeout=3.0)
        assert status is not None
        assert not status.onboard_control_sensors_health & m2.MAV_SYS_STATUS_PREARM_CHECK
    finally:
        conn.close()
        srv.stop()
