"""The uploaded geofence: items → shapes in the local frame, inside / outside / on the edge,
exclusion, circles, the shapes PX4 drops on loading, and a mission's waypoints outside."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.core.geodesy import GeoOrigin
from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import MavCmd, MavFrame
from simlink.autopilot.feasibility import mission_problem
from simlink.autopilot.fence import (
    CIRCLE_EXCLUSION,
    CIRCLE_INCLUSION,
    NO_HOME_TEXT,
    NO_POSITION_TEXT,
    POLYGON_EXCLUSION,
    POLYGON_INCLUSION,
    Fence,
    load_fence,
    read_shapes,
)

ORIGIN = GeoOrigin(22.5431, 114.0579, 12.0)
HOME = np.zeros(3)
G = int(MavFrame.GLOBAL)


def _latlon_e7(east_m: float, north_m: float) -> tuple[int, int]:
    lat, lon, _ = ORIGIN.to_geodetic(np.array([east_m, north_m, 0.0]))
    return int(round(lat * 1e7)), int(round(lon * 1e7))


def polygon(cmd: int, corners_en: list[tuple[float, float]], start: int = 0,
            count: float | None = None) -> list[MissionItem]:
    n = float(len(corners_en)) if count is None else count
    return [MissionItem(start + k, G, cmd, n, x=_latlon_e7(*c)[0], y=_latlon_e7(*c)[1],
                        mission_type=1) for k, c in enumerate(corners_en)]


def circle(cmd: int, centre_en: tuple[float, float], radius_m: float,
           seq: int = 0) -> list[MissionItem]:
    lat, lon = _latlon_e7(*centre_en)
    return [MissionItem(seq, G, cmd, radius_m, x=lat, y=lon, mission_type=1)]


def square(c_east: float, c_north: float, half: float) -> list[tuple[float, float]]:
    return [(c_east - half, c_north - half), (c_east + half, c_north - half),
            (c_east + half, c_north + half), (c_east - half, c_north + half)]


def fence_of(items: list[MissionItem]) -> Fence:
    fence, texts = load_fence(items, ORIGIN, HOME)
    assert texts == []
    return fence


def test_inclusion_polygon_inside_outside_and_on_the_edge():
    fence = fence_of(polygon(POLYGON_INCLUSION, square(0, 0, 20)))
    assert len(fence) == 1
    assert fence.allows([0.0, 0.0, 5.0]) and fence.allows([19.9, -19.9, 30.0])
    assert not fence.allows([20.1, 0.0, 5.0]) and not fence.allows([0.0, -25.0, 5.0])
    # the vertices went through degE7: the edge is within 1 cm of 20 m; a point on the edge
    # itself is outside (PX4's strict test)
    edge = read_shapes(polygon(POLYGON_INCLUSION, square(0, 0, 20)), ORIGIN)[0]
    x_edge = max(v[0] for v in edge.shape.vertices_m)
    assert abs(x_edge - 20.0) < 0.01
    assert not fence.allows([x_edge, 0.0, 5.0])
    assert fence.breached_by([30.0, 0.0, 0.0]).seq == 0


def test_height_is_not_part_of_the_polygon_test():
    fence = fence_of(polygon(POLYGON_INCLUSION, square(0, 0, 20)))
    assert fence.allows([5.0, 5.0, -100.0]) and fence.allows([5.0, 5.0, 1e4])


def test_concave_polygon_excludes_its_notch():
    # a U open to the north: the notch between x in (-5, 5), y in (0, 20) is outside
    u = [(-20, -20), (20, -20), (20, 20), (5, 20), (5, 0), (-5, 0), (-5, 20), (-20, 20)]
    fence = fence_of(polygon(POLYGON_INCLUSION, u))
    assert fence.allows([0.0, -10.0, 0.0]) and fence.allows([12.0, 15.0, 0.0])
    assert not fence.allows([0.0, 10.0, 0.0])


def test_a_repeated_vertex_changes_nothing():
    corners = square(0, 0, 20)
    fence = fence_of(polygon(POLYGON_INCLUSION, corners[:2] + [corners[1]] + corners[2:]))
    plain = fence_of(polygon(POLYGON_INCLUSION, corners))
    for p in ([0, 0, 0], [19.5, 0, 0], [20.5, 0, 0], [0, 21, 0], [-19, 19, 0]):
        assert fence.allows(p) == plain.allows(p)


def test_exclusion_polygon_and_circles():
    items = (polygon(POLYGON_INCLUSION, square(0, 0, 60))
             + polygon(POLYGON_EXCLUSION, square(20, 0, 5), start=4)
             + circle(CIRCLE_EXCLUSION, (-20, 0), 5.0, seq=8))
    fence = fence_of(items)
    assert len(fence) == 3
    assert fence.allows([0.0, 0.0, 0.0])
    assert not fence.allows([20.0, 0.0, 0.0]) and fence.breached_by([20.0, 0, 0]).seq == 4
    assert not fence.allows([-20.0, 3.0, 0.0]) and fence.breached_by([-20.0, 3, 0]).seq == 8
    assert fence.allows([-20.0, 5.5, 0.0])
    assert not fence.allows([70.0, 0.0, 0.0])


def test_inclusion_circle_is_strict_and_a_negative_radius_is_its_magnitude():
    fence = fence_of(circle(CIRCLE_INCLUSION, (0, 0), 20.0))
    assert fence.allows([14.0, 14.0, 0.0]) and not fence.allows([14.2, 14.2, 0.0])
    assert not fence.allows([20.0, 0.0, 0.0])      # on the circle: outside (d^2 < r^2)
    neg = fence_of(circle(CIRCLE_INCLUSION, (0, 0), -20.0))
    assert neg.allows([14.0, 14.0, 0.0]) and not neg.allows([14.2, 14.2, 0.0])


def test_every_shape_must_allow_the_position():
    """PX4 ands the shapes: two overlapping inclusion squares allow their intersection only."""
    fence = fence_of(polygon(POLYGON_INCLUSION, square(0, 0, 20))
                     + polygon(POLYGON_INCLUSION, square(10, 0, 20), start=4))
    assert fence.allows([5.0, 0.0, 0.0])
    assert not fence.allows([-15.0, 0.0, 0.0]) and not fence.allows([25.0, 0.0, 0.0])


def test_shapes_without_home_are_dropped_with_pxs_text():
    items = (polygon(POLYGON_INCLUSION, square(120, 0, 20))           # home outside
             + polygon(POLYGON_EXCLUSION, square(0, 0, 5), start=4)   # home inside
             + circle(CIRCLE_INCLUSION, (0, 0), 50.0, seq=8))
    fence, texts = load_fence(items, ORIGIN, HOME)
    assert texts == [NO_HOME_TEXT, NO_HOME_TEXT]
    assert [s.seq for s in fence.shapes] == [8]
    assert fence.allows([30.0, 0.0, 0.0])            # the far polygon does not count


def test_flying_shapes_without_the_vehicle_are_dropped():
    items = polygon(POLYGON_INCLUSION, square(0, 0, 20))
    fence, texts = load_fence(items, ORIGIN, HOME, flying_pos_enu_m=np.array([30.0, 0, 5]))
    assert texts == [NO_POSITION_TEXT] and not fence
    fence, texts = load_fence(items, ORIGIN, HOME, flying_pos_enu_m=np.array([10.0, 0, 5]))
    assert texts == [] and len(fence) == 1


@pytest.mark.parametrize("items,kept", [
    (polygon(POLYGON_INCLUSION, square(0, 0, 20), count=5.0), 0),     # count past the items
    (polygon(POLYGON_INCLUSION, square(0, 0, 20)[:3], count=4.0)
     + circle(CIRCLE_INCLUSION, (0, 0), 50.0, seq=3), 0),             # runs over the circle
    (circle(CIRCLE_INCLUSION, (0, 0), math.nan), 0),                  # NaN radius
    (polygon(POLYGON_INCLUSION, [(-20, -20), (0, 0), (20, 20)]), 0),  # collinear: no area
], ids=["count-past-end", "count-over-circle", "nan-radius", "collinear"])
def test_unreadable_or_degenerate_shapes_are_dropped_not_raised(items, kept):
    fence, texts = load_fence(items, ORIGIN, HOME)
    assert texts == [NO_HOME_TEXT] and len(fence) == kept
    assert fence.allows([100.0, 100.0, 0.0])


def test_zero_and_nan_vertex_counts_and_a_return_point_are_skipped():
    ret = MissionItem(0, G, int(MavCmd.NAV_FENCE_RETURN_POINT), x=_latlon_e7(0, 0)[0],
                      y=_latlon_e7(0, 0)[1], mission_type=1)
    zero = [MissionItem(1, G, POLYGON_INCLUSION, 0.0, x=1, y=1, mission_type=1),
            MissionItem(2, G, POLYGON_INCLUSION, math.nan, x=1, y=1, mission_type=1)]
    assert read_shapes([ret, *zero], ORIGIN) == []
    assert not fence_of([ret, *zero])


def test_mission_waypoints_outside_the_fence_are_a_geofence_violation():
    fence = fence_of(polygon(POLYGON_INCLUSION, square(0, 0, 20)))
    rel = int(MavFrame.GLOBAL_RELATIVE_ALT_INT)

    def item(seq: int, cmd: MavCmd, east: float) -> MissionItem:
        lat, lon = _latlon_e7(east, 0.0)
        return MissionItem(seq, rel, int(cmd), x=lat, y=lon, z=5.0)

    inside = [item(0, MavCmd.NAV_TAKEOFF, 0), item(1, MavCmd.NAV_WAYPOINT, 10),
              item(2, MavCmd.DO_SET_ROI_LOCATION, 40), item(3, MavCmd.NAV_LAND, 0)]
    assert mission_problem(inside, 0.0, fence, ORIGIN) is None      # an ROI may be outside
    outside = inside[:2] + [item(2, MavCmd.NAV_WAYPOINT, 40), inside[3]]
    assert mission_problem(outside, 0.0, fence, ORIGIN) == "Geofence violation for waypoint 3"
    assert mission_problem(outside) is None                          # no fence given


@settings(max_examples=40)
@given(st.lists(st.tuples(st.sampled_from([POLYGON_INCLUSION, POLYGON_EXCLUSION,
                                           CIRCLE_INCLUSION, CIRCLE_EXCLUSION]),
                          st.floats(-50, 50), st.floats(-50, 50), st.floats(1, 30)),
                min_size=1, max_size=6),
       st.lists(st.tuples(st.floats(-90, 90), st.floats(-90, 90)), min_size=1, max_size=20))
def test_the_bounding_box_shortcut_answers_as_every_shape_tested(shapes, points):
    items: list[MissionItem] = []
    for cmd, e, n, size in shapes:
        if cmd in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION):
            items += circle(cmd, (e, n), size, seq=len(items))
        else:
            items += polygon(cmd, [(e - size, n), (e, n - size), (e + size, n + size)],
                             start=len(items))
    fence = Fence(tuple(s for s in read_shapes(items, ORIGIN) if s is not None))
    for p in points:
        brute = next((s for s in fence.shapes if not s.allows(p)), None)
        assert fence.breached_by(p) is brute
        assert fence.allows(p) == (brute is None)


@settings(max_examples=40)
@given(st.lists(st.tuples(st.sampled_from([5000, POLYGON_INCLUSION, POLYGON_EXCLUSION,
                                           CIRCLE_INCLUSION, CIRCLE_EXCLUSION, 16]),
                          st.floats(allow_nan=True, allow_infinity=True),
                          st.integers(-2**31, 2**31 - 1), st.integers(-2**31, 2**31 - 1)),
                max_size=12))
def test_any_fence_items_load_without_raising(rows):
    """Whatever the items (NaN or huge counts and radii, latitudes past the pole), the fence
    loads, drops what contains no home, and answers for any point."""
    items = [MissionItem(k, G, cmd, p1, x=x, y=y, mission_type=1)
             for k, (cmd, p1, x, y) in enumerate(rows)]
    fence, texts = load_fence(items, ORIGIN, HOME)
    assert all(t == NO_HOME_TEXT for t in texts)
    assert fence.allows(HOME)               # every kept shape holds home
    fence.allows([1e6, -1e6, 0.0])
