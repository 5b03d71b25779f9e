"""The uploader's guard and cancel against simlink's mission server over loopback: a hostile item
is refused before anything reaches the vehicle (its stored plan and state untouched), and a
failure of ours half-way cancels the vehicle's transfer with MISSION_ACK(OPERATION_CANCELLED)
instead of leaving it open until the vehicle's own timeout."""

from __future__ import annotations

import logging
import math
import sys
from dataclasses import replace
from pathlib import Path

import pytest
from simlink_fixtures import serve, wait_for

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "mission"))
from qgc_paths import bundled  # noqa: E402

from mission.export.planbuild import PlanOptions, export_plan  # noqa: E402
from mission.fly.mission_client import MissionClient, compare  # noqa: E402
from mission.fly.missioncheck import MissionItemError  # noqa: E402
from mission.mavlink.link import open_link  # noqa: E402


@pytest.fixture(scope="module")
def plans():
    sc, xy = bundled("small.json")
    return export_plan(sc, xy, options=PlanOptions(rally_xy_m=(sc.start_m,))).plan.items_by_type()


def _wp(items):
    return next(k for k, it in enumerate(items) if it.command == 16)


def test_hostile_items_never_reach_simlink(plans):
    srv, _ = serve("small.json", speed=4.0)
    try:
        conn = open_link(f"udpout:127.0.0.1:{srv.ports[0]}", heartbeat_timeout_s=10.0)
        client = MissionClient(conn)
        client.upload_and_verify(plans)
        stored = {t: srv.ap.missions.items(t) for t in plans}
        k = _wp(plans[0])
        for field, value in (("x", 950_000_000), ("x", 10 ** 17), ("z", 1e40),
                             ("z", math.nan), ("frame", 1000)):
            bad = list(plans[0])
            bad[k] = replace(bad[k], **{field: value})
            with pytest.raises(MissionItemError, match=rf"mission item {k} .*{field} = "):
                client.upload(bad, 0)
            # a bad fence stops the whole plan: the mission is not replaced either
            fence = list(plans[1])
            fence[0] = replace(fence[0], **{field: value})
            with pytest.raises(MissionItemError, match=rf"fence item 0 .*{field} = "):
                client.upload_and_verify({0: plans[0][:3], 1: fence})
        with pytest.raises(MissionItemError, match="66000 items"):
            client.upload([plans[0][k]] * 66_000, 0)
        assert not srv.mission_server.busy
        assert {t: srv.ap.missions.items(t) for t in plans} == stored
        conn.close()
    finally:
        srv.stop()


def test_failure_half_way_cancels_simlinks_transfer(plans, caplog):
    caplog.set_level(logging.INFO, logger="simlink.mavlink.mission_server")
    srv, _ = serve("small.json", speed=1.0)  # simlink's own transfer timeout: 5 s
    try:
        conn = open_link(f"udpout:127.0.0.1:{srv.ports[0]}", heartbeat_timeout_s=10.0)
        client = MissionClient(conn)
        client.upload(plans[0], 0)
        k = _wp(plans[0])
        bad = list(plans[0])
        bad[k] = replace(bad[k], x=10 ** 17)  # cannot be packed into MISSION_ITEM_INT
        with pytest.raises(Exception) as e:  # noqa: PT011 - pymavlink's struct.error
            client.upload(bad, 0, check=False)
        assert not isinstance(e.value, MissionItemError)
        wait_for(lambda: not srv.mission_server.busy, 4.0, what="transfer ended")
        text = caplog.text
        assert "cancelled by the client" in text and "timed out" not in text
        assert compare(plans[0], client.download(0), 0) == []  # the stored plan is untouched
        client.upload(plans[0][:4], 0)  # and the next upload goes through at once
        assert len(srv.ap.missions.items(0)) == 4
        conn.close()
    finally:
        srv.stop()
