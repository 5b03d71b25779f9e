"""ScaledJacobian: the trust-region solver's products with J diag(d), byte for byte scipy's."""

from __future__ import annotations

import numpy as np
import pytest
import scipy
import scipy.optimize._lsq.trf as trf
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares
from scipy.optimize._lsq.common import right_multiplied_operator

from mission.smooth import scaledjacobian
from mission.smooth.scaledjacobian import (
    CHECKED_SCIPY,
    ScaledJacobian,
    scaled_jacobian_products,
    scaled_operator,
)

checked = pytest.mark.skipif(scipy.__version__ not in CHECKED_SCIPY,
                             reason=f"scipy {scipy.__version__} not checked")


def _random_jacobian(rng: np.random.Generator, m: int, n: int, density: float,
                     container: type = sp.csr_array) -> sp.csr_array:
    """A random CSR (m, n) with empty rows and columns, explicit zeros and wide magnitudes."""
    a = sp.random_array((m, n), density=density, format="coo", rng=rng)
    vals = a.data * 10.0 ** rng.integers(-6, 6, a.nnz)
    vals[rng.random(a.nnz) < 0.05] = 0.0   # explicit zeros stay stored
    vals *= rng.choice([-1.0, 1.0], a.nnz)
    return container(sp.coo_array((vals, (a.row, a.col)), shape=(m, n)).tocsr())


@checked
@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 300), st.integers(1, 60),
       st.floats(0.0, 0.5), st.booleans())
def test_every_product_is_scipys_byte_for_byte(seed, m, n, density, as_matrix):
    """matvec, rmatvec, matmat (one and two columns) and dot of 1-D and 2-D operands equal
    those of scipy's right_multiplied_operator on the same J and d, byte for byte (sparse and
    dense, empty rows, explicit zeros, csr_array and csr_matrix)."""
    rng = np.random.default_rng(seed)
    jac = _random_jacobian(rng, m, n, density, sp.csr_matrix if as_matrix else sp.csr_array)
    d = rng.uniform(0.1, 10.0, n) * 10.0 ** rng.integers(-3, 3, n)
    ref, ours = right_multiplied_operator(jac, d), scaled_operator(jac, d)
    assert isinstance(ours, ScaledJacobian)
    x, u = rng.normal(size=n), rng.normal(size=m)
    pairs = [(ref.matvec(x), ours.matvec(x)), (ref.rmatvec(u), ours.rmatvec(u)),
             (ref.matvec(x[:, None]), ours.matvec(x[:, None])),
             (ref.dot(x), ours.dot(x)), (ref.matvec(x.astype(np.float32)),
                                         ours.matvec(x.astype(np.float32))),
             (ref.rmatvec(list(u)), ours.rmatvec(list(u)))]
    # (not rmatvec of a column: scipy's broadcasts d wrongly there; the solver passes vectors)
    for k in (1, 2, 3):
        s = rng.normal(size=(n, k))
        pairs += [(ref.matmat(s), ours.matmat(s)), (ref.dot(s), ours.dot(s))]
    for want, got in pairs:
        assert got.shape == want.shape and got.dtype == want.dtype
        assert got.tobytes() == want.tobytes()


def _curve_fit_problem(rng: np.random.Generator, n: int):
    """A sparse nonlinear least-squares problem: a smooth chain x (n,) fitted to noisy targets
    with a banded, nonlinear coupling (residuals 2 n - 1, Jacobian CSR)."""
    target = np.cumsum(rng.normal(size=n))
    w = rng.uniform(0.5, 2.0, n - 1)

    def fun(x):
        return np.concatenate([np.sin(x) + x - target, w * (x[1:] - x[:-1]) ** 3])

    def jac(x):
        d = 3.0 * w * (x[1:] - x[:-1]) ** 2
        rows = np.concatenate([np.arange(n), n + np.arange(n - 1), n + np.arange(n - 1)])
        cols = np.concatenate([np.arange(n), np.arange(1, n), np.arange(n - 1)])
        vals = np.concatenate([np.cos(x) + 1.0, d, -d])
        return sp.csr_array((vals, (rows, cols)), shape=(2 * n - 1, n))

    return fun, jac, rng.normal(size=n)


@checked
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_solve_within_the_block_is_scipys_own_bit_for_bit(seed):
    """least_squares (trf, lsmr, x_scale='jac', as the smooth stage calls it) ends at the very
    same x, cost and evaluation counts with the products in place as without."""
    fun, jac, x0 = _curve_fit_problem(np.random.default_rng(seed), 80 + 40 * seed)
    kw = dict(jac=jac, method="trf", x_scale="jac", tr_solver="lsmr", ftol=1e-12, xtol=1e-12,
              gtol=1e-12, max_nfev=60)
    want = least_squares(fun, x0, **kw)
    calls = []
    before = scaledjacobian.ScaledJacobian._rmatvec

    def counted(self, x):
        calls.append(1)
        return before(self, x)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(scaledjacobian.ScaledJacobian, "_rmatvec", counted)
        with scaled_jacobian_products():
            got = least_squares(fun, x0, **kw)
    assert calls, "the solve did not use the scaled Jacobian"
    assert want.nfev > 3
    assert got.x.tobytes() == want.x.tobytes()
    assert (got.cost, got.nfev, got.njev, got.status) == (want.cost, want.nfev, want.njev,
                                                          want.status)


@checked
def test_the_block_puts_back_what_was_there_and_nests():
    original = trf.right_multiplied_operator
    with scaled_jacobian_products():
        assert trf.right_multiplied_operator is scaled_operator
        with scaled_jacobian_products():
            assert trf.right_multiplied_operator is scaled_operator
        assert trf.right_multiplied_operator is scaled_operator
    assert trf.right_multiplied_operator is original
    with pytest.raises(RuntimeError), scaled_jacobian_products():
        raise RuntimeError("inside")
    assert trf.right_multiplied_operator is original


def test_anything_but_a_float64_csr_gets_scipys_operator():
    rng = np.random.default_rng(5)
    jac = _random_jacobian(rng, 20, 7, 0.3)
    d = rng.uniform(0.5, 2.0, 7)
    for other, scales in ((jac.tocsc(), d), (jac.toarray(), d), (jac.astype(np.float32), d),
                          (jac, d.astype(np.float32))):
        op = scaled_operator(other, scales)
        assert not isinstance(op, ScaledJacobian)
        x = rng.normal(size=7)
        np.testing.assert_allclose(op.matvec(x), jac @ (x * d), rtol=1e-6)
    with pytest.raises(ValueError):   # scipy's own refusal of scales of the wrong length
        scaled_operator(jac, d[:5])


@pytest.mark.parametrize("checked", ["other version", "other file"])
def test_an_unchecked_scipy_leaves_the_solver_alone(monkeypatch, checked):
    files = {name: "0" * 64 for name in next(iter(CHECKED_SCIPY.values()))}
    monkeypatch.setattr(scaledjacobian, "CHECKED_SCIPY", {} if checked == "other version"
                        else {scipy.__version__: files})
    scaledjacobian._trf.cache_clear()
    try:
        original = trf.right_multiplied_operator
        with scaled_jacobian_products():
            assert trf.right_multiplied_operator is original
    finally:
        scaledjacobian._trf.cache_clear()
