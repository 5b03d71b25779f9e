"""One LP through HiGHS (``mission.timing.highs``): linprog's optimum, no optimum reported."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import linprog

from mission.timing.highs import solve_lp


def _csc(a: np.ndarray) -> sp.csc_matrix:
    return sp.csc_matrix(a)


@pytest.mark.parametrize("seed", range(6))
def test_a_random_bounded_lp_has_linprogs_optimum(seed):
    rng = np.random.default_rng(seed)
    m, n = 40, 15
    a = rng.normal(size=(m, n)) * (rng.random((m, n)) < 0.3)
    x_feasible = rng.random(n)
    h = a @ x_feasible + rng.random(m)   # x_feasible satisfies every row
    cost = rng.normal(size=n)
    lo, hi = np.zeros(n), np.full(n, 2.0)
    mat = _csc(a)
    got = solve_lp(cost, mat.indptr, mat.indices, mat.data, h, lo, hi)
    want = linprog(cost, A_ub=a, b_ub=h, bounds=np.column_stack([lo, hi]), method="highs")
    assert got.ok and want.status == 0
    assert cost @ got.x == pytest.approx(want.fun, abs=1e-9)
    assert np.all(a @ got.x <= h + 1e-7)
    assert np.all((got.x >= lo - 1e-9) & (got.x <= hi + 1e-9))


def test_the_greatest_element_lp_is_solved_exactly():
    # max sum b, |b[i+1] - b[i]| <= step, 0 <= b <= cap: the optimum is min_j cap_j + step |i-j|
    rng = np.random.default_rng(3)
    n, step = 300, 0.05
    cap = rng.random(n) * 3.0
    d = sp.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
    mat = sp.vstack([d, -d]).tocsc()
    got = solve_lp(-np.ones(n), mat.indptr, mat.indices, mat.data, np.full(2 * (n - 1), step),
                   np.zeros(n), cap)
    i = np.arange(n)
    want = np.min(cap[None, :] + step * np.abs(i[:, None] - i[None, :]), axis=1)
    assert got.ok
    np.testing.assert_allclose(got.x, want, atol=1e-9)


def test_an_infeasible_lp_reports_no_optimum():
    # x0 + x1 <= -1 with x >= 0
    mat = _csc(np.array([[1.0, 1.0]]))
    got = solve_lp(np.array([1.0, 1.0]), mat.indptr, mat.indices, mat.data, np.array([-1.0]),
                   np.zeros(2), np.ones(2))
    assert not got.ok
    assert got.x is None
    assert "nfeasible" in got.message


def test_the_linprog_fallback_and_highs_defaults_give_the_same_optimum():
    # the paths taken without scipy's HiGHS binding (linprog) and after a failed fast solve
    # (HiGHS's defaults) solve the same LP
    from mission.timing import highs

    rng = np.random.default_rng(11)
    m, n = 30, 12
    a = rng.normal(size=(m, n))
    h = a @ rng.random(n) + rng.random(m)
    cost = rng.normal(size=n)
    mat = _csc(a)
    args = (cost, mat.indptr, mat.indices, mat.data, h, np.zeros(n), np.ones(n))
    fast = solve_lp(*args)
    slow = highs._solve_linprog(*args)
    model = highs._Model(cost, np.zeros(n), np.ones(n), h, mat.indptr.astype(np.int32),
                         mat.indices.astype(np.int32), mat.data)
    default = highs._run(model, fast=False)
    assert fast.ok and slow.ok and default.ok
    assert cost @ slow.x == pytest.approx(cost @ fast.x, abs=1e-9)
    assert cost @ default.x == pytest.approx(cost @ fast.x, abs=1e-9)
