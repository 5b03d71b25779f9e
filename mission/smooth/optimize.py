"""Smooth coverage path: least squares over B-spline control points, verified and repaired.

The paper's back end (section "Optimized B-Spline"): the control points of a clamped B-spline in
the horizontal plane are the unknowns of ``min 0.5 ||eps_total||^2`` (residual blocks in
``mission.smooth.residuals``), solved by ``scipy.optimize.least_squares`` (trust-region reflective,
LSMR on the analytic sparse Jacobian, ``x_scale="jac"``).

1. Initial guess: the ordering stage's obstacle-aware legs start -> POIs -> end, concatenated and
   resampled by arc length every ``planner.control_spacing_m`` (never straight lines through
   obstacles). Each POI is assigned the initial curve's sample nearest to it.
2. Solve; re-assign each POI to the curve's sample nearest to it; solve again if that moved.
3. Verify against the exact geometry (``mission.smooth.verify``). On failure, repair locally: insert
   knots (more control points) around each failing spot, raise the failing term's weight there
   and its margin by the shortfall, and re-solve from the current curve; at most
   ``planner.repair_tries`` times. If it still fails, raise ``PlanningError`` with the
   verification's messages (the ids, positions and shortfalls). A path is never returned unverified.

A 3-D scenario (obstacle or POI heights, issue 16) optimises ``z`` as well: the control points
are (M, 3), the legs (K, 3), the world a ``mission.world.prismfield.PrismField`` and the path
runs from ``(start, altitude_m)`` to ``(end, altitude_m)`` (``residuals.end_points_m``).
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import logging
import math
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares
from scipy.spatial import cKDTree

from mission.core.errors import PlanningError, ScenarioError
from mission.scenario.model import Scenario
from mission.smooth.bspline import BSpline
from mission.smooth.residuals import (
    DistanceField,
    PathProblem,
    Targets,
    Weights,
    end_points_m,
    path_dim,
    row_norm,
)
from mission.smooth.scaledjacobian import scaled_jacobian_products
from mission.smooth.verify import Issue, Verification, verify_path
from mission.world.heights import poi_xyz_m

log = logging.getLogger(__name__)

OBSTACLE_SAMPLE_M = 0.2
"""Arc-length spacing of the obstacle samples along the curve, m."""
VERIFY_SPACING_M = 0.05
_BOOST = 4.0
_MAX_NFEV = 60
_FTOL = 1e-4
_MAX_SHOWN = 6
LSMR_MAXITER_3D = 40
"""LSMR iterations per trust-region step of a 3-D solve (scipy's default: up to the unknowns'
count). An inexact step is cheaper and, measured on the 1000-POI 3-D bench site, reaches a lower
cost within the evaluation budget (24.7 s -> 11.5 s CPU, cost 4.64 -> 3.94). 2-D solves keep
scipy's default: their plans are pinned."""


@dataclass(frozen=True)
class SolveStats:
    """What the optimisation did: solves, repair rounds, function evaluations, wall time."""

    n_solves: int
    n_repairs: int
    n_evaluations: int
    time_s: float
    n_control: int
    final_cost: float


@dataclass(frozen=True, eq=False)
class SmoothPath:
    """The optimised, verified coverage path.

    Attributes
    ----------
    spline : the B-spline ``q(u)`` (ENU metres), ``u`` in [0, 1].
    time_scale_s : the optimised time-scale ``T`` (s); ``t = T u`` (the timing stage re-times).
    verification : the verification of :meth:`sample` at 5 cm, always ``ok``.
    poi_u : (n,) curve parameter assigned to each POI (scenario order).
    stats : solver statistics.
    """

    spline: BSpline
    time_scale_s: float
    verification: Verification
    poi_u: NDArray[np.float64]
    stats: SolveStats
    repairs: tuple[str, ...] = field(default=())
    #: the verified samples (s_m, xy_m) at ``VERIFY_SPACING_M``: :meth:`sample` at that spacing
    #: returns copies instead of sampling the curve again
    verified_samples: tuple[NDArray[np.float64], NDArray[np.float64]] | None = field(
        default=None, repr=False)

    @property
    def length_m(self) -> float:
        return self.verification.path_length_m

    def __call__(self, u: ArrayLike, order: int = 0, /) -> NDArray[np.float64]:
        """The path's ``order``-th derivative at ``u`` in [0, 1] (its spline's): a
        :class:`~mission.smooth.path.Path`."""
        return self.spline(u, order)

    def sample(self, spacing_m: float = VERIFY_SPACING_M
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Points on the curve about ``spacing_m`` apart in arc length (never more than that).

        Returns
        -------
        s_m : (N,) arc length from the start, m.
        xy_m : (N, 2) ENU positions, m (exactly on the curve; first = start, last = end);
            (N, 3) for a 3-D path.
        """
        if self.verified_samples is not None and spacing_m == VERIFY_SPACING_M:
            s, xy = self.verified_samples
            return s.copy(), xy.copy()
        s, xy, _ = sample_curve(self.spline, spacing_m)
        return s, xy


def sample_curve(spline: BSpline, spacing_m: float
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(s_m (N,), xy_m (N, dim), u (N,)) on ``spline``, uniform in arc length, <= spacing_m
    apart."""
    if not spacing_m > 0:
        raise ScenarioError.at("", "spacing_m", spacing_m, "must be > 0")
    ctrl = spline.control_points
    poly_len = float(np.sum(row_norm(np.diff(ctrl, axis=0))))
    n1 = int(min(2_000_000, max(200, math.ceil(2.0 * poly_len / spacing_m) + 1)))
    u1 = np.linspace(0.0, 1.0, n1)
    xy1 = spline(u1)
    s1 = np.concatenate([[0.0], np.cumsum(row_norm(np.diff(xy1, axis=0)))])
    length = float(s1[-1])
    n = max(2, math.ceil(length / spacing_m * 1.02) + 1)
    u = np.interp(np.linspace(0.0, length, n), s1, u1)
    xy = spline(u)
    s = np.concatenate([[0.0], np.cumsum(row_norm(np.diff(xy, axis=0)))])
    return s, xy, u


MAX_CONTROL_POINTS = 20_000
"""Most control points of the smooth path (each solve is O(n); 20,000 is a 40 km route at the
default 2 m spacing)."""


def initial_spline(scenario: Scenario, legs: Sequence[NDArray[np.float64]]) -> BSpline:
    """The B-spline whose control points are the legs resampled every ``control_spacing_m``.

    Parameters
    ----------
    legs : polylines (K_i, 2) ENU start -> POI -> ... -> end (``OrderResult.legs``); (K_i, 3)
        in 3-D (a 2-column leg is lifted to ``altitude_m``).
    """
    cfg = scenario.planner
    pts = _concatenate(scenario, legs)
    seg = row_norm(np.diff(pts, axis=0))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(s[-1])
    p = cfg.spline_degree
    m = max(p + 3, math.ceil(length / cfg.control_spacing_m) + 1)
    if m > MAX_CONTROL_POINTS:
        raise ScenarioError.at(scenario.source, "planner.control_spacing_m",
                               cfg.control_spacing_m,
                               f"the {length / 1000:.3g} km route would need {m:,} control "
                               f"points (limit {MAX_CONTROL_POINTS:,}): use a larger spacing "
                               "or a smaller site")
    s_ctrl = np.linspace(0.0, length, m)
    ctrl = np.column_stack([np.interp(s_ctrl, s, pts[:, k]) for k in range(pts.shape[1])])
    first, last = end_points_m(scenario)
    ctrl[:2] = first  # at rest at both ends: zero end velocity (eps_b = 0)
    ctrl[-2:] = last
    return BSpline(ctrl, p)


class HasLegs(Protocol):
    """What the optimiser needs of ``OrderResult``: the legs start -> POIs -> end."""

    legs: Sequence[NDArray[np.float64]]


def optimize_path(scenario: Scenario, world: DistanceField, order_result: HasLegs | None, *,
                  initial: BSpline | None = None,
                  progress: Callable[[float], None] | None = None) -> SmoothPath:
    """Optimise, verify and (if needed) repair the smooth coverage path.

    Parameters
    ----------
    scenario : the scenario (its ``planner`` section has the weights and knobs).
    world : the signed distance map: ``mission.world.worldmap.WorldMap`` for a 2-D scenario,
        ``mission.world.prismfield.PrismField`` for a 3-D one (a mismatch is a ValueError).
    order_result : the ordering (``OrderResult``); its ``legs`` seed the control points.
    initial : optional starting spline instead of the one built from the legs (then
        ``order_result`` may be None); its end control points are moved onto start and end.
    progress : optional callback with the fraction of repair tries used.

    Raises
    ------
    PlanningError : no path passing verification within ``planner.repair_tries`` repairs.
    """
    t0 = time.perf_counter()
    cfg = scenario.planner
    _check_config(scenario)
    if world.dim != path_dim(scenario):
        kind = "3-D (heights or POI z_m)" if path_dim(scenario) == 3 else "2-D"
        need = ("prismfield.PrismField" if path_dim(scenario) == 3 else "worldmap.WorldMap")
        raise ValueError(f"optimize_path: {scenario.name} is {kind} but the distance field "
                         f"measures {world.dim}-D points: pass mission.world.{need}"
                         f".build(scenario)")
    if initial is not None:
        spline = initial.with_control_points(_pin_ends(scenario, initial.control_points))
    elif order_result is None:
        raise PlanningError("optimize_path needs the ordering's legs or an initial spline")
    else:
        spline = initial_spline(scenario, order_result.legs)
    weights = Weights.from_config(cfg)
    state = _RepairState.fresh(scenario, spline)
    length0 = max(spline.length_m(), 1e-3)
    t_s = length0 / scenario.vehicle.max_speed_m_s
    log.info("smooth path: optimising %d control points along %.0f m", spline.n_control, length0)
    try:
        # (the solver's products with the scaled Jacobian by scipy's kernels without its
        # wrapper layers: the same numbers, mission.smooth.scaledjacobian)
        with single_threaded_blas(), scaled_jacobian_products():
            return _solve_and_repair(scenario, world, spline, state, weights, length0, t_s, t0,
                                     progress)
    except np.linalg.LinAlgError as e:
        raise PlanningError(f"{scenario.source or scenario.name}: the smooth-path solve failed "
                            f"numerically ({e}) with planner.spline_degree = "
                            f"{cfg.spline_degree}, planner.control_spacing_m = "
                            f"{cfg.control_spacing_m:g}") from e


def _solve_and_repair(scenario: Scenario, world: DistanceField, spline: BSpline,
                      state: _RepairState, weights: Weights, length0: float, t_s: float,
                      t0: float, progress: Callable[[float], None] | None = None) -> SmoothPath:
    cfg = scenario.planner
    n_solves = n_eval = 0
    cost = 0.0
    repairs: list[str] = []
    tr_options = {"maxiter": LSMR_MAXITER_3D} if path_dim(scenario) == 3 else {}
    for attempt in range(cfg.repair_tries + 1):
        for _ in range(3):
            problem = PathProblem(scenario, world, spline, state.targets(spline), weights, length0)
            res = least_squares(problem.residuals, problem.pack(spline.control_points, t_s),
                                jac=problem.jacobian, method="trf", x_scale="jac",
                                tr_solver="lsmr", max_nfev=_MAX_NFEV, ftol=_FTOL, xtol=1e-7,
                                gtol=1e-6, tr_options=tr_options)
            n_solves += 1
            log.debug("solve %d: %d evaluations, status %d, cost %.4g", n_solves, res.nfev,
                      res.status, res.cost)
            n_eval += int(res.nfev)
            cost = float(res.cost)
            ctrl, t_s = problem.unpack(res.x)
            spline = spline.with_control_points(ctrl)
            if not state.reassign_pois(spline):
                break
        s_m, xy, u = sample_curve(spline, VERIFY_SPACING_M)
        ver = verify_path(scenario, xy)
        log.debug("attempt %d: %d control points, cost %.4g, %d failures", attempt,
                  spline.n_control, cost, len(ver.failures))
        if progress is not None:
            progress((attempt + 1) / (cfg.repair_tries + 1))
        if ver.ok:
            stats = SolveStats(n_solves, attempt, n_eval, time.perf_counter() - t0,
                               spline.n_control, cost)
            log.info("smooth path: %.1f m, min clearance %.2f m, %d control points, %d solves, "
                     "%d repairs, %.2f s", ver.path_length_m, ver.min_clearance_m,
                     spline.n_control, n_solves, attempt, stats.time_s)
            return SmoothPath(spline, t_s, ver, state.poi_u.copy(), stats, tuple(repairs),
                              (s_m, xy))
        if attempt == cfg.repair_tries:
            break
        repairs += [f"try {attempt + 1}: {msg}" for msg in ver.failures]
        spline = state.repair(spline, ver.issues, u)
    shown = list(ver.failures[:_MAX_SHOWN])
    if len(ver.failures) > _MAX_SHOWN:
        shown.append(f"and {len(ver.failures) - _MAX_SHOWN} more")
    raise PlanningError(f"{scenario.source or scenario.name}: no smooth path passed verification "
                        f"after {cfg.repair_tries} repair tries: " + "; ".join(shown))


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run the block with numpy's and scipy's bundled OpenBLAS on one thread (no-op elsewhere).

    LSMR and the trust-region steps do level-1 BLAS (``dot``, ``norm``) on residual-length
    vectors. OpenBLAS threads those above 10,000 elements, which on a busy 2-core machine costs
    milliseconds per call instead of microseconds (measured: 4.4 ms vs 12 us for a norm of 11,000
    elements; the large scenario's solve 85 s vs 4 s). The previous thread count is restored.
    """
    libs = _openblas_thread_controls()
    old = [get() for get, _ in libs]
    for _, set_threads in libs:
        set_threads(1)
    try:
        yield
    finally:
        for (_, set_threads), n in zip(libs, old, strict=True):
            set_threads(max(1, n))


_BLAS_CONTROLS: list[tuple[Callable[[], int], Callable[[int], None]]] | None = None


def _openblas_thread_controls() -> list[tuple[Callable[[], int], Callable[[int], None]]]:
    global _BLAS_CONTROLS
    if _BLAS_CONTROLS is not None:
        return _BLAS_CONTROLS
    controls = []
    site = os.path.dirname(os.path.dirname(np.__file__))
    for path in sorted(glob.glob(os.path.join(site, "numpy.libs", "libscipy_openblas*.so*"))
                       + glob.glob(os.path.join(site, "scipy.libs", "libscipy_openblas*.so*"))):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for suffix in ("64_", ""):
            get = getattr(lib, f"scipy_openblas_get_num_threads{suffix}", None)
            put = getattr(lib, f"scipy_openblas_set_num_threads{suffix}", None)
            if get is not None and put is not None:
                get.restype = ctypes.c_int
                put.argtypes = [ctypes.c_int]
                controls.append((get, put))
                break
    _BLAS_CONTROLS = controls
    log.debug("OpenBLAS thread controls found: %d", len(controls))
    return controls


@dataclass
class _RepairState:
    """The mutable bookkeeping of one optimisation: targets per POI and local boosts by ``u``."""

    scenario: Scenario
    poi_u: NDArray[np.float64]
    poi_weight: NDArray[np.float64]
    poi_target_m: NDArray[np.float64]
    boosts: list[tuple[float, float, float, float]]  # (u_lo, u_hi, weight factor, extra margin)
    bounds_weight: float = 1.0

    @classmethod
    def fresh(cls, scenario: Scenario, spline: BSpline) -> _RepairState:
        n = len(scenario.pois)
        target = scenario.poi_radii_m * (1.0 - scenario.planner.coverage_margin)
        state = cls(scenario, np.zeros(n), np.ones(n), target, [])
        state.poi_u = _nearest_u(spline, state.poi_m)
        return state

    @property
    def poi_m(self) -> NDArray[np.float64]:
        """The POIs (n, dim) ENU m: (x, y), or (x, y, z) in 3-D."""
        if path_dim(self.scenario) == 3:
            return poi_xyz_m(self.scenario)
        return self.scenario.poi_xy_m

    def targets(self, spline: BSpline) -> Targets:
        sc = self.scenario
        length = spline.length_m(400)
        n = int(min(200_000, max(64, math.ceil(length / OBSTACLE_SAMPLE_M) + 1)))
        u = np.linspace(0.0, 1.0, n)
        weight = np.ones(n)
        target = np.full(n, sc.vehicle.safety_distance_m + sc.planner.clearance_margin_m)
        for lo, hi, factor, extra in self.boosts:
            inside = (u >= lo) & (u <= hi)
            weight[inside] *= factor
            target[inside] += extra
        return Targets(u, weight, target, self.poi_u.copy(), self.poi_weight.copy(),
                       self.poi_target_m.copy(), self.bounds_weight)

    def reassign_pois(self, spline: BSpline) -> bool:
        """Move each POI's assigned parameter to the curve point nearest it; True if any moved."""
        xy = self.poi_m
        new_u = _nearest_u(spline, xy)
        d_old = row_norm(spline(self.poi_u) - xy)
        d_new = row_norm(spline(new_u) - xy)
        # only where the assigned point misses its target and another point is clearly nearer
        better = (d_old > self.poi_target_m) & (d_new < d_old - 0.05 * self.scenario.poi_radii_m)
        self.poi_u = np.where(better, new_u, self.poi_u)
        return bool(np.any(better))

    def repair(self, spline: BSpline, issues: Sequence[Issue], u_samples: NDArray[np.float64]
               ) -> BSpline:
        """Refine the knots and raise weights and margins where ``issues`` are; new spline."""
        s_samples = np.concatenate([[0.0], np.cumsum(
            row_norm(np.diff(spline(u_samples), axis=0)))])
        ids = self.scenario.poi_ids
        spots: list[float] = []
        for issue in issues:
            u_at = float(np.interp(issue.s_m, s_samples, u_samples))
            if issue.kind == "coverage":
                i = ids.index(issue.id)
                self.poi_weight[i] *= _BOOST
                self.poi_target_m[i] = max(0.0, self.poi_target_m[i] - issue.shortfall_m
                                           - 0.05 * self.scenario.pois[i].radius_m)
                self.poi_u[i] = u_at
                spots.append(u_at)
            elif issue.kind in ("clearance", "bounds", "altitude"):
                half = _span_at(spline, u_at) * (spline.degree + 1) / 2
                if issue.kind in ("bounds", "altitude"):
                    self.bounds_weight *= _BOOST
                self.boosts.append((u_at - half, u_at + half, _BOOST,
                                    issue.shortfall_m + 0.05 if issue.kind == "clearance"
                                    else 0.0))
                spots.append(u_at)
            else:
                raise PlanningError(f"unrepairable: {issue.message}")
        log.info("repairing %d issue(s): %s", len(issues), "; ".join(i.message for i in issues))
        for u_at in sorted(set(spots)):
            spline = _refine_near(spline, u_at)
        self.poi_u = np.clip(self.poi_u, 0.0, 1.0)
        return spline


def _refine_near(spline: BSpline, u_at: float) -> BSpline:
    """Halve the knot intervals at and next to ``u_at`` (knot insertion: the curve is unchanged)."""
    breaks = spline.breakpoints
    k = int(np.clip(np.searchsorted(breaks, u_at, side="right") - 1, 0, len(breaks) - 2))
    for j in range(max(0, k - 1), min(len(breaks) - 1, k + 2)):
        mid = 0.5 * (breaks[j] + breaks[j + 1])
        if breaks[j + 1] - breaks[j] > 1e-6 and not np.any(np.abs(spline.knots - mid) < 1e-9):
            spline = spline.insert_knot(mid)
    return spline


def _span_at(spline: BSpline, u_at: float) -> float:
    breaks = spline.breakpoints
    k = int(np.clip(np.searchsorted(breaks, u_at, side="right") - 1, 0, len(breaks) - 2))
    return float(breaks[k + 1] - breaks[k])


def _nearest_u(spline: BSpline, pts_m: NDArray[np.float64], n: int | None = None
               ) -> NDArray[np.float64]:
    """Curve parameter (P,) of the dense sample nearest to each point (P, dim)."""
    n = n or int(min(400_000, max(500, 20 * spline.n_control)))
    u = np.linspace(0.0, 1.0, n)
    _, idx = cKDTree(spline(u)).query(pts_m)
    return u[np.asarray(idx)]


def _concatenate(scenario: Scenario, legs: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
    if not legs:
        raise PlanningError("the ordering returned no legs")
    dim = path_dim(scenario)
    parts = [_leg(legs[0], dim, scenario.altitude_m)]
    parts += [_leg(leg, dim, scenario.altitude_m)[1:] for leg in legs[1:]]
    pts = np.vstack(parts)
    first, last = end_points_m(scenario)
    for name, target, k in (("start", first, 0), ("end", last, -1)):
        if float(np.linalg.norm(pts[k] - target)) > 1e-3:
            raise PlanningError(f"the ordering's legs do not {name} at {name} {target}: {pts[k]}")
    keep = np.concatenate([[True], row_norm(np.diff(pts, axis=0)) > 1e-9])
    return pts[keep]


def _leg(leg: NDArray[np.float64], dim: int, z_m: float) -> NDArray[np.float64]:
    """A leg as (K, dim): a 2-D leg lifted to ``z_m`` in 3-D."""
    a = np.asarray(leg, dtype=float)
    if dim == 2:
        return a.reshape(-1, 2)
    a = a.reshape(len(a), -1)
    if a.shape[1] == 2:
        a = np.column_stack([a, np.full(len(a), z_m)])
    return a


def _pin_ends(scenario: Scenario, ctrl: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.array(ctrl, dtype=float)
    first, last = end_points_m(scenario)
    if out.shape[1] != len(first):
        raise PlanningError(f"the initial spline has {out.shape[1]} coordinates; the scenario's "
                            f"path needs {len(first)}")
    out[0] = first
    out[-1] = last
    return out


def _check_config(scenario: Scenario) -> None:
    cfg = scenario.planner
    src = scenario.source
    if not 0.0 <= cfg.coverage_margin < 1.0:
        raise ScenarioError.at(src, "planner.coverage_margin", cfg.coverage_margin,
                               "must be >= 0 and < 1")
