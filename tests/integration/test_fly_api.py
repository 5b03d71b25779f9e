"""``mission.fly`` in Python: a real lockstep flight of ``missions/small.json`` on simlink returns
the typed report, and its ``to_dict()`` is ``flight.json`` in exactly the shape ``mission fly``
has always written (the keys and their order pinned here)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import mission

ROOT = Path(__file__).resolve().parents[2]

#: flight.json's top-level keys, in file order, of an offboard flight on simlink
FLIGHT_JSON_KEYS = [
    "scenario", "mode", "outcome", "reason", "planned_duration_s", "flown_duration_s",
    "final_mode", "phases", "telemetry_samples", "takeoff_wait_s", "tracked_from_t_s",
    "touchdown_from_t_s", "arm_attempts", "vehicle_setup", "tracking", "max_speed_m_s",
    "max_accel_m_s2", "max_tilt_deg", "min_clearance", "coverage", "landing", "home",
    "energy_used_j", "photos", "setpoints", "mission_items_reached", "status_texts", "link",
    "vehicle_after", "wall_time_s"]
SECTION_KEYS = {
    "vehicle_setup": ["params", "params_from", "uploaded", "fence", "verified"],
    "tracking": ["rmse_m", "max_m", "max_at_t_s", "max_at_m", "samples", "lag_s",
                 "rmse_at_lag_m"],
    "min_clearance": ["distance_m", "obstacle", "at_m", "collision", "airframe_radius_m"],
    "coverage": ["covered", "total", "all_covered", "pois"],
    "landing": ["landed_state", "armed", "landed_at_t_s", "on_ground_at_m",
                "on_ground_distance_to_end_m", "touchdown_at_t_s", "at_m", "distance_to_end_m",
                "distance_to_home_m"],
    "home": ["from_start_m", "alt_amsl_m", "alt_changes_in_flight", "largest_alt_step_m",
             "alt_range_m"],
    "setpoints": ["count", "skipped", "achieved_rate_hz", "interval_mean_s", "jitter_std_s",
                  "lag_max_s"],
    "link": ["messages_in", "messages_out"],
    "vehicle_after": ["final_mode", "armed", "landed", "failsafes", "crash", "photos",
                      "energy_used_j", "sim_time_s"],
}


@pytest.mark.slow  # one lockstep flight: ~20 s on the loaded 2-core machine
def test_fly_returns_the_typed_report_of_flight_json(tmp_path):
    seen = []
    report = mission.fly(ROOT / "missions" / "small.json", tmp_path / "out",
                         on_flight=lambda info: seen.append(info.phase))
    assert isinstance(report, mission.FlightReport)
    assert report.completed and report.all_covered, report.reason
    assert report.min_clearance_m > 0.5 and report.tracking_rmse_m <= 0.10
    on_disk = json.loads((tmp_path / "out" / "flight" / "flight.json").read_text())
    assert report.to_dict() == on_disk
    assert list(on_disk) == FLIGHT_JSON_KEYS
    for section, keys in SECTION_KEYS.items():
        assert list(on_disk[section]) == keys, section
    assert sorted(on_disk["coverage"]["pois"]) == ["P1", "P2", "P3", "P4", "P5"]
    assert mission.FlightReport.read(tmp_path / "out" / "flight" / "flight.json") == report
    assert "fly" in seen  # the caller's progress callback saw the flight
    for name in ("report.json", "mission.plan", "flight/trajectory.png", "flight/states.png",
                 "flight/session.tlog"):
        assert (tmp_path / "out" / name).stat().st_size > 1000, name
