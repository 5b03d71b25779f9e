"""The 3-D world map (PrismField): exact in z, within the 2-D EDT's error across, gradients."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mission.core.prisms import prism_distance
from mission.scenario.model import Scenario
from mission.world.prismfield import PrismField, height_classes
from mission.world.worldmap import WorldMap


def _scenario(obstacles: list[dict]) -> Scenario:
    return Scenario.from_dict({
        "name": "t", "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
        "bounds": {"x_min_m": 0, "x_max_m": 40, "y_min_m": 0, "y_max_m": 30},
        "altitude_m": 5.0, "start": {"x_m": 1.0, "y_m": 1.0},
        "pois": [{"id": "P1", "x_m": 39.0, "y_m": 29.0, "z_m": 3.0}],
        "obstacles": obstacles,
    }, source="t.json")


_OBSTACLES = [
    {"id": "C1", "type": "circle", "x_m": 12.0, "y_m": 14.0, "radius_m": 4.0, "height_m": 4.0},
    {"id": "C2", "type": "circle", "x_m": 4.0, "y_m": 24.0, "radius_m": 2.0, "height_m": 4.0},
    {"id": "B1", "type": "polygon", "vertices_m": [[22, 6], [33, 9], [30, 22], [24, 18]],
     "height_m": 12.5},
    {"id": "W1", "type": "polygon", "vertices_m": [[35, 2], [36, 2], [36, 20], [35, 20]]},
]


@pytest.fixture(scope="module")
def site() -> tuple[Scenario, PrismField]:
    sc = _scenario(_OBSTACLES)
    return sc, PrismField.build(sc, cap_m=math.inf)  # exact everywhere


def test_field_matches_exact_prisms_within_the_grid_error(site):
    sc, field = site
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(0, 40, 5000), rng.uniform(0, 30, 5000),
                           rng.uniform(0, 20, 5000)])
    exact = prism_distance(sc.obstacles, pts)
    got = field.distance_m(pts)
    # the 2-D EDT's error (within a cell, as tests/mission/world/test_worldmap.py bounds it);
    # the closed form adds none in z
    err = got - exact
    assert np.max(np.abs(err)) <= field.step_m
    # one class per distinct top, the wall unbounded
    assert field.tops_m == (4.0, 12.5, math.inf)


def test_above_a_low_box_reads_the_height_above_its_top(site):
    _, field = site
    d = field.distance_m([[12.0, 14.0, 9.0], [12.0, 14.0, 4.5], [36.0 - 0.5, 10.0, 40.0]])
    assert d[0] == pytest.approx(5.0, abs=1e-9)  # exact in z over the footprint's middle
    assert d[1] == pytest.approx(0.5, abs=1e-9)
    assert d[2] < 0  # inside the unbounded wall at any height


def test_gradient_is_the_derivative(site):
    _, field = site
    rng = np.random.default_rng(2)
    pts = np.column_stack([rng.uniform(0, 40, 2000), rng.uniform(0, 30, 2000),
                           rng.uniform(0, 20, 2000)])
    d, g = field.distance_and_gradient(pts)
    eps = 1e-6
    for axis in range(3):
        q = pts.copy()
        q[:, axis] += eps
        fd = (field.distance_m(q) - d) / eps
        # piecewise smooth: away from the cell edges and kinks the derivative matches
        assert np.median(np.abs(fd - g[:, axis])) < 1e-5


def test_unbounded_field_is_the_2d_map():
    sc = Scenario.from_dict({
        "name": "t", "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
        "bounds": {"x_min_m": 0, "x_max_m": 40, "y_min_m": 0, "y_max_m": 30},
        "altitude_m": 5.0, "start": {"x_m": 1.0, "y_m": 1.0},
        "pois": [{"id": "P1", "x_m": 39.0, "y_m": 29.0}],
        "obstacles": [{k: v for k, v in o.items() if k != "height_m"} for o in _OBSTACLES],
    })
    field = PrismField.build(sc)
    world = WorldMap.build(sc)
    rng = np.random.default_rng(3)
    xy = np.column_stack([rng.uniform(0, 40, 500), rng.uniform(0, 30, 500)])
    pts = np.column_stack([xy, rng.uniform(0, 50, 500)])
    np.testing.assert_array_equal(field.distance_m(pts), world.distance_m(xy))


def test_height_classes_merge_upwards_to_the_cap():
    tops = np.array([1.0, 1.1, 5.0, 5.2, 9.0, np.inf, 1.0])
    classes = height_classes(tops, max_classes=3)
    assert [t for t, _ in classes] == [1.1, 5.2, 9.0, math.inf]
    assert classes[0][1] == [0, 1, 6]
    for top, idx in classes:
        assert all(tops[i] <= top for i in idx)  # never mapped lower than it is
    assert sorted(i for _, idx in classes for i in idx) == list(range(len(tops)))


def test_level_map_is_the_field_at_that_height(site):
    _, field = site
    rng = np.random.default_rng(4)
    xy = np.column_stack([rng.uniform(0, 40, 3000), rng.uniform(0, 30, 3000)])
    for z in (2.0, 4.5, 13.0):
        level = field.level_map(z)
        exact = field.distance_m(np.column_stack([xy, np.full(len(xy), z)]))
        assert np.max(np.abs(level.distance_m(xy) - exact)) <= field.step_m
        capped = field.level_map(z, cap_m=2.0)
        assert np.all(capped.distance_m(xy) <= 2.0 + 1e-9)
        near = exact < 1.5
        np.testing.assert_allclose(capped.distance_m(xy)[near], level.distance_m(xy)[near])


@pytest.mark.parametrize("cap", [math.inf, 2.0, 9.0])
def test_level_map_is_the_cell_by_cell_minimum_of_every_class_bit_for_bit(site, cap):
    # the level map takes the classes it is above only where they can lower the minimum: the
    # same bits as the plain minimum of every class's extrusion (the general form, one height
    # per cell), capped, at heights on, between and above the tops
    _, field = site
    shape = field.maps[0].shape
    for z in (2.0, 4.0, 4.5, 8.0, 12.5, 13.0, 30.0):
        want = np.full(shape, cap)
        for world, top in zip(field.maps, field.tops_m, strict=True):
            if z - top >= cap:
                continue
            d = world.sdf_m
            if not math.isinf(top):
                d_z = np.full(shape, z) - top
                d = np.minimum(np.maximum(d, d_z), 0.0) + np.hypot(np.maximum(d, 0.0),
                                                                   np.maximum(d_z, 0.0))
            want = np.minimum(want, d)
        want = np.where(np.isfinite(want), want, field.maps[0].far_m)
        got = field.level_map(z, cap_m=cap)
        assert got.sdf_m.tobytes() == want.tobytes()
        assert np.array_equal(got.occupied, want <= 0.0)


def test_beyond_the_cap_the_field_reads_the_footprint_distance(site):
    sc, exact_field = site
    field = PrismField.build(sc, cap_m=3.0)
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(0, 40, 4000), rng.uniform(0, 30, 4000),
                           rng.uniform(0, 20, 4000)])
    d, g = field.distance_and_gradient(pts)
    e, ge = exact_field.distance_and_gradient(pts)
    near = e < 2.5  # where planning looks: the same values and gradients
    np.testing.assert_allclose(d[near], e[near])
    np.testing.assert_allclose(g[near], ge[near])
    assert np.all(d[~near] >= 2.5 - 1e-9) and np.all(d <= e + 1e-9)  # a lower bound, >= cap
    np.testing.assert_allclose(field.distance_m(pts), d)
    # bit for bit: the footprint map (and its planar gradient) where it reads >= cap_m, the
    # classes elsewhere; the split lookup answers the same
    fp, g_fp = field.footprints.distance_and_gradient(pts[:, :2])
    far = fp >= 3.0
    assert 0 < far.sum() < len(pts)
    np.testing.assert_array_equal(d[far], fp[far])
    np.testing.assert_array_equal(g[far, :2], g_fp[far])
    assert np.all(g[far, 2] == 0.0)
    np.testing.assert_array_equal(d[~far], e[~far])
    np.testing.assert_array_equal(g[~far], ge[~far])
    look = field.lookup(pts)
    np.testing.assert_array_equal(look.distance_m, d)
    np.testing.assert_array_equal(look.gradient(), g)


def test_one_shared_lookup_equals_each_class_map_read_on_its_own(site):
    """The field reads every class at once (one cell lookup, stacked maps); it must equal each
    class's own 2-D map read separately and extruded to its top, the nearest class winning
    (the first of equals), distance and gradient bit for bit, on and off the grid."""
    from mission.world.prismfield import prism_distance as class_distance
    sc, field = site
    rng = np.random.default_rng(7)
    pts = np.column_stack([rng.uniform(-6.0, 46.0, 4000), rng.uniform(-6.0, 36.0, 4000),
                           rng.uniform(-1.0, 20.0, 4000)])
    pts[0] = np.nan
    best = np.full(len(pts), np.inf)
    grad = np.zeros((len(pts), 3))
    for world, top in zip(field.maps, field.tops_m, strict=True):
        d2, g2 = world.distance_and_gradient(pts[:, :2])
        d, g = class_distance(d2, g2, pts[:, 2], top)
        nearer = d < best
        best = np.where(nearer, d, best)
        grad[nearer] = g[nearer]
    best[0], grad[0] = np.nan, np.nan
    d, g = field.distance_and_gradient(pts)
    np.testing.assert_array_equal(d, best)
    np.testing.assert_array_equal(g, grad)
    np.testing.assert_array_equal(field.distance_m(pts), best)
    # the split lookup (distance now, gradient when asked) answers the same numbers
    look = field.lookup(pts)
    np.testing.assert_array_equal(look.distance_m, best)
    np.testing.assert_array_equal(look.gradient(), grad)
    assert len(field.maps) >= 3  # the site has two finite tops and an unbounded wall
