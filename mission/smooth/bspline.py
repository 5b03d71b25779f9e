"""Clamped B-spline curves in the ENU plane: evaluation of any derivative and sparse basis matrices.

The coverage path is ``q(u) = sum_i N_i,p(u) P_i`` for ``u`` in [0, 1] (paper, section "Optimized
B-Spline"). The knot vector is clamped (``p + 1`` repeated knots at each end, so the curve starts at
the first control point and ends at the last) and uniform inside. Non-uniform interior knots exist
only after :meth:`BSpline.insert_knot`, which the repair loop uses to add control points locally
without changing the curve.

Derivatives use the standard identity: the derivative of a degree-``p`` B-spline is a degree-``p-1``
B-spline on the knots ``t[1:-1]`` whose control points are ``p (P[i+1] - P[i]) / (t[i+p+1] -
t[i+1])``. The basis matrix of order ``r`` is therefore the degree ``p-r`` design matrix times a
chain of sparse difference matrices — exact, sparse and banded.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import BSpline as _ScipyBSpline

from mission.core.errors import MissionError

log = logging.getLogger(__name__)

_U_TOL = 1e-9


class SplineError(MissionError, ValueError):
    """A B-spline was built or evaluated with invalid arguments."""


def clamped_uniform_knots(n_control: int, degree: int) -> NDArray[np.float64]:
    """The clamped uniform knot vector on [0, 1] for ``n_control`` control points.

    Returns
    -------
    knots : (n_control + degree + 1,) non-decreasing; ``degree + 1`` zeros, ``degree + 1`` ones.
    """
    if degree < 1:
        raise SplineError(f"degree = {degree}: must be >= 1")
    if n_control < degree + 1:
        raise SplineError(f"{n_control} control points: degree {degree} needs >= {degree + 1}")
    interior = np.linspace(0.0, 1.0, n_control - degree + 1)[1:-1]
    return np.concatenate([np.zeros(degree + 1), interior, np.ones(degree + 1)])


@dataclass(frozen=True, eq=False)
class BSpline:
    """A clamped B-spline curve ``q(u)``, ``u`` in [0, 1].

    Parameters
    ----------
    control_points : (M, D) control points (metres, ENU; D = 2 for the coverage path).
    degree : polynomial degree p >= 1 (the planner uses p >= 3; p = 5 has continuous snap).
    knots : optional (M + p + 1,) clamped knot vector on [0, 1]; default uniform.
    """

    control_points: NDArray[np.float64]
    degree: int
    knots: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        ctrl = np.array(self.control_points, dtype=float)
        if ctrl.ndim == 1:
            ctrl = ctrl[:, None]
        if ctrl.ndim != 2 or not np.all(np.isfinite(ctrl)):
            raise SplineError(f"control_points shape {ctrl.shape}: must be finite (M, D)")
        p = int(self.degree)
        if self.knots is None:
            t = clamped_uniform_knots(len(ctrl), p)
        else:
            t = np.array(self.knots, dtype=float)
            if t.shape != (len(ctrl) + p + 1,):
                raise SplineError(f"knots length {t.size}: must be M + p + 1 = {len(ctrl) + p + 1}")
            if np.any(np.diff(t) < 0) or np.any(t[:p + 1] != 0.0) or np.any(t[-p - 1:] != 1.0):
                raise SplineError("knots must be non-decreasing, clamped at 0 and 1")
            if len(ctrl) < p + 1:
                raise SplineError(f"{len(ctrl)} control points: degree {p} needs >= {p + 1}")
        ctrl.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "control_points", ctrl)
        object.__setattr__(self, "degree", p)
        object.__setattr__(self, "knots", t)

    # --- basic views -------------------------------------------------------------------------
    @property
    def n_control(self) -> int:
        """Number of control points M."""
        return int(self.control_points.shape[0])

    @property
    def breakpoints(self) -> NDArray[np.float64]:
        """The distinct knot values (K,) in [0, 1], both ends included."""
        return np.unique(self.knots)

    def __call__(self, u: ArrayLike, order: int = 0) -> NDArray[np.float64]:
        """The ``order``-th derivative with respect to ``u`` at parameters ``u`` (N,).

        Returns
        -------
        (N, D) values: metres for order 0, metres per unit ``u`` ** order otherwise.
        """
        uu = _check_u(u)
        _check_order(order)
        if order > self.degree:
            return np.zeros((len(uu), self.control_points.shape[1]))
        if order == 0:
            return _evaluate(self.control_points, *basis_values(uu, self.knots, self.degree))
        return np.asarray(self._derivative_curve(int(order))(uu))

    def _derivative_curve(self, order: int) -> _ScipyBSpline:
        """The ``order``-th derivative as a degree ``p - order`` spline (kept: immutable).

        Its control points are ``difference_matrix(order) @ control_points`` on the knots
        ``t[order:-order]``; scipy evaluates it by de Boor's recursion in compiled code, four to
        seven times faster than building the sparse basis matrix for the same points, and equal
        to ``basis_matrix(u, order) @ control_points`` to rounding (test_bspline checks it).
        """
        cache = self.__dict__.setdefault("_derivative_curves", {})
        curve = cache.get(order)
        if curve is None:
            t_r = self.knots[order:len(self.knots) - order] if order else self.knots
            c = np.asarray(self.difference_matrix(order) @ self.control_points, dtype=float)
            curve = cache[order] = _ScipyBSpline.construct_fast(
                np.ascontiguousarray(t_r), np.ascontiguousarray(c), self.degree - order,
                extrapolate=False)
        return curve

    def basis_matrix(self, u: ArrayLike, order: int = 0) -> sp.csr_array:
        """Sparse (N, M) matrix ``B`` with ``q^(order)(u) = B @ control_points``.

        Each row has at most ``degree + 1`` non-zeros; rows of neighbouring ``u`` overlap (banded).
        """
        uu = _check_u(u)
        p = self.degree
        m = self.n_control
        _check_order(order)
        if order > p:
            return sp.csr_array((len(uu), m))
        t_r = self.knots[order:len(self.knots) - order] if order else self.knots
        basis = design_matrix(uu, t_r, p - order)
        return sp.csr_array(basis @ self.difference_matrix(order))

    def difference_matrix(self, order: int) -> sp.csr_array:
        """Sparse (M - order, M) map from control points to the ``order``-th derivative's ones.

        Built once per order and kept (the spline is immutable): every evaluation uses it, and
        building it cost as much as a 100-point evaluation. Do not modify the returned matrix.
        """
        cache = self.__dict__.setdefault("_difference_matrices", {})
        d = cache.get(order)
        if d is None:
            d = cache[order] = self._build_difference_matrix(order)
        return d

    def _build_difference_matrix(self, order: int) -> sp.csr_array:
        p = self.degree
        t = self.knots
        m = self.n_control
        d = sp.identity(m, format="csr")
        for r in range(order):
            k = p - r  # degree of the curve being differentiated
            n = m - r  # its control point count
            tk = t[r:len(t) - r]
            span = tk[k + 1:k + n] - tk[1:n]  # (n - 1,)
            if np.any(span <= 0):
                raise SplineError("knot multiplicity too high to differentiate")
            scale = k / span
            step = sp.diags([-scale, scale], [0, 1], shape=(n - 1, n), format="csr")
            d = step @ d
        return sp.csr_array(d)

    # --- derived curves ----------------------------------------------------------------------
    def with_control_points(self, control_points: ArrayLike) -> BSpline:
        """The same knots and degree with new control points (M, D)."""
        return BSpline(np.asarray(control_points, dtype=float), self.degree, self.knots)

    def insert_knot(self, u_new: float) -> BSpline:
        """The same curve with one more knot at ``u_new`` (Boehm's algorithm): M + 1 points.

        Raises ``SplineError`` if ``u_new`` is outside (0, 1) or already a knot.
        """
        u0 = float(u_new)
        t = self.knots
        p = self.degree
        if not 0.0 < u0 < 1.0:
            raise SplineError(f"u_new = {u0}: must be inside (0, 1)")
        if np.any(np.abs(t - u0) < 1e-12):
            raise SplineError(f"u_new = {u0}: already a knot")
        k = int(np.searchsorted(t, u0, side="right") - 1)  # t[k] <= u0 < t[k + 1]
        ctrl = self.control_points
        new = np.empty((len(ctrl) + 1, ctrl.shape[1]))
        new[:k - p + 1] = ctrl[:k - p + 1]
        new[k + 1:] = ctrl[k:]
        for i in range(k - p + 1, k + 1):
            a = (u0 - t[i]) / (t[i + p] - t[i])
            new[i] = (1.0 - a) * ctrl[i - 1] + a * ctrl[i]
        knots = np.insert(t, k + 1, u0)
        return BSpline(new, p, knots)

    def length_m(self, n_samples: int = 2000) -> float:
        """Arc length (metres) by the polyline through ``n_samples`` points."""
        xy = self(np.linspace(0.0, 1.0, max(2, n_samples)))
        return float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))


def basis_values(u: NDArray[np.float64], knots: NDArray[np.float64], degree: int
                 ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The ``degree + 1`` B-spline basis functions that can be non-zero at each ``u`` (N,).

    ``u`` must lie in ``[knots[degree], knots[-degree - 1]]`` (the clamped ends: [0, 1]). Returns
    ``values`` (N, degree + 1) and ``first`` (N,): ``values[i, j]`` is basis function
    ``first[i] + j`` at ``u[i]``. De Boor's recursion (the triangular scheme of FITPACK's
    ``fpbspl``) with the operations in the order scipy's ``BSpline.design_matrix`` performs
    them, so the numbers are its numbers bit for bit (test_bspline checks it), without its
    per-call overheads (a sparse matrix built and validated, Python ``min``/``max`` over ``u``).
    """
    t = knots
    k = int(degree)
    n = len(t) - k - 1
    x = np.asarray(u, dtype=float)
    # the interval t[ell] <= x < t[ell + 1]; the right end belongs to the last interval
    ell = np.clip(np.searchsorted(t, x, side="right") - 1, k, n - 1)
    h = np.zeros((len(x), k + 1))
    h[:, 0] = 1.0
    for j in range(1, k + 1):
        hh = h[:, :j].copy()
        h[:, 0] = 0.0
        for m in range(1, j + 1):
            xb = t[ell + m]
            xa = t[ell + m - j]
            span = xb - xa  # > 0 on a non-empty interval; a zero span's term is zero
            zero = span == 0.0
            if zero.any():
                w = np.where(zero, 0.0, hh[:, m - 1] / np.where(zero, 1.0, span))
            else:
                w = hh[:, m - 1] / span
            h[:, m - 1] += w * (xb - x)
            np.multiply(w, x - xa, out=h[:, m])
    return h, ell - k


def design_matrix(u: NDArray[np.float64], knots: NDArray[np.float64], degree: int
                  ) -> sp.csr_array:
    """Sparse (N, len(knots) - degree - 1) basis matrix at ``u`` (N,): scipy's
    ``BSpline.design_matrix(u, knots, degree)``, the same CSR arrays (``degree + 1`` stored
    entries per row, zeros included), from :func:`basis_values`."""
    values, first = basis_values(u, knots, degree)
    k1 = int(degree) + 1
    n = len(values)
    dtype = np.int32 if n * k1 < np.iinfo(np.int32).max else np.int64
    indices = (first.astype(dtype)[:, None] + np.arange(k1, dtype=dtype)).ravel()
    indptr = np.arange(0, (n + 1) * k1, k1, dtype=dtype)
    return sp.csr_array((values.ravel(), indices, indptr),
                        shape=(n, len(knots) - int(degree) - 1))


def _evaluate(ctrl: NDArray[np.float64], values: NDArray[np.float64], first: NDArray[np.int64]
              ) -> NDArray[np.float64]:
    """``sum_j values[:, j] ctrl[first + j]`` (N, D), summed as the sparse product
    ``basis_matrix(u, 0) @ ctrl`` sums it (the basis times the identity difference matrix keeps
    a row's non-zero entries, last first): the same numbers."""
    out = np.zeros((len(values), ctrl.shape[1]))
    for j in range(values.shape[1] - 1, -1, -1):
        v = values[:, j]
        term = v[:, None] * ctrl.take(first + j, axis=0)
        np.add(out, term, out=out, where=(v != 0.0)[:, None])
    return out


def _check_order(order: object) -> None:
    if not isinstance(order, int | np.integer) or order < 0:
        raise SplineError(f"order = {order!r}: must be an integer >= 0")


def _check_u(u: ArrayLike) -> NDArray[np.float64]:
    uu = np.atleast_1d(np.asarray(u, dtype=float)).ravel()
    if not np.all(np.isfinite(uu)):
        raise SplineError("u must be finite")
    if uu.size and (uu.min() < -_U_TOL or uu.max() > 1.0 + _U_TOL):
        raise SplineError(f"u in [{uu.min():g}, {uu.max():g}]: must lie in [0, 1]")
    return np.clip(uu, 0.0, 1.0)
