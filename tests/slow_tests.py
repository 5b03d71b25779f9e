"""Which planning-heavy tests are ``slow`` (applied in ``tests/conftest.py``)."""

from __future__ import annotations

#: Planning-heavy tests over ~4 s, marked ``slow`` here rather than in their files (seconds
#: measured with --durations on the shared 2-core machine, load ~4): (file, test, parameter id
#: or None for every case). Loopback flights and fuzzing carry ``@pytest.mark.slow`` themselves.
SLOW_TESTS: tuple[tuple[str, str | None, str | None, float], ...] = (
    ("tests/mission/cli/test_cmd_plan.py", None, "large", 62.0),
    ("tests/mission/pipeline/test_plan_pins.py", None, "large", 35.0),
    ("tests/mission/cli/test_cmd_plan.py", None, "substation", 12.0),
    ("tests/mission/export/test_waypoints.py",
     "test_bundled_scenarios_straight_legs_clear_and_cover",
     "large.json", 19.4),
    ("tests/mission/export/test_waypoints.py",
     "test_random_sites_straight_legs_keep_safety", None, 16.3),
    ("tests/mission/smooth/test_optimize.py",
     "test_every_path_reported_good_really_is", None, 15.6),
    ("tests/mission/smooth/test_optimize.py", "test_bundled_scenarios_are_covered_with_clearance",
     "substation.json", 4.3),
    ("tests/mission/timing/test_timing.py",
     "test_bundled_scenarios_pass_the_csv_checks", "substation",
     14.4),
    ("tests/mission/timing/test_timing.py", "test_random_splines_respect_limits", None, 11.5),
    ("tests/mission/timing/test_timing_tilt.py",
     "test_bundled_substation_plan_within_its_tilt_budget",
     None, 7.9),
    ("tests/mission/timing/test_timing_tilt.py", "test_tilt_budget_invariant", None, 6.4),
    # both methods on a random spline (load ~5)
    ("tests/mission/timing/test_timing_topp.py",
     "test_random_splines_within_limits_and_smoother_than_the_chain", None, 12.8),
    ("tests/mission/fly/test_mission_client.py",
     "test_upload_with_30_percent_drop_each_way_completes_and_verifies", None, 7.2),
    ("tests/mission/pipeline/test_pipeline.py",
     "test_every_plan_reported_good_clears_and_covers", None,
     7.0),
    ("tests/mission/world/test_geodesic.py", "test_large_mission_full_matrix", None, 6.6),
    ("tests/mission/world/test_worldmap.py",
     "test_big_many_sided_polygon_is_rasterised_in_chunks", None,
     4.8),
    ("tests/mission/fly/test_offboard.py",
     "test_link_cut_ends_in_the_vehicle_failsafe_without_hanging",
     None, 4.7),
    ("tests/mission/ordering/test_memetic.py", "test_pure_python_fallback_gives_the_same_tour",
     None, 4.7),
    ("tests/mission/smooth/test_path.py",
     "test_bspline_derivatives_match_finite_differences", None, 4.8),
    # five random missions flown on the real Simulation; its two regressions stay fast
    ("tests/simlink/autopilot/test_executor.py", "test_random_missions_complete_in_order", None,
     7.5),
    ("tests/integration/test_pymavlink_flight.py", "test_pymavlink_modes_arming_takeoff_rtl", None,
     5.3),
)
