"""Under seeded packet loss and delay (--drop / --delay-ms), MAVSDK's mission upload, download
and commands still come out right: the vehicle re-requests items, re-acks repeated last items and
answers retried commands."""

from __future__ import annotations

import math

import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw  # noqa: E402
from mavsdk.plugins.telemetry import Telemetry  # noqa: E402
from simlink_fixtures import free_udp_port, serve, wait_for  # noqa: E402

from simlink.mavlink.transport import Faults  # noqa: E402

pytestmark = pytest.mark.slow  # a loopback flight: 8 s

def test_mission_round_trip_and_commands_under_loss_and_delay():
    port = free_udp_port()
    srv, sc = serve("small.json", url=f"udpout:127.0.0.1:{port}", speed=2.0,
                    faults=Faults(drop=0.1, delay_s=0.02, seed=3))
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        m.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = m.first_autopilot(10.0)
        assert system is not None
        tel, act, mis = Telemetry(system), Action(system), MissionRaw(system)
        lat, lon, _ = sc.origin.to_geodetic([sc.start_m[0], sc.start_m[1], 0.0])
        items = [MissionItem(i, 6, 16, int(i == 0), 1, 0.0, 1.0, 0.0, math.nan,
                             int(round((lat + 1e-5 * i) * 1e7)), int(round(lon * 1e7)),
                             5.0 + i, 0) for i in range(12)]
        mis.upload_mission(items)
        stored = srv.ap.missions.items(0)
        assert [(s.seq, s.x, s.z) for s in stored] == [(i.seq, i.x, i.z) for i in items]
        back = mis.download_mission()
        assert [(b.seq, b.x, b.y, b.z) for b in back] == [(i.seq, i.x, i.y, i.z) for i in items]
        act.set_takeoff_altitude(3.0)
        _under_loss(act.arm)
        _under_loss(act.takeoff)
        wait_for(lambda: tel.position().relative_altitude_m > 2.5, 20.0, what="takeoff")
        _under_loss(act.land)
        wait_for(lambda: not srv.sim.armed, 40.0, what="landed and disarmed")
        link = srv.links[0].transport
        assert link.dropped_in > 0 and link.dropped_out > 0  # the faults really happened
        assert srv.sim.crashed is None
    finally:
        m.destroy()
        srv.stop()


def _under_loss(command, tries: int = 3):
    """A MAVSDK action as a pilot gives it over a lossy link: again if MAVSDK timed out (its own
    retransmissions lost too: at 10 % loss each way that happened once in a loaded full run)."""
    from mavsdk.plugins.action import ActionError

    for k in range(tries):
        try:
            return command()
        except ActionError as e:
            if "TIMEOUT" not in str(e) or k == tries - 1:
                raise
    return None
