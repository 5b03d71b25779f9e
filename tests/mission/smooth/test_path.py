"""ArcLengthPath: arc-length reparametrisation of curves and polylines."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mission.smooth.path as path_mod
from mission.core.errors import MissionError
from mission.smooth.bspline import BSpline
from mission.smooth.path import ArcLengthPath, PathError


def warped_circle(radius_m: float, warp: float):
    """A circle of ``radius_m`` traversed once with non-uniform speed (theta = 2 pi g(u))."""
    def f(u, order):
        u = np.asarray(u, dtype=float)
        w = 2 * np.pi / (1 + warp)
        th, d1, d2 = w * (u + warp * u**2), w * (1 + 2 * warp * u), np.full_like(u, 2 * w * warp)
        c, s = np.cos(th), np.sin(th)
        e_r, e_t = np.column_stack([c, s]), np.column_stack([-s, c])
        if order == 0:
            return radius_m * e_r
        if order == 1:
            return radius_m * e_t * d1[:, None]
        if order == 2:
            return radius_m * (-e_r * (d1**2)[:, None] + e_t * d2[:, None])
        return radius_m * (-e_t * (d1**3)[:, None] - 3 * e_r * (d1 * d2)[:, None])
    return f


@settings(max_examples=25, deadline=None)
@given(st.floats(0.5, 50.0), st.floats(0.0, 0.9))
def test_circle_arc_length_and_derivatives_exact(radius_m, warp):
    p = ArcLengthPath.from_curve(warped_circle(radius_m, warp), 0.0, 1.0, z_m=7.0)
    assert p.length_m == pytest.approx(2 * np.pi * radius_m, rel=1e-9)
    s = np.linspace(0.0, p.length_m, 397)
    q, q1, q2, q3 = p.derivatives(s, 3)
    ang = np.unwrap(np.arctan2(q[:, 1], q[:, 0]))
    np.testing.assert_allclose(ang - ang[0], s / radius_m, atol=1e-9)
    np.testing.assert_allclose(q[:, 2], 7.0)
    np.testing.assert_allclose(np.linalg.norm(q1, axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(q2, axis=1), 1 / radius_m, rtol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(q3, axis=1), 1 / radius_m**2, rtol=1e-6)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000))
def test_bspline_derivatives_match_finite_differences(seed):
    rng = np.random.default_rng(seed)
    cp = np.cumsum(rng.uniform(1.0, 3.0, size=(12, 2)) * [1.0, 0.3], axis=0)
    p = ArcLengthPath.from_curve(BSpline(cp, 5), z_m=3.0)
    s = np.linspace(0.5, p.length_m - 0.5, 50)
    h = 1e-4
    for k in (1, 2, 3):
        fd = (p(s + h, k - 1) - p(s - h, k - 1)) / (2 * h)
        scale = max(1.0, float(np.max(np.abs(fd))))
        np.testing.assert_allclose(p(s, k), fd, atol=2e-5 * scale)
    # positions lie exactly on the curve: the nearest dense curve sample is within its chord
    u = np.linspace(0, 1, 200_001)
    dense = BSpline(cp, 5)(u, 0)
    got = p(s)[:, :2]
    d = np.min(np.linalg.norm(dense[None, ::10] - got[:, None], axis=2), axis=1)
    assert np.max(d) < 0.05


def test_u_of_s_is_monotone_and_inverts_the_table():
    rng = np.random.default_rng(4)
    spl = BSpline(np.cumsum(rng.normal(size=(20, 2)) * 3 + [2, 0], axis=0), 5)
    p = ArcLengthPath.from_curve(spl)
    s = np.linspace(0, p.length_m, 5000)
    u = p.u_of_s(s)
    assert np.all(np.diff(u) > 0)
    assert u[0] == 0.0 and u[-1] == pytest.approx(1.0)
    # s(u(s)) = s, with s(u) the length of a very fine polyline on the curve
    ud = np.linspace(0, 1, 1_000_001)
    ld = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(spl(ud), axis=0), axis=1))])
    np.testing.assert_allclose(np.interp(u, ud, ld), s, atol=1e-6 * p.length_m)


def test_polyline_corners_length_and_evaluation():
    pts = np.array([[0, 0, 0], [10, 0, 0], [10, 0, 0], [10, 5, 0], [10, 10, 0], [0, 10, 2]])
    p = ArcLengthPath.from_polyline(pts)
    assert p.length_m == pytest.approx(20 + np.hypot(10, 2))
    assert p.corner_s_m == pytest.approx((10.0, 20.0))
    np.testing.assert_allclose(p(np.array([5.0, 15.0])), [[5, 0, 0], [10, 5, 0]])
    np.testing.assert_allclose(p(np.array([5.0]), 1), [[1, 0, 0]])
    np.testing.assert_allclose(p(np.array([5.0]), 2), [[0, 0, 0]])
    s, q = p.sample(1.0)
    assert s[0] == 0 and s[-1] == pytest.approx(p.length_m) and np.all(np.diff(s) <= 1.0 + 1e-12)


@pytest.mark.parametrize("bad, words", [
    (np.zeros((1, 3)), "N >= 2"),
    (np.zeros((3, 4)), "shape"),
    (np.zeros((3, 3)), "zero length"),
    (np.array([[0, 0, 0], [np.nan, 1, 0]]), "NaN"),
])
def test_polyline_errors_name_the_problem(bad, words):
    with pytest.raises(PathError, match=words) as e:
        ArcLengthPath.from_polyline(bad)
    assert isinstance(e.value, MissionError) and isinstance(e.value, ValueError)


def test_curve_errors():
    with pytest.raises(PathError, match="u1"):
        ArcLengthPath.from_curve(warped_circle(1, 0), 1.0, 0.0)
    p = ArcLengthPath.from_curve(warped_circle(1, 0))
    with pytest.raises(PathError, match="order = 4"):
        p(np.array([0.0]), 4)
    with pytest.raises(PathError, match="cusp"):
        ArcLengthPath.from_curve(lambda u, k: np.column_stack([u**2, u**2]) if k == 0 else
                                 np.column_stack([2 * u, 2 * u]) * (1 if k == 1 else 0), 0, 1)


def test_arc_length_is_exact_near_a_slow_start():
    """A curve whose parameter speed nearly vanishes at u = 0 (a spline with ~zero end
    velocity): u(s) must still be exact there, or positions jump along the timed path."""
    def f(u, order):
        u = np.asarray(u, dtype=float)
        # x = 1e-3 u + u^3, y = 0: speed 1e-3 at u = 0
        if order == 0:
            return np.column_stack([1e-3 * u + u**3, np.zeros_like(u)])
        if order == 1:
            return np.column_stack([1e-3 + 3 * u**2, np.zeros_like(u)])
        if order == 2:
            return np.column_stack([6 * u, np.zeros_like(u)])
        return np.column_stack([np.full_like(u, 6.0), np.zeros_like(u)])

    path = ArcLengthPath.from_curve(f, 0.0, 1.0)
    s = np.array([1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1, 0.5])
    np.testing.assert_allclose(path(s)[:, 0] - path(np.array([0.0]))[0, 0], s, rtol=1e-5,
                               atol=2e-9)


def _reference_derivatives(p: ArcLengthPath, u, max_order: int):
    """The arc-length derivatives at ``u`` as they were computed before session 8: every order
    of the curve evaluated anew (the first one too), the chain rule on them."""
    f = p._curve
    d = [f(u, k) for k in range(max(1, max_order) + 1)]
    d = [np.column_stack([x, np.full(len(x), p._z_m if k == 0 else 0.0)]) if x.shape[1] == 2
         else x for k, x in enumerate(d)]
    f1 = d[1]
    g = np.sqrt(np.einsum("ij,ij->i", f1, f1))
    u1 = 1.0 / g
    out = [d[0], f1 * u1[:, None]]
    if max_order >= 2:
        f2 = d[2]
        g_u = np.einsum("ij,ij->i", f1, f2) / g
        u2 = -g_u / g**3
        out.append(f2 * (u1**2)[:, None] + f1 * u2[:, None])
    if max_order >= 3:
        f3 = d[3]
        g_uu = (np.einsum("ij,ij->i", f2, f2) + np.einsum("ij,ij->i", f1, f3) - g_u**2) / g
        u3 = -g_uu / g**4 + 3.0 * g_u**2 / g**5
        out.append(f3 * (u1**3)[:, None] + f2 * (3.0 * u1 * u2)[:, None] + f1 * u3[:, None])
    return out[:max_order + 1]


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 400), st.booleans())
def test_derivatives_of_any_orders_are_the_full_evaluations_bit_for_bit(seed, n, few_steps):
    """``derivatives(s, max_order, min_order)`` (the curve's first derivative taken from the
    Newton step that found ``u``, the position left out below ``min_order``), ``__call__`` and
    ``derivatives_at_u`` give the numbers of every order evaluated anew at ``u_of_s(s)``, byte
    for byte; also when the inversion ends before every point has converged (``few_steps``:
    one Newton step, the derivative then evaluated again) and at the path's ends."""
    rng = np.random.default_rng(seed)
    cp = np.cumsum(rng.normal(size=(int(rng.integers(6, 30)), 2)) * 3 + [2, 0], axis=0)
    p = ArcLengthPath.from_curve(BSpline(cp, int(rng.integers(3, 6))), z_m=4.0)
    s = np.concatenate([[0.0, p.length_m, -1.0, p.length_m + 1.0],
                        rng.uniform(0.0, p.length_m, n)])
    saved = path_mod._NEWTON_MAX_ITER
    try:
        if few_steps:
            path_mod._NEWTON_MAX_ITER = 1
        u = p.u_of_s(s)
        want = _reference_derivatives(p, u, 3)
        for lo in range(4):
            for hi in range(lo, 4):
                got = p.derivatives(s, hi, min_order=lo)
                assert len(got) == hi - lo + 1
                for k, g in zip(range(lo, hi + 1), got, strict=True):
                    assert g.tobytes() == want[k].tobytes(), (lo, hi, k)
                at_u = p.derivatives_at_u(u, hi, min_order=lo)
                for k, g in zip(range(lo, hi + 1), at_u, strict=True):
                    assert g.tobytes() == want[k].tobytes(), (lo, hi, k)
            assert p(s, lo).tobytes() == want[lo].tobytes()
    finally:
        path_mod._NEWTON_MAX_ITER = saved


def test_derivatives_orders_outside_0_to_3_are_refused():
    p = ArcLengthPath.from_curve(BSpline(np.array([[0.0, 0], [1, 0], [2, 1], [3, 1]]), 3))
    for lo, hi in ((2, 1), (-1, 2), (0, 4)):
        with pytest.raises(PathError, match="orders"):
            p.derivatives(np.array([0.5]), hi, min_order=lo)
    line = ArcLengthPath.from_polyline(np.array([[0.0, 0.0], [3.0, 4.0]]))
    d1, d2 = line.derivatives(np.array([1.0, 2.0]), 2, min_order=1)
    np.testing.assert_array_equal(d1, [[0.6, 0.8, 0.0]] * 2)
    np.testing.assert_array_equal(d2, np.zeros((2, 3)))
