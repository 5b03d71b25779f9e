"""The CSV timing check catches what it claims to catch."""

from __future__ import annotations

import numpy as np
import pytest

from mission.scenario.model import Scenario
from mission.timing.jerk_limited import time_flight
from mission.timing.timecheck import check_trajectory_csv
from mission.timing.trajectory import CSV_COLUMNS


def scenario(obstacles=()) -> Scenario:
    return Scenario.from_dict({
        "name": "c", "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
        "bounds": {"x_min_m": -50, "x_max_m": 80, "y_min_m": -50, "y_max_m": 50},
        "altitude_m": 6.0, "start": {"x_m": 0, "y_m": 0},
        "pois": [{"id": "A", "x_m": 30, "y_m": 0}], "obstacles": list(obstacles)}, "c.json")


@pytest.fixture()
def written(tmp_path):
    sc = scenario()
    flight = time_flight(sc, np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 20.0]]))
    out = tmp_path / "trajectory.csv"
    flight.trajectory.to_csv(out)
    ref = np.vstack([leg.path.sample(0.005)[1] for leg in flight.legs])
    return sc, out, ref


def rewrite(path, fn):
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    rows = fn(rows)
    lines = [",".join(CSV_COLUMNS)] + [",".join(f"{x:.6f}" for x in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")


def test_clean_file_passes(written):
    sc, out, ref = written
    chk = check_trajectory_csv(out, sc, ref)
    assert chk.ok, chk.failures
    assert chk.max_speed_m_s <= 5.0 * 1.01 and chk.max_deviation_m < 1e-3


def test_faster_clock_breaks_the_limits(written):
    sc, out, ref = written

    def squeeze(r):
        r[:, 0] *= 0.8  # same positions in 80 % of the time
        return r
    rewrite(out, squeeze)
    chk = check_trajectory_csv(out, sc, ref)
    assert not chk.ok
    assert any(f.startswith("|v|") for f in chk.failures)


def test_shifted_rows_break_the_deviation(written):
    sc, out, ref = written

    def shift(r):
        r[100, 2] += 0.05
        return r
    rewrite(out, shift)
    chk = check_trajectory_csv(out, sc, ref)
    assert any("deviation" in f for f in chk.failures)
    assert chk.max_deviation_m == pytest.approx(0.05, abs=2e-3)


def test_obstacle_clearance_is_checked(written):
    _, out, ref = written
    sc = scenario([{"id": "pole", "type": "circle", "x_m": 15, "y_m": 2, "radius_m": 1.5}])
    chk = check_trajectory_csv(out, sc, ref)
    assert any("clearance" in f for f in chk.failures)
    assert chk.min_clearance_m == pytest.approx(0.5, abs=1e-3)


def test_position_jump_the_velocity_column_hides_is_caught(written):
    """A few millimetres of position jump along the path (an arc-length inversion error) with
    consistent-looking v and a columns must show as an acceleration spike."""
    sc, out, ref = written

    def jump(r):
        moving = np.flatnonzero(np.abs(r[:, 4]) > 1.0)
        k = int(moving[len(moving) // 2])
        r[k:, 1] += 0.006  # later rows 6 mm further along x (the path is along x there)
        return r
    rewrite(out, jump)
    chk = check_trajectory_csv(out, sc, ref, max_deviation_m=1.0)
    assert any(f.startswith("|a|") for f in chk.failures), chk.failures
