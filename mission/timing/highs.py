"""One linear programme through HiGHS: ``min c x`` subject to ``A x <= h``, ``lo <= x <= hi``.

The jerk LP of ``mission.timing.topp`` (substation: 7 392 columns, 120 568 rows) is solved by
HiGHS's dual simplex. ``scipy.optimize.linprog`` wraps it with validation, a CSR to CSC
conversion and a Python loop over the columns for the bound multipliers (0.12 s of 0.52 s);
this module passes the CSC matrix to the HiGHS binding that scipy ships
(``scipy.optimize._highspy._core``, scipy >= 1.15) and reads back the primal values only.

Options: no presolve (it found next to nothing to remove from the banded rows and took 60 % of
the time) and no scaling (the coefficients are within a few decades of each other; scaling
took the run from 0.13 to 0.22 s CPU at the same 1 145 iterations, the same optimum to 5e-14),
and a dual feasibility tolerance of 1e-9 rather than HiGHS's 1e-7 (the jerk LP's costs span
five decades: at 1e-7 the dual simplex stopped 9e-8 of the objective short of large.json's
optimum, at a vertex its pivoting path decides, b up to 0.055 m^2/s^2 from the optimum it
reaches at 1e-8, 1e-9 and 1e-10 alike; the substation's and small.json's optima are the same
at either). Should the dual simplex so configured end without an optimum, HiGHS solves again
with its defaults (presolve and scaling on). ``mission.timing.lprows`` solves the jerk LP over
the rows that bind and calls this for the whole LP only where that fails. Where scipy has no
such binding (older scipy), ``linprog`` solves it as before.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

log = logging.getLogger(__name__)

try:   # the binding scipy builds HiGHS into (private; absent before scipy 1.15)
    import scipy.optimize._highspy._core as _core
except ImportError:   # pragma: no cover - older scipy
    _core = None


@dataclass(frozen=True)
class LpResult:
    """``x`` (n,) the optimum (None without one); ``ok``; ``message`` HiGHS's model status."""

    x: NDArray[np.float64] | None
    ok: bool
    message: str


def solve_lp(cost: NDArray[np.float64], indptr: NDArray[np.int64], indices: NDArray[np.int64],
             data: NDArray[np.float64], row_upper: NDArray[np.float64],
             col_lower: NDArray[np.float64], col_upper: NDArray[np.float64]) -> LpResult:
    """``min cost x`` s.t. ``A x <= row_upper`` (m,), ``col_lower <= x <= col_upper`` (n,),
    ``A`` (m, n) in compressed columns (``indptr`` (n + 1,), ``indices``, ``data``; finite
    bounds). The dual simplex without presolve or scaling, then HiGHS's defaults should it end
    without an optimum (module doc)."""
    if _core is None:   # pragma: no cover - older scipy
        return _solve_linprog(cost, indptr, indices, data, row_upper, col_lower, col_upper)
    model = _Model(np.ascontiguousarray(cost, dtype=np.float64),
                   np.ascontiguousarray(col_lower, dtype=np.float64),
                   np.ascontiguousarray(col_upper, dtype=np.float64),
                   np.ascontiguousarray(row_upper, dtype=np.float64),
                   np.ascontiguousarray(indptr, dtype=np.int32),
                   np.ascontiguousarray(indices, dtype=np.int32),
                   np.ascontiguousarray(data, dtype=np.float64))
    res = _run(model, fast=True)
    if not res.ok:
        log.debug("timing: HiGHS dual simplex without scaling: %s; again with its defaults",
                  res.message)
        res = _run(model, fast=False)
    return res


@dataclass(frozen=True)
class _Model:
    """``solve_lp``'s arrays, contiguous and of the types HiGHS reads."""

    cost: NDArray[np.float64]
    col_lower: NDArray[np.float64]
    col_upper: NDArray[np.float64]
    row_upper: NDArray[np.float64]
    indptr: NDArray[np.int32]
    indices: NDArray[np.int32]
    data: NDArray[np.float64]

    def pass_to(self, highs: object) -> object:
        """Hand the model to ``highs`` (a ``_Highs``); its status. The arrays go by pointer
        (the ``HighsLp`` attributes would convert them element by element: 0.04 s)."""
        assert _core is not None
        n, m = len(self.cost), len(self.row_upper)
        row_lower = np.full(m, -_core.kHighsInf)
        try:
            return highs.passModel(   # type: ignore[attr-defined]
                n, m, len(self.data), int(_core.MatrixFormat.kColwise),
                int(_core.ObjSense.kMinimize), 0.0, self.cost, self.col_lower,
                self.col_upper, row_lower, self.row_upper, self.indptr, self.indices,
                self.data, np.zeros(n, dtype=np.int32))
        except TypeError:   # pragma: no cover - a binding without the pointer overload
            lp = _core.HighsLp()
            lp.num_col_ = lp.a_matrix_.num_col_ = n
            lp.num_row_ = lp.a_matrix_.num_row_ = m
            lp.a_matrix_.format_ = _core.MatrixFormat.kColwise
            lp.col_cost_, lp.col_lower_, lp.col_upper_ = (self.cost, self.col_lower,
                                                          self.col_upper)
            lp.row_lower_, lp.row_upper_ = row_lower, self.row_upper
            lp.a_matrix_.start_ = self.indptr
            lp.a_matrix_.index_ = self.indices
            lp.a_matrix_.value_ = self.data
            return highs.passModel(lp)   # type: ignore[attr-defined]


FAST_OPTIONS: dict[str, object] = {"presolve": "off", "simplex_strategy": 1,   # dual simplex
                                   "simplex_scale_strategy": 0,                 # no scaling
                                   "dual_feasibility_tolerance": 1e-9}
"""The options of the first solve (module doc)."""


def quiet_highs(options: dict[str, object]) -> tuple[object | None, str]:
    """A ``_Highs`` that logs nothing, with ``options`` set; ``(None, why)`` should HiGHS
    refuse one."""
    assert _core is not None
    highs = _core._Highs()
    for key, value in {"output_flag": False, "log_to_console": False, **options}.items():
        if highs.setOptionValue(key, value) == _core.HighsStatus.kError:
            return None, f"HiGHS refused the option {key} = {value!r}"
    return highs, ""


def _run(model: _Model, *, fast: bool) -> LpResult:
    """Solve ``model``: ``fast`` the dual simplex without presolve or scaling, else HiGHS's
    defaults (its presolve, scaling and choice of solver)."""
    assert _core is not None
    highs, why = quiet_highs(FAST_OPTIONS if fast else {})
    if highs is None:
        return LpResult(None, False, why)
    if model.pass_to(highs) == _core.HighsStatus.kError:
        return LpResult(None, False, "HiGHS refused the model")
    if highs.run() == _core.HighsStatus.kError:
        return LpResult(None, False, highs.modelStatusToString(highs.getModelStatus()))
    status = highs.getModelStatus()
    if status != _core.HighsModelStatus.kOptimal:
        return LpResult(None, False, highs.modelStatusToString(status))
    return LpResult(np.array(highs.getSolution().col_value), True, "Optimal")


def _solve_linprog(cost: NDArray[np.float64], indptr: NDArray[np.int64],
                   indices: NDArray[np.int64], data: NDArray[np.float64],
                   row_upper: NDArray[np.float64], col_lower: NDArray[np.float64],
                   col_upper: NDArray[np.float64]) -> LpResult:
    """``solve_lp`` by ``scipy.optimize.linprog`` (scipy without the HiGHS binding)."""
    import scipy.sparse as sp
    from scipy.optimize import linprog

    a_ub = sp.csc_matrix((data, indices, indptr), shape=(len(row_upper), len(cost)))
    bounds = np.column_stack([col_lower, col_upper])
    res = linprog(cost, A_ub=a_ub, b_ub=row_upper, bounds=bounds, method="highs-ds",
                  options={"presolve": False})
    if res.status != 0:
        res = linprog(cost, A_ub=a_ub, b_ub=row_upper, bounds=bounds, method="highs")
    return LpResult(res.x if res.status == 0 else None, res.status == 0, str(res.message))
