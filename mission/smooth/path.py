"""The path: the :class:`Path` protocol, and :class:`ArcLengthPath`, a path parametrised by arc
length, ``q(s)`` in local ENU, ``s`` in metres.

:class:`Path` is what the stages pass between them: a curve evaluated with its derivatives,
``path(x, order)``. The optimiser's :class:`~mission.smooth.bspline.BSpline` is one (parameter
``u`` in [0, 1]), :class:`ArcLengthPath` is one (parameter ``s`` in [0, ``length_m``] metres), and
a :class:`~mission.smooth.optimize.SmoothPath` holds one (``spline``: :class:`SplineHolder`).
:data:`PathSource` is everything the timing stage accepts as the coverage path.

The timing stage works on a path whose parameter is its own arc length, so that ``|q'(s)| = 1``
and the speed along the path is just ``ds/dt``. Two constructors:

- ``ArcLengthPath.from_curve(f, u0, u1)`` for a smooth parametric curve ``f(u, order)`` (the
  optimised B-spline). A Gauss-Legendre table gives ``s(u)`` on a fine grid of intervals; the
  inverse ``u(s)`` is a monotone cubic Hermite interpolant of the table (slopes ``du/ds = 1/|f'|``)
  refined by one Newton step with the same quadrature. Derivatives with respect to ``s`` follow
  from the chain rule: with ``g = |f'(u)|`` and ``u' = 1/g``,
  ``q' = f' u'``, ``q'' = f'' u'^2 + f' u''``, ``q''' = f''' u'^3 + 3 f'' u' u'' + f' u'''``.
- ``ArcLengthPath.from_polyline(pos_enu_m)``: straight segments; its interior vertices where the
  direction changes are ``corner_s_m`` (the timing stage stops there).

Every position the path returns lies on the curve ``f`` exactly (only ``u(s)`` is approximated),
so a trajectory built on it cannot leave the geometric path.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Protocol, TypeAlias, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mission.core.errors import MissionError

log = logging.getLogger(__name__)


@runtime_checkable
class Path(Protocol):
    """A path evaluated with its derivatives: ``path(x (N,), order) -> (N, 2) or (N, 3)`` ENU
    metres, the ``order``-th derivative (0..3) with respect to the path's own parameter ``x``.

    Implemented by :class:`ArcLengthPath` (``x`` = arc length ``s_m``, metres),
    :class:`~mission.smooth.bspline.BSpline` and :class:`~mission.smooth.optimize.SmoothPath`
    (``x`` = ``u`` in [0, 1]);
    :meth:`ArcLengthPath.from_curve` turns any Path into one parametrised by arc length.
    """

    def __call__(self, x: ArrayLike, order: int = 0, /) -> NDArray[np.float64]: ...


class SplineHolder(Protocol):
    """A result that holds its path as ``spline`` (:class:`~mission.smooth.optimize.SmoothPath`)."""

    @property
    def spline(self) -> Path: ...


PathSource: TypeAlias = "ArcLengthPath | SplineHolder | Path | ArrayLike"
"""What the timing stage takes as the coverage path (``mission.timing.jerk_limited.time_flight``):
an :class:`ArcLengthPath` (ENU, at altitude), a :class:`SplineHolder` or a planar :class:`Path`
(lifted to the scenario's altitude), or a polyline array ``(N, 2)`` / ``(N, 3)`` metres."""

CurveFn = Path
"""The curve :meth:`ArcLengthPath.from_curve` reparametrises (a :class:`Path`; its old name)."""

# 5-point Gauss-Legendre nodes and weights on [0, 1].
_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W
# u(s) inversion: arc-length tolerance and iteration cap (Newton converges in 2-3 steps).
_S_TOL_M = 1e-9
_NEWTON_MAX_ITER = 30


class PathError(MissionError, ValueError):
    """An arc-length path was built or evaluated with invalid arguments."""


@dataclass(frozen=True, eq=False)
class ArcLengthPath:
    """A path ``q(s)`` in local ENU metres, ``s`` in [0, ``length_m``].

    Build with ``from_curve`` or ``from_polyline``; evaluate with ``path(s_m, order)``.
    """

    length_m: float
    corner_s_m: tuple[float, ...] = ()
    _curve: CurveFn | None = field(default=None, repr=False)
    _z_m: float = 0.0
    _u_tab: NDArray[np.float64] | None = field(default=None, repr=False)
    _s_tab: NDArray[np.float64] | None = field(default=None, repr=False)
    _duds_tab: NDArray[np.float64] | None = field(default=None, repr=False)
    _vertices_m: NDArray[np.float64] | None = field(default=None, repr=False)
    _vertex_s_m: NDArray[np.float64] | None = field(default=None, repr=False)

    # --- constructors ------------------------------------------------------------------------
    @classmethod
    def from_curve(cls, f: CurveFn, u0: float = 0.0, u1: float = 1.0, *, z_m: float = 0.0,
                   interval_m: float = 0.2) -> ArcLengthPath:
        """Reparametrise a smooth curve by arc length.

        Parameters
        ----------
        f : ``f(u (N,), order) -> (N, 2) or (N, 3)`` ENU metres, the ``order``-th derivative with
            respect to ``u``, for ``order`` 0..3. A 2-column curve is lifted to height ``z_m``.
        u0, u1 : parameter range, ``u1 > u0``.
        z_m : ENU height (metres) of a planar curve.
        interval_m : target arc length (metres) of one quadrature interval of the table.
        """
        if not (np.isfinite(u0) and np.isfinite(u1) and u1 > u0):
            raise PathError(f"from_curve: u1 = {u1!r} must be > u0 = {u0!r}")
        if not interval_m > 0:
            raise PathError(f"from_curve: interval_m = {interval_m!r}: must be > 0")
        rough = _gl_lengths(f, np.linspace(u0, u1, 257))
        n = int(np.clip(np.ceil(rough.sum() / interval_m), 256, 200_000))
        u_tab = np.linspace(u0, u1, n + 1)
        seg = _gl_lengths(f, u_tab)
        s_tab = np.concatenate([[0.0], np.cumsum(seg)])
        length = float(s_tab[-1])
        if not length > 1e-9:
            raise PathError("from_curve: the curve has zero length")
        speed = _norm(_pad3(f(u_tab, 1), 0.0))
        if np.any(speed <= 1e-12 * max(1.0, length)):
            k = int(np.argmin(speed))
            raise PathError(f"from_curve: |f'(u)| = 0 at u = {u_tab[k]:.6g} (a cusp); "
                            "the curve must be regular")
        return cls(length_m=length, _curve=f, _z_m=float(z_m), _u_tab=u_tab, _s_tab=s_tab,
                   _duds_tab=1.0 / speed)

    @classmethod
    def from_polyline(cls, pos_enu_m: ArrayLike, *, corner_tol_rad: float = 1e-6
                      ) -> ArcLengthPath:
        """A path of straight segments through ``pos_enu_m`` (N, 3) or (N, 2) (z = 0), N >= 2.

        Repeated consecutive points are dropped. Interior vertices where the direction turns by
        more than ``corner_tol_rad`` are listed in ``corner_s_m``.
        """
        p = np.asarray(pos_enu_m, dtype=float)
        if p.ndim != 2 or p.shape[1] not in (2, 3) or len(p) < 2:
            raise PathError(f"from_polyline: pos_enu_m has shape {p.shape}: expected (N, 3), "
                            "N >= 2")
        if not np.all(np.isfinite(p)):
            raise PathError("from_polyline: pos_enu_m contains NaN or infinite values")
        p = _pad3(p, 0.0)
        keep = np.concatenate([[True], _norm(np.diff(p, axis=0)) > 1e-9])
        p = p[keep]
        if len(p) < 2:
            raise PathError("from_polyline: all points coincide (zero length)")
        seg = _norm(np.diff(p, axis=0))
        s_v = np.concatenate([[0.0], np.cumsum(seg)])
        d = np.diff(p, axis=0) / seg[:, None]
        cosang = np.clip(np.einsum("ij,ij->i", d[:-1], d[1:]), -1.0, 1.0)
        corners = tuple(float(s) for s, c in zip(s_v[1:-1], cosang, strict=True)
                        if np.arccos(c) > corner_tol_rad)
        return cls(length_m=float(s_v[-1]), corner_s_m=corners, _vertices_m=p, _vertex_s_m=s_v)

    # --- evaluation --------------------------------------------------------------------------
    def __call__(self, s_m: ArrayLike, order: int = 0) -> NDArray[np.float64]:
        """The ``order``-th derivative (0..3) with respect to arc length at ``s_m`` (N,).

        Returns (N, 3) ENU: metres for order 0, then 1/m^(order-1). ``s_m`` is clipped to
        [0, ``length_m``].
        """
        if order not in (0, 1, 2, 3):
            raise PathError(f"ArcLengthPath: order = {order!r}: must be 0, 1, 2 or 3")
        s = np.clip(np.atleast_1d(np.asarray(s_m, dtype=float)), 0.0, self.length_m)
        if self._vertices_m is not None:
            return self._polyline(s, order)
        return self.derivatives(s, order, min_order=order)[0]

    def derivatives(self, s_m: ArrayLike, max_order: int = 3, min_order: int = 0
                    ) -> list[NDArray[np.float64]]:
        """``[q^(min_order), ..., q^(max_order)]`` at ``s_m`` (N,), each (N, 3) ENU, in one pass
        (``min_order`` 1: without the position, which a caller of the derivatives alone need not
        have evaluated)."""
        s = np.clip(np.atleast_1d(np.asarray(s_m, dtype=float)), 0.0, self.length_m)
        if self._vertices_m is not None:
            return [self._polyline(s, k) for k in range(min_order, max_order + 1)]
        u, f1 = self._invert(s)
        return self._at_u(u, max_order, min_order, f1)

    def derivatives_at_u(self, u: ArrayLike, max_order: int = 3, min_order: int = 0
                         ) -> list[NDArray[np.float64]]:
        """``[q^(min_order), ..., q^(max_order)]`` (derivatives with respect to arc length) at
        the curve parameters ``u`` (N,) (``from_curve`` only; ``derivatives(s)`` is this at
        ``u_of_s(s)``): for samples that need not sit at given arc lengths, without the
        inversion of ``s(u)``."""
        if self._curve is None:
            raise PathError("derivatives_at_u: a polyline path has no curve parameter")
        return self._at_u(np.atleast_1d(np.asarray(u, dtype=float)), max_order, min_order, None)

    def _at_u(self, u: NDArray[np.float64], max_order: int, min_order: int,
              f1: NDArray[np.float64] | None) -> list[NDArray[np.float64]]:
        """``derivatives_at_u``, given the curve's first derivative ``f1`` (N, 3) at ``u`` if
        already evaluated (``_invert``'s, the very numbers: the curve is evaluated point by
        point); each derivative of the curve evaluated only if the result needs it."""
        f = self._curve
        assert f is not None
        if not 0 <= min_order <= max_order <= 3:
            raise PathError(f"derivatives: orders {min_order}..{max_order}: must be within 0..3")
        out: list[NDArray[np.float64] | None] = [
            _pad3(f(u, 0), self._z_m) if min_order == 0 else None]
        if max_order == 0:
            return out[min_order:]   # type: ignore[return-value]
        if f1 is None:
            f1 = _pad3(f(u, 1), 0.0)
        g = _norm(f1)
        u1 = 1.0 / g
        out.append(f1 * u1[:, None])
        if max_order == 1:
            return out[min_order:]   # type: ignore[return-value]
        f2 = _pad3(f(u, 2), 0.0)
        g_u = np.einsum("ij,ij->i", f1, f2) / g
        u2 = -g_u / g**3
        out.append(f2 * (u1**2)[:, None] + f1 * u2[:, None])
        if max_order == 2:
            return out[min_order:]   # type: ignore[return-value]
        f3 = _pad3(f(u, 3), 0.0)
        g_uu = (np.einsum("ij,ij->i", f2, f2) + np.einsum("ij,ij->i", f1, f3) - g_u**2) / g
        u3 = -g_uu / g**4 + 3.0 * g_u**2 / g**5
        out.append(f3 * (u1**3)[:, None] + f2 * (3.0 * u1 * u2)[:, None] + f1 * u3[:, None])
        return out[min_order:]   # type: ignore[return-value]

    def u_of_s(self, s_m: ArrayLike) -> NDArray[np.float64]:
        """The curve parameter (N,) at arc lengths ``s_m`` (N,) metres (``from_curve`` only)."""
        s = np.clip(np.atleast_1d(np.asarray(s_m, dtype=float)), 0.0, self.length_m)
        return self._invert(s)[0]

    def _invert(self, s: NDArray[np.float64]
                ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """``u_of_s`` at ``s`` (N,) (in [0, ``length_m``]) and the curve's first derivative
        (N, 3) there, from the Newton step that found each ``u`` (None if a point took every
        iteration: its ``u`` was not evaluated)."""
        if self._u_tab is None or self._s_tab is None or self._duds_tab is None:
            raise PathError("u_of_s: a polyline path has no curve parameter")
        st, ut, mt = self._s_tab, self._u_tab, self._duds_tab
        k = np.clip(np.searchsorted(st, s, side="right") - 1, 0, len(st) - 2)
        h = st[k + 1] - st[k]
        x = (s - st[k]) / h
        # Cubic Hermite on (s, u) with slopes du/ds; clipped to the interval (monotone result).
        h00 = 2 * x**3 - 3 * x**2 + 1
        h10 = x**3 - 2 * x**2 + x
        h01 = -2 * x**3 + 3 * x**2
        h11 = x**3 - x**2
        u = h00 * ut[k] + h10 * h * mt[k] + h01 * ut[k + 1] + h11 * h * mt[k + 1]
        u = np.clip(u, ut[k], ut[k + 1])
        # Safeguarded Newton on s(u) - s = 0 inside the table interval (bisection when a step
        # leaves the bracket). The Hermite guess alone is poor where |f'| is small (the ends of a
        # spline with zero end velocity): one Newton step there left u off by millimetres.
        f = self._curve
        assert f is not None
        lo, hi = ut[k].copy(), ut[k + 1].copy()
        todo = np.arange(len(s))
        f1 = np.empty((len(s), 3))   # f'(u) at each point's last Newton point
        found = np.zeros(len(s), dtype=bool)
        for _ in range(_NEWTON_MAX_ITER):
            kk, uu = k[todo], u[todo]
            span = uu - ut[kk]
            nodes = ut[kk][:, None] + span[:, None] * _GL_X[None, :]
            # one curve evaluation for the quadrature nodes and the Newton points (pointwise,
            # so the same numbers as two calls)
            d1 = _pad3(f(np.concatenate([nodes.ravel(), uu]), 1), 0.0)
            both = _norm(d1)
            sp = both[:nodes.size].reshape(nodes.shape)
            speed = both[nodes.size:]
            err = st[kk] + span * (sp @ _GL_W) - s[todo]
            done = np.abs(err) <= _S_TOL_M
            high = err > 0
            hi[todo] = np.where(high, uu, hi[todo])
            lo[todo] = np.where(high, lo[todo], uu)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = uu - err / speed
            inside = np.isfinite(step) & (step > lo[todo]) & (step < hi[todo])
            nxt = np.where(inside, step, 0.5 * (lo[todo] + hi[todo]))
            u[todo] = np.where(done, uu, nxt)
            f1[todo[done]] = d1[nodes.size:][done]
            found[todo[done]] = True
            todo = todo[~done]
            if len(todo) == 0:
                break
        return np.clip(u, ut[k], ut[k + 1]), (f1 if found.all() else None)

    def curvature(self, s_m: ArrayLike) -> NDArray[np.float64]:
        """Curvature ``|q''(s)|`` (N,) in 1/m (zero on a polyline's segments)."""
        return _norm(self(s_m, 2))

    def sample(self, spacing_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(s_m (N,), pos_enu_m (N, 3))`` at uniform arc-length spacing, both ends included."""
        if not spacing_m > 0:
            raise PathError(f"sample: spacing_m = {spacing_m!r}: must be > 0")
        n = max(2, int(np.ceil(self.length_m / spacing_m)) + 1)
        s = np.linspace(0.0, self.length_m, n)
        return s, self(s, 0)

    # --- internals ---------------------------------------------------------------------------
    def _polyline(self, s: NDArray[np.float64], order: int) -> NDArray[np.float64]:
        v, sv = self._vertices_m, self._vertex_s_m
        assert v is not None and sv is not None
        k = np.clip(np.searchsorted(sv, s, side="right") - 1, 0, len(sv) - 2)
        seg = sv[k + 1] - sv[k]
        d = (v[k + 1] - v[k]) / seg[:, None]
        if order == 0:
            return v[k] + d * (s - sv[k])[:, None]
        if order == 1:
            return d
        return np.zeros((len(s), 3))


def _gl_lengths(f: CurveFn, u_edges: NDArray[np.float64]) -> NDArray[np.float64]:
    """Arc length (metres) of each interval between consecutive ``u_edges`` (5-point GL)."""
    a, b = u_edges[:-1], u_edges[1:]
    nodes = a[:, None] + (b - a)[:, None] * _GL_X[None, :]
    speed = _norm(_pad3(f(nodes.ravel(), 1), 0.0)).reshape(nodes.shape)
    return (b - a) * (speed @ _GL_W)


def _pad3(p: NDArray[np.float64], z: float) -> NDArray[np.float64]:
    """(N, 2) -> (N, 3) with constant ``z``; (N, 3) unchanged."""
    p = np.asarray(p, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise PathError(f"curve returned shape {p.shape}: expected (N, 2) or (N, 3)")
    if p.shape[1] == 3:
        return p
    return np.column_stack([p, np.full(len(p), z)])


def _norm(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.sqrt(np.einsum("ij,ij->i", v, v))
