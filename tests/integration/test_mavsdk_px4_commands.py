"""MAVSDK 4.1.0 against simlink: the commands and mission items PX4 executes that simlink used to
refuse (issue 13): ``action.goto_location`` (DO_REPOSITION), ``action.set_current_speed``
(DO_CHANGE_SPEED), and a ``mission`` plugin mission with a camera action, a gimbal pitch, a
speed and a loiter time (NAV_DELAY 93, DO_MOUNT_CONTROL / gimbal manager, IMAGE_START_CAPTURE,
DO_CHANGE_SPEED) flown to its end, as PX4 SITL does (measured: docs/simlink-autopilot.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action, ActionError, ActionResult  # noqa: E402
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, Telemetry  # noqa: E402
from simlink_fixtures import free_udp_port, serve, wait_for  # noqa: E402

from simlink.autopilot.events import Photo  # noqa: E402

pytestmark = pytest.mark.slow  # loopback flights

SPEED = 4.0


@pytest.fixture
def vehicle():
    port = free_udp_port()
    srv, _ = serve("small.json", url=f"udpout:127.0.0.1:{port}", speed=SPEED)
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        assert int(m.add_any_connection(f"udpin://127.0.0.1:{port}")) == 0
        system = m.first_autopilot(10.0)
        assert system is not None, "MAVSDK saw no autopilot"
        yield srv, system
    finally:
        m.destroy()
        srv.stop()


def _take_off(tel: Telemetry, act: Action, height_m: float = 4.0) -> None:
    wait_for(lambda: tel.health().is_armable, 5.0, what="armable")
    act.set_takeoff_altitude(height_m)
    act.arm()
    act.takeoff()
    wait_for(lambda: tel.flight_mode() == FlightMode.HOLD
             and tel.position().relative_altitude_m > height_m - 0.8, 20.0,
             what="takeoff, then Hold")


def _offset(lat_deg: float, lon_deg: float, north_m: float, east_m: float):
    return (lat_deg + north_m / 111_320.0,
            lon_deg + east_m / (111_320.0 * math.cos(math.radians(lat_deg))))


def test_set_current_speed_accepted_goto_location_refused_as_px4(vehicle):
    """PX4 SITL v1.18-dev (measured with MAVSDK 4.1.0): ``set_current_speed`` succeeds;
    ``goto_location`` sends DO_REPOSITION as COMMAND_INT in frame GLOBAL (0), which PX4 answers
    with MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME (9), so MAVSDK raises ActionError UNKNOWN and
    the vehicle stays. simlink answers the same (DO_REPOSITION in GLOBAL_INT or as COMMAND_LONG
    works: tests/integration/test_pymavlink_px4_commands.py)."""
    srv, system = vehicle
    tel, act = Telemetry(system), Action(system)
    _take_off(tel, act)
    act.set_current_speed(2.0)
    assert srv.ap.ctx.cruise_xy_m_s == pytest.approx(2.0)
    pos = tel.position()
    lat, lon = _offset(pos.latitude_deg, pos.longitude_deg, 20.0, 0.0)
    before = srv.sim.pos_ned_m.copy()
    with pytest.raises(ActionError) as err:
        act.goto_location(lat, lon, pos.absolute_altitude_m + 2.0, float("nan"))
    assert err.value.result == ActionResult.UNKNOWN
    assert tel.flight_mode() == FlightMode.HOLD
    assert np.linalg.norm(srv.sim.pos_ned_m[:2] - before[:2]) < 0.5


def test_mavsdk_mission_plugin_with_camera_gimbal_and_loiter_flies_to_the_end(vehicle):
    srv, system = vehicle
    tel, act, mis = Telemetry(system), Action(system), Mission(system)
    _take_off(tel, act)
    home = tel.home()
    nan = float("nan")
    items = []
    for i, (n, e) in enumerate([(0.0, 8.0), (8.0, 8.0), (8.0, 0.0)]):   # clear of C2
        lat, lon = _offset(home.latitude_deg, home.longitude_deg, n, e)
        items.append(MissionItem(
            lat, lon, 5.0, 3.0, False, -30.0 if i == 1 else nan, nan,
            MissionItem.CameraAction.TAKE_PHOTO if i == 1 else MissionItem.CameraAction.NONE,
            2.0 if i == 1 else nan, nan, 1.0, nan, nan, MissionItem.VehicleAction.NONE))
    mis.upload_mission(MissionPlan(items))
    raw = [it.command for it in srv.ap.missions.items(0)]
    assert 93 in raw and 2000 in raw                     # NAV_DELAY and the photo
    assert {1000, 205} & set(raw)                        # gimbal manager / mount control
    mis.start_mission()
    wait_for(lambda: tel.flight_mode() == FlightMode.MISSION, 3.0, what="MISSION")
    wait_for(mis.is_mission_finished, 60.0, what="mission finished")
    end = srv.sim.pos_ned_m
    want = srv.origin.to_enu(*_offset(home.latitude_deg, home.longitude_deg, 8.0, 0.0))
    assert math.hypot(end[0] - want[1], end[1] - want[0]) < 1.5   # at the last waypoint
    assert len(srv.photos) == 1 and isinstance(srv.photos[0], Photo)
    # PX4 (measured, docs/conformance.md): "Mission finished, loitering", Hold at the last item
    assert srv.ap.mode.name == "HOLD" and srv.sim.armed
