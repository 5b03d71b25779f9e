"""PX4's answers to the scripted mission-safety session simlink is tested with, measured.

``tests/integration/test_mission_safety.py`` holds simlink to these answers; here the same
session runs against PX4 SITL, so the conformance is measured, not assumed:

- no valid mission: armed in Hold, Mission mode ACKed but not entered ("Switching to Mission is
  currently not available"); disarmed, Mission mode entered and arming refused; MISSION_START
  DENIED ("Mission start denied! No valid mission");
- a transfer in progress: ARM, Mission mode and MISSION_START accepted, the stored mission flown,
  and the new one once the upload completes;
- a waypoint at latitude 214°: ACKed, and started it flies north without end. This is where
  simlink deliberately differs (it refuses, in PX4's words for "no valid mission"); the test
  records what PX4 does so the difference stays known.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "integration"))
from mission_safety_session import (  # noqa: E402
    ACCEPTED,
    PX4_AUTO_MISSION,
    Session,
    during_upload_mismatches,
    mission_items,
    no_valid_mission_mismatches,
)

from mission.mavlink.link import open_link, wait_heartbeat  # noqa: E402

HOME = (47.397742, 8.545594, 488.0)
SPEED = float(os.environ.get("PX4_SIM_SPEED_FACTOR", "5"))


@pytest.fixture
def px4_session(px4_factory):
    sitl = px4_factory(*HOME)
    conn = open_link(sitl.api_url, heartbeat_timeout_s=None)
    try:
        wait_heartbeat(conn, 20.0, url=sitl.api_url)
        s = Session(conn, time_scale=SPEED)
        s.quiet_streams()
        assert s.wait_ready(30.0), "PX4's pre-arm checks did not pass"
        yield s
    finally:
        conn.close()


def test_px4_without_a_valid_mission_then_during_an_upload(px4_session):
    s = px4_session
    assert no_valid_mission_mismatches(s.try_without_mission(), armed=False) == []
    lat, lon, _ = HOME
    assert s.upload(mission_items(lat, lon, north_m=10.0)) == ACCEPTED
    s.drain(1.0)
    out = s.try_during_upload(mission_items(lat, lon, north_m=20.0))
    assert during_upload_mismatches(out) == []
    seen = s.observe(15.0)
    assert seen["armed"] and seen["custom_mode"] == PX4_AUTO_MISSION, seen
    assert seen["far_m"] > 12.0, seen          # on to the new mission's waypoint, 20 m north


def test_px4_armed_without_a_mission_then_a_waypoint_at_latitude_214(px4_session):
    s = px4_session
    assert no_valid_mission_mismatches(s.try_armed_without_mission(), armed=True) == []
    lat, lon, _ = HOME
    out = s.try_bad_mission(mission_items(lat, lon, bad="lat"))
    assert out.upload == ACCEPTED
    assert (out.arm.result, out.set_mode.result, out.start.result) == (ACCEPTED,) * 3, out
    seen = s.observe(15.0)
    assert seen["custom_mode"] == PX4_AUTO_MISSION and seen["far_m"] > 20.0, seen
