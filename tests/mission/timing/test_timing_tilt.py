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
from mission.timing.config import TimingConfig
from mission.timing.jerk_limited import time_flight
from mission.timing.limits import tilt_budget, tracking_allowance_m_s2

G = 9.80665
NO_ALLOWANCE = TimingConfig(tracking=None)   # the budget's mechanics alone
MISSIONS = Path(__file__).resolve().parents[3] / "missions"


def planned_tilt_deg(traj, drag_per_mass_1_s: float) -> np.ndarray:
    """Tilt (N,) deg of the thrust the plan needs: specific force a - g + k v (level flight)."""
    f_h = traj.acc_enu_m_s2[:, :2] + drag_per_mass_1_s * traj.vel_enu_m_s[:, :2]
    return np.degrees(np.arctan2(np.linalg.norm(f_h, axis=1), G + traj.acc_enu_m_s2[:, 2]))


def test_tilt_budget_binds_and_is_held_with_drag():
    path = ArcLengthPath.from_curve(figure_eight(25.0), 0.0, 1.0, z_m=8.0)
    free = time_flight(scenario(max_tilt_deg=45.0), path).trajectory
    assert planned_tilt_deg(free, 0.3).max() > 16.0   # the budget below does bind
    sc = scenario(max_tilt_deg=14.0, drag_per_mass_1_s=0.3)
    flight = time_flight(sc, path, config=NO_ALLOWANCE)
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
    traj = time_flight(scenario(max_tilt_deg=tilt, drag_per_mass_1_s=drag), path,
                       config=NO_ALLOWANCE).trajectory
    assert planned_tilt_deg(traj, drag).max() <= tilt + 1e-3


def test_default_budget_is_20_deg_less_the_tracking_allowance():
    # the paper's 20 deg flown: the plan keeps g tan(20 deg) less the cascade's overshoot
    assert VehicleLimits().max_tilt_deg == 20.0
    path = ArcLengthPath.from_curve(figure_eight(20.0), 0.0, 1.0, z_m=8.0)
    sc = scenario()
    d = tracking_allowance_m_s2(sc.vehicle, TimingConfig())
    planned = time_flight(sc, path).trajectory
    limit = math.degrees(math.atan((G * math.tan(math.radians(20.0)) - d) / G))
    assert planned_tilt_deg(planned, sc.vehicle.drag_per_mass_1_s).max() <= limit + 1e-3
    # and it binds: without the allowance the same path is flown faster and tilts more
    free = time_flight(sc, path, config=NO_ALLOWANCE).trajectory
    assert free.duration_s < planned.duration_s
    assert planned_tilt_deg(free, sc.vehicle.drag_per_mass_1_s).max() > limit + 0.5


def test_budget_below_the_drag_at_top_speed_caps_topp_and_stops_the_chain():
    path = ArcLengthPath.from_polyline([[0, 0, 8], [50, 0, 8]])
    chain = TimingConfig(method="chain")
    with pytest.raises(PlanningError, match="max_tilt_deg"):
        time_flight(scenario(max_tilt_deg=1.0, drag_per_mass_1_s=0.5), path, config=chain)
    # the chain needs acceleration left at top speed; TOPP caps the speed below A / k instead
    with pytest.raises(PlanningError, match="max_tilt_deg"):
        time_flight(scenario(max_tilt_deg=8.0), path, config=chain)
    traj = time_flight(scenario(max_tilt_deg=8.0), path).trajectory
    top = float(np.max(np.linalg.norm(traj.vel_enu_m_s, axis=1)))
    sc8 = scenario(max_tilt_deg=8.0).vehicle
    a8, k8 = tilt_budget(sc8, TimingConfig())
    assert 0.5 < top <= a8 / k8 < 4.95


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
    assert sc.vehicle.max_tilt_deg == 20.0  # the default: no hand-set budget any more
    traj = plan(sc).trajectory
    d = tracking_allowance_m_s2(sc.vehicle, TimingConfig())
    limit = math.degrees(math.atan((G * math.tan(math.radians(20.0)) - d) / G))
    assert planned_tilt_deg(traj, sc.vehicle.drag_per_mass_1_s).max() <= limit + 1e-3
    assert math.isclose(sc.vehicle.drag_per_mass_1_s, 0.08 / 0.5)
