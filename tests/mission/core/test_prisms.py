"""Exact 3-D distances to obstacle prisms, against closed-form box and cylinder references."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.core.geometry import Circle, Polygon, clearance
from mission.core.prisms import extrude, prism_clearance, prism_distance, prism_signed_distance

BOX = Polygon("B", ((0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (0.0, 2.0)), height_m=4.0)
CYL = Circle("C", (10.0, 0.0), 1.5, height_m=3.0)
coords = st.floats(-8, 14, allow_nan=False)
heights = st.floats(-2, 10, allow_nan=False)


def _box_reference(p: np.ndarray) -> float:
    """Signed distance to [0, 4] x [0, 2] x (-inf, 4], from the box's closest point."""
    lo, hi = np.array([0.0, 0.0, -np.inf]), np.array([4.0, 2.0, 4.0])
    q = np.clip(p, lo, hi)
    if np.any(q != p):
        return float(np.linalg.norm(p - q))
    return -float(min(p[0], 4.0 - p[0], p[1], 2.0 - p[1], 4.0 - p[2]))


def _cyl_reference(p: np.ndarray) -> float:
    r = np.hypot(p[0] - 10.0, p[1])
    dr, dz = r - 1.5, p[2] - 3.0
    if dr <= 0 and dz <= 0:
        return float(max(dr, dz))
    return float(np.hypot(max(dr, 0.0), max(dz, 0.0)))


def test_half_a_metre_above_a_4m_box_is_clear_by_half_a_metre():
    d = prism_signed_distance(BOX, [[2.0, 1.0, 4.5], [2.0, 1.0, 3.5], [6.0, 1.0, 4.0],
                                    [5.0, 3.0, 5.0], [2.0, 1.0, 0.0], [2.0, 1.0, -3.0]])
    np.testing.assert_allclose(d, [0.5, -0.5, 2.0, np.sqrt(3.0), -1.0, -1.0])


@given(coords, coords, heights)
def test_box_prism_matches_its_closest_point(x, y, z):
    p = np.array([x, y, z])
    assert prism_signed_distance(BOX, p[None])[0] == pytest.approx(_box_reference(p), abs=1e-9)


@given(coords, coords, heights)
def test_cylinder_prism_matches_the_closed_form(x, y, z):
    p = np.array([x, y, z])
    assert prism_signed_distance(CYL, p[None])[0] == pytest.approx(_cyl_reference(p), abs=1e-9)


@given(st.lists(st.tuples(coords, coords, heights), min_size=1, max_size=20))
def test_unbounded_obstacles_give_the_2d_clearance_exactly(pts):
    obs = (dataclasses.replace(BOX, height_m=None), dataclasses.replace(CYL, height_m=None))
    p = np.array(pts)
    flat, tall = clearance(obs, p[:, :2]), prism_clearance(obs, p)
    np.testing.assert_array_equal(tall.distance_m, flat.distance_m)
    np.testing.assert_array_equal(tall.obstacle_index, flat.obstacle_index)


@given(st.lists(st.tuples(coords, coords, heights), min_size=1, max_size=20))
def test_a_prism_is_never_closer_than_its_footprint(pts):
    """d_3d >= d_2d: what lets a judge prune by footprint bounding boxes."""
    p = np.array(pts)
    assert np.all(prism_distance((BOX, CYL), p) >= clearance((BOX, CYL), p[:, :2]).distance_m
                  - 1e-12)


def test_nearest_prism_and_none():
    cl = prism_clearance((BOX, CYL), [[2.0, 1.0, 5.0], [10.0, 0.0, 3.25], [10.0, 0.0, 4.0]])
    assert list(cl.obstacle_index) == [0, 1, 1]
    np.testing.assert_allclose(cl.distance_m, [1.0, 0.25, 1.0])
    none = prism_clearance((), [[0.0, 0.0, 1.0]])
    assert np.isinf(none.distance_m[0]) and none.obstacle_index[0] == -1


def test_nan_is_a_failure_never_far():
    d = prism_clearance((BOX, CYL), [[np.nan, 0.0, 1.0], [2.0, 1.0, np.nan], [50, 50, 1.0]])
    assert np.isnan(d.distance_m[:2]).all() and d.distance_m[2] > 40
    bad = Polygon("n", ((0.0, 0.0), (4.0, 0.0), (np.nan, 2.0)), height_m=2.0)
    c = prism_clearance((BOX, bad), [[100.0, 100.0, 50.0], [2.0, 1.0, 10.0]])
    assert np.isnan(c.distance_m).all() and (c.obstacle_index == 1).all()


def test_points_must_be_3d():
    with pytest.raises(ValueError, match=r"shape \(2, 2\): need \(N, 3\)"):
        prism_clearance((BOX,), [[0.0, 0.0], [1.0, 1.0]])


def _extrude_general(d_xy: np.ndarray, z: np.ndarray, top: float) -> np.ndarray:
    """The extrusion formula term by term (the module docstring's), with one height per point."""
    d_z = z - top
    return np.minimum(np.maximum(d_xy, d_z), 0.0) + np.hypot(np.maximum(d_xy, 0.0),
                                                             np.maximum(d_z, 0.0))


@pytest.mark.parametrize("z", [0.0, -0.0, 2.5, 4.0, 4.5, 12.0, -3.0, np.nan, np.inf])
@pytest.mark.parametrize("top", [0.0, 4.0, 4.5, 7.25])
def test_one_height_for_all_gives_the_general_form_bit_for_bit(z: float, top: float) -> None:
    # a scalar height takes a one- or two-pass form: the same bits as the general one (signed
    # zeros, NaN, infinities included), whether the height is a float, a numpy scalar or 0-d
    rng = np.random.default_rng(7)
    d_xy = np.concatenate([rng.normal(0.0, 3.0, 2000), np.round(rng.normal(0.0, 3.0, 200), 1),
                           [0.0, -0.0, np.nan, np.inf, -np.inf, 5e-324, -5e-324, top - z]])
    with np.errstate(invalid="ignore"):
        want = _extrude_general(d_xy, np.full(len(d_xy), z), top)
        for height in (z, np.float64(z), np.array(z)):
            assert extrude(d_xy, height, top).tobytes() == want.tobytes()
