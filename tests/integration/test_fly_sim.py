"""``mission fly --sim`` end to end on loopback: plan, fly the built-in simlink in lockstep over
MAVLink, and check the flight report as flown (coverage, collision, tracking, tilt), the tlog,
the figures; a link cut, Ctrl-C and a far-away home; the threaded ``--speed`` simulator."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import mission.cli.cmd_fly as cmd_fly
from mission.cli.main import build_parser, main
from mission.fly.flighttypes import FlightUpdate
from mission.scenario.model import Scenario
from simlink.airframe.params import PAPER_QUAD
from simlink.harness import inprocess

ROOT = Path(__file__).resolve().parents[2]


def _plan_tilt_deg(traj) -> float:
    """The tilt the plan itself asks for (flatness with the airframe's drag)."""
    t = np.arange(0.0, traj.duration_s, 0.004)
    smp = traj.sample_many(t)
    a, v = np.asarray(smp.acc_enu_m_s2), np.asarray(smp.vel_enu_m_s)
    k = PAPER_QUAD.drag_xy_n_s_m / PAPER_QUAD.mass_kg
    h = np.hypot(a[:, 0] + k * v[:, 0], a[:, 1] + k * v[:, 1])
    return float(np.degrees(np.max(np.arctan2(h, PAPER_QUAD.gravity_m_s2 + a[:, 2]))))


def _args(*argv):
    return build_parser().parse_args(["fly", *argv])


def _check_completed(rep: dict, out: Path) -> None:
    assert rep["outcome"] == "completed", rep["reason"]
    assert rep["coverage"]["all_covered"], rep["coverage"]
    assert not rep["min_clearance"]["collision"]
    assert rep["min_clearance"]["distance_m"] > 0.5
    assert rep["tracking"]["rmse_m"] <= 0.10
    assert rep["tracking"]["max_m"] <= 0.30
    # on the plan's own time to its end, less the last half metre of descent flown slowly
    assert rep["flown_duration_s"] == pytest.approx(
        rep["touchdown_from_t_s"] or rep["planned_duration_s"], abs=0.05)
    assert rep["landing"]["distance_to_end_m"] <= 0.3 and rep["landing"]["landed_state"] == 1
    sp = rep["setpoints"]
    assert sp["achieved_rate_hz"] == pytest.approx(50.0, rel=1e-3) and sp["skipped"] == 0
    assert rep["vehicle_after"]["armed"] is False and rep["vehicle_after"]["crash"] is None
    for name in ("flight.json", "trajectory.png", "states.png", "session.tlog"):
        assert (out / "flight" / name).stat().st_size > 1000, name
    from pymavlink import mavutil

    tl = mavutil.mavlink_connection(str(out / "flight" / "session.tlog"), dialect="common")
    kinds: dict[str, int] = {}
    while (m := tl.recv_match()) is not None:
        kinds[m.get_type()] = kinds.get(m.get_type(), 0) + 1
    assert kinds["SET_POSITION_TARGET_LOCAL_NED"] >= sp["count"]
    assert kinds["HEARTBEAT"] > 10 and kinds["LOCAL_POSITION_NED"] > 100


@pytest.mark.slow  # 17 s small, 49 s substation (loaded machine)
@pytest.mark.parametrize("name", ["small", "substation"])
def test_fly_sim_completes_as_flown(name, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["fly", str(ROOT / "missions" / f"{name}.json"), "--sim", "--out", str(out)])
    text = capsys.readouterr().out
    rep = json.loads((out / "flight" / "flight.json").read_text())
    assert rc == 0, rep["reason"]
    _check_completed(rep, out)
    from mission.timing.trajectory import Trajectory

    traj = Trajectory.from_csv(out / "trajectory.csv")
    # The paper's 20 deg is not met as flown: the timing stage's plan itself asks for 19.7 deg
    # (small) at its sharpest turn, and simlink's controller adds ~3.5 deg there (23.1 deg
    # flown; the in-process fly_trajectory flies 25.3 deg on the same plan). Bound what the
    # streamer is responsible for: no more than the plan's demand + 4 deg.
    assert rep["max_tilt_deg"] <= max(20.0, _plan_tilt_deg(traj) + 4.0)
    # the default 20 deg budget less the tracking allowance (mission.timing.tilt_allowance)
    assert rep["max_tilt_deg"] <= 20.0
    assert "COMPLETED" in text and "POIs covered" in text and "tracking: RMSE" in text
    assert (out / "report.json").exists()  # the plan's outputs sit beside the flight


@pytest.mark.slow  # 11 s
def test_link_cut_mid_flight_is_a_clear_aborted_report(tmp_path, monkeypatch):
    real = inprocess.SimVehicle
    monkeypatch.setattr(inprocess, "SimVehicle", lambda sc, speed: real(
        sc, speed, during_flight=inprocess.cut_link_at(8.0)))
    out = tmp_path / "out"
    args = _args(str(ROOT / "missions" / "small.json"), "--sim", "--out", str(out), "--quiet")
    rc = cmd_fly.run(args)
    assert rc == 1
    rep = json.loads((out / "flight" / "flight.json").read_text())
    assert rep["outcome"] == "aborted" and rep["reason"].startswith("link lost")
    after = rep["vehicle_after"]
    assert after["failsafes"][0]["reason"] == "offboard signal lost"
    assert after["armed"] is False and after["landed"] and after["crash"] is None
    assert 8.0 < rep["flown_duration_s"] < 8.0 + 5.0


@pytest.mark.slow  # 10 s
def test_ctrl_c_mid_flight_leaves_hold_and_a_report(tmp_path, monkeypatch):
    out = tmp_path / "out"
    args = _args(str(ROOT / "missions" / "small.json"), "--sim", "--out", str(out), "--quiet")

    def ctrl_c(_vehicle, info):
        if info.phase == "fly" and info.t_s >= 5.0:
            raise KeyboardInterrupt

    real = inprocess.SimVehicle
    monkeypatch.setattr(inprocess, "SimVehicle",
                        lambda sc, speed: real(sc, speed, during_flight=ctrl_c))
    assert cmd_fly.run(args) == 1
    rep = json.loads((out / "flight" / "flight.json").read_text())
    assert rep["outcome"] == "aborted" and "Ctrl-C" in rep["reason"]
    assert rep["vehicle_after"]["final_mode"] == "HOLD" and rep["vehicle_after"]["armed"]


@pytest.mark.slow  # 7 s
def test_home_far_from_start_is_refused_before_arming(tmp_path, monkeypatch, capsys):
    real = inprocess.SimVehicle

    def elsewhere(scenario, speed):  # the vehicle stands 25 m east of the plan's start
        moved = dataclasses.replace(scenario, start_m=(scenario.start_m[0] + 25.0,
                                                       scenario.start_m[1]))
        sim = real(moved, speed)
        elsewhere.sim = sim
        return sim

    monkeypatch.setattr(inprocess, "SimVehicle", elsewhere)
    out = tmp_path / "out"
    rc = main(["fly", str(ROOT / "missions" / "small.json"), "--sim", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert "home position is 25.0 m from the scenario start" in err and "Traceback" not in err
    assert not (out / "flight" / "flight.json").exists()
    assert not elsewhere.sim.server.sim.armed


@pytest.mark.slow  # 22 s
def test_threaded_simulator_at_speed(tmp_path):
    out = tmp_path / "out"
    rc = main(["fly", str(ROOT / "missions" / "small.json"), "--sim", "--speed", "4",
               "--out", str(out), "--quiet"])
    rep = json.loads((out / "flight" / "flight.json").read_text())
    assert rc == 0, rep["reason"]
    assert rep["coverage"]["all_covered"] and not rep["min_clearance"]["collision"]
    assert rep["tracking"]["rmse_m"] <= 0.15  # wall-clock pacing on a shared CPU


@pytest.mark.parametrize("argv, needle", [
    (["--connect", "serial:/dev/null"], "serial:/dev/null"),
    (["--sim", "--rate-hz", "10"], "rate_hz = 10"),
    (["--sim", "--speed", "0"], "--speed = 0"),
    (["--sim", "--speed", "1e-300"], "--speed = 1e-300: must be in [0.05, 1000]"),
    (["--sim", "--tracking-limit-m", "nan"], "tracking_limit_m = nan"),
    (["--sim", "--battery-endurance-s", "-5"], "full_battery_endurance_s = -5"),
    (["--sim", "--tracking-allowance-m", "wide"], "--tracking-allowance-m = 'wide'"),
    (["--sim", "--tracking-allowance-m", "-1"], "--tracking-allowance-m = -1: must be in [0, 5]"),
    (["--sim", "--tilt-allowance-deg", "steep"], "--tilt-allowance-deg = 'steep'"),
    (["--sim", "--tilt-allowance-deg", "18"], "--tilt-allowance-deg = 18: leaves 2 deg"),
])
def test_bad_options_are_one_line_and_exit_2(argv, needle, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["fly", str(ROOT / "missions" / "small.json"), "--out", str(out), *argv])
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.slow  # 30 s
def test_connect_to_a_served_vehicle_on_the_wall_clock(tmp_path):
    """The path a real PX4 takes: ``--connect udpin:...`` on the wall clock (the vehicle's
    simulator runs at 2x, given as --speed), the vehicle sending to us like PX4's API link.

    Speed 2, not more: the served simulator and the streamer share this process's GIL, and at 4x
    on a loaded 2-core CI machine the vehicle fell behind its own clock (RMSE 0.32 m, once a 2.1 m
    tracking abort); at 2x it keeps up with a wide margin."""
    from simlink_fixtures import free_udp_port, serve

    port = free_udp_port()
    srv, _ = serve("small.json", url=f"udpout:127.0.0.1:{port}", speed=2.0)
    out = tmp_path / "out"
    try:
        rc = main(["fly", str(ROOT / "missions" / "small.json"), "--connect",
                   f"udpin:127.0.0.1:{port}", "--speed", "2", "--out", str(out), "--quiet"])
    finally:
        srv.stop()
    rep = json.loads((out / "flight" / "flight.json").read_text())
    assert rc == 0, rep["reason"]
    assert rep["coverage"]["all_covered"] and not rep["min_clearance"]["collision"]
    assert rep["tracking"]["rmse_m"] <= 0.3  # wall-clock pacing on a shared CPU
    after = rep["vehicle_after"]  # a real vehicle: only what its own messages said
    assert after["source"].startswith("the vehicle's own messages")
    assert after["armed"] is False and after["landed"] and after["failsafes"] == []
    assert not srv.sim.armed and srv.sim.crashed is None


def test_scenario_loads():  # the helper scenario is the bundled one
    assert Scenario.from_file(ROOT / "missions" / "small.json").pois


@pytest.mark.slow  # 16 s
def test_a_real_sigint_mid_flight_leaves_hold(tmp_path):
    """SIGINT to the ``mission fly`` process (real time, --speed 1): Hold, report, exit 1."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "mission.cli.main", "fly", str(ROOT / "missions" / "small.json"),
         "--sim", "--speed", "1", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
        env={**os.environ, "PYTHONUNBUFFERED": "1"}, preexec_fn=_as_in_a_terminal)
    try:
        deadline = time.monotonic() + 90.0
        line = ""
        while "flying offboard" not in line and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                break
        assert "flying offboard" in line, proc.stderr.read()
        time.sleep(9.0)  # connect ~2 s, pre-stream 1.2 s, arm, then seconds of the 24 s plan
        proc.send_signal(signal.SIGINT)
        rest, err = proc.communicate(timeout=60.0)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    rep = json.loads((out / "flight" / "flight.json").read_text())
    assert rep["outcome"] == "aborted" and "Ctrl-C" in rep["reason"] and "in Hold" in rep["reason"]
    assert rep["vehicle_after"]["final_mode"] == "HOLD" and rep["vehicle_after"]["armed"]
    assert 2.0 < rep["flown_duration_s"] < 20.0
    assert "Traceback" not in err and "ABORTED" in rest


def test_progress_line_on_a_terminal_shows_phase_time_pois_and_off_path():
    import io

    from mission.pipeline.run import plan

    sc = Scenario.from_file(ROOT / "missions" / "small.json")
    traj = plan(sc).trajectory

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty = Tty()
    prog = cmd_fly._Progress(sc, traj, tty)
    smp = traj.sample(10.0)
    from mission.core.frames import enu_to_ned

    prog(FlightUpdate("fly", 10.0, traj.duration_s, "OFFBOARD", True,
                      enu_to_ned(smp.pos_enu_m), np.zeros(3), None))
    prog.done()
    text = tty.getvalue()
    assert text.startswith(f"\r[      fly]   10.0/{traj.duration_s:.1f} s  POIs ")
    assert "off path  0.00 m  OFFBOARD armed" in text and text.endswith("\n")
    quiet = io.StringIO()
    cmd_fly._Progress(sc, traj, quiet)(FlightUpdate("fly", 1.0, 2.0, "X", False, None,
                                                    np.zeros(3), None))
    assert quiet.getvalue() == ""  # silent in pipes


@pytest.mark.slow  # 34 s
def test_ten_percent_packet_loss_both_ways_still_completes(tmp_path, monkeypatch):
    """simlink's seeded fault injection drops 10 % of the packets in each direction: commands
    are retried until acknowledged, the stream and the watchdogs ride it out."""
    from simlink.mavlink.transport import Faults

    real = inprocess.SimVehicle
    monkeypatch.setattr(inprocess, "SimVehicle",
                        lambda sc, speed: real(sc, speed, Faults(drop=0.1, seed=3)))
    out = tmp_path / "out"
    rc = main(["fly", str(ROOT / "missions" / "small.json"), "--sim", "--out", str(out),
               "--quiet"])
    rep = json.loads((out / "flight" / "flight.json").read_text())
    assert rc == 0, rep["reason"]
    assert rep["coverage"]["all_covered"] and rep["tracking"]["rmse_m"] <= 0.10
    assert rep["vehicle_after"]["armed"] is False


def _as_in_a_terminal() -> None:
    """The child's Ctrl-C as in a terminal: a test run started in the background (``cmd &``
    ignores SIGINT, and the ignore is inherited) must not leave the command deaf to it."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
