"""MAVSDK 4.1.0 flies simlink over UDP loopback: telemetry, arm, takeoff, offboard, MissionRaw
upload / download / start / progress, RTL, land, disarm (the whole scenario at 4x speed)."""

from __future__ import annotations

import contextlib
import math
import threading

import numpy as np
import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action, ActionError  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw  # noqa: E402
from mavsdk.plugins.offboard import Offboard, PositionNedYaw  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry  # noqa: E402
from simlink_fixtures import free_udp_port, serve, wait_for  # noqa: E402

pytestmark = pytest.mark.slow  # a loopback flight: 12 s

SPEED = 4.0


@pytest.fixture
def mavsdk_vehicle():
    port = free_udp_port()
    srv, sc = serve("small.json", url=f"udpout:127.0.0.1:{port}", speed=SPEED)
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        assert int(m.add_any_connection(f"udpin://127.0.0.1:{port}")) == 0  # SUCCESS
        system = m.first_autopilot(10.0)
        assert system is not None, "MAVSDK saw no autopilot"
        yield srv, system
    finally:
        m.destroy()
        srv.stop()


def _items(lat0, lon0, offsets_ne_m, alt_m):
    """Waypoints (frame 6: relative altitude) at north/east offsets from (lat0, lon0)."""
    out = []
    for i, (n, e) in enumerate(offsets_ne_m):
        lat = lat0 + n / 111_320.0
        lon = lon0 + e / (111_320.0 * math.cos(math.radians(lat0)))
        out.append(MissionItem(i, 6, 16, int(i == 0), 1, 0.0, 1.0, 0.0, math.nan,
                               int(round(lat * 1e7)), int(round(lon * 1e7)), alt_m, 0))
    return out


def test_mavsdk_flies_the_whole_scenario(mavsdk_vehicle):
    srv, system = mavsdk_vehicle
    tel, act, off, mis = Telemetry(system), Action(system), Offboard(system), MissionRaw(system)

    # telemetry
    health = wait_for(lambda: (h := tel.health()).is_armable and h.is_home_position_ok and h,
                      5.0, what="health ok")
    assert health.is_global_position_ok and health.is_local_position_ok
    pos = tel.position()
    home_geo = srv.origin.to_geodetic(srv.sim.pos_ned_m[[1, 0, 2]] * [1, 1, -1])
    assert abs(pos.latitude_deg - home_geo[0]) < 1e-6
    assert abs(pos.relative_altitude_m) < 0.1
    assert tel.flight_mode() == FlightMode.HOLD
    assert not tel.armed() and tel.landed_state() == LandedState.ON_GROUND
    bat = tel.battery()
    assert 15.0 < bat.voltage_v < 17.0 and bat.remaining_percent > 90
    att = tel.attitude_euler()
    assert abs(att.roll_deg) < 2 and abs(att.pitch_deg) < 2

    # arm, take off (MAVSDK sets MIS_TAKEOFF_ALT by PARAM_SET)
    act.set_takeoff_altitude(4.0)
    assert abs(act.get_takeoff_altitude() - 4.0) < 1e-4
    act.set_return_to_launch_altitude(6.0)
    act.arm()
    wait_for(tel.armed, 3.0, what="armed")
    act.takeoff()
    wait_for(lambda: tel.in_air() and tel.position().relative_altitude_m > 3.7, 15.0,
             what="takeoff to 4 m")
    wait_for(lambda: tel.flight_mode() == FlightMode.HOLD, 10.0, what="hold after takeoff")

    # offboard: fly 6 m north-east of the start, then stop (→ Hold)
    start = srv.sim.pos_ned_m.copy()
    target = start + np.array([6.0, 3.0, 0.0])
    target[2] = -5.0
    off.set_position_ned(PositionNedYaw(float(target[0]), float(target[1]), float(target[2]),
                                        45.0))
    off.start()
    wait_for(lambda: tel.flight_mode() == FlightMode.OFFBOARD, 3.0, what="OFFBOARD")
    wait_for(lambda: np.linalg.norm(srv.sim.pos_ned_m - target) < 0.3, 20.0,
             what=f"offboard position {target}")
    pv = tel.position_velocity_ned().position
    assert abs(pv.north_m - target[0]) < 0.5 and abs(pv.down_m - target[2]) < 0.5
    off.stop()
    wait_for(lambda: tel.flight_mode() == FlightMode.HOLD, 3.0, what="Hold after offboard")

    # mission: upload, download, start, progress to the end
    home = tel.home()
    items = _items(home.latitude_deg, home.longitude_deg, [(0, 8), (8, 8), (8, 0)], 5.0)
    mis.upload_mission(items)
    back = mis.download_mission()
    assert [(b.seq, b.command, b.x, b.y) for b in back] == [(i.seq, i.command, i.x, i.y)
                                                           for i in items]
    progress = []
    done = threading.Event()

    def on_progress(p, _user):
        progress.append((p.current, p.total))
        if p.current == p.total:
            done.set()

    mis.subscribe_mission_progress(on_progress)
    mis.start_mission()
    wait_for(lambda: tel.flight_mode() == FlightMode.MISSION, 3.0, what="MISSION mode")
    wait_for(done.is_set, 40.0, what=f"mission progress to the end (got {progress[-3:]})")
    assert mis.is_mission_finished()
    assert progress[-1] == (3, 3)

    # RTL → lands at home → auto-disarm
    act.return_to_launch()
    wait_for(lambda: tel.flight_mode() == FlightMode.RETURN_TO_LAUNCH, 3.0, what="RTL mode")
    wait_for(lambda: not tel.armed(), 60.0, what="landed and disarmed after RTL")
    assert np.linalg.norm(srv.sim.pos_ned_m[:2] - start[:2]) < 1.0
    assert srv.sim.crashed is None

    # take off again, land by command, disarm by command
    act.arm()
    act.takeoff()
    wait_for(lambda: tel.position().relative_altitude_m > 3.0, 15.0, what="second takeoff")
    with pytest.raises(ActionError):  # PX4: "Disarming denied: not landed"
        act.disarm()
    act.land()
    wait_for(lambda: tel.landed_state() == LandedState.ON_GROUND, 30.0, what="landed")
    if tel.armed():
        with contextlib.suppress(ActionError):  # auto-disarm may beat us to it
            act.disarm()
    wait_for(lambda: not tel.armed(), 5.0, what="disarmed")
