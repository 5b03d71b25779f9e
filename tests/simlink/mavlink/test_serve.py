"""The server loop over real UDP with a pymavlink client (fake autopilot, real physics)."""

from __future__ import annotations

import math

from fake_autopilot import FakeAutopilot
from pymavlink.dialects.v20 import common as m2

from mission.core.geodesy import GeoOrigin
from simlink.harness.clock import LockstepClock
from simlink.harness.serve import LinkSpec, ServeConfig, Server
from simlink.vehicle.sim import Simulation


def test_heartbeat_identifies_a_px4_quadrotor(served):
    srv, c = served
    hb = c.hello()
    assert hb.get_srcComponent() == 1
    assert hb.type == m2.MAV_TYPE_QUADROTOR and hb.autopilot == m2.MAV_AUTOPILOT_PX4
    assert hb.base_mode & 1 and not hb.base_mode & 128
    assert hb.custom_mode == 50593792  # AUTO.LOITER (Hold)
    assert hb.system_status == m2.MAV_STATE_STANDBY
    assert c.conn.flightmode == "LOITER"  # pymavlink's name for AUTO.LOITER (Hold)


def test_streams_every_telemetry_message(served):
    srv, c = served
    c.hello()
    want = {"SYS_STATUS", "EXTENDED_SYS_STATE", "ATTITUDE", "ATTITUDE_QUATERNION",
            "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "GPS_RAW_INT", "ALTITUDE", "VFR_HUD",
            "BATTERY_STATUS", "HOME_POSITION", "MISSION_CURRENT"}
    seen = {}
    import time
    deadline = time.monotonic() + 4.0
    while want - set(seen) and time.monotonic() < deadline:
        m = c.conn.recv_match(blocking=True, timeout=0.2)
        if m is not None:
            seen.setdefault(m.get_type(), m)
    assert want <= set(seen), want - set(seen)
    sys_status = seen["SYS_STATUS"]
    assert sys_status.onboard_control_sensors_health & m2.MAV_SYS_STATUS_PREARM_CHECK
    assert sys_status.onboard_control_sensors_health & m2.MAV_SYS_STATUS_SENSOR_GPS
    g = seen["GLOBAL_POSITION_INT"]
    expect = GeoOrigin(47.3977, 8.5456, 12.0).to_geodetic([5.0, 5.0, 0.0])  # NED (5,5) = ENU (5,5)
    assert abs(g.lat - expect[0] * 1e7) < 20 and abs(g.lon - expect[1] * 1e7) < 20
    assert abs(g.relative_alt) < 100
    assert seen["EXTENDED_SYS_STATE"].landed_state == m2.MAV_LANDED_STATE_ON_GROUND
    bat = seen["BATTERY_STATUS"]
    assert 14000 < sum(v for v in bat.voltages if v != 65535) < 17000
    assert seen["HOME_POSITION"].altitude == 12000


def test_commands_ack_arm_nan_params_unknown_and_wrong_target(served):
    srv, c = served
    c.hello()
    ack = c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)  # params 2..7 NaN, as MAVSDK sends
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    assert ack.target_system == 255 and ack.target_component == 190
    assert c.wait("HEARTBEAT", 3.0, lambda m: m.base_mode & 128) is not None
    ack = c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, math.nan)
    assert ack.result == m2.MAV_RESULT_DENIED
    assert c.command(31999).result == m2.MAV_RESULT_UNSUPPORTED
    assert c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, target=(7, 1), timeout_s=0.8) is None
    assert c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, target=(1, 99), timeout_s=0.8) is None
    ack = c.command(m2.MAV_CMD_DO_SET_MODE, math.nan, math.nan, math.nan)
    assert ack.result == m2.MAV_RESULT_DENIED
    assert c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, 0.0).result == 0


def test_request_message_sends_then_acks(served):
    srv, c = served
    c.hello()
    c.mav.command_long_send(1, 1, m2.MAV_CMD_REQUEST_MESSAGE, 0, 148, *[math.nan] * 6)
    av = c.wait("AUTOPILOT_VERSION")
    assert av is not None and av.capabilities & m2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert c.wait("COMMAND_ACK", cond=lambda m: m.command == 512).result == 0
    assert c.command(m2.MAV_CMD_REQUEST_MESSAGE, 242).result == 0
    assert c.command(m2.MAV_CMD_REQUEST_MESSAGE, 9999).result == m2.MAV_RESULT_DENIED
    assert c.command(m2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1, target=(0, 0)).result == 0


def test_command_int_is_handled_like_command_long(served):
    srv, c = served
    c.hello()
    c.mav.command_int_send(1, 1, m2.MAV_FRAME_GLOBAL_INT, m2.MAV_CMD_REQUEST_MESSAGE, 0, 0,
                           242, math.nan, math.nan, math.nan, 0, 0, math.nan)
    assert c.wait("HOME_POSITION") is not None
    ack = c.wait("COMMAND_ACK", cond=lambda m: m.command == m2.MAV_CMD_REQUEST_MESSAGE)
    assert ack is not None and ack.result == 0
    c.mav.command_int_send(1, 0, 0, m2.MAV_CMD_DO_SET_MODE, 0, 0, 1, 4, 6, math.nan,
                           0x7FF80000, 0x7FF80000, math.nan)  # Land; x/y "NaN" patterns
    ack = c.wait("COMMAND_ACK", cond=lambda m: m.command == m2.MAV_CMD_DO_SET_MODE)
    assert ack is not None and ack.result == 0
    assert srv.ap.mode.name == "LAND"


def test_timesync_and_ping_answered(served):
    srv, c = served
    c.hello()
    c.mav.timesync_send(0, 123456789)
    ts = c.wait("TIMESYNC", cond=lambda m: m.ts1 == 123456789)
    assert ts is not None and ts.tc1 > 0
    c.mav.ping_send(42, 7, 1, 1)
    p = c.wait("PING", cond=lambda m: m.seq == 7)
    assert p is not None and p.time_usec == 42 and (p.target_system, p.target_component) == (
        255, 190)


def test_set_message_interval_changes_the_rate(served):
    srv, c = served
    c.hello()
    ack = c.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, m2.MAVLINK_MSG_ID_ALTITUDE, -1)
    assert ack.result == 0
    assert srv.links[0].streams.interval_us(m2.MAVLINK_MSG_ID_ALTITUDE) == -1
    ack = c.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, m2.MAVLINK_MSG_ID_ALTITUDE, 500000)
    assert ack.result == 0
    assert srv.links[0].streams.interval_us(m2.MAVLINK_MSG_ID_ALTITUDE) == 500000
    mi = None
    c.mav.command_long_send(1, 1, m2.MAV_CMD_GET_MESSAGE_INTERVAL, 0,
                            m2.MAVLINK_MSG_ID_ALTITUDE, *[0] * 6)
    mi = c.wait("MESSAGE_INTERVAL")
    assert mi is not None and mi.interval_us == 500000


def test_rejection_sends_statustext(served):
    srv, c = served
    c.hello()
    c.mav.command_long_send(1, 1, m2.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, *[math.nan] * 4)
    got = {}
    for _ in range(100):
        m = c.conn.recv_match(type=["STATUSTEXT", "COMMAND_ACK"], blocking=True, timeout=0.2)
        if m is not None:
            got.setdefault(m.get_type(), m)
        if len(got) == 2:
            break
    assert got["COMMAND_ACK"].result == m2.MAV_RESULT_TEMPORARILY_REJECTED
    assert "Offboard" in got["STATUSTEXT"].text


def test_lockstep_runs_physics_without_waiting():
    sim = Simulation(start_ned_m=(0.0, 0.0, 0.0))
    ap = FakeAutopilot(sim)
    srv = Server(sim, ap, GeoOrigin(47.0, 8.0, 10.0),
                 ServeConfig(links=(LinkSpec("udpin:127.0.0.1:0"),)), clock=LockstepClock())
    try:
        srv.run_until(2.0)
        assert abs(srv.t_s - 2.0) < 1e-6 and srv.ticks == 100
        ap.arm()
        ap.takeoff(3.0)
        srv.run_until(8.0)
        assert -3.3 < sim.pos_ned_m[2] < -2.7
    finally:
        srv.stop()


def test_lockstep_with_a_real_client_is_deterministic():
    """A client and the server in one thread, no wall clock: send, then run_until (loopback UDP
    delivers at once). The way ``mission fly --sim`` can stream in simulated time."""
    import os
    from pathlib import Path

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    from mission.scenario.model import Scenario
    from simlink.harness.serve import build_server

    sc = Scenario.from_file(Path(__file__).resolve().parents[3] / "missions" / "small.json")
    finals = []
    for _ in range(2):
        srv = build_server(sc, ServeConfig(links=(LinkSpec("udpin:127.0.0.1:0"),)),
                           clock=LockstepClock())
        conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{srv.ports[0]}",
                                          source_system=255, source_component=190)
        try:
            start = srv.sim.pos_ned_m.copy()
            target = (start[0] + 3.0, start[1], -2.0)
            t = 0.0
            for k in range(400):  # 8 s of 50 Hz setpoints
                conn.mav.set_position_target_local_ned_send(
                    int(t * 1000), 1, 1, 1, 2552, *target, 0, 0, 0, 0, 0, 0, 0, 0)
                if k == 60:
                    conn.mav.command_long_send(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0)
                if k == 62:
                    conn.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
                t += 0.02
                srv.run_until(t)
            assert srv.ap.mode.name == "OFFBOARD"
            assert max(abs(a - b) for a, b in zip(srv.sim.pos_ned_m, target, strict=True)) < 0.2
            finals.append(tuple(srv.sim.pos_ned_m))
        finally:
            conn.close()
            srv.stop()
    assert finals[0] == finals[1]  # same inputs, same flight, bit for bit
