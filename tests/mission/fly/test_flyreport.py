"""The flight report from recorded telemetry: tracking error against the plan at the same
time, coverage and clearance as flown against the exact geometry, tilt, speeds, JSON safety,
figures; on synthetic telemetry (no simulator), so every number has a known answer."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.core.errors import MissionError
from mission.core.frames import enu_to_ned
from mission.fly.flyreport import (
    build_report,
    flown_track,
    states_figure,
    trajectory_figure,
    write_flight,
)
from mission.fly.offboard import FlightRecord, Outcome, SetpointTiming
from mission.fly.report import FlightReport
from mission.fly.vehicle import VehicleLink
from mission.scenario.model import Scenario
from mission.timing.trajectory import build_table

MISSIONS = Path(__file__).resolve().parents[3] / "missions"
SMALL = Scenario.from_file(MISSIONS / "small.json")


def _line(p0, p1, duration_s=10.0, n=201):
    """A constant-velocity trajectory from p0 to p1 (ENU, m)."""
    t = np.linspace(0.0, duration_s, n)
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    pos = p0 + (p1 - p0) * (t / duration_s)[:, None]
    vel = np.tile((p1 - p0) / duration_s, (n, 1))
    return build_table(t, pos, vel, np.zeros((n, 3)), np.zeros(n), np.zeros(n))


class _Conn:  # no message_hooks: VehicleLink only needs the attribute to be absent
    pass


def _record(traj, offset_enu_m=(0.0, 0.0, 0.0), t0=5.0, rate_hz=30.0, tilt_rad=0.0,
            outcome=Outcome.COMPLETED):
    """A record whose telemetry is the plan shifted by ``offset_enu_m`` (vehicle NED)."""
    link = VehicleLink(_Conn())
    t = np.arange(0.0, traj.duration_s, 1.0 / rate_hz)
    smp = traj.sample_many(t)
    pos = np.asarray(smp.pos_enu_m) + np.asarray(offset_enu_m)
    for ti, p, v in zip(t, pos, np.asarray(smp.vel_enu_m_s), strict=True):
        n = enu_to_ned(p)
        vn = enu_to_ned(v)
        link.telemetry.pos.append((t0 + ti, *n, *vn))
        link.telemetry.att.append((t0 + ti, tilt_rad, 0.0, 0.0))
    timing = SetpointTiming([t0 + k * 0.02 for k in range(11)],
                            [t0 + k * 0.02 for k in range(11)])
    return FlightRecord(outcome, "test", traj.duration_s, t0, t0 + traj.duration_s, timing,
                        link, np.zeros(3), [(0.0, "fly")], "LAND")


@settings(max_examples=15)
@given(dx=st.floats(-0.5, 0.5), dy=st.floats(-0.5, 0.5), dz=st.floats(-0.3, 0.3))
def test_tracking_error_of_a_constant_offset_is_that_offset(dx, dy, dz):
    traj = _line((2.0, 2.0, 5.0), (2.0, 12.0, 5.0))
    rep = build_report(_record(traj, (dx, dy, dz)), SMALL, traj)
    d = float(np.linalg.norm([dx, dy, dz]))
    assert rep["tracking"]["rmse_m"] == pytest.approx(d, abs=2e-4)
    assert rep["tracking"]["max_m"] == pytest.approx(d, abs=2e-4)
    assert rep["max_speed_m_s"] == pytest.approx(1.0, abs=1e-3)
    assert rep["max_accel_m_s2"] == pytest.approx(0.0, abs=1e-6)


def test_coverage_and_clearance_as_flown_match_brute_force():
    sc = SMALL
    c = next(o for o in sc.obstacles if hasattr(o, "center_m"))
    cx, cy = c.center_m
    # fly straight through the middle of a circular obstacle: a collision
    traj = _line((cx - 10.0, cy, 5.0), (cx + 10.0, cy, 5.0))
    rep = build_report(_record(traj), sc, traj)
    assert rep["min_clearance"]["collision"] is True
    assert rep["min_clearance"]["obstacle"] == c.id
    assert rep["min_clearance"]["distance_m"] == pytest.approx(-c.radius_m, abs=0.06)
    assert rep["outcome"] == "crashed"  # a completed flight through an obstacle is not one
    for pid, p, r in zip(sc.poi_ids, sc.poi_xy_m, sc.poi_radii_m, strict=True):
        # distance from the POI to the segment y = cy, x in [cx - 10, cx + 10]
        x = np.clip(p[0], cx - 10.0, cx + 10.0)
        d = float(np.hypot(p[0] - x, p[1] - cy))
        got = rep["coverage"]["pois"][pid]
        assert got["closest_m"] == pytest.approx(d, abs=0.03)
        assert got["covered"] == (got["closest_m"] <= r)


def test_tilt_and_setpoint_numbers():
    traj = _line((2.0, 2.0, 5.0), (2.0, 12.0, 5.0))
    rep = build_report(_record(traj, tilt_rad=np.radians(12.0)), SMALL, traj)
    assert rep["max_tilt_deg"] == pytest.approx(12.0, abs=1e-6)
    assert rep["setpoints"]["achieved_rate_hz"] == pytest.approx(50.0)
    assert rep["flown_duration_s"] == pytest.approx(10.0)


def test_an_empty_record_is_json_safe(tmp_path):
    traj = _line((2.0, 2.0, 5.0), (2.0, 12.0, 5.0))
    rec = FlightRecord(Outcome.ABORTED, "link lost", traj.duration_s, None, None,
                       SetpointTiming(), VehicleLink(_Conn()), np.zeros(3), [], "HOLD")
    rep = write_flight(tmp_path / "flight", rec, SMALL, traj)
    back = json.loads((tmp_path / "flight" / "flight.json").read_text())
    assert back["outcome"] == "aborted" and back["tracking"]["rmse_m"] is None
    assert back["coverage"]["covered"] == 0 and rep.to_dict() == back


def test_figures_are_written(tmp_path):
    traj = _line((2.0, 2.0, 5.0), (2.0, 12.0, 5.0))
    write_flight(tmp_path / "f", _record(traj, (0.2, 0.0, 0.0)), SMALL, traj)
    for name in ("flight.json", "trajectory.png", "states.png"):
        assert (tmp_path / "f" / name).stat().st_size > 1000


def test_the_report_is_typed_and_reads_back_as_written(tmp_path):
    traj = _line((2.0, 2.0, 5.0), (2.0, 12.0, 5.0))
    rep = write_flight(tmp_path / "f", _record(traj, (0.2, 0.0, 0.0)), SMALL, traj,
                       figures=False, wall_time_s=1.5)
    assert isinstance(rep, FlightReport)
    assert rep.outcome == "completed" and rep.completed and rep.mode == "offboard"
    assert rep.tracking_rmse_m == pytest.approx(0.2, abs=1e-3)
    assert rep.wall_time_s == 1.5 and rep.vehicle_after is None
    text = (tmp_path / "f" / "flight.json").read_text()
    assert text == rep.to_json()
    back = FlightReport.read(tmp_path / "f" / "flight.json")
    assert back == rep and back.to_dict() == json.loads(text)
    # the optional sections absent from the file stay absent; the required ones are there
    assert "vehicle_after" not in json.loads(text) and "arm_attempts" not in json.loads(text)
    assert json.loads(text)["touchdown_from_t_s"] is None
    # to_dict is a copy: changing it leaves the report alone
    d = rep.to_dict()
    d["coverage"]["covered"] = 99
    assert rep.coverage["covered"] != 99
    assert "FlightReport('small-yard', offboard, completed" in repr(rep)
    assert len(repr(rep)) < 250


@pytest.mark.parametrize(("change", "message"), [
    (lambda d: d.pop("coverage"), "missing field 'coverage'"),
    (lambda d: d.update(coverge={}), "unknown field 'coverge'"),
])
def test_a_malformed_report_names_the_field(tmp_path, change, message):
    traj = _line((2.0, 2.0, 5.0), (2.0, 12.0, 5.0))
    data = build_report(_record(traj), SMALL, traj)
    change(data)
    (tmp_path / "flight.json").write_text(json.dumps(data))
    with pytest.raises(MissionError, match=message):
        FlightReport.read(tmp_path / "flight.json")
    (tmp_path / "bad.json").write_text("[1, 2]")
    with pytest.raises(MissionError, match="expected a JSON object"):
        FlightReport.read(tmp_path / "bad.json")


def test_the_flight_figures_are_matplotlib_figures():
    from matplotlib.figure import Figure

    traj = _line((2.0, 2.0, 5.0), (2.0, 12.0, 5.0))
    rec = _record(traj, (0.2, 0.0, 0.0))
    fig = trajectory_figure(SMALL, traj, rec)
    assert isinstance(fig, Figure)
    flown = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_color() == "#1f5fbf"]
    assert len(flown) == 1 and np.allclose(flown[0].get_xdata()[:3], 2.2)
    states = states_figure(traj, rec, "t")
    assert isinstance(states, Figure) and len(states.axes) == 9
    assert states._suptitle.get_text() == "t"
    empty = FlightRecord(Outcome.ABORTED, "link lost", traj.duration_s, None, None,
                         SetpointTiming(), VehicleLink(_Conn()), np.zeros(3), [], "HOLD")
    assert states_figure(traj, empty) is None


def test_home_its_offset_from_the_start_and_its_altitude_steps_in_flight():
    # PX4 moves home's altitude in the air (its GNSS home correction; 1-2 m steps on SITL):
    # the report counts the steps after the stream starts, the largest, and the range about
    # the altitude home had when the flight began; the landing is measured against home too
    from mission.fly.vehicle import Home

    start = np.asarray(SMALL.start_m, dtype=float)
    end = start + np.array([3.0, 4.0])  # lands 5 m from small's end (= its start)
    traj = _line([*start, 5.0], [*end, 0.0])
    rec = _record(traj, t0=5.0)
    st_ = rec.link.state

    def home(alt, lat=0.0, ne=(start[1], start[0] + 1.0)):  # 1 m east of the start
        return Home(lat, 0.0, alt, (*ne, 12.0 - alt))

    # set at boot, corrected in flight (t0 = 5 s), then a new home where it landed (PX4 does)
    st_.home_changes[:] = [(1.0, home(12.0)), (3.0, home(12.4)), (6.0, home(13.5)),
                           (9.0, home(11.9)), (12.0, home(12.3)),
                           (16.0, home(12.1, lat=1e-5, ne=(end[1], end[0])))]
    st_.home = st_.home_changes[-1][1]
    rep = build_report(rec, SMALL, traj)
    home = rep["home"]
    assert home["from_start_m"] == pytest.approx(1.0, abs=1e-6)
    assert home["alt_changes_in_flight"] == 3  # 12.4 (at the start) -> 13.5 -> 11.9 -> 12.3
    assert home["largest_alt_step_m"] == pytest.approx(1.6)
    assert home["alt_range_m"] == pytest.approx([-0.5, 1.1])
    # landed 5 m from the scenario's end, hypot(2, 4) from the home it flew from
    assert rep["landing"]["distance_to_end_m"] == pytest.approx(5.0, abs=0.05)
    assert rep["landing"]["distance_to_home_m"] == pytest.approx(np.hypot(2.0, 4.0), abs=0.05)
    typed = FlightReport.from_dict(json.loads(json.dumps(rep)))
    assert typed.to_dict()["home"] == rep["home"]


def test_a_mission_flights_heights_are_above_the_home_px4_flew_them_from():
    # Mission mode: PX4 flies an item's height above its home of the moment, and moves home's
    # altitude in the air (SITL: 1-2 m steps). Home 1 m higher from t = 8 s (NED z -1 m) and
    # the vehicle 1 m higher with it: the track is the plan's heights; an OFFBOARD flight
    # (local setpoints, home not involved) keeps its raw heights
    from dataclasses import fields

    from mission.fly.missionfly import MissionRecord
    from mission.fly.vehicle import Home

    start = np.asarray(SMALL.start_m, dtype=float)
    traj = _line([*start, 5.0], [*(start + [10.0, 0.0]), 5.0])
    rec = _record(traj, t0=5.0)
    tel = rec.link.telemetry.pos
    tel[:] = [(t, n, e, d - (1.0 if t >= 8.0 else 0.0), *v) for t, n, e, d, *v in tel]
    st_ = rec.link.state
    boot = Home(0.0, 0.0, 12.0, (start[1], start[0], 0.0))
    st_.home_changes[:] = [(1.0, boot), (8.0, Home(0.0, 0.0, 13.0, (start[1], start[0], -1.0))),
                           (30.0, Home(1e-5, 0.0, 12.5, (0.0, 0.0, -0.5)))]  # landed: new home
    st_.home = st_.home_changes[-1][1]
    mission = MissionRecord(**{f.name: getattr(rec, f.name) for f in fields(rec)}, mission={})
    z = flown_track(mission)["pos_enu_m"][:, 2]
    assert np.allclose(z, 5.0, atol=1e-9)
    raw = flown_track(rec)["pos_enu_m"][:, 2]
    t = np.asarray([row[0] for row in tel])
    assert np.allclose(raw[t >= 8.0], 6.0) and np.allclose(raw[t < 8.0], 5.0)
