"""simlink refuses to fly a mission it cannot fly, and answers commands during an upload, as PX4.

The scripted session (``mission_safety_session``) is the one
``tests/px4/test_px4_mission_safety.py`` runs against PX4 SITL; the expected answers below are
PX4's, measured there:

- no valid mission: armed in Hold, DO_SET_MODE AUTO.MISSION is ACKed (0) but the mode stays,
  with the STATUSTEXT "Switching to Mission is currently not available"; disarmed, the mode is
  entered and ARM is refused (1); MISSION_START is DENIED (2) with "Mission start denied! No
  valid mission".
- a transfer in progress: ARM, DO_SET_MODE and MISSION_START are all accepted; the vehicle flies
  the stored mission, and the new one once the upload completes.

A waypoint at latitude 214° or with a NaN altitude: PX4 ACKs the upload (so does simlink) and,
started, flies north without end / hovers forever. simlink instead treats such a mission as
"no valid mission" (above), with a "Mission rejected: ..." STATUSTEXT when it arrives.
"""

from __future__ import annotations

import pytest
from mission_safety_session import (
    ACCEPTED,
    PX4_AUTO_MISSION,
    Session,
    during_upload_mismatches,
    mission_items,
    no_valid_mission_mismatches,
)
from simlink_fixtures import serve

from mission.mavlink.link import open_link
from simlink.autopilot.px4_modes import FlightMode

SPEED = 5.0


@pytest.fixture
def vehicle():
    srv, sc = serve("small.json", speed=SPEED)
    conn = open_link(f"udpout:127.0.0.1:{srv.ports[0]}", heartbeat_timeout_s=10.0)
    lat, lon, _ = sc.origin.to_geodetic([sc.start_m[0], sc.start_m[1], 0.0])
    try:
        yield srv, Session(conn, time_scale=SPEED), (float(lat), float(lon))
    finally:
        conn.close()
        srv.stop()


@pytest.mark.parametrize("bad, why", [("lat", "latitude 214.0000000 deg out of range"),
                                      ("alt", "altitude nan m not finite")])
def test_an_unflyable_mission_is_stored_but_never_started(vehicle, bad, why):
    srv, s, (lat, lon) = vehicle
    assert s.wait_ready(10.0)
    out = s.try_bad_mission(mission_items(lat, lon, bad=bad))
    assert out.upload == ACCEPTED                      # the protocol ACKs it, as PX4 does
    assert any(t.startswith("Mission rejected: item 1: ") and why in t for t in s.texts), s.texts
    assert out.arm.result == ACCEPTED                  # arming in Hold, as PX4
    assert no_valid_mission_mismatches(out, armed=True) == []
    seen = s.observe(4.0)
    assert seen["far_m"] < 0.5 and seen["climb_m"] < 0.5   # it never left the ground
    assert srv.ap.mode is FlightMode.HOLD and srv.sim.crashed is None


def test_no_mission_is_refused_in_px4s_words(vehicle):
    srv, s, _ = vehicle
    assert s.wait_ready(10.0)
    assert no_valid_mission_mismatches(s.try_armed_without_mission(), armed=True) == []
    s.wait(lambda m: not srv.sim.armed, 5.0)
    s.command(176, 1.0, 4.0, 3.0)                          # back to Hold
    assert no_valid_mission_mismatches(s.try_without_mission(), armed=False) == []


def test_a_bad_mission_uploaded_in_flight_stops_the_mission(vehicle):
    srv, s, (lat, lon) = vehicle
    assert s.wait_ready(10.0)
    assert s.upload(mission_items(lat, lon, north_m=30.0)) == ACCEPTED
    assert s.start_mission().result == ACCEPTED
    assert s.wait(lambda m: srv.ap.missions.current_seq >= 1 and srv.sim.pos_ned_m[2] < -4.0,
                  20.0) is not None
    assert s.upload(mission_items(lat, lon, bad="lat")) == ACCEPTED
    s.drain(3.0)
    assert srv.ap.mode is FlightMode.HOLD
    assert any(t.startswith("Mission stopped: item 1: latitude") for t in s.texts), s.texts
    north_m = srv.sim.pos_ned_m[0]
    s.drain(3.0)
    assert abs(srv.sim.pos_ned_m[0] - north_m) < 1.0        # holding, not flying off


def test_commands_during_an_upload_are_answered_as_px4(vehicle):
    srv, s, (lat, lon) = vehicle
    assert s.wait_ready(10.0)
    assert s.upload(mission_items(lat, lon, north_m=10.0)) == ACCEPTED
    out = s.try_during_upload(mission_items(lat, lon, north_m=20.0))
    assert during_upload_mismatches(out) == []
    seen = s.observe(12.0)
    assert seen["armed"] and seen["custom_mode"] == PX4_AUTO_MISSION
    assert seen["far_m"] > 12.0, (seen, srv.sim.pos_ned_m)  # to the new waypoint, 20 m north
