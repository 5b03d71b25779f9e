"""The plan's mission.params on real PX4: `mission upload` sets GF_MAX_VER_DIST and
RTL_RETURN_ALT by PARAM_SET (PX4's PARAM_VALUE echo verified) and a fresh connection reads the
same values back (PARAM_REQUEST_READ); a name PX4 does not have is one error line and no mission
goes up."""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "mission"))
from qgc_paths import bundled  # noqa: E402

import mission.cli.main as cli  # noqa: E402
from mission.export.planbuild import export_plan  # noqa: E402
from mission.export.siteparams import PARAMS_FILE, site_params  # noqa: E402
from mission.fly.mission_client import MissionClient  # noqa: E402
from mission.mavlink.link import open_link, send_heartbeat  # noqa: E402


def _read_back(conn, names: list[str], timeout_s: float = 10.0) -> dict[str, float]:
    """PARAM_REQUEST_READ each name; PARAM_VALUE's float (REAL32 parameters only)."""
    got: dict[str, float] = {}
    end = time.monotonic() + timeout_s
    next_ask = 0.0
    while time.monotonic() < end and len(got) < len(names):
        if time.monotonic() >= next_ask:
            send_heartbeat(conn)
            for n in names:
                if n not in got:
                    conn.mav.param_request_read_send(conn.target_system, 1, n.encode(), -1)
            next_ask = time.monotonic() + 1.0
        m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.1)
        if m is not None:
            pid = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
            if pid.rstrip("\x00") in names:
                got[pid.rstrip("\x00")] = float(m.param_value)
    return got


def test_upload_sets_the_plans_parameters_on_px4_and_they_read_back(px4_factory, tmp_path,
                                                                    capsys):
    sc, xy = bundled("substation.json")  # 3-D: ceiling 30 m, Return over the equipment
    plan = export_plan(sc, xy).plan
    lat, lon, alt = plan.home_deg
    sitl = px4_factory(lat, lon, alt)
    path = tmp_path / "mission.plan"
    plan.write(path)
    site = site_params(sc, xy)
    (tmp_path / PARAMS_FILE).write_text(site.file_text(sc.name))
    want = {p.name: p.value for p in site.params()}
    assert want["GF_MAX_VER_DIST"] == 30.0 and want["RTL_RETURN_ALT"] < 29.0
    rc = cli.main(["upload", str(path), "--connect", sitl.api_url, "--timeout-s", "20",
                   "--no-fence"])  # the substation's fence is beyond PX4 SITL's 64 items
    out = capsys.readouterr()
    assert rc == 0, out.err
    assert f"set and verified GF_MAX_VER_DIST = 30, RTL_RETURN_ALT = {want['RTL_RETURN_ALT']:g}" \
        in out.out
    conn = open_link(sitl.api_url, heartbeat_timeout_s=20.0)
    try:
        assert _read_back(conn, list(want)) == want
        # a parameter PX4 does not have: named, exit 2, nothing of the mission sent
        MissionClient(conn).clear()
        bad = tmp_path / "bad.params"
        bad.write_text("1\t1\tGF_NO_SUCH\t1.0\t9\n")
        rc = cli.main(["upload", str(path), "--connect", sitl.api_url, "--timeout-s", "20",
                       "--no-fence", "--params", str(bad)])
        err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("INFO")]
        assert rc == 2 and len(err) == 1, err
        assert "GF_NO_SUCH: no PARAM_VALUE answer" in err[0]
        assert MissionClient(conn).download() == []
    finally:
        conn.close()



def test_px4_holds_a_climb_through_the_ceiling(px4_factory):
    """What simlink's geofence copies (tests/integration/test_upload_params.py runs the same
    session on simlink): GF_MAX_VER_DIST 6 m, an OFFBOARD climb to 10 m; PX4's default GF_ACTION
    (2) leaves Offboard for Hold at the ceiling. (A mission with a waypoint above the ceiling is
    never started: PX4's feasibility check says "Geofence violation for waypoint 1".)"""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "conformance"))
    from conformance_session import ceiling_session
    from conformance_targets import HOME, _session

    sitl = px4_factory(*HOME)
    r = _session(sitl.api_url, sitl.speed_factor or 1.0, sitl.instance + 1)
    try:
        got = ceiling_session(r, 6.0)
    finally:
        r.conn.close()
    print("PX4 ceiling session:", got)
    assert got["param_set_echo"] == 6.0 and got["arm_ack"] == 0 and got["offboard_ack"] == 0
    assert got["breach_mode"] == "Hold"
    # measured (4 runs at x5 on a loaded machine, GLOBAL_POSITION_INT.relative_alt): the mode
    # changed at 5.2-7.2 m, the climb topped out at 5.3-8.1 m and Hold settled at 4.7-6.7 m
    assert 5.0 <= got["top_m"] < 9.5 and got["stopped_m"] < 9.5  # short of the 10 m asked for
    assert any("Geofence" in t for t in got["texts"]), got["texts"]
