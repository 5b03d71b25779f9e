"""Residual blocks and their analytic sparse Jacobian for the B-spline path optimisation.

Implements the paper's cost (section "Optimized B-Spline"), minimised as ``0.5 ||eps_total||^2``
with ``eps_total = w_s eps_s + w_b eps_b + w_e eps_e + w_t eps_t + w_p eps_p`` stacked as blocks:

- ``eps_s`` smoothness: velocity ``q'/T``, acceleration ``q''/T^2`` and jerk ``q'''/T^3`` of the
  curve ``q(u)``, ``t = T u``, each normalised by the vehicle limit (in 3-D the vertical
  velocity by the lower of the climb and descent rates) and integrated exactly over
  ``u``: ``int |q^(r)|^2 du = ||U_r D_r P||^2`` with ``U_r`` the banded Cholesky factor of the
  degree ``p - r`` basis' Gram matrix (one residual per derivative control point, not per sample);
- ``eps_e`` obstacles: ``max(0, d_safe + margin - sdf(q(u_k)))`` at dense samples *along the
  curve*, plus a hinge keeping the samples inside the site bounds (the paper's ``g(x) <= 0``);
- ``eps_v`` parameter speed: ``max(0, c L ramp(u) - |q'(u_k)|) / L`` at the same samples, which
  keeps the control points from bunching up (``|q'|`` near zero is a near-cusp: a kink a few mm
  wide with a curvature of 1e2-1e4 1/m that the timing stage must crawl through);
- ``eps_b`` boundary: zero velocity at both ends (the end positions are hard equality
  constraints, the paper's ``h(x) = 0``: the first and last control points are fixed);
- ``eps_p`` POI coverage: ``max(0, |q(u_i) - c_i| - rho_i)`` at the curve point assigned to POI i;
- ``eps_t`` time: ``T / T_ref`` with ``T_ref = length / max_speed``.

Unknowns ``x = [P_x (free), P_y (free), tau]`` with ``T = T_ref exp(tau)`` (so ``T > 0``). The
Jacobian is banded: a curve sample depends on ``degree + 1`` neighbouring control points, plus
the dense ``tau`` column.

In 3-D (issue 16: a scenario with obstacle or POI heights) ``z`` is a free coordinate too:
``x = [P_x, P_y, P_z, tau]``, the world is the prism field (``mission.world.prismfield``, distance
and gradient at ``(x, y, z)``), the POI terms measure 3-D distance (spheres), the smoothness
terms the 3-D derivatives, and the bounds hinge has a third axis: the altitude band
``[min_altitude_m, max_altitude_m]`` less ``BOUNDS_MARGIN_M``. With ``dim = 2`` every expression
is the one of the 2-D case, in the same order (the pinned plans do not move).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol, runtime_checkable

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.linalg import cholesky_banded

from mission.scenario.model import PlannerConfig, Scenario
from mission.smooth.bspline import BSpline, design_matrix
from mission.smooth.jacobian import JacobianPattern
from mission.world.heights import band_m, is_3d, poi_xyz_m

log = logging.getLogger(__name__)

BOUNDS_MARGIN_M = 0.2
MIN_PARAM_SPEED = 0.25  # |q'(u)| >= this * L (L = reference length; uniform spacing gives ~1)


class DistanceField(Protocol):
    """What the optimiser needs of the world map (``mission.world.worldmap.WorldMap`` in 2-D,
    ``mission.world.prismfield.PrismField`` in 3-D): ``dim`` is the points' dimension."""

    @property
    def dim(self) -> int: ...

    def distance_and_gradient(self, pts: NDArray[np.float64]
                              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...


def path_dim(scenario: Scenario) -> int:
    """3 when the scenario is 3-D (z is optimised), else 2 (the paper's planar case)."""
    return 3 if is_3d(scenario) else 2


def end_points_m(scenario: Scenario) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The path's fixed first and last points, (dim,) ENU m (at ``altitude_m`` in 3-D)."""
    a = np.asarray(scenario.start_m, dtype=float)
    b = np.asarray(scenario.end_m, dtype=float)
    if path_dim(scenario) == 3:
        a = np.append(a, scenario.altitude_m)
        b = np.append(b, scenario.altitude_m)
    return a, b


def row_norm(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Euclidean norm of each row of (N, 2) or (N, 3); ``np.hypot`` for 2 columns."""
    if v.shape[1] == 2:
        return np.hypot(v[:, 0], v[:, 1])
    return np.sqrt(np.einsum("ij,ij->i", v, v))


@dataclass(frozen=True)
class Weights:
    """The paper's weights (dimensionless): smoothness per derivative, boundary, obstacle, POI,
    time."""

    velocity: float = 1.0
    acceleration: float = 1.0
    jerk: float = 10.0
    obstacle: float = 100.0
    boundary: float = 100.0
    poi: float = 100.0
    time: float = 1.0
    param_speed: float = 100.0  # weight of the parameter-speed hinge (not a scenario field)

    @classmethod
    def from_config(cls, cfg: PlannerConfig) -> Weights:
        return cls(cfg.w_velocity, cfg.w_acceleration, cfg.w_jerk, cfg.w_obstacle,
                   cfg.w_boundary, cfg.w_poi, cfg.w_time)


@dataclass(frozen=True, eq=False)
class Targets:
    """Per-sample and per-POI targets the repair loop adjusts.

    obstacle_u : (K,) curve parameters of the obstacle samples.
    obstacle_weight : (K,) multiplier of ``Weights.obstacle`` per sample.
    obstacle_target_m : (K,) wanted signed distance per sample (safety + margin).
    poi_u : (n,) assigned curve parameter per POI (scenario order).
    poi_weight : (n,) multiplier of ``Weights.poi`` per POI.
    poi_target_m : (n,) wanted distance bound per POI (radius * (1 - margin)).
    """

    obstacle_u: NDArray[np.float64]
    obstacle_weight: NDArray[np.float64]
    obstacle_target_m: NDArray[np.float64]
    poi_u: NDArray[np.float64]
    poi_weight: NDArray[np.float64]
    poi_target_m: NDArray[np.float64]
    bounds_weight: float = 1.0


class PathProblem:
    """The least-squares problem for one knot vector: ``residuals(x)`` and ``jacobian(x)``.

    Parameters
    ----------
    scenario : supplies start/end, POIs, bounds and vehicle limits.
    world : a signed distance field with ``distance_and_gradient(pts (N, 2))``.
    template : a BSpline whose degree and knots define the unknowns (its points are ignored).
    targets : sample positions, weights and wanted distances.
    weights : the paper's weights.
    length_ref_m : reference path length for ``T_ref = length_ref_m / max_speed``.
    """

    def __init__(self, scenario: Scenario, world: DistanceField, template: BSpline,
                 targets: Targets, weights: Weights, length_ref_m: float):
        self.scenario = scenario
        self.world = world
        self.template = template
        self.targets = targets
        self.weights = weights
        veh = scenario.vehicle
        self.v_max = veh.max_speed_m_s
        self.a_max = veh.max_accel_m_s2
        self.j_max = veh.max_jerk_m_s3
        self.t_ref_s = max(length_ref_m, 1e-3) / self.v_max
        m = template.n_control
        self.m = m
        self.n_free = m - 2
        self.dim = path_dim(scenario)
        self.p_first, self.p_last = end_points_m(scenario)
        # the vertical speed has its own limits: its smoothness term is normalised by the lower
        # of the climb and descent rates instead of max_speed_m_s (3-D only)
        v_z = min(veh.max_climb_rate_m_s, veh.max_descent_rate_m_s)
        self.vertical_scale = max(1.0, self.v_max / v_z)
        # smoothness: exact integrals of |q^(r)|^2 du as ||U_r D_r P||^2 (banded Cholesky)
        limits = (self.v_max, self.a_max, self.j_max)
        wts = (weights.velocity, weights.acceleration, weights.jerk)
        self._smooth: list[tuple[int, sp.csr_array]] = []
        for r in (1, 2, 3):
            if r <= template.degree:
                op = _smoothness_operator(template, r) * (wts[r - 1] / limits[r - 1])
                self._smooth.append((r, sp.csr_array(op)))
        self._b_obs = template.basis_matrix(targets.obstacle_u, 0)
        self._b_poi = template.basis_matrix(targets.poi_u, 0)
        self._b_end = template.basis_matrix(np.array([0.0, 1.0]), 1)
        self._b_vel = template.basis_matrix(targets.obstacle_u, 1)
        self.length_ref_m = max(length_ref_m, 1e-3)
        self._speed_target = speed_target(template, targets.obstacle_u)
        b = scenario.bounds
        mb = BOUNDS_MARGIN_M
        self._lo = np.array([b.x_min_m + mb, b.y_min_m + mb])
        self._hi = np.array([b.x_max_m - mb, b.y_max_m - mb])
        self._poi_xy = scenario.poi_xy_m
        if self.dim == 3:
            z_lo, z_hi = band_m(scenario)
            self._lo = np.append(self._lo, z_lo + mb)
            self._hi = np.append(self._hi, z_hi - mb)
            self._poi_xy = poi_xyz_m(scenario)
        # sparsity structure of the Jacobian, as COO triplets over the free unknowns
        self._coo = {name: _free_coo(mat) for name, mat in (
            ("obs", self._b_obs), ("poi", self._b_poi), ("end", self._b_end), ("vel", self._b_vel))}
        self._smooth_coo = [_free_coo(op) for _, op in self._smooth]
        # every linear map of the control points as one matrix: one sparse product per
        # evaluation instead of seven (row for row the same sums, in the same order)
        parts = [self._b_obs, *(op for _, op in self._smooth), self._b_vel, self._b_end,
                 self._b_poi]
        self._stacked = sp.csr_array(sp.vstack(parts, format="csr"))
        self._stack_rows = np.cumsum([0] + [int(a.shape[0]) for a in parts])
        # the residual vector's blocks, in order: name -> its slice
        n_obs = len(targets.obstacle_u)
        sizes = [(f"smooth_{'vaj'[r - 1]}", self.dim * int(op.shape[0])) for r, op in self._smooth]
        sizes += [("obstacle", n_obs), ("bounds", self.dim * n_obs), ("param_speed", n_obs),
                  ("boundary", 2 * self.dim), ("poi", len(targets.poi_u)), ("time", 1)]
        ends = np.cumsum([0] + [n for _, n in sizes]).tolist()
        self._slices = {name: slice(a, b) for (name, _), a, b in
                        zip(sizes, ends[:-1], ends[1:], strict=True)}
        self._n_residuals = int(ends[-1])
        # the constant factors the hinge terms start with (the same products, made once)
        self._c_obs = weights.obstacle * targets.obstacle_weight
        self._c_poi = weights.poi * targets.poi_weight
        self._w_bounds = weights.obstacle * targets.bounds_weight
        self._lo_col = self._lo[:, None]
        self._hi_col = self._hi[:, None]
        self._split = isinstance(world, SplitDistanceField)
        self._curve: _Curve | None = None
        self._pattern: JacobianPattern | None = None
        self._n_factors = 0

    # --- packing ---------------------------------------------------------------------------
    def pack(self, control_points: NDArray[np.float64], time_scale_s: float) -> NDArray:
        """x (dim (M - 2) + 1,) from control points (M, dim) and T (s)."""
        free = control_points[1:-1]
        tau = math.log(max(time_scale_s, 1e-9) / self.t_ref_s)
        return np.concatenate([free[:, k] for k in range(self.dim)] + [[tau]])

    def unpack(self, x: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
        """Control points (M, dim) with the fixed ends, and T (s)."""
        n = self.n_free
        ctrl = np.empty((self.m, self.dim))
        ctrl[0] = self.p_first
        ctrl[-1] = self.p_last
        ctrl[1:-1] = x[:self.dim * n].reshape(self.dim, n).T
        return ctrl, self.t_ref_s * math.exp(float(np.clip(x[-1], -30.0, 30.0)))

    def _eval(self, x: NDArray[np.float64]) -> _Curve:
        """Curve quantities at x, kept for the last x (least_squares asks for f and J at the
        same x)."""
        curve = self._curve
        if curve is not None and np.array_equal(x, curve.x):
            return curve
        ctrl, t_s = self.unpack(x)
        every = self._stacked @ ctrl
        cut = self._stack_rows
        ns = len(self._smooth)
        q = every[cut[0]:cut[1]]
        if self._split:  # the gradient only when the Jacobian asks for it (an accepted step)
            look = self.world.lookup(q)
            d, gradient = look.distance_m, look.gradient
        else:
            d, grad = self.world.distance_and_gradient(q)

            def gradient() -> NDArray[np.float64]:
                return grad
        smooth = [self._axis_smooth(every[cut[1 + i]:cut[2 + i]], r)
                  for i, (r, _) in enumerate(self._smooth)]
        curve = self._curve = _Curve(
            x=np.array(x, copy=True), ctrl=ctrl, t_s=t_s, q=q, d=d, gradient=gradient,
            smooth=smooth, vel=every[cut[1 + ns]:cut[2 + ns]] / self.length_ref_m,
            v_end=every[cut[2 + ns]:cut[3 + ns]], dq=every[cut[3 + ns]:cut[4 + ns]] - self._poi_xy)
        return curve

    def _axis_smooth(self, val: NDArray[np.float64], r: int) -> NDArray[np.float64]:
        """Smoothness values (K, dim); in 3-D the vertical velocity is normalised by its own
        limit (``vertical_scale``)."""
        if self.dim == 3 and r == 1:
            val = val.copy()
            val[:, 2] *= self.vertical_scale
        return val

    # --- residuals ---------------------------------------------------------------------------
    def blocks(self, x: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        """Each residual block by name: smooth_v/a/j, obstacle, bounds, boundary, poi, time."""
        f = self.residuals(x)
        return {name: f[cut] for name, cut in self._slices.items()}

    def residuals(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The stacked residual vector (R,), blocks in the order of :meth:`blocks`.

        Each block is written into its slice of one new vector (no per-block arrays and no
        concatenation); the hinges' arguments are kept on the curve for the Jacobian.
        """
        c = self._eval(x)
        f = np.empty(self._n_residuals)
        cut = self._slices
        dim = self.dim
        t_s = c.t_s
        for (r, _), val in zip(self._smooth, c.smooth, strict=True):
            np.divide(val.T, t_s ** r, out=f[cut[f"smooth_{'vaj'[r - 1]}"]].reshape(dim, -1))
        tg = self.targets
        c.obstacle_gap_m = gap = tg.obstacle_target_m - c.d
        out = f[cut["obstacle"]]
        np.maximum(0.0, gap, out=out)
        out *= self._c_obs
        q_t = c.q.T  # (dim, K): the bounds block is axis by axis
        low = self._lo_col - q_t
        np.maximum(0.0, low, out=low)
        high = q_t - self._hi_col
        np.maximum(0.0, high, out=high)
        low += high
        np.multiply(low, self._w_bounds, out=f[cut["bounds"]].reshape(dim, -1))
        c.speed = row_norm(c.vel)
        out = f[cut["param_speed"]]
        np.subtract(self._speed_target, c.speed, out=out)
        np.maximum(0.0, out, out=out)
        out *= self.weights.param_speed
        out = f[cut["boundary"]].reshape(dim, 2)
        np.multiply(c.v_end.T, self.weights.boundary, out=out)
        out /= t_s * self.v_max
        c.poi_dist_m = row_norm(c.dq)
        out = f[cut["poi"]]
        np.subtract(c.poi_dist_m, tg.poi_target_m, out=out)
        np.maximum(0.0, out, out=out)
        out *= self._c_poi
        f[-1] = self.weights.time * t_s / self.t_ref_s
        return f

    def jacobian(self, x: NDArray[np.float64]) -> sp.csr_array:
        """The analytic sparse Jacobian (R, dim (M - 2) + 1) of :meth:`residuals`.

        Every entry is a fixed basis value times a per-row factor of the current curve (or, in
        the ``tau`` column, a value of its own): the pattern (``JacobianPattern``) is built once,
        each call computes the factors, gathers them into the CSR order and drops the zeros (the
        rows of inactive hinges), the same matrix as assembling triplets, bit for bit.
        """
        pattern = self._pattern
        if pattern is None:
            pattern = self._pattern = self._jacobian_pattern()
        return pattern.matrix(self._jacobian_factors(self._eval(x)))

    def _jacobian_pattern(self) -> JacobianPattern:
        """The Jacobian's entries in the block order of :meth:`_jacobian_factors`."""
        n, dim = self.n_free, self.dim
        tau = dim * n
        groups: list[list[tuple[NDArray, NDArray, NDArray, NDArray]]] = []
        cur: list[tuple[NDArray, NDArray, NDArray, NDArray]] = []
        offset = n_src = 0

        def basis(coo: tuple[NDArray, NDArray, NDArray, int], stacked: bool) -> int:
            """A block's basis entries, one factor per row and axis; its row count."""
            nonlocal n_src
            r_i, c_i, b_v, k = coo
            for a in range(dim):
                cur.append((offset + r_i + (a * k if stacked else 0), c_i + a * n, b_v,
                            n_src + a * k + r_i))
            n_src += dim * k
            return dim * k if stacked else k

        def tau_column(k: int) -> None:
            """``tau`` entries on the first ``k`` rows from ``offset``, a value each."""
            nonlocal n_src
            cur.append((offset + np.arange(k), np.full(k, tau), np.ones(k),
                        n_src + np.arange(k)))
            n_src += k

        def close() -> None:
            """The rows so far are one group (rows of later groups come after them)."""
            nonlocal cur
            groups.append(cur)
            cur = []

        for coo in self._smooth_coo:
            k = basis(coo, True)
            tau_column(k)
            offset += k
            close()
        smooth_rows = offset  # never an inactive hinge: every row is read
        offset += basis(self._coo["obs"], False)
        close()
        offset += basis(self._coo["obs"], True)  # the bounds hinge
        close()
        offset += basis(self._coo["vel"], False)
        close()
        basis(self._coo["end"], True)
        tau_column(2 * dim)
        offset += 2 * dim
        offset += basis(self._coo["poi"], False)
        tau_column(1)
        offset += 1
        close()
        self._n_factors = n_src
        return JacobianPattern.build(groups, n_src, (offset, dim * n + 1),
                                     dense_rows=smooth_rows)

    def _jacobian_factors(self, c: _Curve) -> NDArray[np.float64]:
        """The per-row factors and ``tau`` values (F,) in the order of ``_jacobian_pattern``,
        each block written into its slice of one vector."""
        if c.obstacle_gap_m is None:  # the hinges' arguments come with the residuals
            self.residuals(c.x)
        if self._pattern is None:
            self._pattern = self._jacobian_pattern()
        t_s = c.t_s
        dim = self.dim
        tg = self.targets
        factors = np.empty(self._n_factors)
        at = 0

        def take(n: int) -> NDArray[np.float64]:
            """The next ``n`` factors as (dim, n / dim), axis by axis."""
            nonlocal at
            view = factors[at:at + n].reshape(dim, -1)
            at += n
            return view

        # smoothness: (U D_r P) / T^r, d/dtau = -r * residual
        for (r, _), coo, val in zip(self._smooth, self._smooth_coo, c.smooth, strict=True):
            scale = take(dim * coo[3])
            scale[:] = t_s ** -r
            if dim == 3 and r == 1:
                scale[2] = (t_s ** -r) * self.vertical_scale
            out = take(dim * coo[3])
            np.multiply(val.T, -r, out=out)
            out /= t_s ** r
        # obstacles: d/dP of max(0, target - d(q)) = -grad d . B where active
        w_o = self._c_obs * (c.obstacle_gap_m > 0)
        np.multiply(-w_o, c.gradient().T, out=take(dim * len(w_o)))
        # bounds hinge, x rows then y rows (then z rows: the altitude band)
        q_t = c.q.T
        sign = -(q_t < self._lo_col).astype(float)
        sign += q_t > self._hi_col
        np.multiply(sign, self._w_bounds, out=take(sign.size))
        # parameter speed: d/dP of -|B1 P| / L = -(v / |v|) . B1 / L where active
        speed = np.maximum(c.speed, 1e-12)
        w_v = (-self.weights.param_speed * ((self._speed_target - speed) > 0)
               / (speed * self.length_ref_m))
        np.multiply(w_v, c.vel.T, out=take(dim * len(w_v)))
        # zero end velocities
        c_b = self.weights.boundary / (t_s * self.v_max)
        take(2 * dim)[:] = c_b
        np.multiply(c.v_end.T, -c_b, out=take(2 * dim))
        # POIs: d/dP of |q - c| = (q - c) / |q - c| . B where active
        dist = np.maximum(c.poi_dist_m, 1e-9)
        w_p = self._c_poi * ((dist - tg.poi_target_m) > 0) / dist
        np.multiply(w_p, c.dq.T, out=take(dim * len(w_p)))
        # time: w_t exp(tau)
        factors[at] = self.weights.time * t_s / self.t_ref_s
        return factors


@runtime_checkable
class SplitDistanceField(Protocol):
    """A distance field that answers the distance first and the gradient when asked
    (``mission.world.prismfield.PrismField.lookup``): the optimiser skips the gradient at the
    steps the solver rejects."""

    def lookup(self, pts: NDArray[np.float64]) -> FieldAnswer: ...


class FieldAnswer(Protocol):
    """A field's answer at points (N, dim): ``distance_m`` (N,), ``gradient()`` (N, dim)."""

    distance_m: NDArray[np.float64]

    def gradient(self) -> NDArray[np.float64]: ...


@dataclass(eq=False)
class _Curve:
    """The curve quantities at one unknown vector ``x`` that the residuals and the Jacobian
    share (``obstacle_gap_m``, ``speed`` and ``poi_dist_m`` set by the residuals)."""

    x: NDArray[np.float64]
    ctrl: NDArray[np.float64]
    t_s: float
    q: NDArray[np.float64]
    d: NDArray[np.float64]
    gradient: Callable[[], NDArray[np.float64]]
    smooth: list[NDArray[np.float64]]
    vel: NDArray[np.float64]
    v_end: NDArray[np.float64]
    dq: NDArray[np.float64]
    obstacle_gap_m: NDArray[np.float64] | None = None
    speed: NDArray[np.float64] | None = None
    poi_dist_m: NDArray[np.float64] | None = None


def speed_target(spline: BSpline, u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Lower bound (K,) on ``|q'(u)| / L``: ``MIN_PARAM_SPEED``, ramped to 0 at both ends.

    The ends are at rest (``q'(0) = q'(1) = 0``: the second and second-last control points sit on
    start and end), so the bound rises linearly over ``degree`` knot intervals from each end.
    """
    n_int = max(1, spline.n_control - spline.degree)
    ramp_u = spline.degree / n_int
    u = np.asarray(u, dtype=float)
    ramp = np.clip(np.minimum(u, 1.0 - u) / ramp_u, 0.0, 1.0)
    return MIN_PARAM_SPEED * ramp


def _free_coo(mat: sp.csr_array) -> tuple[NDArray, NDArray, NDArray, int]:
    """(rows, cols - 1, values, n_rows) of ``mat`` restricted to the free columns 1..M-2."""
    n_rows, m = mat.shape
    # the COO triplets in storage order (what ``coo_array(mat)`` holds, without building it)
    row = np.repeat(np.arange(n_rows, dtype=np.int64), np.diff(mat.indptr))
    col = mat.indices
    keep = (col > 0) & (col < m - 1)
    return (row[keep], col[keep].astype(np.int64) - 1, mat.data[keep].astype(float),
            int(n_rows))


def _scale_rows(mat: sp.csr_array, scale: NDArray[np.float64]) -> sp.csr_array:
    """``diag(scale) @ mat`` for a CSR matrix, without building the diagonal."""
    m = sp.csr_array(mat, copy=True)
    counts = np.diff(m.indptr)
    m.data = m.data * np.repeat(np.asarray(scale, dtype=float), counts)
    return m


def _smoothness_operator(spline: BSpline, order: int) -> sp.csr_array:
    """Sparse (M - order, M) ``A`` with ``||A P||^2 = integral_0^1 |q^(order)(u)|^2 du``.

    ``q^(r) = N_{p-r}(u)^T D_r P``; the mass matrix ``G = integral N N^T du`` of the degree
    ``p - r`` basis is banded SPD, so ``G = U^T U`` (banded Cholesky) and ``A = U D_r``.
    """
    p = spline.degree
    k = p - order
    t_r = spline.knots[order:len(spline.knots) - order]
    u, w = _gauss_samples(spline.breakpoints, max(1, k + 1))
    basis = design_matrix(u, t_r, k)
    gram = sp.csr_array(basis.T @ _scale_rows(basis, w))  # banded: never densified (n^2)
    n = gram.shape[0]
    band = np.zeros((k + 1, n))
    for j in range(k + 1):  # upper banded storage for cholesky_banded
        band[k - j, j:] = gram.diagonal(j)
    upper = cholesky_banded(band, lower=False)
    rows = []
    cols = []
    vals = []
    for j in range(k + 1):
        idx = np.arange(n - j)
        rows.append(idx)
        cols.append(idx + j)
        vals.append(upper[k - j, j:])
    u_mat = sp.csr_array((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n, n))
    return sp.csr_array(u_mat @ spline.difference_matrix(order))


def _gauss_samples(breaks: NDArray[np.float64], n: int
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gauss-Legendre nodes (K n,) and weights on every interval between ``breaks``."""
    xg, wg = _legendre_rule(n)
    a, b = breaks[:-1], breaks[1:]
    half = (b - a) / 2
    u = ((a + b) / 2)[:, None] + half[:, None] * xg[None, :]
    w = half[:, None] * wg[None, :]
    return np.clip(u.ravel(), 0.0, 1.0), w.ravel()


@lru_cache(maxsize=16)
def _legendre_rule(n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``numpy.polynomial.legendre.leggauss(n)`` (nodes, weights on [-1, 1]), read-only: made
    once per ``n`` (an eigenvalue problem per call; every problem asks for the same few)."""
    xg, wg = np.polynomial.legendre.leggauss(n)
    xg.setflags(write=False)
    wg.setflags(write=False)
    return xg, wg
