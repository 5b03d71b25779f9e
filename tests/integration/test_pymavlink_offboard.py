"""Offboard over pymavlink: stream SET_POSITION_TARGET_LOCAL_NED, switch to OFFBOARD, arm, fly
there; stop streaming → after COM_OF_LOSS_T (1 s × the speed factor, as PX4 SITL sets it) the
vehicle leaves OFFBOARD for Return with a STATUSTEXT (PX4 without manual control: NAV_RCL_ACT),
lands at home and disarms; the flight log records the failsafe."""

from __future__ import annotations

import json
import math
import threading
import time

import pytest
from pymavlink.dialects.v20 import common as m2
from simlink_fixtures import serve, wait_for
from test_pymavlink_flight import _command, _connect

pytestmark = pytest.mark.slow  # a loopback flight: 9 s

POS_YAW = 2552  # position + yaw (MAVSDK's set_position_ned mask)


class _Streamer(threading.Thread):
    """Streams one setpoint at 20 Hz wall (as MAVSDK does) until stopped."""

    def __init__(self, conn, ned, rate_hz=20.0):
        super().__init__(daemon=True)
        self.conn, self.ned, self.period = conn, ned, 1.0 / rate_hz
        self.halt = threading.Event()

    def run(self):
        nxt = time.monotonic()
        while not self.halt.is_set():
            self.conn.mav.set_position_target_local_ned_send(
                0, 1, 1, m2.MAV_FRAME_LOCAL_NED, POS_YAW, *self.ned, 0, 0, 0, 0, 0, 0, 0, 0)
            nxt += self.period
            self.halt.wait(max(0.0, nxt - time.monotonic()))

    def stop(self):
        self.halt.set()
        self.join(2.0)


def test_offboard_flight_and_setpoint_loss_failsafe(tmp_path):
    srv, sc = serve("small.json", speed=2.0, log_dir=tmp_path / "log")
    conn = _connect(srv.ports[0])
    try:
        start = srv.sim.pos_ned_m.copy()
        target = (start[0] + 4.0, start[1] - 2.0, -3.0)
        streamer = _Streamer(conn, target)
        streamer.start()
        time.sleep(0.6)  # >= 1 s of simulated proof of life at 2x
        # the command protocol retries on a lost ACK (the stream shares the link)
        assert _command(conn, 176, 1, 6, 0, *[math.nan] * 4).result == 0
        assert _command(conn, 400, 1, *[math.nan] * 6).result == 0
        wait_for(lambda: max(abs(a - b) for a, b in zip(srv.sim.pos_ned_m, target,
                                                        strict=True)) < 0.2, 15.0,
                 what=f"offboard position {target}")
        time.sleep(0.5)
        err = [abs(a - b) for a, b in zip(srv.sim.pos_ned_m, target, strict=True)]
        assert max(err) < 0.3, (srv.sim.pos_ned_m, target)
        assert srv.ap.mode.name == "OFFBOARD"
        echo = conn.recv_match(type="POSITION_TARGET_LOCAL_NED", blocking=True, timeout=1.0)
        assert echo is not None and echo.type_mask == POS_YAW and abs(echo.x - target[0]) < 1e-4

        # stop streaming: COM_OF_LOSS_T (2 s simulated at speed 2) later → Return
        assert srv.ap.params.get("COM_OF_LOSS_T") == 2.0
        streamer.stop()
        texts = []

        def hold_seen():
            m = conn.recv_match(type=["STATUSTEXT", "HEARTBEAT"], blocking=True, timeout=0.2)
            if m is not None and m.get_type() == "STATUSTEXT":
                texts.append(m.text)
            return srv.ap.mode.name == "RTL"

        wait_for(hold_seen, 3.0, step_s=0.0, what="Return after setpoint loss")
        t_last_setpoint_s = srv.ap.offboard.last_t_s  # when the last setpoint arrived

        def failsafe_text():
            hold_seen()
            return any("offboard" in t.lower() for t in texts)

        wait_for(failsafe_text, 2.0, step_s=0.0, what=f"failsafe STATUSTEXT (got {texts})")
        wait_for(lambda: not srv.sim.armed, 30.0, what="returned, landed and disarmed")
        assert max(abs(a - b) for a, b in zip(srv.sim.pos_ned_m[:2], start[:2],
                                              strict=True)) < 0.5      # at home
        assert srv.sim.crashed is None
    finally:
        conn.close()
        srv.stop()
    events = json.loads((tmp_path / "log" / "events.json").read_text())["events"]
    fs = [e for e in events if e["kind"] == "failsafe"]
    assert fs and fs[0]["reason"] == "offboard signal lost"
    assert fs[0]["action"] == "Return"
    assert 1.95 <= fs[0]["t_s"] - t_last_setpoint_s <= 2.2  # COM_OF_LOSS_T = 2 s at speed 2
    outcome = json.loads((tmp_path / "log" / "outcome.json").read_text())
    assert outcome["failsafes"] and outcome["outcome"] == "stopped"
