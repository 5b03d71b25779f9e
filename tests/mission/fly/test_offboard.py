"""The offboard streamer against the in-process simlink vehicle in lockstep (127.0.0.1 only):
pre-flight refusals before arming, Ctrl-C -> Hold, link cut -> vehicle failsafe, the pilot
leaving OFFBOARD, the tracking limit; setpoint content (ENU -> NED), timing, mode names."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.core.frames import enu_to_ned, yaw_enu_to_ned
from mission.fly.offboard import (
    FlyConfig,
    FlyConfigError,
    OffboardFlight,
    Outcome,
    PreflightError,
    SetpointTiming,
)
from mission.fly.vehicle import VehicleLink, open_connection
from mission.mavlink.tlog import TlogWriter
from mission.mavlink.vocabulary import px4_mode_name
from mission.pipeline.run import plan
from mission.scenario.model import Scenario
from simlink.harness.inprocess import SimVehicle

MISSIONS = Path(__file__).resolve().parents[3] / "missions"


@pytest.fixture(scope="module")
def small():
    sc = Scenario.from_file(MISSIONS / "small.json")
    return sc, plan(sc).trajectory


class _Rig:
    """A lockstep simlink vehicle and a client link to it."""

    def __init__(self, scenario, tlog=None):
        self.sim = SimVehicle(scenario, None)
        self.conn = open_connection(self.sim.url)
        self.link = VehicleLink(self.conn, tlog=tlog)

    def fly(self, scenario, traj, config=None, progress=None):
        return OffboardFlight(self.link, scenario, traj, self.sim.clock, config or FlyConfig(),
                              progress).run()

    def close(self):
        self.conn.close()
        self.sim.close()


@pytest.fixture
def rig(small):
    r = _Rig(small[0])
    yield r
    r.close()


def _moved(sc: Scenario, dx_m: float) -> Scenario:
    return dataclasses.replace(sc, start_m=(sc.start_m[0] + dx_m, sc.start_m[1]))


def test_home_far_from_the_scenario_start_is_refused_before_arming(rig, small):
    sc, traj = small
    with pytest.raises(PreflightError, match=r"home position is 40\.0 m from the scenario start"):
        rig.fly(_moved(sc, 40.0), traj)
    assert not rig.sim.server.sim.armed
    assert rig.sim.server.ap.mode.name == "HOLD"
    assert rig.sim.server.sim.pos_ned_m[2] == pytest.approx(0.0, abs=0.05)


def test_within_tolerance_passes_preflight_but_an_armed_vehicle_is_refused(rig, small):
    sc, traj = small
    rig.sim.server.ap.arm(False)
    rig.sim.clock.sleep_until(rig.sim.clock.now_s() + 1.0)
    with pytest.raises(PreflightError, match="already armed"):
        rig.fly(_moved(sc, 1.0), traj)


def test_a_low_battery_is_refused_before_arming(rig, small):
    sc, traj = small
    bat = rig.sim.server.battery
    bat.consumed_mah = 0.8 * bat.params.capacity_mah  # 20 % left; the plan needs 23 %
    rig.sim.clock.sleep_until(rig.sim.clock.now_s() + 2.5)  # a BATTERY_STATUS goes out
    with pytest.raises(PreflightError, match=r"battery remaining = 20 %: the plan needs 23 %"):
        rig.fly(sc, traj)
    assert not rig.sim.server.sim.armed


def test_ctrl_c_mid_flight_leaves_the_vehicle_in_hold(rig, small):
    sc, traj = small

    def interrupt(info):
        if info.phase == "fly" and info.t_s >= 6.0:
            raise KeyboardInterrupt

    rec = rig.fly(sc, traj, progress=interrupt)
    assert rec.outcome is Outcome.ABORTED
    assert "interrupted" in rec.reason and "in Hold" in rec.reason
    srv = rig.sim.server
    assert srv.ap.mode.name == "HOLD" and srv.sim.armed and not srv.ap.landed
    assert rec.final_mode == "HOLD"
    assert 5.9 <= rec.t_stream_end_s - rec.t_stream_start_s <= 7.0


def test_link_cut_ends_in_the_vehicle_failsafe_without_hanging(rig, small):
    sc, traj = small
    cut = {"done": False}

    def cutter(info):
        if info.phase == "fly" and info.t_s >= 8.0 and not cut["done"]:
            cut["done"] = True
            rig.sim.cut_link()

    rec = rig.fly(sc, traj, progress=cutter)
    assert rec.outcome is Outcome.ABORTED
    assert rec.reason.startswith("link lost: no heartbeat")
    flown = rec.t_stream_end_s - rec.t_stream_start_s
    assert 8.0 + 2.0 <= flown <= 8.0 + FlyConfig().link_timeout_s + 1.5
    rig.sim.settle(60.0)
    facts = rig.sim.facts()
    assert facts["failsafes"] and facts["failsafes"][0]["reason"] == "offboard signal lost"
    assert not facts["armed"] and facts["landed"] and facts["crash"] is None


def test_pilot_leaving_offboard_stops_the_stream(rig, small):
    sc, traj = small
    srv = rig.sim.server
    from simlink.autopilot.px4_modes import FlightMode

    def pilot(info):
        if info.phase == "fly" and info.t_s >= 5.0 and srv.ap.mode.name == "OFFBOARD":
            srv.ap.set_mode(FlightMode.RTL)

    rec = rig.fly(sc, traj, progress=pilot)
    assert rec.outcome is Outcome.ABORTED
    assert "left OFFBOARD for RTL" in rec.reason and "not fighting" in rec.reason
    n_sent = len(rec.timing.sent_t_s)
    rig.sim.clock.sleep_until(rig.sim.clock.now_s() + 2.0)
    assert len(rec.timing.sent_t_s) == n_sent  # nothing streams afterwards
    assert srv.ap.mode.name == "RTL"


def test_tracking_limit_switches_to_hold(rig, small):
    sc, traj = small
    rec = rig.fly(sc, traj, FlyConfig(tracking_limit_m=0.002))
    assert rec.outcome is Outcome.ABORTED and "tracking error" in rec.reason
    assert rig.sim.server.ap.mode.name == "HOLD"


def test_setpoints_are_the_trajectory_in_ned_at_the_rate(small, tmp_path):
    sc, traj = small
    tlog = TlogWriter(tmp_path / "s.tlog")
    r = _Rig(sc, tlog)
    try:
        def stop(info):
            if info.phase == "fly" and info.t_s >= 4.0:
                raise KeyboardInterrupt
        rec = r.fly(sc, traj, progress=stop)
    finally:
        r.close()
        tlog.close()
    summ = rec.timing.summary()
    assert summ["achieved_rate_hz"] == pytest.approx(50.0, rel=1e-3)
    assert summ["skipped"] == 0 and summ["jitter_std_s"] < 1e-6
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(str(tmp_path / "s.tlog"), dialect="common")
    sps = []
    while (msg := m.recv_match(type="SET_POSITION_TARGET_LOCAL_NED")) is not None:
        sps.append(msg)
    assert len(sps) > 200
    assert all(s.coordinate_frame == 1 and s.type_mask == 2048 for s in sps)
    # the trajectory part: setpoint k is the plan at k / 50 s, converted to NED
    tail = sps[-len(rec.timing.sent_t_s):]
    assert np.all(np.abs(rec.offset_ned_m) < 0.02)  # simlink: local NED about the origin
    for k in (0, 37, 150):
        smp = traj.sample(k / 50.0)
        ned = enu_to_ned(smp.pos_enu_m) + rec.offset_ned_m
        assert (tail[k].x, tail[k].y, tail[k].z) == pytest.approx(tuple(ned), abs=1e-4)
        assert (tail[k].vx, tail[k].vy, tail[k].vz) == pytest.approx(
            tuple(enu_to_ned(smp.vel_enu_m_s)), abs=1e-4)
        assert tail[k].afx == pytest.approx(float(enu_to_ned(smp.acc_enu_m_s2)[0]), abs=1e-4)
        assert tail[k].yaw == pytest.approx(float(yaw_enu_to_ned(smp.yaw_enu_rad)), abs=1e-5)


def test_fly_config_validates_its_fields():
    with pytest.raises(FlyConfigError, match=r"rate_hz = 10: must be in \[20, 250\]"):
        FlyConfig(rate_hz=10)
    with pytest.raises(ValueError, match="tracking_limit_m"):
        FlyConfig(tracking_limit_m=-1.0)


def test_setpoint_timing_summary_measures_rate_and_jitter():
    t = SetpointTiming()
    rng = np.random.default_rng(0)
    for k in range(101):
        t.deadline_t_s.append(k * 0.02)
        t.sent_t_s.append(k * 0.02 + rng.uniform(0, 1e-3))
    s = t.summary()
    assert s["achieved_rate_hz"] == pytest.approx(50.0, rel=0.01)
    assert 1e-4 < s["jitter_std_s"] < 1e-3 and s["lag_max_s"] <= 1e-3


@given(st.sampled_from([(6, 0, "OFFBOARD"), (4, 3, "HOLD"), (4, 6, "LAND"), (4, 4, "MISSION"),
                        (3, 0, "POSCTL"), (4, 5, "RTL")]))
def test_px4_mode_names_decode_custom_mode(mode):
    main, sub, name = mode
    assert px4_mode_name(main << 16 | sub << 24) == name


def test_no_vehicle_is_a_clear_link_error():
    from mission.core.errors import LinkError
    from mission.fly.offboard import WallClock

    conn = open_connection("udpin:127.0.0.1:0")
    try:
        link = VehicleLink(conn)
        with pytest.raises(LinkError, match="no autopilot heartbeat within 0.3 s"):
            link.wait_ready(WallClock(), 0.3)
    finally:
        conn.close()
    assert math.isfinite(FlyConfig().link_timeout_s)
