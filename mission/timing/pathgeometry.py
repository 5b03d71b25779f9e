"""The path's geometry on the timing grid: its samples (:class:`GridSamples`: q and three arc-length
derivatives at the nodes and inside the cells, evaluated once) and what the speed profile needs of
them at each node (:class:`PathGeometry`: curvature, the third derivative in the Frenet frame,
slope and vertical curvature, each the range over the node's two cells). Read by
``mission.timing.topp`` and the lower bound (``mission.timing.jerk_limited``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mission.smooth.path import ArcLengthPath, PathError


@dataclass(frozen=True)
class GridSamples:
    """The path's first three arc-length derivatives (``node[k - 1]`` of order k, each (N, 3);
    not its position, which no reader needs) at the nodes of the uniform grid ``s`` (N,) m and
    (``cell``, each ((N - 1) (sub - 1), 3)) at ``sub - 1`` inner points a cell, ``pts``
    ((N - 1, sub - 1) m): evaluated once, read by ``stop_points``, ``path_geometry`` and the
    lower bound (the path's evaluation was half the timing stage)."""

    s: NDArray[np.float64]
    sub: int
    node: list[NDArray[np.float64]]
    pts: NDArray[np.float64]
    cell: list[NDArray[np.float64]]

    @classmethod
    def of(cls, path: ArcLengthPath, s: NDArray[np.float64], sub: int = 6) -> GridSamples:
        """The samples of ``path`` on ``s``: a curve's inner points at equal steps of its
        parameter ``u`` within each cell (``pts`` then their arc lengths to first order: they
        only need to lie in the cell), which spares the inversion of ``s(u)`` for five
        sixths of them; a polyline's at equal steps of ``s``."""
        x = np.linspace(0.0, 1.0, sub + 1)[1:-1]
        pts = s[:-1, None] + np.diff(s)[:, None] * x[None, :]
        try:
            u = path.u_of_s(s)
        except PathError:   # a polyline: no curve parameter
            both = path.derivatives(np.concatenate([s, pts.ravel()]), 3, min_order=1)
            return cls(s=s, sub=sub, node=[d[:len(s)] for d in both], pts=pts,
                       cell=[d[len(s):] for d in both])
        u_in = u[:-1, None] + np.diff(u)[:, None] * x[None, :]
        both = path.derivatives_at_u(np.concatenate([u, u_in.ravel()]), 3, min_order=1)
        return cls(s=s, sub=sub, node=[d[:len(s)] for d in both], pts=pts,
                   cell=[d[len(s):] for d in both])

    def matches(self, s: NDArray[np.float64], sub: int) -> bool:
        """True if these are the samples of grid ``s`` (N,) at ``sub``."""
        return sub == self.sub and len(s) == len(self.s) and bool(np.array_equal(s, self.s))


@dataclass(frozen=True)
class PathGeometry:
    """What the profile needs of the path at each grid node (N,), each the range over the node
    and its two grid cells (so that a spike between two nodes is seen): the curvature
    ``kappa_lo .. kappa_hi`` (1/m), ``|q'''|`` at most ``c3`` (1/m^2) and its components in the
    Frenet frame (``q''' = alpha t + beta n + gamma w``: ``alpha_lo .. alpha_hi``,
    ``beta_lo .. beta_hi``, ``|gamma| <= gamma_hi``), the climb slope ``dz/ds`` up to
    ``slope_up`` and down to ``-slope_down`` (>= 0), ``|d2z/ds2| <= kz`` (1/m) and
    ``d2z/ds2 >= -sag`` (``sag >= 0``: where the path curves downwards)."""

    kappa_lo: NDArray[np.float64]
    kappa_hi: NDArray[np.float64]
    c3: NDArray[np.float64]
    alpha_lo: NDArray[np.float64]
    alpha_hi: NDArray[np.float64]
    beta_lo: NDArray[np.float64]
    beta_hi: NDArray[np.float64]
    gamma_hi: NDArray[np.float64]
    slope_up: NDArray[np.float64]
    slope_down: NDArray[np.float64]
    kz: NDArray[np.float64]
    sag: NDArray[np.float64]

    @property
    def level(self) -> bool:
        """True if the path keeps its height (to 1e-9 in slope and curvature)."""
        return bool(np.all(self.slope_up < 1e-9) and np.all(self.slope_down < 1e-9)
                    and np.all(self.kz < 1e-9))


def _frenet_terms(d1: NDArray[np.float64], d2: NDArray[np.float64], d3: NDArray[np.float64]
                  ) -> tuple[NDArray[np.float64], ...]:
    """Per sample (M,): kappa, |q'''|, alpha, beta (lo, hi), gamma, dz/ds, d2z/ds2."""
    kappa = np.linalg.norm(d2, axis=1)
    alpha = np.einsum("ij,ij->i", d3, d1)
    ok = kappa > 1e-9
    n = d2 / np.where(ok, kappa, 1.0)[:, None]
    beta = np.where(ok, np.einsum("ij,ij->i", d3, n), 0.0)
    perp = d3 - alpha[:, None] * d1 - beta[:, None] * n
    rest = np.linalg.norm(perp, axis=1)
    # no normal where the path is straight: the n component is then of either sign
    beta_lo = np.where(ok, beta, -rest)
    beta_hi = np.where(ok, beta, rest)
    gamma = np.where(ok, rest, 0.0)
    return (kappa, np.linalg.norm(d3, axis=1), alpha, beta_lo, beta_hi, gamma, d1[:, 2],
            d2[:, 2])


def path_geometry(path: ArcLengthPath, s: NDArray[np.float64], sub: int = 6,
                  end_m: float = 0.5, sharp_1_m: float = 2.0,
                  samples: GridSamples | None = None) -> PathGeometry:
    """``PathGeometry`` at the uniform grid ``s`` (N,) m: each quantity at the nodes and at
    ``sub`` samples a cell (1 mm in a cell where the curvature exceeds ``sharp_1_m``: a
    near-cusp of the spline is a spike far narrower than a cell). Cell samples within ``end_m``
    of the path's ends are left out (the spline starts and ends at rest, where the arc-length
    derivatives are ill-conditioned)."""
    if samples is None or not samples.matches(s, sub):
        samples = GridSamples.of(path, s, sub)
    node = _frenet_terms(*samples.node)
    pts = samples.pts
    cell = [t.reshape(pts.shape) for t in _frenet_terms(*samples.cell)]
    inside = (pts > end_m) & (pts < path.length_m - end_m)
    tight = np.flatnonzero(np.maximum(np.maximum(node[0][:-1], node[0][1:]),
                                      row_max(np.where(inside, cell[0], 0.0))) > sharp_1_m)
    # (lo, hi) per cell of each quantity over its ends and its inner samples
    lo_hi = []
    # a node within end_m of an end keeps its own value but does not pass it on, nor does a
    # cell sample there: the cells with such a node or sample (near the path's ends) are
    # reduced over the others; every other cell over all of them, by running np.minimum /
    # np.maximum over the columns (rows of 2 and 5 values: a tenth of the time of a reduction
    # along each row, the same numbers)
    inner = (s > end_m) & (s < path.length_m - end_m)
    e_in = np.column_stack([inner[:-1], inner[1:]])
    ends_cut = np.flatnonzero(~(e_in.all(axis=1) & inside.all(axis=1)))
    for k in range(len(node)):
        c = cell[k]
        lo = np.minimum(np.minimum(node[k][:-1], node[k][1:]), row_min(c))
        hi = np.maximum(np.maximum(node[k][:-1], node[k][1:]), row_max(c))
        if len(ends_cut):
            ends = np.column_stack([node[k][:-1], node[k][1:]])[ends_cut]
            e_k, c_k, in_k = e_in[ends_cut], c[ends_cut], inside[ends_cut]
            lo[ends_cut] = np.minimum(np.where(e_k, ends, np.inf).min(axis=1),
                                      np.where(in_k, c_k, np.inf).min(axis=1))
            hi[ends_cut] = np.maximum(np.where(e_k, ends, -np.inf).max(axis=1),
                                      np.where(in_k, c_k, -np.inf).max(axis=1))
        lo_hi.append([lo, hi])
    if len(tight):
        xf = np.linspace(0.0, 1.0, max(2, int(np.ceil((s[1] - s[0]) / 1e-3))) + 1)
        pf = s[tight, None] + (s[tight + 1] - s[tight])[:, None] * xf[None, :]
        f1, f2, f3 = path.derivatives(pf.ravel(), 3, min_order=1)
        fine = [t.reshape(pf.shape) for t in _frenet_terms(f1, f2, f3)]
        ok = (pf > end_m) & (pf < path.length_m - end_m)
        for k in range(len(node)):
            lo_hi[k][0][tight] = np.minimum(lo_hi[k][0][tight],
                                            np.where(ok, fine[k], np.inf).min(axis=1))
            lo_hi[k][1][tight] = np.maximum(lo_hi[k][1][tight],
                                            np.where(ok, fine[k], -np.inf).max(axis=1))

    def node_range(k: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        lo, hi = node[k].copy(), node[k].copy()
        lo[:-1] = np.minimum(lo[:-1], lo_hi[k][0])
        lo[1:] = np.minimum(lo[1:], lo_hi[k][0])
        hi[:-1] = np.maximum(hi[:-1], lo_hi[k][1])
        hi[1:] = np.maximum(hi[1:], lo_hi[k][1])
        return lo, hi

    kappa_lo, kappa_hi = node_range(0)
    _, c3 = node_range(1)
    alpha_lo, alpha_hi = node_range(2)
    beta_lo, _ = node_range(3)
    _, beta_hi = node_range(4)
    _, gamma_hi = node_range(5)
    slope_lo, slope_hi = node_range(6)
    zpp_lo, zpp_hi = node_range(7)
    return PathGeometry(kappa_lo=kappa_lo, kappa_hi=kappa_hi, c3=c3, alpha_lo=alpha_lo,
                        alpha_hi=alpha_hi, beta_lo=beta_lo, beta_hi=beta_hi, gamma_hi=gamma_hi,
                        slope_up=np.maximum(slope_hi, 0.0), slope_down=np.maximum(-slope_lo, 0.0),
                        kz=np.maximum(np.abs(zpp_lo), np.abs(zpp_hi)),
                        sag=np.maximum(-zpp_lo, 0.0))


def row_min(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """The least value of each row of ``a`` (N, M): ``a.min(axis=1)`` by a running
    ``np.minimum`` over the M columns (NaN wins either way)."""
    out = a[:, 0].copy()
    for j in range(1, a.shape[1]):
        np.minimum(out, a[:, j], out=out)
    return out


def row_max(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """The greatest value of each row of ``a`` (N, M): ``a.max(axis=1)`` as ``row_min``."""
    out = a[:, 0].copy()
    for j in range(1, a.shape[1]):
        np.maximum(out, a[:, j], out=out)
    return out
