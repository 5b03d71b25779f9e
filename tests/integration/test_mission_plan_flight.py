"""A planned mission.plan uploaded with `mission upload`'s client and FLOWN on simlink in Mission
mode: MISSION_START after arming, every waypoint reached, one photo per POI, landed, disarmed."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "mission"))
from qgc_paths import bundled  # noqa: E402
from simlink_fixtures import serve  # noqa: E402

from mission.core.frames import ned_to_enu  # noqa: E402
from mission.export.planbuild import export_plan  # noqa: E402
from mission.export.qgcplan import NAV_WAYPOINT  # noqa: E402
from mission.fly.mission_client import MissionClient  # noqa: E402
from mission.mavlink.link import open_link, send_heartbeat  # noqa: E402


@pytest.mark.slow  # 8 s
def test_planned_mission_flies_on_simlink():
    sc, xy = bundled("small.json")
    plan = export_plan(sc, xy).plan
    items = plan.mission_items()
    last_wp = max(i.seq for i in items if i.command == NAV_WAYPOINT)
    srv, _ = serve("small.json", speed=8.0)
    try:
        conn = open_link(f"udpout:127.0.0.1:{srv.ports[0]}", heartbeat_timeout_s=10.0)
        client = MissionClient(conn)
        client.upload_and_verify(plan.items_by_type())
        client.start_mission()
        reached: set[int] = set()
        armed_seen = False
        deadline = time.monotonic() + 90.0
        last_hb = 0.0
        while time.monotonic() < deadline:
            if time.monotonic() - last_hb > 0.5:
                send_heartbeat(conn)
                last_hb = time.monotonic()
            msg = conn.recv_match(type=["MISSION_ITEM_REACHED", "HEARTBEAT"], blocking=True,
                                  timeout=0.2)
            if msg is None or msg.get_srcSystem() != 1:
                continue
            if msg.get_type() == "MISSION_ITEM_REACHED":
                reached.add(int(msg.seq))
            elif msg.type != 6:
                armed = bool(msg.base_mode & 128)
                armed_seen |= armed
                if armed_seen and not armed and last_wp in reached:
                    break
        else:
            raise AssertionError(f"mission did not finish: reached {sorted(reached)}, "
                                 f"last waypoint seq {last_wp}")
        wp_seqs = {i.seq for i in items if i.command == NAV_WAYPOINT}
        assert wp_seqs <= reached
        assert len(srv.photos) == len(sc.pois)
        for ph in srv.photos:  # each photo inside some POI's coverage disc
            e, n, _ = sc.origin.to_enu(ph.lat_deg, ph.lon_deg)
            assert min(((e - p.xy_m[0]) ** 2 + (n - p.xy_m[1]) ** 2) ** 0.5 - p.radius_m
                       for p in sc.pois) <= 0.0
        assert srv.sim.crashed is None
        assert srv.ap.landed
        conn.close()
    finally:
        srv.stop()


@pytest.mark.slow  # 45 s
def test_cli_upload_start_flies_substation(tmp_path, capsys):
    """`mission upload PLAN --connect URL --start` on the bigger bundled site: the vehicle
    arms, flies the plan in Mission mode, photographs every POI and lands (open route)."""
    from simlink_fixtures import wait_for

    import mission.cli.main as cli

    sc, xy = bundled("substation.json")
    path = tmp_path / "mission.plan"
    export_plan(sc, xy).plan.write(path)
    srv, _ = serve("substation.json", speed=20.0)
    try:
        rc = cli.main(["upload", str(path), "--connect", f"udpout:127.0.0.1:{srv.ports[0]}",
                       "--start"])
        assert rc == 0, capsys.readouterr().err
        assert "started" in capsys.readouterr().out
        wait_for(lambda: srv.ap.armed, 10.0, what="armed")
        wait_for(lambda: not srv.ap.armed and srv.ap.landed, 120.0,
                 what="landed and disarmed at the end")
        assert len(srv.photos) == len(sc.pois)
        assert srv.sim.crashed is None
        end_enu_m = ned_to_enu(srv.sim.pos_ned_m)
        assert abs(end_enu_m[0] - sc.end_m[0]) < 1.0 and abs(end_enu_m[1] - sc.end_m[1]) < 1.0
    finally:
        srv.stop()


def test_mavsdk_imports_and_uploads_our_plan(tmp_path):
    """Interop: MAVSDK imports our mission.plan and uploads it to simlink (mission + fence);
    the vehicle stores exactly the items of our own .plan -> items conversion, and MAVSDK
    downloads them back."""
    import pytest

    pytest.importorskip("mavsdk")
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionRaw
    from simlink_fixtures import free_udp_port

    from mission.fly.mission_client import compare

    sc, xy = bundled("small.json")
    plan = export_plan(sc, xy).plan
    port = free_udp_port()
    srv, _ = serve("small.json", url=f"udpout:127.0.0.1:{port}", speed=4.0)
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        assert int(m.add_any_connection(f"udpin://127.0.0.1:{port}")) == 0
        system = m.first_autopilot(10.0)
        assert system is not None
        mr = MissionRaw(system)
        data = mr.import_qgroundcontrol_mission_from_string(plan.to_json())
        mr.upload_mission(data.mission_items)
        mr.upload_geofence(data.geofence_items)
        assert compare(plan.mission_items(), list(srv.ap.missions.items(0)), 0) == []
        assert compare(plan.fence_items(), list(srv.ap.missions.items(1)), 1) == []
        downloaded = mr.download_mission()
        assert [(i.command, i.x, i.y) for i in downloaded] == [
            (i.command, i.x, i.y) for i in plan.mission_items()]
    finally:
        m.destroy()
        srv.stop()
