"""Robustness: >= 100,000 random and mutated packets, then the vehicle still answers and flies."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import pytest
from fuzzing import Fuzzer
from mavlink_client import Client
from pymavlink.dialects.v20 import common as m2

from mission.scenario.model import Scenario
from simlink.harness.serve import LinkSpec, ServeConfig, build_server

SMALL = Path(__file__).resolve().parents[3] / "missions" / "small.json"

N_PACKETS = 100_000


@pytest.mark.slow  # 27 s
def test_fuzz_flood_then_heartbeat_and_flight():
    cfg = ServeConfig(links=(LinkSpec("udpin:127.0.0.1:0"),), speed=1.0)
    srv = build_server(Scenario.from_file(SMALL), cfg).start()  # the real autopilot
    client = Client(srv.ports[0])
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        client.hello()
        fz = Fuzzer(seed=7)
        t_wall0, t_sim0 = time.monotonic(), srv.t_s
        def seen():
            link = srv.links[0]
            return link.transport.packets_in

        for i, datagram in enumerate(fz.stream(N_PACKETS)):
            sock.sendto(datagram, ("127.0.0.1", srv.ports[0]))
            if i % 100 == 99:  # keep ~100 in flight: the kernel buffer would drop the rest
                deadline = time.monotonic() + 0.5
                while seen() < i - 100 and time.monotonic() < deadline:
                    time.sleep(0.0005)
        wall = time.monotonic() - t_wall0
        time.sleep(0.3)
        assert srv._thread.is_alive()
        assert seen() > N_PACKETS * 0.95, seen()  # the server really read them
        # physics kept running during the flood (at least a third of real time on a busy CPU)
        assert srv.t_s - t_sim0 > wall / 3, (srv.t_s - t_sim0, wall)
        # undo what random commands may legitimately have done, as a GCS would
        for msg_id in (0, 32, 245):
            client.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 0)
        for name in srv.ap.params.names():  # (a GCS would PARAM_SET them back)
            srv.ap.params.reset(name)
        client.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)
        hb = client.wait("HEARTBEAT", 3.0, lambda m: m.get_srcSystem() == 1)
        assert hb is not None and hb.autopilot == m2.MAV_AUTOPILOT_PX4
        for _ in range(3):  # a fuzzed SET_MODE may have left any mode: land must still work
            if srv.sim.landed:
                break
            time.sleep(1.0)
        ack = client.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196)
        assert ack is not None and ack.result == 0
        z0 = srv.sim.pos_ned_m[2]
        client.command(m2.MAV_CMD_DO_SET_MODE, 1, 4, 3)  # Hold
        ack = client.command(m2.MAV_CMD_NAV_TAKEOFF, *[float("nan")] * 6, 3.0)
        assert ack is not None and ack.result == 0, ack
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and srv.sim.pos_ned_m[2] > z0 - 2.0:
            time.sleep(0.1)
        assert srv.sim.pos_ned_m[2] < z0 - 2.0, (srv.sim.pos_ned_m, srv.sim.crashed)
    finally:
        sock.close()
        client.close()
        srv.stop()
