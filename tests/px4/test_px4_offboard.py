"""OFFBOARD flights on the real PX4 (SITL, SIH physics, the paper airframe), each on its own PX4.

End to end: ``mission fly small.json --connect --vehicle-params`` (the shipped PX4 profile,
uploaded and echoed back by PX4) completes, covers every POI as flown, keeps the
clearance, lands at the end and PX4 reports itself landed and disarmed; the plan's site
parameters and geofence, set before arming, are what PX4 holds afterwards (read back).
Failure paths against PX4 itself: home far from the start (refused, never armed), arming
refused while PX4's estimator settles (retried, then the error names PX4's STATUSTEXT), Ctrl-C
(Hold), the setpoint stream cut (PX4's offboard-loss failsafe observed and reported), PX4 gone
silent (aborted, no hang).
Asserted: physical outcomes, never timings.
"""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from mission.cli.main import main
from mission.export.qgcplan import QgcPlan
from mission.fly.mission_client import MissionClient
from mission.fly.missioncompare import compare
from mission.fly.offboard import FlyConfig, OffboardFlight, Outcome, PreflightError
from mission.fly.vehicle import VehicleLink, open_connection
from mission.fly.vehicleparams import read_params
from mission.mavlink.flightclock import VehicleClock
from mission.pipeline.run import plan
from mission.scenario.model import Scenario

SPEED_FACTOR = float(os.environ.get("PX4_SIM_SPEED_FACTOR", "5"))  # as conftest.py

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "missions" / "small.json"


@pytest.fixture(scope="module")
def small():
    sc = Scenario.from_file(SMALL)
    return sc, plan(sc).trajectory


def _home(sc: Scenario, east_m: float = 0.0) -> tuple[float, float, float]:
    """Geodetic point of the scenario start (+ ``east_m``), on the ground (origin altitude)."""
    x, y = sc.start_m[0] + east_m, sc.start_m[1]
    lat, lon, _alt = sc.origin.to_geodetic([x, y])
    return float(lat), float(lon), sc.origin.alt_amsl_m


class _Flight:
    """A client link to one PX4 on the vehicle's clock."""

    def __init__(self, sitl):
        self.speed = sitl.speed_factor or 1.0
        self.clock = VehicleClock(self.speed)
        self.conn = open_connection(sitl.api_url)
        self.link = VehicleLink(self.conn, clock=self.clock)

    def fly(self, sc, traj, progress=None, **cfg) -> OffboardFlight:
        cfg.setdefault("trim_streams", self.speed > 1)
        cfg.setdefault("drag_ff_1_s", sc.vehicle.drag_per_mass_1_s)  # as mission fly --connect
        f = OffboardFlight(self.link, sc, traj, self.clock, FlyConfig(**cfg), progress)
        return f

    def close(self):
        self.conn.close()


@pytest.fixture
def flight():
    made = []

    def make(sitl):
        f = _Flight(sitl)
        made.append(f)
        return f

    yield make
    for f in made:
        f.close()


def test_offboard_flight_of_small_completes_as_flown(px4_factory, tmp_path):
    sc = Scenario.from_file(SMALL)
    sitl = px4_factory(*_home(sc))
    out = tmp_path / "out"
    rc = main(["fly", str(SMALL), "--connect", sitl.api_url, "--speed", f"{SPEED_FACTOR:g}",
               "--out", str(out), "--quiet",
               "--vehicle-params", str(ROOT / "vehicles" / "px4-sih-paper-quad.params")])
    rep = json.loads((out / "flight" / "flight.json").read_text())
    assert rc == 0, (rep["reason"], rep["status_texts"])
    assert rep["outcome"] == "completed"
    assert rep["coverage"]["all_covered"], rep["coverage"]
    safety = 1.0  # small.json vehicle.safety_distance_m
    assert rep["min_clearance"]["distance_m"] >= safety - 0.3
    assert not rep["min_clearance"]["collision"]
    land = rep["landing"]
    # usually 0.0-0.5 m (bench/px4.py prints it against issue 11's 0.5 m); up to 1.0-1.14 m when
    # PX4's estimate puts the ground low and its own land detector ends the touchdown (measured in
    # 2 of ~20 flights on a loaded machine): the vehicle lands at the end, not elsewhere
    assert land["distance_to_end_m"] <= 1.5, land
    assert land["landed_state"] == 1 and land["armed"] is False  # PX4: ON_GROUND, disarmed
    texts = " ".join(x["text"] for x in rep["status_texts"])
    assert "Takeoff detected" in texts and "Landing detected" in texts
    phases = [p["phase"] for p in rep["phases"]]
    assert phases.index("params") < phases.index("arm")  # the profile, confirmed by PX4
    assert phases.index("takeoff") < phases.index("fly") < phases.index("land")
    assert rep["tracking"]["rmse_m"] is not None and rep["max_tilt_deg"] > 1.0
    for name in ("trajectory.png", "states.png", "session.tlog"):
        assert (out / "flight" / name).stat().st_size > 1000, name
    # the site's safety net went up before arming and PX4 holds it (a failsafe's Return climbs
    # to RTL_RETURN_ALT inside the plan's fence, not to PX4's default 30 m): asked back here
    setup = rep["vehicle_setup"]
    assert phases.index("upload") < phases.index("arm")
    want = {p.name: p.value for p in read_params(out / "mission.params")}
    assert {k: setup["params"][k] for k in want} == want
    doc = QgcPlan.read(out / "mission.plan")
    assert setup["uploaded"] == {"fence": len(doc.fence_items()), "rally": 0}
    conn = open_connection(sitl.api_url)
    try:
        link = VehicleLink(conn, clock=VehicleClock(SPEED_FACTOR))
        link.wait_ready(link.clock, 10.0)
        for name, value in want.items():
            conn.mav.param_request_read_send(link.target_system, 1, name.encode(), -1)
            end = link.clock.now_s() + 5.0
            while link.clock.now_s() < end and name not in link.param_values:
                link.pump(link.clock.now_s())
                link.clock.sleep_until(link.clock.now_s() + 0.05)
            assert link.param_values.get(name) == pytest.approx(value), name
        fence = MissionClient(conn, target_system=link.target_system).download(1)
        assert compare(doc.fence_items(), fence, 1) == []
    finally:
        conn.close()


def test_home_far_from_the_start_is_refused_before_arming(px4_factory, flight, small):
    sc, traj = small
    sitl = px4_factory(*_home(sc, east_m=40.0))
    f = flight(sitl)
    far = r"home position is (39|40)\.\d m from the scenario start \(5, 5\)"
    with pytest.raises(PreflightError, match=far):
        f.fly(sc, traj).run()
    t = f.clock.now_s()
    while f.clock.now_s() < t + 3.0:  # PX4 keeps saying it is disarmed, on the ground
        f.link.pump(f.clock.now_s())
        f.clock.sleep_until(f.clock.now_s() + 0.1)
    assert not f.link.state.armed and f.link.state.landed_state == 1
    assert not any("Armed" in x for _t, _s, x in f.link.state.texts)


def test_arming_refused_while_the_estimator_settles_is_retried(px4_factory, flight, small):
    """Just after boot PX4 refuses to arm ("heading estimate not stable") for a few seconds
    (at real time here, so the window is wide): with no time to retry the flight ends REFUSED
    naming PX4's reason; with the default bound it retries until PX4 arms. Ctrl-C -> Hold."""
    sc, traj = small
    sitl = px4_factory(*_home(sc), speed_factor=1.0)
    f = flight(sitl)
    rec = f.fly(sc, traj, arm_timeout_s=0.05).run()
    if rec.arm_attempts and rec.arm_attempts[0][1] == 0:
        pytest.skip("PX4's estimator had settled before the first arming attempt")
    assert rec.outcome is Outcome.REFUSED, rec.reason
    assert "arming" in rec.reason and "the vehicle says" in rec.reason, rec.reason
    assert "Arming denied" in rec.reason or "Preflight Fail" in rec.reason, rec.reason
    assert rec.arm_attempts[0][1] not in (0, None)  # PX4's COMMAND_ACK: not accepted
    assert not f.link.state.armed

    def ctrl_c(info):
        if info.phase == "takeoff" and f.link.state.landed_state == 2:
            raise KeyboardInterrupt

    rec = f.fly(sc, traj, progress=ctrl_c).run()
    assert rec.outcome is Outcome.ABORTED and "in Hold" in rec.reason, rec.reason
    assert rec.arm_attempts and rec.arm_attempts[-1][1] == 0  # armed in the end
    st = f.link.state
    assert st.mode == "HOLD" and st.armed and st.landed_state == 2  # airborne, in Hold


def test_setpoint_stream_cut_ends_in_px4s_failsafe(px4_factory, flight, small):
    sc, traj = small
    sitl = px4_factory(*_home(sc))
    f = flight(sitl)
    fl = f.fly(sc, traj)
    fl.stream_cut_at_s = 5.0
    rec = fl.run()
    assert rec.outcome is Outcome.ABORTED
    assert "setpoint stream stopped" in rec.reason and "left OFFBOARD" in rec.reason
    st = f.link.state
    assert st.mode not in ("OFFBOARD", "UNKNOWN")
    said = " ".join(x for _t, _s, x in st.texts).lower()
    assert "failsafe" in said or "offboard" in said, st.texts
    # PX4 flies its failsafe alone: watch it end on the ground, disarmed
    end = f.clock.now_s() + 90.0
    while f.clock.now_s() < end and (st.armed or st.landed_state != 1):
        f.link.pump(f.clock.now_s())
        f.clock.sleep_until(f.clock.now_s() + 0.2)
    assert not st.armed and st.landed_state == 1


def test_px4_going_silent_aborts_without_hanging(px4_factory, flight, small):
    sc, traj = small
    sitl = px4_factory(*_home(sc))
    f = flight(sitl)
    frozen = {"done": False}

    def freeze(info):
        if info.phase == "fly" and info.t_s >= 6.0 and not frozen["done"]:
            frozen["done"] = True
            os.killpg(sitl.proc.pid, signal.SIGSTOP)

    try:
        rec = f.fly(sc, traj, progress=freeze).run()
    finally:
        if frozen["done"]:
            os.killpg(sitl.proc.pid, signal.SIGCONT)
    assert frozen["done"]
    assert rec.outcome is Outcome.ABORTED and rec.reason.startswith("link lost"), rec.reason
    assert np.isfinite(rec.t_stream_end_s)

