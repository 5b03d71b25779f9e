"""Telemetry builders (NED → geodetic through the scenario origin), stream schedule, heartbeat."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as m2

from mission.core.frames import ned_to_enu
from mission.core.geodesy import GeoOrigin
from simlink.autopilot.px4_modes import FlightMode
from simlink.mavlink import telemetry as tm
from simlink.mavlink.battery import Battery
from simlink.mavlink.codec import Codec
from simlink.mavlink.heartbeat import heartbeat, statustext
from simlink.mavlink.telemetry import Snapshot, StreamScheduler, Telemetry

ORIGIN = GeoOrigin(47.3977, 8.5456, 12.0)


def _snap(pos=(3.0, -4.0, -10.0), vel=(1.0, 2.0, -0.5), yaw=0.5, mode=FlightMode.HOLD, t=12.5):
    c, s = math.cos(yaw / 2), math.sin(yaw / 2)
    return Snapshot(t, np.array(pos), np.array(vel), np.zeros(3), np.array([c, 0, 0, s]),
                    np.array([0.1, -0.2, 0.3]), (0.0, 0.0, yaw), True, mode, 2, 4, True,
                    np.array([5.0, 5.0, 0.0]), 1, 4, 0.5)


def _wire(msg):
    (m,) = Codec(255, 190).decode(Codec().encode(msg))
    return m


@settings(max_examples=50, deadline=None)
@given(n=st.floats(-2000, 2000), e=st.floats(-2000, 2000), d=st.floats(-300, 0))
def test_global_position_matches_geodesy(n, e, d):
    t = Telemetry(ORIGIN, Battery())
    s = _snap(pos=(n, e, d))
    g = _wire(t.build(tm.GLOBAL_POSITION_INT, s))
    lat, lon, alt = ORIGIN.to_geodetic(ned_to_enu([n, e, d]))
    assert abs(g.lat - lat * 1e7) <= 1 and abs(g.lon - lon * 1e7) <= 1
    assert abs(g.alt - alt * 1000) <= 1
    assert abs(g.relative_alt - (0.0 - d) * 1000) <= 1  # home z = 0


def test_each_builder_packs_and_carries_the_state():
    t = Telemetry(ORIGIN, Battery())
    s = _snap()
    for msg_id in (tm.SYS_STATUS, tm.EXTENDED_SYS_STATE, tm.ATTITUDE, tm.ATTITUDE_QUATERNION,
                   tm.LOCAL_POSITION_NED, tm.GLOBAL_POSITION_INT, tm.GPS_RAW_INT, tm.ALTITUDE,
                   tm.VFR_HUD, tm.BATTERY_STATUS, tm.HOME_POSITION, tm.MISSION_CURRENT,
                   tm.GPS_GLOBAL_ORIGIN):
        assert _wire(t.build(msg_id, s)).get_msgId() == msg_id
    lp = _wire(t.build(tm.LOCAL_POSITION_NED, s))
    assert (lp.x, lp.y, lp.z, lp.vx) == (3.0, -4.0, -10.0, 1.0) and lp.time_boot_ms == 12500
    att = _wire(t.build(tm.ATTITUDE, s))
    assert abs(att.yaw - 0.5) < 1e-6 and abs(att.rollspeed - 0.1) < 1e-6
    q = _wire(t.build(tm.ATTITUDE_QUATERNION, s))
    assert abs(q.q1 - math.cos(0.25)) < 1e-6 and abs(q.q4 - math.sin(0.25)) < 1e-6
    g = _wire(t.build(tm.GLOBAL_POSITION_INT, s))
    assert g.hdg == round(math.degrees(0.5) * 100) and g.vz == -50
    h = _wire(t.build(tm.HOME_POSITION, s))
    assert (h.x, h.y, h.z) == (5.0, 5.0, 0.0) and h.altitude == 12000
    mc = _wire(t.build(tm.MISSION_CURRENT, s))
    assert (mc.seq, mc.total, mc.mission_state) == (1, 4, 0)
    mc = _wire(t.build(tm.MISSION_CURRENT, replace(s, mission_state=3)))   # 3 active (PX4)
    assert (mc.seq, mc.total, mc.mission_state) == (1, 4, 3)
    assert t.build(tm.POSITION_TARGET_LOCAL_NED, s) is None  # not in OFFBOARD
    assert t.build(9999, s) is None


def test_battery_drains_with_power():
    b = Battery()
    v0 = b.voltage_v
    for _ in range(600):
        b.step(100.0, 1.0)  # 100 W for 10 min
    assert b.remaining < 0.75 and b.voltage_v < v0
    assert 0.4 < b.energy_j / (600 * (100 / 0.7 + 3.0)) <= 1.0001


def test_scheduler_rates_and_set_interval():
    s = StreamScheduler({tm.HEARTBEAT: 1.0, tm.ATTITUDE: 10.0})
    counts = {tm.HEARTBEAT: 0, tm.ATTITUDE: 0}
    for k in range(1000):
        for mid in s.due(k * 0.01):
            counts[mid] += 1
    assert counts == {tm.HEARTBEAT: 10, tm.ATTITUDE: 100}
    assert s.set_interval(tm.ATTITUDE, -1) and tm.ATTITUDE not in s.due(20.0)
    assert s.set_interval(tm.ALTITUDE, 200000) and s.interval_us(tm.ALTITUDE) == 200000
    assert s.set_interval(tm.ATTITUDE, 0) and s.interval_us(tm.ATTITUDE) == 100000
    assert not s.set_interval(tm.ATTITUDE, math.nan)
    assert not s.set_interval(77777, 1000)  # nothing to stream
    assert s.due(100.0)  # no burst of catch-up messages after a jump
    assert len([1 for _ in range(3) if tm.HEARTBEAT in s.due(100.0)]) == 0


def test_heartbeat_and_long_statustext():
    hb = _wire(heartbeat(FlightMode.OFFBOARD, True, 4))
    assert hb.custom_mode == 393216 and hb.base_mode & 128 and hb.base_mode & 1
    assert hb.type == 2 and hb.autopilot == 12 and hb.system_status == 4
    parts = statustext("x" * 120, m2.MAV_SEVERITY_WARNING)
    assert len(parts) == 3 and len({p.id for p in parts}) == 1 and parts[0].id != 0
    assert [p.chunk_seq for p in parts] == [0, 1, 2]
    (one,) = statustext("short")
    assert one.id == 0
