"""Timing v2: a TOPP-style speed profile with the acceleration norm as a path constraint.

The motion along the arc length ``s`` is described by ``b(s) = v^2`` (TOPP's ``x``). With the
arc-length path ``q(s)`` (``|q'| = 1``, ``q' . q'' = 0``, ``|q''| = kappa``) and its third
derivative in the Frenet frame, ``q''' = alpha t + beta n + gamma w`` (``alpha = -kappa^2``)

- ``|v| = sqrt(b)``; the vertical speed ``sqrt(b) dz/ds`` (a path whose height changes);
- ``a = q'' b + q' b'/2``, so ``|a|^2 = (kappa b)^2 + (b'/2)^2`` (the friction circle);
- ``j = sqrt(b) [t (b''/2 + alpha b) + n (beta b + 3 kappa b'/2) + w gamma b]``;
- the tilt budget (drag ``k``): ``|a + k v|^2 = (kappa b)^2 + (b'/2 + k sqrt(b))^2`` within
  ``A`` on a level path, within a smaller budget where the height changes
  (``tilt_budget_along``).

Two passes:

1. **Reachability (jerk ignored).** A forward-backward pass over the grid with the tangential
   limit that the friction circle (and the tilt circle) leaves at every grid point,
   ``sqrt(a^2 - (kappa b)^2)``: the greatest feasible ``b_ref(s)`` (the TOPP-RA result for
   these constraints). Next to every stop it is also capped by the jerk-limited start from rest
   (``start_envelope_b``).
2. **Jerk (one linear programme).** With ``b <= b_ref`` every constraint above becomes linear in
   ``b`` when ``sqrt(b)`` is bounded by ``r = sqrt(b_ref)`` (or its tangent), the concave
   circle boundary ``sqrt(a^2 - x^2)`` by its chord on ``[0, kappa b_ref]`` and the jerk's
   ``(t, n)`` circle by its inscribed octagon (all conservative). The acceleration and tilt
   rows hold per cell on forward differences, the jerk rows per node on central ones.
   Maximising ``sum w_i b_i`` with ``w_i = ds / b_ref^1.5`` (the gradient of the traversal time
   ``sum ds / sqrt(b)``) under them is one sparse LP (HiGHS, ``mission.timing.highs``, over
   the rows that bind, found by row generation: ``mission.timing.lprows``); there is no repair
   loop.

The time law follows from ``b``: a uniform cubic B-spline with the LP values as coefficients
(``SplineProfile``), optionally convolved in time with a Gaussian (``SmoothedProfile``). The
caller checks the exact norms on the result and refuses a profile over its limits.

toppra (PyPI) frames step 1 the same way (constraints linear in ``(u = s'', x = s'^2)`` per
grid point, reachable sets by small LPs) but has no jerk constraints; for the two scalar
circle constraints here the forward-backward pass is the same result in closed form per step,
so it is written out (no extra dependency). ruckig plans jerk-limited motions between states
under constant limits only, so it keeps the straight legs (takeoff, landing).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, fields

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from mission.core.errors import PlanningError
from mission.smooth.path import ArcLengthPath
from mission.timing.lprows import solve_lp_rows
from mission.timing.lpwindows import solve_windowed
from mission.timing.pathgeometry import GridSamples, PathGeometry, path_geometry, row_max
from mission.timing.sweep import capped_sweep
from mission.timing.timelaw import SplineProfile, time_law

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ToppLimits:
    """Limits the profile is planned to (already margined): m/s, m/s^2, m/s^3, 1/s."""

    v_max: float
    a_max: float
    j_max: float
    tilt_a: float          # horizontal specific-force budget A = g tan(max_tilt) - D, level
    drag: float            # k, 1/s
    tilt_tan: float = 0.0  # tan(max_tilt) (margined): a climbing path's budget is less
    climb_m_s: float = math.inf     # the climb rate, v dz/ds <= this
    descent_m_s: float = math.inf   # the descent rate, -v dz/ds <= this
    accel_share: float = 0.995  # the LP keeps the acceleration norm below this share
    jerk_share: float = 0.97    # and the jerk norm below this share (discretisation room)
    rate_share: float = 0.98    # and the climb and descent rates below this share (the time
    #                             law's b between nodes mixes its neighbours' caps)
    yaw_rate_max: float = math.inf   # travel-exact yaw: kappa_xy v <= this
    trust_rounds: int = 0       # re-solves with b <= (1 + trust)^2 b_prev (sequential LP)
    trust: float = 0.1


def stop_points(path: ArcLengthPath, lim: ToppLimits, grid_m: float, stop_speed_m_s: float,
                samples: GridSamples | None = None) -> list[float]:
    """Arc lengths (m) where the flight stops: the ends, the corners, and the sharpest point
    (1 mm search) of every stretch where the lateral limit ``sqrt(a / kappa)`` or the
    curvature jerk limit ``cbrt(j / |q'''|)`` is below ``stop_speed_m_s`` (a hairpin where the
    spline is nearly a cusp)."""
    n = max(3, int(np.ceil(path.length_m / grid_m)) + 1)
    s = np.linspace(0.0, path.length_m, n)
    out = sorted({0.0, float(path.length_m), *[float(c) for c in path.corner_s_m]})
    # candidates: cells that look tight at 6 samples a cell (as path_geometry sees them; on the
    # nodes alone, random spline seed 23's spike, kappa 977 1/m at s = 198.86 m, was missed and
    # flown through at 10 cm/s); each is scanned at 1 mm, then 0.01 mm around its sharpest point
    # (a near-cusp of the spline is a spike far narrower than a cell)
    sub = 6
    if samples is None or not samples.matches(s, sub):
        samples = GridSamples.of(path, s, sub)
    k_node = np.linalg.norm(samples.node[1], axis=1)
    k_cell = np.linalg.norm(samples.cell[1], axis=1).reshape(samples.pts.shape)
    tight = np.flatnonzero(np.maximum(np.maximum(k_node[:-1], k_node[1:]),
                                      row_max(k_cell)) > 2.0)
    if len(tight):
        x = np.linspace(0.0, 1.0, max(2, int(np.ceil(grid_m / 1e-3))) + 1)
        fine = s[tight, None] + (s[tight + 1] - s[tight])[:, None] * x[None, :]
        kf = path.curvature(fine.ravel()).reshape(fine.shape)
        peak = fine[np.arange(len(tight)), np.argmax(kf, axis=1)]
        y = np.linspace(-1e-3, 1e-3, 201)
        finer = np.clip(peak[:, None] + y[None, :], 0.0, path.length_m)
        f2, f3 = path.derivatives(finer.ravel(), 3, min_order=2)
        kk = np.linalg.norm(f2, axis=1).reshape(finer.shape)
        c3 = np.linalg.norm(f3, axis=1).reshape(finer.shape)
        # too sharp to pass at stop_speed_m_s: the lateral acceleration, or the curvature's own
        # jerk |q'''| v^3 (random spline seed 200: kappa 558 1/m, |q'''| 4e5 1/m^2 at
        # s = 93.31 m, passed at 3 cm/s with 1.06 x the jerk limit)
        sharp = ((kk.max(axis=1) * stop_speed_m_s**2 > lim.a_max)
                 | (c3.max(axis=1) * stop_speed_m_s**3 > lim.j_max))
        for c in finer[np.arange(len(tight)), np.argmax(kk, axis=1)][sharp]:
            # a hairpin within a grid step of another stop is that stop (the spline's ends
            # are at rest, where the arc-length curvature is ill-conditioned)
            if min(abs(float(c) - o) for o in out) >= grid_m:
                out = sorted([*out, float(c)])
    return out


def reachable_b(cap2: NDArray[np.float64], ds: float, kappa: NDArray[np.float64],
                tilt_a: NDArray[np.float64], lim: ToppLimits) -> NDArray[np.float64]:
    """Greatest ``b = v^2`` (N,) under ``cap2`` (N,) with the tangential acceleration the
    friction circle and the tilt circle (budget ``tilt_a`` (N,) m/s^2) leave at each grid point
    (forward-backward pass; each a ``mission.timing.sweep.capped_sweep``, its loop only where
    ``b`` is below its cap)."""
    a2, k = (lim.accel_share * lim.a_max) ** 2, lim.drag
    t2 = (lim.accel_share * tilt_a) ** 2

    def rooms(b: NDArray[np.float64], kap: NDArray[np.float64], t2_: NDArray[np.float64],
              sign: float) -> NDArray[np.float64]:
        lat = kap * b
        return np.minimum(np.sqrt(np.maximum(a2 - lat * lat, 0.0)),
                          np.sqrt(np.maximum(t2_ - lat * lat, 0.0)) + sign * k * np.sqrt(b))

    # speeding up: the drag adds to the tilt (at the step's start)
    kap_l, t2_l = kappa.tolist(), t2.tolist()

    def up(i: int, b: float) -> float:
        lat = kap_l[i] * b
        room = min(math.sqrt(max(a2 - lat * lat, 0.0)),
                   math.sqrt(max(t2_l[i] - lat * lat, 0.0)) - k * math.sqrt(b))
        return b + 2.0 * ds * max(room, 0.0)

    b0 = cap2[:-1]
    fwd = capped_sweep(cap2, up, b0 + 2.0 * ds * np.maximum(
        rooms(b0, kappa[:-1], t2[:-1], -1.0), 0.0))
    # braking: the drag helps (at the step's lower speed, its end); on the reversed arrays
    kap_r, t2_r = kappa[::-1].copy(), t2[::-1].copy()
    kap_rl, t2_rl = kap_r.tolist(), t2_r.tolist()

    def down(j: int, b: float) -> float:
        lat = kap_rl[j] * b
        room = min(math.sqrt(max(a2 - lat * lat, 0.0)),
                   math.sqrt(max(t2_rl[j] - lat * lat, 0.0)) + k * math.sqrt(b))
        return b + 2.0 * ds * room

    rev = fwd[::-1].copy()
    b1 = rev[:-1]
    back = capped_sweep(rev, down, b1 + 2.0 * ds * rooms(b1, kap_r[:-1], t2_r[:-1], 1.0))
    return back[::-1].copy()


def _chord(limit: NDArray[np.float64], x_ref: NDArray[np.float64]
           ) -> tuple[NDArray[np.float64], ...]:
    """The chord of ``sqrt(limit^2 - x^2)`` on ``[0, x_ref]`` per node (N,): ``limit - slope x``
    (below the circle there, so conservative); returns ``(limit, slope)``."""
    x_ref = np.minimum(x_ref, limit)
    end = np.sqrt(np.maximum(limit**2 - x_ref**2, 0.0))
    slope = np.where(x_ref > 1e-12, (limit - end) / np.maximum(x_ref, 1e-12), 0.0)
    return limit, slope


def _implied(c1: NDArray[np.float64], h1: NDArray[np.float64], c2: NDArray[np.float64],
             h2: NDArray[np.float64], top: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Per row (N,): is ``y + c1 b <= h1`` implied by ``y + c2 b <= h2`` for every ``b`` in
    ``[0, top]``? (``h2 - c2 b <= h1 - c1 b`` at both ends, linear between.)"""
    return (h2 <= h1) & (h2 - c2 * top <= h1 - c1 * top)


LP_WHOLE_NODES = 50_000
"""Largest grid whose jerk LP is solved in one piece (2.5 km at 5 cm; every bundled scenario's
pieces are shorter); a longer one is solved in windows (``mission.timing.lpwindows``)."""
LP_WINDOW_NODES = 4_000
"""Nodes a window keeps (200 m at 5 cm). 1000 POIs (193 299 nodes), CPU and peak memory of the
LP: in one piece 32.7 s, 5.0 GB; windows of 20 000 + 4 000 19.6 s, 719 MiB; 8 000 + 2 000
15.7 s, 360 MiB; 4 000 + 1 000 13.9 s, 224 MiB (objective within 4e-8 of the one piece's,
speeds within 7 mm/s)."""
LP_OVERLAP_NODES = 1_000
"""Nodes a window solves past those it keeps (50 m at 5 cm: several braking distances)."""


def jerk_limited_b(b_ref: NDArray[np.float64], ds: float, geom: PathGeometry,
                   tilt_a: NDArray[np.float64], lim: ToppLimits, *,
                   whole_nodes: int | None = None, window_nodes: int | None = None,
                   overlap_nodes: int | None = None) -> NDArray[np.float64]:
    """The LP of step 2: ``b`` (N,) below ``b_ref`` within the linearised acceleration, tilt
    (``tilt_a`` (N,) m/s^2, the budget at each node) and jerk norms at every interior node,
    maximising the time-weighted sum of ``b``. Over more than ``whole_nodes`` nodes it is solved
    in windows of ``window_nodes`` + ``overlap_nodes`` (``mission.timing.lpwindows``: the memory
    of one window, a feasible point of the whole LP), in one piece should a window fail
    (defaults: ``LP_WHOLE_NODES``, ``LP_WINDOW_NODES``, ``LP_OVERLAP_NODES``)."""
    n = len(b_ref)
    if n > (LP_WHOLE_NODES if whole_nodes is None else whole_nodes):
        def window(lo: int, hi: int, fixed: NDArray[np.float64]) -> NDArray[np.float64] | None:
            try:
                return _jerk_lp(b_ref[lo:hi], ds, _geometry_window(geom, lo, hi),
                                tilt_a[lo:hi], lim, fixed)
            except PlanningError as e:
                log.debug("timing: LP window [%d, %d): %s", lo, hi, e)
                return None

        b = solve_windowed(
            n, window, window=LP_WINDOW_NODES if window_nodes is None else window_nodes,
            overlap=LP_OVERLAP_NODES if overlap_nodes is None else overlap_nodes)
        if b is not None:
            return b
        log.warning("timing: a window of the speed-profile LP had no solution; solving the "
                    "%d nodes in one piece", n)
    return _jerk_lp(b_ref, ds, geom, tilt_a, lim, np.zeros(0))


def _geometry_window(geom: PathGeometry, lo: int, hi: int) -> PathGeometry:
    """``geom`` on the nodes ``[lo, hi)``."""
    return PathGeometry(**{f.name: getattr(geom, f.name)[lo:hi] for f in fields(geom)})


def _jerk_lp(b_ref: NDArray[np.float64], ds: float, geom: PathGeometry,
             tilt_a: NDArray[np.float64], lim: ToppLimits, fixed: NDArray[np.float64]
             ) -> NDArray[np.float64]:
    """``jerk_limited_b``'s LP in one piece, its first ``len(fixed)`` values fixed to ``fixed``
    (a window's pinned start); PlanningError if HiGHS ends without an optimum."""
    n = len(b_ref)
    r = np.sqrt(b_ref)
    i = np.arange(1, n - 1)
    kappa = geom.kappa_hi
    a_lim, a_slope = _chord(np.full(n, lim.accel_share * lim.a_max), kappa * b_ref)
    t_lim, t_slope = _chord(lim.accel_share * tilt_a, kappa * b_ref)
    j_lim = lim.jerk_share * lim.j_max
    rows, cols, vals, rhs, keys = [], [], [], [], []
    nrow = 0

    def add(coef: list[tuple[NDArray[np.int64], NDArray[np.float64] | float]],
            bound: NDArray[np.float64], keep: NDArray[np.bool_] | None = None) -> None:
        """Rows ``sum_k v_k b[c_k] <= bound`` (one per node of ``coef[0][0]``, ascending)."""
        nonlocal nrow
        if keep is not None:   # only the rows ``keep`` (the others implied by the box)
            coef = [(c[keep], v[keep] if isinstance(v, np.ndarray) else v) for c, v in coef]
            bound = bound[keep]
        m = len(bound)
        ridx = nrow + np.arange(m)
        for c, v in coef:
            rows.append(ridx)
            cols.append(c)
            vals.append(np.broadcast_to(v, (m,)))
        rhs.append(bound)
        # the row generation's key: this kind of row (one call) at its node, the kinds apart
        keys.append(len(keys) * 2 * n + coef[0][0])
        nrow += m

    # the acceleration and tilt rows per cell c = (m, m + 1), with its forward difference
    # y = b'/2 = (b[m+1] - b[m]) / (2 ds) and x = kappa b at each end e of the cell: the time
    # law's b'/2 anywhere is a convex combination of the forward differences of three cells
    # (central differences at the nodes let the forward ones zigzag from cell to cell: the
    # spline's acceleration then broke the tilt budget between nodes)
    m = np.arange(n - 1)
    cy = 1.0 / (2.0 * ds)
    rs = np.maximum(r, 1e-6)
    for e in (m, m + 1):
        # per sign of y, the acceleration row |y| <= a_lim - a_slope kappa b and the tilt row:
        # speeding up, y + k sqrt(b) <= t_lim - t_slope x with sqrt(b) below its tangent at
        # b_ref, r/2 + b/(2r) (concave: exact at b_ref, tighter than r below it); braking,
        # -y - k sqrt(b) <= t_lim - t_slope x, the drag's help counted with sqrt(b) >= b / r
        # (b <= b_ref = r^2). Each is sign*y + c b_e <= h; of the two of a sign, one that the
        # other implies for every b_e in [0, b_ref] is left out (the same feasible set; the
        # substation: every acceleration row of speeding up, 40 % of braking's, 17 % of the
        # LP's rows)
        a_c = a_slope[e] * kappa[e]
        tilt = {1.0: (t_slope[e] * kappa[e] + lim.drag / (2.0 * rs[e]),
                      t_lim[e] - lim.drag * rs[e] / 2.0),
                -1.0: (t_slope[e] * kappa[e] - lim.drag / rs[e], t_lim[e])}
        for sign in (1.0, -1.0):
            t_c, t_h = tilt[sign]
            acc_implied = _implied(a_c, a_lim[e], t_c, t_h, b_ref[e])
            tilt_implied = _implied(t_c, t_h, a_c, a_lim[e], b_ref[e]) & ~acc_implied
            add([(m + 1, sign * cy), (m, -sign * cy), (e, a_c)], a_lim[e], ~acc_implied)
            add([(m + 1, sign * cy), (m, -sign * cy), (e, t_c)], t_h, ~tilt_implied)
    # jerk in the Frenet frame (t, n, w) of the path: with q''' = alpha t + beta n + gamma w
    # (alpha = -kappa^2 on an arc-length path),
    #   j = sqrt(b) [t (b''/2 + alpha b) + n (beta b + 3 kappa b'/2) + w gamma b]:
    # the t and n components with their signs (braking into a curve, 3 kappa b'/2 < 0, cancels
    # the curvature's own beta b > 0), the w component at its largest (gamma b_ref), sqrt(b) by
    # r, and |(j_t, j_n)| <= sqrt(j^2 - j_w^2) by the inscribed octagon (8 rows, exact on the
    # axes). Each coefficient is taken at the end of its range over the node's cells that
    # makes the row tightest (a row is linear in it); b' central, b'' the second difference.
    j_tn = np.sqrt(np.maximum(j_lim**2 - (geom.gamma_hi[i] * b_ref[i] * r[i]) ** 2, 0.0))
    rhs_j = j_tn * math.cos(math.pi / 8.0)   # (N - 2,): per interior node i
    cs = 1.0 / (2.0 * ds * ds)
    cp = 3.0 / (4.0 * ds)
    # Where the curvature's range over the cells is narrow, one row at its middle with the
    # rest, r 3/2 (dkappa/2) |b'| <= r 3/2 dkappa a, taken off the bound (|b'/2| <= a); two
    # rows (its ends) elsewhere: a third fewer rows at the same guarantee.
    k_mid = 0.5 * (geom.kappa_lo[i] + geom.kappa_hi[i])
    k_slack = 1.5 * (geom.kappa_hi[i] - geom.kappa_lo[i]) * lim.a_max * r[i]
    one = k_slack <= 0.02 * rhs_j
    ii, jj = i[one], i[~one]
    variants = [(ii, k_mid[one], k_slack[one]), (jj, geom.kappa_lo[jj], 0.0),
                (jj, geom.kappa_hi[jj], 0.0)]
    for phi in (math.pi / 8.0, 3.0 * math.pi / 8.0):
        ct, cn = math.cos(phi), math.sin(phi)
        for st in (1.0, -1.0):
            for sn in (1.0, -1.0):
                for idx, kap, slack in variants:
                    if len(idx) == 0:
                        continue
                    alpha = geom.alpha_hi[idx] if st > 0 else geom.alpha_lo[idx]
                    beta = geom.beta_hi[idx] if sn > 0 else geom.beta_lo[idx]
                    # r [st ct (b''/2 + alpha b) + sn cn (beta b + 3 kappa b'/2)] <= rhs_j
                    ri = r[idx]
                    add([(idx + 1, ri * (st * ct * cs + sn * cn * cp * kap)),
                         (idx - 1, ri * (st * ct * cs - sn * cn * cp * kap)),
                         (idx, ri * (st * ct * (alpha - 2.0 * cs) + sn * cn * beta))],
                        rhs_j[idx - 1] - cn * slack)
    a_ub = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(nrow, n))
    b_ub = np.concatenate(rhs)
    w = ds / np.maximum(b_ref, 1e-2) ** 1.5
    cost = -w / w.max()
    lower = np.zeros(n)
    upper = b_ref.copy()
    k = len(fixed)
    lower[:k] = upper[:k] = np.clip(fixed, 0.0, b_ref[:k])
    # HiGHS's dual simplex over the rows that bind, found by row generation
    # (mission.timing.lprows); over every row should that not end optimal
    res = solve_lp_rows(cost, a_ub, b_ub, lower, upper, np.concatenate(keys))
    if res.x is None:
        raise PlanningError(f"timing: the speed-profile LP failed ({res.message})")
    return np.clip(res.x, 0.0, b_ref)


def _tilt_lateral_b(kappa: NDArray[np.float64], tilt_a: NDArray[np.float64],
                    lim: ToppLimits) -> NDArray[np.float64]:
    """Greatest ``b`` (N,) at zero tangential acceleration within the tilt circle: the lateral
    ``kappa b`` and the drag ``k sqrt(b)`` are orthogonal, ``(kappa b)^2 + k^2 b <= A^2``."""
    a2 = (lim.accel_share * tilt_a) ** 2
    k2 = lim.drag**2
    k4 = k2 * k2
    # the root (sqrt(k^4 + 4 kappa^2 A^2) - k^2) / (2 kappa^2), rationalised (no cancellation
    # at small kappa); a straight path with no drag has no such cap
    with np.errstate(divide="ignore", invalid="ignore"):
        b = 2.0 * a2 / (k2 + np.sqrt(k4 + 4.0 * kappa**2 * a2))
    return np.where(np.isfinite(b), b, np.inf)


def _stops(cap2: NDArray[np.float64], low: float) -> NDArray[np.int64]:
    """Grid indices of the stops: where ``cap2`` is 0, and the lowest point of every dip of
    ``cap2`` below ``low`` (a hairpin where the spline is nearly a cusp)."""
    out = set(np.flatnonzero(cap2 <= 0.0).tolist())
    is_low = cap2 < low
    edges = np.flatnonzero(np.diff(np.concatenate([[0], is_low.astype(np.int8), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        out.add(a + int(np.argmin(cap2[a:b])))
    return np.array(sorted(out), dtype=np.int64)


def tilt_budget_along(geom: PathGeometry, b_cap: NDArray[np.float64], lim: ToppLimits
                      ) -> NDArray[np.float64]:
    """The tilt budget (N,) m/s^2 on the norm ``|a + k v|`` at each node. Level path: ``A``
    (the horizontal specific force is the whole of it). A path whose height changes: the thrust
    must also carry ``F_z = a_z + k v_z``, and ``tilt <= max_tilt`` is
    ``|F_h| <= tan(max_tilt) (g + F_z) - D``; with ``|F_h| <= |F|`` and
    ``F_z = z'' b + z' b'/2 + k v_z >= -(sag b + |z'| (|F| + k v))`` (``sag = max(-z'', 0)``:
    a path curving upwards adds to the thrust's vertical part, one curving downwards takes
    from it; until session 5 ``|z''|`` either way) that holds for
    ``|F| <= (A - tan(max_tilt) (sag b_cap + |z'| k v_cap)) / (1 + tan(max_tilt) |z'|)``
    (``b_cap = v_cap^2`` (N,) the node's speed cap squared)."""
    slope = np.maximum(geom.slope_up, geom.slope_down)
    tan = lim.tilt_tan
    # (the drag's vertical part, k v z', is counted against the budget too: simlink's drag is
    # horizontal, a vehicle's may not be)
    v_cap = np.sqrt(np.minimum(b_cap, lim.v_max**2))
    less = tan * (geom.sag * v_cap**2 + slope * lim.drag * v_cap)
    return np.maximum(lim.tilt_a - less, 0.0) / (1.0 + tan * slope)


def start_envelope_b(d_m: NDArray[np.float64], a_m_s2: float, j_m_s3: float,
                     near_m: float, share: float = 0.8) -> NDArray[np.float64]:
    """An upper bound on ``b = v^2`` (N,) at distances ``d_m`` (N,) from a stop: the start from
    rest with zero acceleration at jerk ``j_m_s3``, ``b = (j/2)^2 (6 d / j)^(4/3)``, while the
    acceleration builds up to ``a_m_s2`` (to ``d_1 = a^3 / (6 j^2)``), then at most
    ``a_m_s2``: ``b_1 + 2 a (d - d_1)``; ``share`` of it within ``near_m`` of the stop, where
    the time law's stop cell (a quintic in time) has to follow it: at 0.8 its jerk peaks at
    0.84 of the limit on small.json; 0.85 broke the limit by 2-4 % where the budget leaves
    ~3 m/s^2 (a 45 deg tilt), and 0.9 everywhere.
    (Without the acceleration limit, the reachability pass let the first cell average the full
    acceleration from ``a = 0``, and the cell broke the tilt budget.)"""
    d1 = a_m_s2**3 / (6.0 * j_m_s3**2)
    b1 = (a_m_s2**2 / (2.0 * j_m_s3)) ** 2
    rise = (j_m_s3 / 2.0) ** 2 * (6.0 * np.minimum(d_m, d1) / j_m_s3) ** (4.0 / 3.0)
    env = np.where(d_m <= d1, rise, b1 + 2.0 * a_m_s2 * (d_m - d1))
    return np.where(d_m <= near_m, share * env, env)


def topp_profile(path: ArcLengthPath, cap: NDArray[np.float64], s: NDArray[np.float64],
                 lim: ToppLimits, *, stop_speed_m_s: float = 0.05,
                 samples: GridSamples | None = None) -> SplineProfile:
    """The time law along ``path`` under the speed cap ``cap`` (N,) m/s on the uniform grid
    ``s`` (N,) m (0 at ends and corners: stops), within ``lim`` (``samples``: the path's
    derivatives there, if already evaluated)."""
    ds = float(s[1] - s[0])
    geom = path_geometry(path, s, samples=samples)
    kappa = geom.kappa_hi
    with np.errstate(divide="ignore", invalid="ignore"):
        cap2 = np.minimum.reduce([np.minimum(cap, lim.v_max) ** 2,
                                  lim.accel_share * lim.a_max / kappa,
                                  (lim.jerk_share * lim.j_max / geom.c3) ** (2.0 / 3.0),
                                  (lim.rate_share * lim.climb_m_s / geom.slope_up) ** 2,
                                  (lim.rate_share * lim.descent_m_s / geom.slope_down) ** 2])
    tilt_a = tilt_budget_along(geom, cap2, lim)
    cap2 = np.minimum(cap2, _tilt_lateral_b(kappa, tilt_a, lim))
    stops = _stops(cap2, stop_speed_m_s ** 2)
    cap2[stops] = 0.0
    # the jerk-limited start from rest (a = 0 at the stop) within the acceleration left there
    a_stop = lim.accel_share * np.minimum(lim.a_max, tilt_a[stops])
    for k, a_k in zip(stops, a_stop, strict=True):
        lo, hi = max(0, k - 8), min(len(s), k + 9)
        cap2[lo:hi] = np.minimum(cap2[lo:hi], start_envelope_b(
            np.abs(s[lo:hi] - s[k]), a_k, lim.jerk_share * lim.j_max, 1.5 * ds))
    b_ref = reachable_b(cap2, ds, kappa, tilt_a, lim)
    b = jerk_limited_b(b_ref, ds, geom, tilt_a, lim)
    for _ in range(lim.trust_rounds):
        # trust region: with b <= (1 + trust)^2 b_prev the bound sqrt(b) <= sqrt(b_ref) is
        # tighter where the jerk kept b below b_ref, so the next LP may go faster there
        b = jerk_limited_b(np.minimum(b_ref, (1.0 + lim.trust) ** 2 * np.maximum(b, 1e-6)),
                           ds, geom, tilt_a, lim)
    b[stops] = 0.0
    return time_law(s, b, stops)
