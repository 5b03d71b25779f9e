"""The accepted ranges and sizes of a scenario's fields, and the airframe's radius they start from.

Outside these the planner would run for hours, allocate gigabytes or write a plan that breaks its
own limits; the parser (:mod:`mission.scenario.model`) refuses with the field, the value and the
range, and ``scripts/make_schema.py`` writes them into the JSON Schema.
"""

from __future__ import annotations

#: The airframe's radius about its centre, m: simlink's collision sphere
#: (``simlink.airframe.params``: arm 0.15 m + a 0.1 m propeller). Clearances are measured from the
#: vehicle's *centre*, so ``vehicle.safety_distance_m`` must be at least this: a plan that keeps its
#: verified clearance keeps the airframe off every obstacle (docs/plan.md "What the clearance
#: guarantees").
AIRFRAME_RADIUS_M = 0.25


SOLVERS = ("memetic", "paper-ga")
METRICS = ("auto", "euclidean", "geodesic")
SELECTIONS = ("truncation", "roulette")

#: Accepted ranges of the numeric fields (README "Scenario format"): (low, high, low included).
#: Outside them the planner would run for hours, allocate gigabytes or write a plan that breaks
#: its own limits; the parser refuses with the field, the value and the range.
RANGES: dict[str, tuple[float, float, bool]] = {
    "altitude_m": (0.0, 1000.0, False),
    "origin.alt_amsl_m": (-500.0, 9000.0, True),
    "coverage_radius_m": (0.0, 1000.0, False),
    "pois[].radius_m": (0.0, 1000.0, False),
    "obstacles[].radius_m": (0.0, 20_000.0, False),
    "obstacles[].height_m": (0.0, 10_000.0, False),
    "pois[].z_m": (0.0, 1000.0, False),
    "min_altitude_m": (0.0, 1000.0, False),
    "max_altitude_m": (0.0, 1000.0, False),
    "vehicle.max_speed_m_s": (0.5, 30.0, True),
    "vehicle.max_accel_m_s2": (0.1, 30.0, True),
    "vehicle.max_jerk_m_s3": (0.1, 500.0, True),
    "vehicle.max_yaw_rate_deg_s": (1.0, 1000.0, True),
    "vehicle.safety_distance_m": (AIRFRAME_RADIUS_M, 100.0, True),
    "vehicle.max_climb_rate_m_s": (0.1, 20.0, True),
    "vehicle.max_descent_rate_m_s": (0.1, 20.0, True),
    "vehicle.max_tilt_deg": (1.0, 89.0, True),
    "vehicle.drag_per_mass_1_s": (0.0, 10.0, True),
    "vehicle.mav_sys_id": (1, 250, True),   # PX4's MAV_SYS_ID range
    "planner.grid_step_m": (0.01, 10.0, True),
    "planner.max_grid_cells": (10_000, 50_000_000, True),
    "planner.energy_factor": (0.0, 1e6, True),
    "planner.time_factor": (0.0, 1e6, True),
    "planner.seed": (0, 2**32 - 1, True),
    "planner.ga_population": (2, 10_000, True),
    "planner.ga_generations": (1, 100_000, True),
    "planner.ga_mutation_rate": (0.0, 1.0, True),
    "planner.spline_degree": (3, 9, True),
    "planner.control_spacing_m": (0.05, 100.0, True),
    "planner.repair_tries": (1, 50, True),
    "planner.clearance_margin_m": (0.0, 10.0, False),
    "planner.coverage_margin": (0.0, 0.9, False),
    **{f"planner.w_{k}": (0.0, 1e6, True)
       for k in ("velocity", "acceleration", "jerk", "obstacle", "boundary", "poi", "time")},
}

DEFAULT_MIN_ALTITUDE_M = 2.0
"""``min_altitude_m`` when the file omits it."""

DEFAULT_MAX_ALTITUDE_M = 50.0
"""``max_altitude_m`` when the file omits it."""

MAX_COORD_M = 100_000.0
"""Largest |coordinate| of ``bounds`` (100 km from the origin)."""

MAX_SITE_M = 20_000.0
"""Largest width or height of ``bounds`` (a quadrotor battery flies about 6 km)."""

MAX_GA_WORK = 10_000_000
"""Most ``ga_population * ga_generations`` (the GA's work; 1.4 ms a generation of 100 measured
on the small site: 10 M is about 140 s)."""

MAX_POIS = 10_000
"""Most POIs: the ordering holds n x n distance matrices (10,000 POIs: 0.8 GB each)."""
