"""A QGroundControl-like initial connect on a NORMAL (GCS) link while an API client is on the
ONBOARD link: AUTOPILOT_VERSION, the full parameter list, mission / fence / rally downloads;
a PARAM_SET from the API client reaches the GCS too."""

from __future__ import annotations

import math
import os
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as m2  # noqa: E402
from simlink_fixtures import MISSIONS, free_udp_port  # noqa: E402

from mission.scenario.model import Scenario  # noqa: E402
from simlink.harness.serve import (  # noqa: E402
    NORMAL,
    ONBOARD,
    LinkSpec,
    ServeConfig,
    build_server,  # noqa: E402
)


def _recv(conn, kind, timeout_s=2.0, cond=None):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = conn.recv_match(type=kind, blocking=True, timeout=0.2)
        if m is not None and (cond is None or cond(m)):
            return m
    return None


def test_gcs_initial_connect_and_two_links():
    api_port = free_udp_port()
    api = mavutil.mavlink_connection(f"udpin:127.0.0.1:{api_port}", source_system=245,
                                     source_component=190, dialect="common")
    cfg = ServeConfig(links=(LinkSpec(f"udpout:127.0.0.1:{api_port}", ONBOARD),
                             LinkSpec("udpin:127.0.0.1:0", NORMAL)), speed=2.0)
    srv = build_server(Scenario.from_file(MISSIONS / "small.json"), cfg).start()
    gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{srv.ports[1]}", source_system=255,
                                     source_component=190, dialect="common")
    try:
        assert api.wait_heartbeat(timeout=3) is not None  # the vehicle speaks first on udpout
        gcs.mav.heartbeat_send(6, 8, 0, 0, 0)
        assert gcs.wait_heartbeat(timeout=3) is not None
        gcs.mav.command_long_send(1, 1, 512, 0, 148, *[0] * 6)
        av = _recv(gcs, "AUTOPILOT_VERSION")
        assert av is not None and av.capabilities & m2.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE

        gcs.mav.param_request_list_send(1, 1)
        got, count = {}, None
        deadline = time.monotonic() + 5
        while (count is None or len(got) < count) and time.monotonic() < deadline:
            m = _recv(gcs, "PARAM_VALUE", 0.5)
            if m is not None:
                count = m.param_count
                got[m.param_index] = m.param_id
        assert count == len(srv.ap.params) and sorted(got) == list(range(count))

        for mtype in (0, 1, 2):
            gcs.mav.mission_request_list_send(1, 1, mtype)
            c = _recv(gcs, "MISSION_COUNT", cond=lambda m, t=mtype: m.mission_type == t)
            assert c is not None and c.count == 0

        api.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", 6.5, m2.MAV_PARAM_TYPE_REAL32)
        pv = _recv(gcs, "PARAM_VALUE", cond=lambda m: m.param_id == "MIS_TAKEOFF_ALT")
        assert pv is not None and math.isclose(pv.param_value, 6.5)
        assert _recv(api, "PARAM_VALUE", cond=lambda m: m.param_id == "MIS_TAKEOFF_ALT")
        # each link keeps its own rates: ATTITUDE 50 Hz (ONBOARD) vs 15 Hz (NORMAL)
        assert srv.links[0].streams.interval_us(30) == 20000
        assert srv.links[1].streams.interval_us(30) == 66667
    finally:
        gcs.close()
        api.close()
        srv.stop()
