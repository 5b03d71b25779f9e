"""``mission upload`` against real PX4 SITL: mission, geofence and rally go up, come back in PX4's
own form (``_INT`` frames, zeroed params, wrapped yaw, fence frame 5) and compare equal; PX4's
measured normalisations still hold; a failure of ours mid-transfer cancels PX4's transfer."""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "mission"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "mission" / "fly"))
from qgc_paths import bundled  # noqa: E402
from test_missioncompare import MEASURED  # noqa: E402

import mission.cli.main as cli  # noqa: E402
from mission.export.planbuild import PlanOptions, export_plan  # noqa: E402
from mission.fly.mission_client import MissionClient, compare  # noqa: E402
from mission.mavlink.link import open_link, wait_heartbeat  # noqa: E402
from mission.mavlink.missionitem import MissionItem  # noqa: E402


def _small_plan():
    sc, xy = bundled("small.json")
    return sc, export_plan(sc, xy, options=PlanOptions(
        rally_xy_m=(sc.start_m, (35.0, 25.0)))).plan


def _texts_and_requests(conn, seconds: float, stop_at: str = "") -> tuple[list[str], list[int]]:
    """STATUSTEXTs and MISSION_REQUEST(_INT) seqs the vehicle sends within ``seconds`` (or
    until a STATUSTEXT containing ``stop_at``)."""
    texts, reqs = [], []
    end = time.monotonic() + seconds
    while time.monotonic() < end and not (stop_at and any(stop_at in t for t in texts)):
        m = conn.recv_match(type=["STATUSTEXT", "MISSION_REQUEST_INT", "MISSION_REQUEST"],
                            blocking=True, timeout=0.1)
        if m is None:
            continue
        if m.get_type() == "STATUSTEXT":
            texts.append(m.text)
        else:
            reqs.append(int(m.seq))
    return texts, reqs


def test_plan_mission_fence_rally_round_trip_on_px4(px4_factory, tmp_path, capsys):
    sc, plan = _small_plan()
    lat, lon, alt = plan.home_deg
    sitl = px4_factory(lat, lon, alt)
    path = tmp_path / "small.plan"
    plan.write(path)
    rc = cli.main(["upload", str(path), "--connect", sitl.api_url, "--timeout-s", "20"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    plans = plan.items_by_type()
    assert f"uploaded and verified {len(plans[0])} mission, {len(plans[1])} fence, 2 rally" \
        in out.out
    conn = open_link(sitl.api_url, heartbeat_timeout_s=20.0)
    try:
        client = MissionClient(conn)
        for mtype, items in plans.items():
            got = client.download(mtype)
            assert len(got) == len(items) > 0
            assert compare(items, got, mtype) == []
            # PX4's own form: every global item comes back in an _INT frame (fence: 5)
            sent_frames = {it.frame for it in items} - {2}
            got_frames = {it.frame for it in got} - {2}
            assert sent_frames <= {0, 3} and got_frames <= {5, 6}
            assert [it.command for it in got] == [it.command for it in items]
            assert [(it.x, it.y) for it in got] == [(it.x, it.y) for it in items]
    finally:
        conn.close()
    # a fence beyond PX4's capacity (64 items in SITL): one line, exit 2, the way out named
    big = replace(plan, circles=plan.circles * 35)
    assert len(big.fence_items()) > 64
    big.write(path)
    rc = cli.main(["upload", str(path), "--connect", sitl.api_url, "--timeout-s", "20"])
    # upload is a live command: its INFO progress lines print as they happen; the error is one line
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if not ln.startswith("INFO ")]
    assert rc == 2 and len(err) == 1
    assert "MAV_MISSION_NO_SPACE" in err[0] and "--no-fence" in err[0]


def test_px4_still_normalises_as_measured(px4_factory):
    sitl = px4_factory(22.5431452, 114.0579486, 12.0)
    conn = open_link(sitl.api_url, heartbeat_timeout_s=20.0)
    try:
        client = MissionClient(conn)
        ups = [up for up, _ in MEASURED if up.mission_type == 0 and up.autocontinue in (0, 1)]
        client.upload(ups, 0)
        got = client.download(0)
        downs = [d for up, d in MEASURED if up.mission_type == 0 and up.autocontinue in (0, 1)]
        assert compare(ups, got, 0) == []
        for want, have in zip(downs, got, strict=True):  # exactly PX4's form, field by field
            assert (have.frame, have.command, have.x, have.y) == (
                want.frame, want.command, want.x, want.y)
            for k in ("param1", "param2", "param3", "param4", "z"):
                a, b = getattr(want, k), getattr(have, k)
                assert (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, abs_tol=1e-4), k
    finally:
        conn.close()


def test_failure_mid_transfer_cancels_px4s_transfer(px4_factory):
    sitl = px4_factory(22.5431452, 114.0579486, 12.0)
    conn = open_link(sitl.api_url, heartbeat_timeout_s=20.0)
    try:
        wait_heartbeat(conn, 10.0)
        client = MissionClient(conn)
        lat, lon = 225431452, 1140579486
        good = [MissionItem(k, 3, 16, 0.0, 0.5, 0.0, math.nan, lat + 100 * k, lon, 5.0)
                for k in range(5)]
        client.upload(good, 0)
        # item 3 cannot be packed (x beyond int32): with the guard off it fails mid-transfer
        bad = [*good[:3], MissionItem(3, 3, 16, x=10 ** 17, y=lon, z=5.0), good[4]]

        # control: without the cancel PX4 keeps the upload open (measured: still asking for
        # item 3 after 75 s of its time, never "Operation timeout")
        real_cancel = client.cancel
        client.cancel = lambda mission_type=0: None
        try:
            client.upload(bad, 0, check=False)
            raise AssertionError("an unpackable item was sent")
        except Exception as e:  # noqa: BLE001 - pymavlink's struct.error
            assert not isinstance(e, AssertionError), e
        texts, reqs = _texts_and_requests(conn, 3.0)
        assert reqs.count(3) >= 2, reqs  # PX4's transfer stayed open
        real_cancel(0)  # the protocol's way out ends it
        texts, reqs = _texts_and_requests(conn, 2.0)
        assert reqs.count(3) <= 1, reqs
        assert compare(good, client.download(0), 0) == []

        client.cancel = real_cancel
        try:
            client.upload(bad, 0, check=False)
            raise AssertionError("an unpackable item was sent")
        except Exception as e:  # noqa: BLE001
            assert not isinstance(e, AssertionError), e
        texts, reqs = _texts_and_requests(conn, 2.0)
        assert reqs.count(3) <= 1, reqs  # at most one already in flight
        assert compare(good, client.download(0), 0) == []  # PX4 kept the previous plan
    finally:
        conn.close()
