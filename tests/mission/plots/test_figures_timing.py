"""profile.png and the speed-coloured track are written (PNG, atomically)."""

from __future__ import annotations

import numpy as np

from mission.plots.figures_timing import plot_profile, plot_trajectory_speed
from mission.plots.profiledata import profile_series
from mission.scenario.model import Scenario
from mission.timing.jerk_limited import time_flight


def test_profile_and_speed_figures(tmp_path):
    sc = Scenario.from_dict({
        "name": "f", "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
        "bounds": {"x_min_m": -10, "x_max_m": 50, "y_min_m": -10, "y_max_m": 40},
        "altitude_m": 5.0, "start": {"x_m": 0, "y_m": 0},
        "pois": [{"id": "A", "x_m": 30, "y_m": 20}]}, "f.json")
    flight = time_flight(sc, np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 20.0]]))
    plot_profile(flight.trajectory, sc, tmp_path / "profile.png")
    plot_trajectory_speed(flight.trajectory, sc, tmp_path / "path_speed.png")
    for name in ("profile.png", "path_speed.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["path_speed.png", "profile.png"]
    t, v, a, j, yr = profile_series(flight.trajectory)
    assert t[-1] == flight.trajectory.duration_s
    assert v.max() <= 5.0 and a.max() <= 3.0 * 1.01 and j.max() <= 10.0 * 1.01
