"""The launcher itself: PX4 starts, speaks MAVLink on its API link, stops and cleans up."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from mission.mavlink.link import open_link, wait_heartbeat


def test_px4_starts_heartbeats_and_cleans_up(px4_factory):
    sitl = px4_factory(22.543145152, 114.057948608, 12.0)
    conn = open_link(sitl.api_url)
    try:
        hb = wait_heartbeat(conn, timeout_s=20.0, url=sitl.api_url)
        assert hb.autopilot == 12  # MAV_AUTOPILOT_PX4
        deadline = time.monotonic() + 20.0
        home = None
        while time.monotonic() < deadline and home is None:
            m = conn.recv_match(type="GPS_RAW_INT", blocking=True, timeout=1.0)
            if m is not None and m.fix_type >= 3:
                home = m
        assert home is not None
        assert abs(home.lat / 1e7 - 22.543145152) < 1e-4
    finally:
        conn.close()
    sitl.stop()
    assert sitl.proc.poll() is not None
    tmp = Path(tempfile.gettempdir())
    assert not (tmp / f"px4_lock-{sitl.instance}").exists()
    assert not (tmp / f"px4-sock-{sitl.instance}").exists()


def test_only_px4_s_own_sensor_timeouts_rerun_a_test(request):
    """A PX4 test runs once more only when its failure carries PX4's sensor-timeout words (the
    host stalled the simulation: conftest.PX4_STARVED) or names a waypoint PX4 passed and
    refused (SITL's home altitude steps: conftest.PX4_HOME_STEP_MISS), never for another
    failure."""
    import re

    marker = request.node.get_closest_marker("flaky")   # what pytest-rerunfailures reads
    assert marker is not None and marker.kwargs["reruns"] == 1
    starved, home_step = marker.kwargs["only_rerun"]
    # conftest.PX4_HOME_STEP_MISS: a waypoint passed within its radius, refused on height
    refused = ("mission stalled at item 45 (NAV_WAYPOINT, acceptance radius 1 m): came within "
               "0.38 m horizontally, 0.04 m below its height, at 3.4 m/s, now 4.62 m away")
    assert re.search(home_step, refused) and not re.search(starved, refused)
    for other in ("mission stalled at item 166 (NAV_LAND): no progress for 60 s",
                  "mission stalled at item 12 (NAV_WAYPOINT, acceptance radius 1 m): no "
                  "progress for 60 s", "landing not detected"):
        assert not re.search(home_step, other), other
    seen_in_ci = ("AssertionError: ('disarmed after 0 of 39 mission items', ['Armed by external "
                  "command\\t', 'BARO #0 failed:  TIMEOUT!\\t', 'Executing Mission'])")
    assert re.search(starved, seen_in_ci)
    assert re.search(starved, "GPS #1 failed: TIMEOUT!")
    assert re.search(starved, "ERROR [sensors] Accel #0 fail:  TIMEOUT!\\t")  # the voter's words
    for other in ("disarmed after 3 of 39 mission items", "Preflight Fail: ekf2 missing data",
                  "Takeoff failed", "Arming denied: Resolve system health failures first",
                  "mission upload failed: TIMEOUT after 5 retries"):
        assert not re.search(starved, other), other


def test_the_tiers_px4_has_no_range_finder(px4_factory):
    """conftest.SITL_PARAMS: SIH publishes no range finder, so PX4 reports no DISTANCE_SENSOR
    and no distance to the ground (ALTITUDE bottom_clearance NaN); with SIH's own, a landing
    could go undetected (CI, the substation's NAV_LAND). The default SIH streams it at 10 Hz."""
    import math

    sitl = px4_factory(22.543145152, 114.057948608, 12.0)
    conn = open_link(sitl.api_url)
    try:
        wait_heartbeat(conn, timeout_s=20.0, url=sitl.api_url)
        seen: dict[str, list] = {"DISTANCE_SENSOR": [], "ALTITUDE": []}
        deadline = time.monotonic() + 3.0  # 15 s of PX4 time at speed 5
        while time.monotonic() < deadline:
            m = conn.recv_match(type=list(seen), blocking=True, timeout=0.5)
            if m is not None:
                seen[m.get_type()].append(m)
        assert seen["ALTITUDE"], "PX4 streams ALTITUDE on its API link"
        assert seen["DISTANCE_SENSOR"] == []
        assert all(math.isnan(m.bottom_clearance) for m in seen["ALTITUDE"])
    finally:
        conn.close()
