"""Return over low obstacles lands home (issue 16): pymavlink flies a mission round a row of low
boxes at 3 m, sets RTL_RETURN_ALT 8 m by PARAM_SET and commands Return; simlink's vehicle climbs to
8 m, flies straight home over the 4-6 m boxes (prisms, not walls to the sky) and lands at home."""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as m2  # noqa: E402
from simlink_fixtures import upload_items, wait_for  # noqa: E402

from mission.core.frames import ned_to_enu  # noqa: E402
from mission.core.prisms import prism_clearance  # noqa: E402
from mission.scenario.model import Scenario  # noqa: E402
from simlink.harness.serve import LinkSpec, ServeConfig, build_server  # noqa: E402

pytestmark = pytest.mark.slow  # one loopback flight: about 60 s simulated

BOXES = [("low4", 20, 4.0), ("low6", 35, 6.0), ("low5", 50, 5.0)]
SITE = {
    "name": "rtl-over-boxes", "origin": {"lat_deg": 47.3977, "lon_deg": 8.5456},
    "bounds": {"x_min_m": 0, "x_max_m": 80, "y_min_m": 0, "y_max_m": 40},
    "altitude_m": 3.0, "start": {"x_m": 5, "y_m": 20},
    "pois": [{"id": "P", "x_m": 70, "y_m": 20}],
    "obstacles": [{"id": oid, "type": "polygon", "height_m": h,
                   "vertices_m": [[x, 10], [x + 5, 10], [x + 5, 30], [x, 30]]}
                  for oid, x, h in BOXES]
    + [{"id": "mast", "type": "circle", "x_m": 40, "y_m": 37, "radius_m": 1.0}],
}
ROUTE_ENU_M = [(5, 20), (12, 5), (70, 5), (70, 20)]  # round the row's south end at 3 m


def _connect(port: int):
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255,
                                      source_component=190, dialect="common")
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        conn.mav.heartbeat_send(6, 8, 0, 0, 0)
        if conn.wait_heartbeat(timeout=0.5) is not None:
            return conn
    raise AssertionError("no heartbeat")



def _items(sc: Scenario) -> list:
    out = []
    for seq, (x, y) in enumerate(ROUTE_ENU_M):
        lat, lon, _ = sc.origin.to_geodetic([x, y, 0.0])
        cmd = 22 if seq == 0 else 16  # NAV_TAKEOFF, then NAV_WAYPOINT
        out.append(m2.MAVLink_mission_item_int_message(
            1, 1, seq, 6, cmd, int(seq == 0), 1, 0, 1.0 if seq else 0, 0, math.nan,
            int(round(lat * 1e7)), int(round(lon * 1e7)), 3.0, 0))
    return out


def test_return_at_rtl_return_alt_over_low_obstacles_lands_home():
    sc = Scenario.from_dict(SITE)
    srv = build_server(sc, ServeConfig(links=(LinkSpec("udpin:127.0.0.1:0"),), speed=6.0)).start()
    conn = _connect(srv.ports[0])
    track: list[np.ndarray] = []

    def sample(pred):
        def run():
            track.append(ned_to_enu(np.array(srv.sim.pos_ned_m, dtype=float)))
            return pred()
        return run

    try:
        conn.mav.param_set_send(1, 1, b"RTL_RETURN_ALT", 8.0, m2.MAV_PARAM_TYPE_REAL32)
        pv = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=3.0)
        assert pv is not None and math.isclose(pv.param_value, 8.0)
        assert upload_items(conn, _items(sc)) == m2.MAV_MISSION_ACCEPTED
        conn.set_mode_auto()  # MISSION_START: arms and flies the route
        reached: set[int] = set()

        def at_last() -> bool:
            m = conn.recv_match(type="MISSION_ITEM_REACHED", blocking=True, timeout=0.2)
            if m is not None:
                reached.add(m.seq)
            return 3 in reached

        wait_for(sample(at_last), 60.0, what="the route's last waypoint")
        assert srv.sim.crashed is None
        conn.set_mode_rtl()
        wait_for(sample(lambda: conn.wait_heartbeat(timeout=0.3) and not conn.motors_armed()),
                 90.0, what="disarmed after Return's landing")
        assert srv.sim.crashed is None, srv.sim.crashed
        home = ned_to_enu(np.array(srv.sim.pos_ned_m, dtype=float))
        assert math.hypot(home[0] - 5.0, home[1] - 20.0) < 1.5 and abs(home[2]) < 0.05
        flown = np.array(track)
        # Return went over every box (inside its footprint, above its top), not round it
        for oid, x, h in BOXES:
            over = (flown[:, 0] > x) & (flown[:, 0] < x + 5) & (flown[:, 1] > 10) \
                & (flown[:, 1] < 30)
            assert over.any(), f"never over {oid}"
            assert np.all(flown[over, 2] > h + 0.25), oid
            assert np.all(flown[over, 2] < 9.0), oid  # at RTL_RETURN_ALT, not higher
        clear = prism_clearance(sc.obstacles, flown).distance_m
        assert np.min(clear) > 0.25  # the airframe's sphere never touched a prism
    finally:
        conn.close()
        srv.stop()
