"""pymavlink's mavutil flies simlink: wait_heartbeat, set_mode by name, arducopter-style arming,
MISSION_START / RTL commands, a mission upload by hand, and MAVLink 2 signing on both sides."""

from __future__ import annotations

import math
import os
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as m2  # noqa: E402
from simlink_fixtures import serve, upload_items, wait_for  # noqa: E402

KEY = bytes(range(32))


def _connect(port, key=None):
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255,
                                      source_component=190, dialect="common")
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True)
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:  # udpout: speak first so the vehicle knows the peer
        conn.mav.heartbeat_send(6, 8, 0, 0, 0)
        if conn.wait_heartbeat(timeout=0.5) is not None:
            return conn
    raise AssertionError("no heartbeat")


def _ack(conn, cmd, timeout_s=2.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
        if m is not None and m.command == cmd:
            return m
    return None


def _command(conn, cmd, *params, tries=3, timeout_s=1.0):
    """COMMAND_LONG as the MAVLink command protocol does it: resend (confirmation + 1) until a
    COMMAND_ACK for ``cmd`` arrives; the ACK or None. ``params`` are param1..param7."""
    for confirmation in range(tries):
        conn.mav.command_long_send(1, 1, cmd, confirmation, *params)
        ack = _ack(conn, cmd, timeout_s)
        if ack is not None:
            return ack
    return None


def _mode(conn, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
    return conn.flightmode


def _wait_mode(conn, name, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.3)
        if hb is not None and hb.get_srcSystem() == 1 and conn.flightmode == name:
            return True
    raise AssertionError(f"mode {name} not reached (now {conn.flightmode})")


def _rel_alt_m(conn):
    m = conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=1.0)
    return None if m is None else m.relative_alt / 1000.0



def test_pymavlink_modes_arming_takeoff_rtl():
    srv, sc = serve("small.json", speed=4.0)
    conn = _connect(srv.ports[0])
    try:
        assert conn.target_system == 1
        hb = conn.messages["HEARTBEAT"]
        assert hb.autopilot == m2.MAV_AUTOPILOT_PX4 and conn.flightmode == "LOITER"
        conn.arducopter_arm()
        assert _ack(conn, 400).result == 0
        wait_for(lambda: conn.wait_heartbeat(timeout=0.5) and conn.motors_armed(), 3.0,
                 what="motors_armed")
        conn.set_mode("TAKEOFF")
        assert _ack(conn, 176).result == 0
        wait_for(lambda: (a := _rel_alt_m(conn)) is not None and a > 2.3, 15.0,
                 what="climb to MIS_TAKEOFF_ALT")
        _wait_mode(conn, "LOITER", 10.0)
        conn.set_mode("OFFBOARD")  # no setpoints streaming: refused, with a STATUSTEXT
        assert _ack(conn, 176).result == m2.MAV_RESULT_TEMPORARILY_REJECTED
        conn.mav.command_long_send(1, 0, 400, 0, 0, *[0] * 6)  # disarm in the air: refused
        assert _ack(conn, 400).result == m2.MAV_RESULT_TEMPORARILY_REJECTED
        conn.set_mode_rtl()  # NAV_RETURN_TO_LAUNCH (20)
        assert _ack(conn, 20).result == 0
        _wait_mode(conn, "RTL", 3.0)
        wait_for(lambda: conn.wait_heartbeat(timeout=0.5) and not conn.motors_armed(), 60.0,
                 what="auto-disarm after RTL landing")
        assert srv.sim.crashed is None
    finally:
        conn.close()
        srv.stop()


def test_pymavlink_mission_start_flies_uploaded_mission():
    srv, sc = serve("small.json", speed=5.0)
    conn = _connect(srv.ports[0])
    try:
        lat, lon, _ = sc.origin.to_geodetic([sc.start_m[0], sc.start_m[1], 0.0])
        items = [m2.MAVLink_mission_item_int_message(1, 1, 0, 6, 22, 1, 1, 0, 0, 0, math.nan,
                                                     int(lat * 1e7), int(lon * 1e7), 4.0, 0),
                 m2.MAVLink_mission_item_int_message(1, 1, 1, 6, 16, 0, 1, 0, 1.0, 0, math.nan,
                                                     int((lat + 6e-5) * 1e7), int(lon * 1e7),
                                                     4.0, 0),
                 m2.MAVLink_mission_item_int_message(1, 1, 2, 2, 2000, 0, 1, 0, 0, 1, 0, 0, 0,
                                                     0.0, 0),  # IMAGE_START_CAPTURE: 1 photo
                 m2.MAVLink_mission_item_int_message(1, 1, 3, 6, 21, 0, 1, 0, 0, 0, math.nan,
                                                     int((lat + 6e-5) * 1e7), int(lon * 1e7),
                                                     0.0, 0)]
        assert upload_items(conn, items) == m2.MAV_MISSION_ACCEPTED
        conn.set_mode_auto()  # MISSION_START (300): switches to MISSION and arms
        assert _ack(conn, 300).result == 0
        reached = set()
        deadline = time.monotonic() + 40
        while time.monotonic() < deadline and 3 not in reached:
            m = conn.recv_match(type="MISSION_ITEM_REACHED", blocking=True, timeout=0.5)
            if m is not None:
                reached.add(m.seq)
        assert {0, 1, 2, 3} <= reached
        (photo,) = srv.photos
        assert photo.seq == 2 and 3.0 < photo.rel_alt_m < 5.0
        wait_for(lambda: conn.wait_heartbeat(timeout=0.5) and not conn.motors_armed(), 20.0,
                 what="disarmed after the mission's landing")
        north = srv.sim.pos_ned_m[0] - sc.start_m[1]
        assert 6.0 < north < 7.5  # landed where the LAND item is (6e-5 deg ~ 6.7 m north)
    finally:
        conn.close()
        srv.stop()


@pytest.mark.parametrize("client_key", [KEY, None, bytes(32 * [7])])
def test_signing_required(client_key):
    """With --signing-key the vehicle signs everything and obeys only correctly signed
    commands; an unsigned client still hears it but is ignored; a wrong key hears nothing."""
    srv, _ = serve("small.json", speed=2.0, signing_key=KEY)
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{srv.ports[0]}", source_system=255,
                                      source_component=190, dialect="common")
    if client_key is not None:
        conn.setup_signing(client_key, sign_outgoing=True)
    try:
        heard = None
        deadline = time.monotonic() + 2.0
        while heard is None and time.monotonic() < deadline:
            conn.mav.heartbeat_send(6, 8, 0, 0, 0)
            heard = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.3)
        conn.mav.command_long_send(1, 1, 400, 0, 1, *[0] * 6)
        ack = _ack(conn, 400, 1.0)
        link = srv.links[0]
        if client_key == KEY:
            assert heard is not None and conn.mav.signing.goodsig_count > 0
            assert ack is not None and ack.result == 0 and srv.sim.armed
        elif client_key is None:
            assert heard is not None  # signed packets are readable without the key
            assert ack is None and not srv.sim.armed
            assert link.codec.rejected_unsigned > 0
        else:
            assert heard is None and ack is None and not srv.sim.armed
    finally:
        conn.close()
        srv.stop()
