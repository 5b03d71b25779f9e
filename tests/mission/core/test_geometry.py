"""Exact geometry: signed distances of circles and polygons against brute force."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from mission.core.geometry import Circle, Polygon, clearance, segment_samples, signed_distance

SQUARE = Polygon("B", ((0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (0.0, 2.0)))
coords = st.floats(-10, 10, allow_nan=False)


def test_square_inside_outside_and_edges():
    pts = np.array([[2.0, 1.0], [5.0, 1.0], [2.0, -3.0], [6.0, 5.0], [0.5, 1.0]])
    d = SQUARE.signed_distance(pts)
    np.testing.assert_allclose(d, [-1.0, 1.0, 3.0, np.hypot(2, 3), -0.5])


def test_concave_polygon_notch_is_outside():
    # a U shape: the notch between the arms is free space
    u = Polygon("U", ((0, 0), (6, 0), (6, 4), (4, 4), (4, 1), (2, 1), (2, 4), (0, 4)))
    assert u.signed_distance(np.array([[3.0, 3.0]]))[0] == np.float64(1.0)
    assert u.signed_distance(np.array([[1.0, 3.0]]))[0] < 0


@given(coords, coords)
def test_polygon_distance_matches_dense_boundary_sampling(x, y):
    boundary = np.vstack([segment_samples(a, b, 0.001) for a, b in
                          zip(SQUARE.vertices_m, SQUARE.vertices_m[1:] + SQUARE.vertices_m[:1],
                              strict=True)])
    brute = np.min(np.hypot(*(boundary - (x, y)).T))
    inside = 0 < x < 4 and 0 < y < 2
    d = SQUARE.signed_distance(np.array([[x, y]]))[0]
    assert abs(abs(d) - brute) < 2e-3
    if abs(d) > 1e-6:
        assert (d < 0) == inside


@given(coords, coords)
def test_circle_distance(x, y):
    c = Circle("C", (1.0, -2.0), 1.5)
    assert c.signed_distance(np.array([[x, y]]))[0] == np.hypot(x - 1, y + 2) - 1.5


def test_clearance_picks_nearest_obstacle_and_handles_none():
    obs = (Circle("C", (10.0, 0.0), 1.0), SQUARE)
    cl = clearance(obs, [[9.0, 3.0], [2.0, 3.0]])
    assert list(cl.obstacle_index) == [0, 1]
    np.testing.assert_allclose(cl.distance_m, [np.hypot(1, 3) - 1, 1.0])
    assert np.isinf(signed_distance((), [[0.0, 0.0]])[0])


def test_segment_samples_spacing():
    s = segment_samples((0, 0), (1, 0), 0.05)
    assert s[0].tolist() == [0, 0] and s[-1].tolist() == [1, 0]
    assert np.max(np.diff(s[:, 0])) <= 0.05 + 1e-12


@given(coords, coords)
def test_a_repeated_vertex_is_measured_as_the_ring_it_repeats(x, y):
    """A closed ring or a zero-length edge used to make the distance NaN everywhere (issue 12);
    validation refuses both, and the distance itself stays that of the ring listed once."""
    v = SQUARE.vertices_m
    closed = Polygon("c", v + (v[0],))
    doubled = Polygon("d", v[:2] + (v[1],) + v[2:])
    p = np.array([[x, y]])
    want = SQUARE.signed_distance(p)
    np.testing.assert_allclose(closed.signed_distance(p), want, atol=1e-12)
    np.testing.assert_allclose(doubled.signed_distance(p), want, atol=1e-12)


def test_a_non_finite_vertex_gives_nan_and_clearance_keeps_it():
    bad = Polygon("n", ((0.0, 0.0), (4.0, 0.0), (np.nan, 2.0)))
    pts = np.array([[100.0, 100.0], [2.0, 1.0]])
    assert np.isnan(bad.signed_distance(pts)).all()
    c = clearance((SQUARE, bad), pts)
    assert np.isnan(c.distance_m).all() and (c.obstacle_index == 1).all()


def _nearest_on_edges(v, pts):
    """The edges ``a -> b`` of vertices ``v`` (K, 2), ``ab = b - a``, and per point and edge the
    parameter ``t`` (N, K) of the edge's nearest point (a zero-length edge: ``t = 0``)."""
    a, b = v, np.roll(v, -1, axis=0)
    ab = b - a
    ab2 = np.einsum("ij,ij->i", ab, ab)
    ab2 = np.where(ab2 > 0.0, ab2, np.inf)
    ap = pts[:, None, :] - a[None]
    return a, b, ab, np.clip(np.einsum("nki,ki->nk", ap, ab) / ab2, 0.0, 1.0)


@given(st.integers(0, 2**31), st.integers(3, 12), st.booleans())
def test_polygon_distance_is_the_norm_of_the_nearest_edge_point_bit_for_bit(seed, k, repeat):
    """The per-axis distance is what np.linalg.norm over the (N, K, 2) offsets gives, exactly
    (an unsigned reference written the obvious way), also with a zero-length edge."""
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0.0, 2 * np.pi, k))
    r = rng.uniform(1.0, 10.0, k)
    v = np.column_stack([r * np.cos(ang), r * np.sin(ang)])
    if repeat:
        v = np.vstack([v, v[-1:]])
    pts = rng.uniform(-15.0, 15.0, (200, 2))
    a, _, ab, t = _nearest_on_edges(v, pts)
    closest = a[None] + t[..., None] * ab[None]
    want = np.min(np.linalg.norm(pts[:, None, :] - closest, axis=2), axis=1)
    got = np.abs(Polygon("p", tuple(map(tuple, v))).signed_distance(pts))
    assert got.tobytes() == want.tobytes()


def _signed_distance_reference(vertices, pts):
    """``Polygon.signed_distance`` as it was written before its edges were kept (session 8):
    the arrays rebuilt at every call, ``np.clip``, the crossings counted by ``np.sum``."""
    a, b, ab, t = _nearest_on_edges(np.asarray(vertices, dtype=float), pts)
    dx = pts[:, 0:1] - (a[:, 0] + t * ab[:, 0])
    dy = pts[:, 1:2] - (a[:, 1] + t * ab[:, 1])
    dist = np.sqrt((dx * dx + dy * dy).min(axis=1))
    ya, yb = a[:, 1][None], b[:, 1][None]
    py, px = pts[:, 1:2], pts[:, 0:1]
    crosses = (ya > py) != (yb > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_int = a[:, 0][None] + (py - ya) * (b[:, 0] - a[:, 0])[None] / (yb - ya)
    inside = np.sum(crosses & (px < x_int), axis=1) % 2 == 1
    return np.where(inside, -dist, dist)


@given(st.integers(0, 2**31), st.integers(3, 12), st.sampled_from(["plain", "repeat", "grid",
                                                                    "nan", "inf"]))
def test_polygon_distance_equals_the_per_call_reference_bit_for_bit(seed, k, kind):
    """The kept edge arrays give the numbers of the arrays rebuilt at each call, byte for byte
    (NaN bits included): random star polygons, also with a repeated vertex, on an integer grid
    (horizontal and vertical edges, points on vertices and edges, zeros of both signs), with a
    NaN vertex, and at points with infinite or NaN coordinates; the same polygon asked twice."""
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0.0, 2 * np.pi, k))
    r = rng.uniform(1.0, 10.0, k)
    v = np.column_stack([r * np.cos(ang), r * np.sin(ang)])
    pts = rng.uniform(-15.0, 15.0, (150, 2))
    if kind == "repeat":
        v = np.vstack([v, v[-1:]])
    if kind == "grid":
        v = np.round(v)
        pts = np.vstack([np.round(pts), v, 0.5 * (v + np.roll(v, -1, axis=0)),
                         [[0.0, -0.0], [-0.0, 0.0], [-0.0, -0.0]]])
    if kind == "nan":
        v[rng.integers(k)] = (np.nan, 1.0)
    if kind == "inf":
        pts[:3] = [[np.inf, 0.0], [0.0, -np.inf], [np.nan, 1.0]]
    poly = Polygon("p", tuple(map(tuple, v.tolist())))
    want = _signed_distance_reference(poly.vertices_m, pts)
    for _ in range(2):
        with np.errstate(all="raise" if kind != "inf" else "ignore"):
            got = poly.signed_distance(pts)
        assert got.tobytes() == want.tobytes()


def test_polygon_distance_of_no_points_and_of_one():
    assert SQUARE.signed_distance(np.zeros((0, 2))).shape == (0,)
    one = np.array([[0.5, 0.5]])
    assert SQUARE.signed_distance(one).tobytes() == _signed_distance_reference(
        SQUARE.vertices_m, one).tobytes()
