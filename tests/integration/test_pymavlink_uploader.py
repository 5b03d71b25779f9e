"""The project's own uploader (``mission.fly.mission_client``) puts a ``.plan`` mission on a signing
simlink, with signing on both sides, verifies it by download, starts it, and it flies to the end
(photo logged, landed, disarmed)."""

from __future__ import annotations

import math

from simlink_fixtures import serve, wait_for

from mission.export.qgcplan import QgcPlan
from mission.fly import mission_client
from mission.mavlink import link
from mission.mavlink.missionitem import MissionItem

KEY = bytes(range(100, 132))


def test_plan_upload_with_signing_then_fly(tmp_path):
    srv, sc = serve("small.json", speed=5.0, signing_key=KEY)
    conn = link.open_link(f"udpout:127.0.0.1:{srv.ports[0]}", heartbeat_timeout_s=None)
    conn.setup_signing(KEY, sign_outgoing=True)
    try:
        link.wait_heartbeat(conn, 5.0)
        lat, lon, alt = sc.origin.to_geodetic([sc.start_m[0], sc.start_m[1], 0.0])
        n = 1 / 111_320.0

        def wp(seq, cmd, dn, z, frame=3, p=(0.0, 1.0, 0.0, math.nan)):
            return MissionItem(seq, frame, cmd, *p, int(round((lat + dn * n) * 1e7)),
                               int(round(lon * 1e7)), z)

        items = [wp(0, 22, 0.0, 4.0, p=(0.0, 0.0, 0.0, math.nan)), wp(1, 16, 5.0, 4.0),
                 MissionItem(2, 2, 2000, 0.0, 1.0, 0.0, 0.0, 0, 0, 0.0),
                 wp(3, 16, 8.0, 4.0), wp(4, 21, 8.0, 0.0, p=(0.0, 0.0, 0.0, math.nan))]
        path = tmp_path / "small.plan"
        QgcPlan.from_items((lat, lon, alt), items).write(path)
        plan = QgcPlan.read(path)

        client = mission_client.MissionClient(conn)
        client.upload_and_verify({0: plan.mission_items()})
        assert [it.command for it in srv.ap.missions.items(0)] == [22, 16, 2000, 16, 21]
        client.start_mission()
        wait_for(lambda: srv.ap.mode.name == "MISSION", 3.0, what="MISSION mode")
        wait_for(lambda: not srv.sim.armed and srv.t_s > 5.0, 40.0, what="landed, disarmed")
        assert len(srv.photos) == 1 and srv.photos[0].seq == 2
        assert 7.0 < srv.sim.pos_ned_m[0] - sc.start_m[1] < 9.0  # at the LAND item, 8 m north
        assert srv.sim.crashed is None
        assert srv.links[0].codec.rejected_unsigned == 0  # every packet of ours was signed
        assert conn.mav.signing.goodsig_count > 0
    finally:
        conn.close()
        srv.stop()
