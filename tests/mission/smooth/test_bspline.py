"""B-spline invariants: partition of unity, derivatives vs finite differences, clamped ends."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline as ScipyBSpline

from mission.core.errors import MissionError
from mission.smooth.bspline import BSpline, SplineError, clamped_uniform_knots, design_matrix

degrees = st.integers(min_value=3, max_value=6)


@st.composite
def splines(draw):
    p = draw(degrees)
    m = draw(st.integers(min_value=p + 1, max_value=p + 20))
    seed = draw(st.integers(min_value=0, max_value=2**31))
    ctrl = np.random.default_rng(seed).uniform(-20.0, 20.0, size=(m, 2))
    return BSpline(ctrl, p)


@settings(max_examples=40, deadline=None)
@given(splines(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=30))
def test_partition_of_unity(spline, us):
    basis = spline.basis_matrix(np.array(us), 0).toarray()
    assert np.allclose(basis.sum(axis=1), 1.0)
    assert np.all(basis >= -1e-12)
    assert np.all(np.count_nonzero(np.abs(basis) > 1e-15, axis=1) <= spline.degree + 1)


@settings(max_examples=40, deadline=None)
@given(splines(), st.floats(0.02, 0.98), st.integers(min_value=1, max_value=3))
def test_derivative_matches_finite_difference(spline, u, order):
    h = 1e-5
    if order >= spline.degree:  # the degree-th derivative is piecewise constant: jumps at knots
        assume(np.min(np.abs(spline.knots - u)) > 10 * h)
    lo = spline(np.array([u - h]), order - 1)
    hi = spline(np.array([u + h]), order - 1)
    fd = (hi - lo) / (2 * h)
    exact = spline(np.array([u]), order)
    scale = max(1.0, float(np.abs(exact).max()))
    assert np.allclose(fd, exact, atol=1e-3 * scale, rtol=1e-3)


@settings(max_examples=30, deadline=None)
@given(splines())
def test_endpoints_interpolate_first_and_last_control_point(spline):
    ends = spline(np.array([0.0, 1.0]))
    assert np.allclose(ends[0], spline.control_points[0])
    assert np.allclose(ends[1], spline.control_points[-1])
    # clamped: the end tangent points along the first / last control leg
    p, m = spline.degree, spline.n_control
    d0 = spline(np.array([0.0]), 1)[0]
    t = spline.knots
    assert np.allclose(d0, p / (t[p + 1] - t[1]) * (spline.control_points[1]
                                                    - spline.control_points[0]))
    assert m >= p + 1


@settings(max_examples=30, deadline=None)
@given(splines(), st.integers(min_value=0, max_value=6))
def test_matches_scipy_reference(spline, order):
    u = np.linspace(0.0, 1.0, 41)
    ref = ScipyBSpline(spline.knots, spline.control_points, spline.degree)
    expected = ref(u, nu=order) if order <= spline.degree else np.zeros((len(u), 2))
    scale = max(1.0, float(np.abs(expected).max()))
    assert np.allclose(spline(u, order), expected, atol=1e-9 * scale)


@settings(max_examples=30, deadline=None)
@given(splines(), st.lists(st.floats(0.01, 0.99), max_size=3), st.integers(0, 7))
def test_evaluation_equals_the_basis_matrix_product(spline, inserted, order):
    """``spline(u, order)`` (the kept derivative curve for order >= 1) is the basis matrix times
    the control points to rounding, on uniform and non-uniform knots, ends included, and stays
    so when evaluated again (the cache is reused, never stale)."""
    for u_new in inserted:
        if not np.any(np.abs(spline.knots - u_new) < 1e-6):
            spline = spline.insert_knot(u_new)
    u = np.concatenate([[0.0, 1.0], np.linspace(0.0, 1.0, 57), spline.knots])
    want = spline.basis_matrix(u, order) @ spline.control_points
    scale = max(1.0, float(np.abs(want).max()))
    first = spline(u, order)
    np.testing.assert_allclose(first, want, rtol=0, atol=1e-12 * scale)
    np.testing.assert_array_equal(spline(u, order), first)
    moved = spline.with_control_points(spline.control_points + 1.0)
    assert np.allclose(moved(u, order) - first, 1.0 if order == 0 else 0.0,
                       atol=1e-9 * scale)


@settings(max_examples=40, deadline=None)
@given(splines(), st.lists(st.floats(0.01, 0.99), max_size=3),
       st.lists(st.floats(0.0, 1.0), min_size=1, max_size=40), st.integers(0, 6))
def test_design_matrix_is_scipys_bit_for_bit(spline, inserted, us, order):
    """The numpy port of scipy's ``BSpline.design_matrix``: the same CSR arrays (values, zeros
    included, column indices, row pointers), at any derivative order's knots, on uniform and
    refined knots, at the ends, at the knots and anywhere between; and order-0 evaluation is the
    sparse product ``basis_matrix(u, 0) @ control_points`` exactly (its summation order)."""
    for u_new in inserted:
        if not np.any(np.abs(spline.knots - u_new) < 1e-6):
            spline = spline.insert_knot(u_new)
    u = np.concatenate([[0.0, 1.0], np.array(us), spline.knots])
    order = min(order, spline.degree)
    t_r = spline.knots[order:len(spline.knots) - order] if order else spline.knots
    mine = design_matrix(u, t_r, spline.degree - order)
    ref = ScipyBSpline.design_matrix(u, t_r, spline.degree - order)
    assert mine.shape == ref.shape
    assert mine.data.tobytes() == ref.data.tobytes()
    np.testing.assert_array_equal(mine.indices, ref.indices)
    np.testing.assert_array_equal(mine.indptr, ref.indptr)
    scipy_basis = ScipyBSpline.design_matrix(u, spline.knots, spline.degree)
    product = np.asarray((scipy_basis @ spline.difference_matrix(0)) @ spline.control_points)
    assert spline(u).tobytes() == product.tobytes()


@settings(max_examples=30, deadline=None)
@given(splines(), st.floats(0.01, 0.99))
def test_knot_insertion_keeps_the_curve(spline, u_new):
    assume(not np.any(np.abs(spline.knots - u_new) < 1e-9))
    finer = spline.insert_knot(u_new)
    u = np.linspace(0.0, 1.0, 101)
    assert finer.n_control == spline.n_control + 1
    assert np.allclose(finer(u), spline(u), atol=1e-9)
    assert np.allclose(finer(u, 1), spline(u, 1), atol=1e-6 * max(1, np.abs(spline(u, 1)).max()))


def test_basis_matrix_is_sparse_and_banded():
    spline = BSpline(np.zeros((200, 2)), 5)
    basis = spline.basis_matrix(np.linspace(0, 1, 1000), 3)
    assert basis.shape == (1000, 200)
    assert basis.nnz <= 1000 * 6
    rows, cols = basis.nonzero()
    assert np.all(np.abs(cols - rows * 200 / 1000) < 12)


def test_uniform_knots_shape():
    t = clamped_uniform_knots(10, 5)
    assert len(t) == 16
    assert np.all(t[:6] == 0) and np.all(t[-6:] == 1)
    assert np.allclose(np.diff(t[5:11]), 0.2)


@pytest.mark.parametrize("kwargs, text", [
    ({"control_points": np.zeros((3, 2)), "degree": 5}, "needs >= 6"),
    ({"control_points": np.full((8, 2), np.nan), "degree": 3}, "finite"),
])
def test_bad_construction(kwargs, text):
    with pytest.raises(SplineError, match=text):
        BSpline(**kwargs)


def test_bad_evaluation_errors_are_value_errors():
    spline = BSpline(np.zeros((8, 2)), 3)
    with pytest.raises(ValueError, match=r"must lie in \[0, 1\]"):
        spline(np.array([1.5]))
    with pytest.raises(MissionError, match="order"):
        spline(np.array([0.5]), -1)
    with pytest.raises(SplineError, match="already a knot"):
        spline.insert_knot(float(spline.knots[5]))
