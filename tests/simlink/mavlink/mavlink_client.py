"""Test helpers: a served vehicle (fake autopilot, real Simulation) and a pymavlink client."""

from __future__ import annotations

import math
import os
import sys
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from mission.core.geodesy import GeoOrigin  # noqa: E402
from simlink.harness.serve import LinkSpec, ServeConfig, Server  # noqa: E402
from simlink.vehicle.sim import Simulation  # noqa: E402

sys.path.insert(0, os.path.dirname(__file__))
from fake_autopilot import FakeAutopilot  # noqa: E402

ORIGIN = GeoOrigin(47.3977, 8.5456, 12.0)


def make_server(speed=4.0, **cfg):
    sim = Simulation(start_ned_m=(5.0, 5.0, 0.0))
    ap = FakeAutopilot(sim)
    config = ServeConfig(links=(LinkSpec("udpin:127.0.0.1:0"),), speed=speed, **cfg)
    return Server(sim, ap, ORIGIN, config)


class Client:
    """A pymavlink GCS on 127.0.0.1 talking to a server's udpin port; every wait bounded."""

    def __init__(self, port, key=None, sysid=255):
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=sysid,
                                               source_component=190, dialect="common")
        if key is not None:
            self.conn.setup_signing(key, sign_outgoing=True)
        self.mav = self.conn.mav

    def hello(self, timeout_s=5.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.mav.heartbeat_send(6, 8, 0, 0, 0)
            m = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.3)
            if m is not None and m.get_srcSystem() == 1:
                return m
        raise AssertionError("no heartbeat from the vehicle")

    def wait(self, kind, timeout_s=3.0, cond=None):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = self.conn.recv_match(type=kind, blocking=True, timeout=0.2)
            if m is not None and (cond is None or cond(m)):
                return m
        return None

    def command(self, cmd, *params, target=(1, 1), timeout_s=2.0):
        p = list(params) + [math.nan] * (7 - len(params))
        self.mav.command_long_send(target[0], target[1], cmd, 0, *p)
        return self.wait("COMMAND_ACK", timeout_s, lambda m: m.command == cmd)

    def close(self):
        self.conn.close()
