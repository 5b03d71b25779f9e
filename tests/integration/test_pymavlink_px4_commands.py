"""pymavlink against simlink: DO_REPOSITION / DO_CHANGE_SPEED as PX4 answers them, PX4's mission
upload rules and ``_INT`` download frames, and MAVLink FTP's clean NAKs. Each expectation is
PX4 SITL v1.18-dev's measured answer (docs/simlink-autopilot.md, docs/simlink-mavlink.md)."""

from __future__ import annotations

import math
import os
import struct
import time

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from simlink_fixtures import serve, wait_for  # noqa: E402

pytestmark = pytest.mark.slow  # loopback flights at 4x


@pytest.fixture
def link():
    srv, _ = serve("small.json", speed=4.0)
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{srv.ports[0]}", source_system=255,
                                      source_component=190, dialect="common")
    try:
        deadline = time.monotonic() + 5.0
        while conn.wait_heartbeat(timeout=0.3) is None:
            conn.mav.heartbeat_send(6, 8, 0, 0, 0)
            assert time.monotonic() < deadline, "no heartbeat"
        yield srv, conn
    finally:
        conn.close()
        srv.stop()


def _ack(conn, cmd, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
        if m is not None and m.command == cmd:
            return m.result
    raise AssertionError(f"no COMMAND_ACK for {cmd}")


def _drain(conn, max_s=3.0):
    """Skip the telemetry queued while the test waited (bounded)."""
    deadline = time.monotonic() + max_s
    while conn.recv_match(blocking=False) is not None and time.monotonic() < deadline:
        pass


def _long(conn, cmd, *p):
    _drain(conn)
    conn.mav.command_long_send(1, 1, cmd, 0, *(list(p) + [0.0] * (7 - len(p))))
    return _ack(conn, cmd)


def _int(conn, cmd, frame, p1, p2, p3, p4, x, y, z):
    _drain(conn)
    conn.mav.command_int_send(1, 1, frame, cmd, 0, 0, p1, p2, p3, p4, x, y, z)
    return _ack(conn, cmd)


def _airborne(srv, conn, height_m=2.5):
    assert _long(conn, 400, 1) == 0
    assert _long(conn, 22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan) == 0
    wait_for(lambda: srv.ap.mode.name == "HOLD" and -srv.sim.pos_ned_m[2] > height_m - 0.8,
             20.0, what="takeoff done")


def _geo(srv, ned):
    lat, lon, alt = srv.ap.ctx.geodetic(np.asarray(ned, dtype=float))
    return lat, lon, alt


def test_reposition_holds_at_the_new_point_at_the_cruising_speed(link):
    srv, conn = link
    _airborne(srv, conn)
    start = srv.sim.pos_ned_m.copy()
    lat, lon, alt = _geo(srv, start + [30.0, 0.0, -2.5])
    # PX4: COMMAND_INT only in GLOBAL_INT; every other frame → 9, nothing moves
    for frame in (0, 3, 6, 10, 11):
        assert _int(conn, 192, frame, -1, 1, 0, math.nan, int(lat * 1e7), int(lon * 1e7),
                    alt) == 9
    assert _int(conn, 192, 5, -1, 1, 0, math.nan, int(round(lat * 1e7)),
                int(round(lon * 1e7)), alt) == 0
    peak = [0.0]

    def there():
        peak[0] = max(peak[0], float(np.linalg.norm(srv.sim.vel_ned_m_s[:2])))
        return np.linalg.norm(srv.sim.pos_ned_m - (start + [30.0, 0.0, -2.5])) < 0.3
    wait_for(there, 30.0, what="at the reposition point")
    assert srv.ap.mode.name == "HOLD"
    assert 4.5 < peak[0] < 5.6           # MPC_XY_CRUISE (PX4 measured 5.12 m/s)
    # DO_CHANGE_SPEED 2 m/s (ACCEPTED), then back: the new cruising speed (PX4: 2.16 m/s)
    assert _long(conn, 178, 1, 2.0, -1, 0) == 0
    lat0, lon0, _ = _geo(srv, start)
    assert _long(conn, 192, -1, 1, 0, math.nan, lat0, lon0, alt) == 0     # COMMAND_LONG: deg
    peak[0] = 0.0

    def back():
        peak[0] = max(peak[0], float(np.linalg.norm(srv.sim.vel_ned_m_s[:2])))
        # COMMAND_LONG carries degrees as float32: about 1 m at longitude 114 deg
        return np.linalg.norm(srv.sim.pos_ned_m[:2] - start[:2]) < 1.0 and (
            np.linalg.norm(srv.sim.vel_ned_m_s) < 0.2)
    wait_for(back, 40.0, what="back at the start")
    assert 1.7 < peak[0] < 2.4
    # without the CHANGE_MODE flag: UNSUPPORTED, but in Hold the point still moves (PX4);
    # NaN lat/lon: an altitude change only (QGroundControl's "Change altitude")
    assert _long(conn, 192, -1, 0, 0, math.nan, math.nan, math.nan, alt + 3.0) == 3
    wait_for(lambda: abs(-srv.sim.pos_ned_m[2] - (-start[2] + 5.5)) < 0.3, 20.0,
             what="3 m higher")
    assert np.linalg.norm(srv.sim.pos_ned_m[:2] - start[:2]) < 1.0


def test_reposition_outside_hold_needs_the_change_mode_flag(link):
    srv, conn = link
    _airborne(srv, conn)
    assert _long(conn, 21) == 0                                 # Land
    lat, lon, alt = _geo(srv, srv.sim.pos_ned_m + [10.0, 0.0, 0.0])
    assert _long(conn, 192, -1, 0, 0, math.nan, lat, lon, alt) == 3
    assert srv.ap.mode.name == "LAND"
    assert _long(conn, 192, -1, 1, 0, math.nan, lat, lon, alt) == 0
    assert srv.ap.mode.name == "HOLD"                           # PX4: switches to Hold


def _upload(conn, items, mtype=0):
    conn.mav.mission_count_send(1, 1, len(items), mtype)
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        m = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True,
                            timeout=0.3)
        if m is None:
            continue
        if m.get_type() == "MISSION_ACK":
            return m.type
        frame, cmd, p1, p2, p3, p4, x, y, z = items[m.seq]
        conn.mav.mission_item_int_send(1, 1, m.seq, frame, cmd, 0, 1, p1, p2, p3, p4, x, y, z,
                                       mtype)
    raise AssertionError("no MISSION_ACK")


def _download(conn, mtype=0):
    conn.mav.mission_request_list_send(1, 1, mtype)
    count = conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=3).count
    out = []
    for seq in range(count):
        conn.mav.mission_request_int_send(1, 1, seq, mtype)
        it = conn.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=3)
        out.append((it.frame, it.command))
    conn.mav.mission_ack_send(1, 1, 0, mtype)
    return out


def test_mission_upload_rules_and_int_frames_as_px4(link):
    _, conn = link
    lat, lon = 225431000, 1140579000
    tk = (3, 22, 0, 0, 0, math.nan, lat, lon, 5.0)
    wp = (3, 16, 0, 0, 0, math.nan, lat + 100, lon, 5.0)
    # measured PX4 answers: frames 3/0 come back 6/5; terrain frames refused (2); DO items and
    # NAV_DELAY only in frame 2 (else 3); CONDITION_YAW refused (3)
    assert _upload(conn, [tk, wp, (0, 16, 0, 0, 0, math.nan, lat + 200, lon, 505.0),
                          (2, 93, 3, -1, -1, -1, 0, 0, 0), (2, 178, 1, 3, -1, 0, 0, 0, 0),
                          (2, 206, 5, 0, 1, 0, 0, 0, 0), (2, 1000, -45, 0, math.nan, math.nan,
                                                          0, 0, 0)]) == 0
    assert _download(conn) == [(6, 22), (6, 16), (5, 16), (2, 93), (2, 178), (2, 206),
                               (2, 1000)]
    for bad, result in [((10, 16, 0, 0, 0, math.nan, lat, lon, 5.0), 2),
                        ((11, 16, 0, 0, 0, math.nan, lat, lon, 5.0), 2),
                        ((3, 93, 3, -1, -1, -1, 0, 0, 0), 3),
                        ((3, 178, 1, 3, -1, 0, 0, 0, 0), 3),
                        ((2, 115, 90, 30, 1, 0, 0, 0, 0), 3)]:
        assert _upload(conn, [tk, bad]) == result, bad
    assert len(_download(conn)) == 7                           # the stored mission stays
    fence = [(3, 5001, 4, 0, 0, 0, lat + a, lon + b, 0) for a, b in
             ((-1000, -1000), (-1000, 1000), (1000, 1000), (1000, -1000))]
    assert _upload(conn, fence, 1) == 0
    assert _download(conn, 1) == [(5, 5001)] * 4               # PX4: fence vertices in frame 5
    assert _upload(conn, [(3, 5100, 0, 0, 0, 0, lat + 300, lon, 10)], 2) == 0
    assert _download(conn, 2) == [(6, 5100)]


def _ftp(conn, seq, opcode, data=b""):
    payload = struct.pack("<HBBBBBBI", seq, 0, opcode, len(data), 0, 0, 0, 0) + data
    conn.mav.file_transfer_protocol_send(0, 1, 1, list(payload.ljust(251, b"\0")))
    m = conn.recv_match(type="FILE_TRANSFER_PROTOCOL", blocking=True, timeout=2.0)
    assert m is not None, f"no FTP answer to opcode {opcode}"
    p = bytes(m.payload)
    rseq, _, op, size, req = struct.unpack("<HBBBB", p[:6])
    assert rseq == seq + 1 and req == opcode and (m.target_system, m.target_component) == (
        255, 190)
    return op, p[12:12 + size]


def test_ftp_answers_at_once_as_px4(link):
    _, conn = link
    # PX4 SITL (measured): ResetSessions ACK; OpenFileRO of a missing file (MAVProxy's
    # @PARAM/param.pck, MAVSDK's component metadata) NAK FileNotFound; TerminateSession
    # without a session NAK InvalidSession; an unknown opcode NAK UnknownCommand
    assert _ftp(conn, 1, 2) == (128, b"")
    assert _ftp(conn, 2, 4, b"@PARAM/param.pck\0") == (129, bytes([10]))
    assert _ftp(conn, 3, 4, b"@MAV_COMP_ID_AUTOPILOT1/general.json\0") == (129, bytes([10]))
    assert _ftp(conn, 4, 14, b"/x\0") == (129, bytes([10]))
    assert _ftp(conn, 5, 1) == (129, bytes([4]))
    assert _ftp(conn, 6, 99) == (129, bytes([7]))
    assert _ftp(conn, 7, 3, b"/\0") == (129, bytes([6]))        # simlink: an empty directory
