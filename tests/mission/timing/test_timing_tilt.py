"""The timing stage's tilt budget: |a_h + k v_h| <= g tan(max_tilt_deg) along the plan."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from timing_cases import figure_eight, scenario

from mission.core.errors import PlanningError, ScenarioError
from mission.scenario.model import Scenario, VehicleLimits
from mission.smooth.path import ArcLengthPath
from mission.timing.jerk_limited import time_flight

G = 9.80665
MISSIONS = Path(__file__).resolve().parents[3] / "missions"


def planned_tilt_deg(traj, drag_per_mass_1_s: float) -> np.ndarray:
    """Tilt (N,) deg of the thrust the plan needs: specific force a - g + k v (level flight)."""
    f_h = traj.acc_enu_m_s2[:, :2] + drag_per_mass_1_s * traj.vel_enu_m_s[:, :2]
    return np.degrees(np.arctan2(np.linalg.norm(f_h, axis=1), G + traj.acc_enu_m_s2[:, 2]))


def test_tilt_budget_binds_and_is_held_with_drag():
    path = ArcLengthPath.from_curve(figure_eight(25.0), 0.0, 1.0, z_m=8.0)
    free = time_flight(scenario(), path).trajectory
    assert planned_tilt_deg(free, 0.3).max() > 16.0   # the budget below does bind
    sc = scenario(max_tilt_deg=14.0, drag_per_mass_1_s=0.3)
    flight = time_flight(sc, path)
    tilt = planned_tilt_deg(flight.trajectory, 0.3)
    assert tilt.max() <= 14.0 + 1e-3
    assert flight.trajectory.duration_s > free.duration_s
    # the other limits still hold
    acc = np.linalg.norm(flight.trajectory.acc_enu_m_s2, axis=1)
    assert acc.max() <= sc.vehicle.max_accel_m_s2 + 1e-6


@settings(max_examples=6, deadline=None)
@given(tilt=st.floats(12.0, 25.0), drag=st.floats(0.0, 0.3))  # feasible: k v_max < A
def test_tilt_budget_invariant(tilt, drag):
    path = ArcLengthPath.from_curve(figure_eight(18.0), 0.0, 1.0, z_m=8.0)
    traj = time_flight(scenario(max_tilt_deg=tilt, drag_per_mass_1_s=drag), path).trajectory
    assert planned_tilt_deg(traj, drag).max() <= tilt + 1e-3


def test_default_budget_does_not_change_plans():
    # PX4's MPC_TILTMAX_AIR default (45 deg) does not bind a 3 m/s^2 vehicle: same plan as none
    assert VehicleLimits().max_tilt_deg == 45.0
    path = ArcLengthPath.from_curve(figure_eight(20.0), 0.0, 1.0, z_m=8.0)
    a = time_flight(scenario(), path).trajectory
    b = time_flight(scenario(max_tilt_deg=89.0, drag_per_mass_1_s=0.0), path).trajectory
    assert a.duration_s == pytest.approx(b.duration_s, abs=1e-9)
    np.testing.assert_allclose(a.pos_enu_m, b.pos_enu_m, atol=1e-9)


def test_budget_leaving_no_acceleration_is_a_planning_error():
    path = ArcLengthPath.from_polyline([[0, 0, 8], [50, 0, 8]])
    with pytest.raises(PlanningError, match="max_tilt_deg"):
        time_flight(scenario(max_tilt_deg=1.0, drag_per_mass_1_s=0.5), path)


@pytest.mark.parametrize(("field", "value", "msg"), [
    ("max_tilt_deg", 90, "must be <= 89"), ("max_tilt_deg", 0, "must be >= 1"),
    ("max_tilt_deg", "x", "must be a number"), ("drag_per_mass_1_s", -0.1, "must be >= 0"),
])
def test_bad_tilt_fields_name_field_and_value(field, value, msg):
    with pytest.raises(ScenarioError, match=f"vehicle.{field}.*{msg}"):
        scenario(**{field: value})


def test_bundled_substation_plan_within_its_tilt_budget():
    from mission.pipeline.run import plan
    sc = Scenario.from_file(MISSIONS / "substation.json")
    assert sc.vehicle.max_tilt_deg == 17.0  # 20 deg flown, less the tracking allowance
    traj = plan(sc).trajectory
    assert planned_tilt_deg(traj, sc.vehicle.drag_per_mass_1_s).max() <= 17.0 + 1e-3
    assert math.isclose(sc.vehicle.drag_per_mass_1_s, 0.08 / 0.5)
