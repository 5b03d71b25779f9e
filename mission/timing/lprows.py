"""An LP with many rows and few of them active, solved by row generation (cutting planes).

``min c x`` s.t. ``A x <= h``, ``lo <= x <= hi``, where most rows of ``A`` never bind: the jerk
LP of ``mission.timing.topp`` (substation: 7 392 columns, 99 910 rows, 2 569 active at the
optimum). HiGHS's dual simplex over all of them spends most of its time pricing rows that stay
slack. Row generation (a cutting-plane loop: Bertsimas & Tsitsiklis, *Introduction to Linear
Optimization*, section 6.3) solves it over a subset:

1. HiGHS solves over the column bounds and the rows in its model (none at first);
2. one sparse product ``A x - h`` finds every row of the full set that ``x`` violates by more
   than ``ROW_TOL (1 + |h|)``; with each, the rows whose ``row_key`` lies within ``reach`` of
   its own join the model (the caller's keys put the same kind of row at neighbouring grid
   nodes next to each other: where a row binds, the speed it cuts makes its neighbours bind
   next, a wave that would otherwise take a round per node); ``reach`` doubles every round;
3. HiGHS solves again from its basis (the new rows enter with their slacks basic: the basis
   stays dual feasible and the dual simplex goes on from where it stopped), back to 2.

When no row is violated, ``x`` is feasible for the full LP and optimal over a subset of its
rows, so optimal for the full LP (to the tolerances: every row within ``ROW_TOL (1 + |h|)``,
the dual simplex's options those of ``mission.timing.highs``, whose dual feasibility tolerance
of 1e-9 makes the optimum reached that of the LP rather than of the pivoting path). Measured
(in process, CPU medians; ``_jerk_lp`` with its assembly, the full LP -> this): small.json
20 -> 9 ms, the substation 126 -> 52 ms (4 rounds, 4 275 of 99 910 rows in the model),
large.json 1.72 -> 0.76 s (4 rounds, 51 847 of 513 886 rows); the same optimum as the full LP
to 5e-14 in ``b`` (large.json 5e-12).

Should a round end without an optimum, HiGHS refuse something, or ``MAX_ROUNDS`` pass, the full
LP is solved as before (``mission.timing.highs.solve_lp``, with its own fallback to HiGHS's
defaults).
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from mission.timing.highs import FAST_OPTIONS, LpResult, _core, _Model, quiet_highs, solve_lp

log = logging.getLogger(__name__)

ROW_TOL = 1e-9
"""A row outside the model joins it when ``A x - h > ROW_TOL (1 + |h|)``."""
FIRST_REACH = 5
"""``row_key`` distance of the rows added with a violated one in the first round (doubling)."""
MAX_ROUNDS = 30
"""Rounds before the full LP is solved instead (the substation and large.json take 4)."""


def solve_lp_rows(cost: NDArray[np.float64], matrix: sp.csr_matrix,
                  row_upper: NDArray[np.float64], col_lower: NDArray[np.float64],
                  col_upper: NDArray[np.float64], row_key: NDArray[np.int64], *,
                  reach: int = FIRST_REACH, max_rounds: int = MAX_ROUNDS) -> LpResult:
    """``min cost x`` s.t. ``matrix x <= row_upper`` (m,), ``col_lower <= x <= col_upper``
    (n,) by row generation (module doc); ``matrix`` (m, n) in compressed rows, ``row_key``
    (m,) ascending (the rows near a violated one: within ``reach`` of its key). The full LP
    (``solve_lp``) should row generation end without an optimum."""
    m, n = matrix.shape
    if row_key.shape != (m,) or (m > 1 and np.any(np.diff(row_key) < 0)):
        raise ValueError(f"solve_lp_rows: row_key of shape {row_key.shape} for {m} rows: "
                         "need one ascending key per row")
    res = _generate(cost, matrix, row_upper, col_lower, col_upper, row_key, reach, max_rounds)
    if res.ok:
        return res
    log.debug("timing: LP by row generation: %s; the full LP", res.message)
    csc = matrix.tocsc()
    return solve_lp(cost, csc.indptr, csc.indices, csc.data, row_upper, col_lower, col_upper)


def _generate(cost: NDArray[np.float64], matrix: sp.csr_matrix, row_upper: NDArray[np.float64],
              col_lower: NDArray[np.float64], col_upper: NDArray[np.float64],
              row_key: NDArray[np.int64], reach: int, max_rounds: int) -> LpResult:
    """The loop of the module doc; ``ok`` False (and why) where it ends without an optimum."""
    if _core is None:   # pragma: no cover - older scipy
        return LpResult(None, False, "no HiGHS binding")
    m, n = matrix.shape
    highs, why = quiet_highs(FAST_OPTIONS)
    if highs is None:
        return LpResult(None, False, why)
    # the columns and their bounds, no rows yet (solve_lp's model, passed the same way)
    no_rows = _Model(np.ascontiguousarray(cost, dtype=np.float64),
                     np.ascontiguousarray(col_lower, dtype=np.float64),
                     np.ascontiguousarray(col_upper, dtype=np.float64), np.zeros(0),
                     np.zeros(n + 1, dtype=np.int32), np.zeros(0, dtype=np.int32), np.zeros(0))
    if no_rows.pass_to(highs) == _core.HighsStatus.kError:
        return LpResult(None, False, "HiGHS refused the model")
    indptr = matrix.indptr.astype(np.int32)
    indices = matrix.indices.astype(np.int32)
    data = np.ascontiguousarray(matrix.data, dtype=np.float64)
    h = np.ascontiguousarray(row_upper, dtype=np.float64)
    tol = ROW_TOL * (1.0 + np.abs(h))
    in_model = np.zeros(m, dtype=bool)
    for _ in range(max_rounds + 1):
        if highs.run() == _core.HighsStatus.kError:   # type: ignore[attr-defined]
            return LpResult(None, False, "HiGHS failed")
        status = highs.getModelStatus()   # type: ignore[attr-defined]
        if status != _core.HighsModelStatus.kOptimal:
            return LpResult(None, False, highs.modelStatusToString(status))  # type: ignore
        x = np.array(highs.getSolution().col_value)   # type: ignore[attr-defined]
        violated = np.flatnonzero((matrix @ x - h > tol) & ~in_model)
        if len(violated) == 0:
            return LpResult(x, True, "Optimal")
        new = np.flatnonzero(_near(row_key, violated, reach) & ~in_model)
        in_model[new] = True
        reach *= 2
        starts = indptr[new]
        ends = indptr[new + 1]
        counts = ends - starts
        take = np.repeat(ends - np.cumsum(counts), counts) + np.arange(int(counts.sum()))
        try:
            added = highs.addRows(   # type: ignore[attr-defined]
                len(new), np.full(len(new), -_core.kHighsInf), h[new], len(take),
                np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int32),
                indices[take], data[take])
        except TypeError:   # pragma: no cover - a binding without this overload
            return LpResult(None, False, "HiGHS's binding takes no rows as arrays")
        if added == _core.HighsStatus.kError:
            return LpResult(None, False, "HiGHS refused the rows added")
    return LpResult(None, False, f"rows still violated after {max_rounds} rounds")


def _near(key: NDArray[np.int64], rows: NDArray[np.int64], reach: int) -> NDArray[np.bool_]:
    """A mask (m,) of the rows whose ``key`` (m,) ascending is within ``reach`` of a key of
    ``rows``."""
    lo = np.searchsorted(key, key[rows] - reach, side="left")
    hi = np.searchsorted(key, key[rows] + reach, side="right")
    edge = np.zeros(len(key) + 1, dtype=np.int64)
    np.add.at(edge, lo, 1)
    np.add.at(edge, hi, -1)
    return np.cumsum(edge[:-1]) > 0
