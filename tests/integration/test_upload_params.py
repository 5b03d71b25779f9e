"""`mission upload` sets the plan's mission.params (fence ceiling, return height) on simlink by
PARAM_SET, verified by PARAM_VALUE, before the mission; a refused parameter is one error line and
no mission goes up; --no-params sets none."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "mission"))
from qgc_paths import bundled  # noqa: E402
from simlink_fixtures import serve  # noqa: E402

import mission.cli.main as cli  # noqa: E402
from mission.export.planbuild import export_plan  # noqa: E402
from mission.export.siteparams import PARAMS_FILE, site_params  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _plan_dir(tmp_path: Path) -> tuple[Path, dict[str, float]]:
    sc, xy = bundled("small.json")
    plan = tmp_path / "mission.plan"
    export_plan(sc, xy).plan.write(plan)
    site = site_params(sc, xy)
    (tmp_path / PARAMS_FILE).write_text(site.file_text(sc.name))
    return plan, {p.name: p.value for p in site.params()}


def test_upload_sets_and_verifies_the_plans_parameters_first(tmp_path, capsys):
    plan, want = _plan_dir(tmp_path)
    srv, _ = serve("small.json")
    try:
        assert srv.ap.params.get("GF_MAX_VER_DIST") == 0.0  # PX4's default: no ceiling
        url = f"udpout:127.0.0.1:{srv.ports[0]}"
        rc = cli.main(["upload", str(plan), "--connect", url])
        out = capsys.readouterr()
        assert rc == 0, out.err
        assert "set and verified GF_MAX_VER_DIST = 50, RTL_RETURN_ALT = 5" in out.out
        assert "Return is not safe" in out.err  # small.json's obstacles have no height
        for name, value in want.items():
            assert srv.ap.params.get(name) == value
        assert srv.ap.missions.count() > 0
        # a value the vehicle refuses: named, exit 2, the mission on board left as it was
        srv.ap.missions.clear()
        bad = tmp_path / "bad.params"
        bad.write_text("1\t1\tRTL_RETURN_ALT\t500\t9\n")
        rc = cli.main(["upload", str(plan), "--connect", url, "--params", str(bad)])
        err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("INFO")]
        assert rc == 2 and len(err) == 1, err
        assert "RTL_RETURN_ALT: set 500, the vehicle keeps 5" in err[0]
        assert srv.ap.missions.count() == 0
        # --no-params: the mission only
        srv.ap.params.set("GF_MAX_VER_DIST", 0.0)
        rc = cli.main(["upload", str(plan), "--connect", url, "--no-params"])
        assert rc == 0 and "set and verified" not in capsys.readouterr().out
        assert srv.ap.params.get("GF_MAX_VER_DIST") == 0.0 and srv.ap.missions.count() > 0
    finally:
        srv.stop()


def test_check_lists_the_parameters_without_a_link(tmp_path, capsys):
    plan, want = _plan_dir(tmp_path)
    assert cli.main(["upload", str(plan), "--check"]) == 0
    out = capsys.readouterr().out
    assert f"parameters ({tmp_path / PARAMS_FILE}): GF_MAX_VER_DIST 50, RTL_RETURN_ALT 5" in out
    (tmp_path / PARAMS_FILE).write_text("1 1 GF_MAX_VER_DIST\n")
    assert cli.main(["upload", str(plan), "--check"]) == 2
    assert "expected 5 fields" in capsys.readouterr().err


def test_a_mission_above_the_uploaded_ceiling_is_never_started(tmp_path, capsys):
    """As PX4 (measured: "Geofence violation for waypoint 1"): GF_MAX_VER_DIST below the plan's
    5 m takeoff makes the mission infeasible. `mission upload` refuses such a plan before it opens
    the link (mission.export.planfence); sent anyway (the client alone), simlink takes it, denies
    MISSION_START and the vehicle stays on the ground."""
    from mission.core.errors import MissionError
    from mission.export.qgcplan import QgcPlan
    from mission.fly.mission_client import MissionClient
    from mission.fly.vehicleparams import read_params, set_params
    from mission.mavlink.link import open_link

    plan, _ = _plan_dir(tmp_path)
    low = tmp_path / "low.params"
    low.write_text("1\t1\tGF_MAX_VER_DIST\t3.5\t9\n")
    srv, _ = serve("small.json", speed=8.0)
    try:
        url = f"udpout:127.0.0.1:{srv.ports[0]}"
        rc = cli.main(["upload", str(plan), "--connect", url, "--params", str(low), "--start"])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1, err
        assert "mission.items[0] (NAV_TAKEOFF" in err and "GF_MAX_VER_DIST = 3.5 m" in err
        assert '"Geofence violation for waypoint 1"' in err
        assert srv.ap.missions.count() == 0 and srv.ap.params.get("GF_MAX_VER_DIST") == 0.0
        conn = open_link(url, heartbeat_timeout_s=10.0)
        try:
            set_params(conn, read_params(low), timeout_s=4.5)
            client = MissionClient(conn)
            client.upload_and_verify(QgcPlan.read(plan).items_by_type())
            with pytest.raises(MissionError, match="DENIED"):
                client.start_mission()
        finally:
            conn.close()
        assert srv.ap.mission_problem == "Geofence violation for waypoint 1"
        assert srv.ap.landed and srv.sim.crashed is None
        # the plan's own ceiling (50 m) leaves it feasible
        assert cli.main(["upload", str(plan), "--connect", url]) == 0
        assert srv.ap.mission_problem is None
    finally:
        srv.stop()


@pytest.mark.slow  # one served flight: about 25 s simulated
def test_simlink_holds_a_climb_through_the_ceiling_as_px4_does():
    """tests/px4/test_px4_site_params.py's ceiling session on simlink: GF_MAX_VER_DIST 6 m, an
    OFFBOARD climb to 10 m, Hold at the ceiling with PX4's texts (PX4 at x5, measured: topped
    out at 5.3-8.1 m, settled at 4.7-6.7 m, "Geofence: exceeding maximum altitude above Home")."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "conformance"))
    from conformance_session import ceiling_session
    from conformance_targets import _session, simlink_vehicle

    with simlink_vehicle(4.0) as (api, _gcs):
        r = _session(api, 4.0, 1)
        try:
            got = ceiling_session(r, 6.0)
        finally:
            r.conn.close()
    assert got["param_set_echo"] == 6.0 and got["arm_ack"] == 0 and got["offboard_ack"] == 0
    assert got["breach_mode"] == "Hold"
    assert 5.5 <= got["top_m"] < 7.5 and got["stopped_m"] < 7.5, got
    assert got["texts"][:2] == ["Geofence: exceeding maximum altitude above Home",
                                "Failsafe activated"]
    assert got["landed_after"]


@pytest.mark.slow  # one in-process Mission-mode flight of small.json: about 10 s
def test_fly_mission_no_params_leaves_the_vehicle_parameters_alone(tmp_path):
    import json

    out = tmp_path / "out"
    rc = cli.main(["fly", str(ROOT / "missions" / "small.json"), "--sim", "--mode", "mission",
                   "--out", str(out), "--no-params", "--quiet"])
    rep = json.loads((out / "flight" / "flight.json").read_text())
    assert rc == 0 and rep["outcome"] == "completed", rep["reason"]
    assert rep["vehicle_setup"]["params"] == {}
    assert (out / PARAMS_FILE).is_file()  # the plan's file is written all the same
