"""RTL_RETURN_ALT guidance: clears the tallest obstacle, names walls, flags a height above the
band."""

from __future__ import annotations

from sites3d import low_box

from mission.export.returnalt import RETURN_MARGIN_M, return_altitude


def test_return_clears_the_tallest_top_by_the_safety_distance():
    sc = low_box(12.0)
    ret = return_altitude(sc)
    assert ret.rtl_return_alt_m >= 12.0 + sc.vehicle.safety_distance_m + RETURN_MARGIN_M
    assert ret.rtl_return_alt_m < 12.0 + sc.vehicle.safety_distance_m + RETURN_MARGIN_M + 0.1
    assert ret.walls == () and not ret.above_band


def test_low_site_returns_at_least_at_cruise_height():
    sc = low_box(1.0)
    assert return_altitude(sc).rtl_return_alt_m == sc.altitude_m


def test_unbounded_obstacles_are_walls_and_tall_ones_leave_the_band():
    assert return_altitude(low_box(None)).walls == ("box",)
    assert return_altitude(low_box(25.0)).above_band  # band top 20 m
