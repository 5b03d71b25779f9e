"""The limits along a path shared by both time parameterisations: the speed cap, the tilt
budget, the exact-norm check of a profile and the lower bound.

Along the arc-length path ``q`` (``mission.smooth.path``), with ``v = ds/dt``, the vector limits
(norms) are

- velocity ``|q' v| = v``;
- acceleration ``|q'' v^2 + q' dv/dt|^2 = (kappa v^2)^2 + (dv/dt)^2``;
- jerk ``|q''' v^3 + 3 q'' v dv/dt + q' d2v/dt2| <= |q'''| v^3 + 3 kappa v |dv/dt| + |d2v/dt2|``.

The speed cap ``v_cap(s)``: the speed limit, the lateral acceleration (``kappa v^2 <=
lateral_share a_max``) and the pure-curvature jerk term (``|q'''| v^3 <= jerk_share_curvature
j_max``). Ruckig plans along ``s`` with ``tangential_accel_share a_max`` and
``tangential_jerk_share j_max``. These shares do not guarantee the norms by themselves (the
coupling term ``3 kappa v dv/dt`` and the sum are not budgeted), so the exact norms are then
evaluated along the profile and, wherever one exceeds its limit, the cap is lowered below the
speed flown there and the profile is planned again ("norm repair"): the result is checked, not
assumed.

The lower bound is the forward-backward time-optimal traversal under every limit but jerk: the
speed, the acceleration norm (the friction circle ``(kappa v^2)^2 + (dv/dt)^2 <= a_max^2``), the
tilt (the level circle below, or on a path whose height changes the cone of
``_TiltGeometry``) and the climb and descent rates, each grid step taken optimistically so the
bound is valid.

The tilt budget (``VehicleLimits.max_tilt_deg``, with the drag allowance ``drag_per_mass_1_s =
k``): a multicopter tilts its thrust along the specific force ``a - g + k v``, so on the level
path the tilt is ``atan(|a_h + k v_h| / g)`` and the budget is ``|a_h + k v_h| <= A = g
tan(max_tilt)``. Along the path ``|a + k v|^2 = (kappa v^2)^2 + (dv/dt + k v)^2``; it is enforced
where the acceleration norm is: the curvature cap (``kappa v^2 <= lateral_share sqrt(A^2 -
(k v_max)^2)``), ruckig's tangential limit (``<= tangential_accel_share (A - k v_max)``) and the
norm repair (the exact ``|a_h + k v_h|`` along the profile).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mission.scenario.model import VehicleLimits
from mission.smooth.path import ArcLengthPath
from mission.timing.config import TimingConfig
from mission.timing.profile1d import Profile1D
from mission.timing.sweep import capped_sweep
from mission.timing.tilt_allowance import tilt_overshoot_m_s2

G_M_S2 = 9.80665                # standard gravity (the tilt budget's)


def speed_cap(path: ArcLengthPath, s_m: NDArray[np.float64], v_max: float,
              lim: VehicleLimits, cfg: TimingConfig, *, yaw_capped: bool
              ) -> NDArray[np.float64]:
    """The speed cap (N,) m/s at arc lengths ``s_m`` (N,): speed limit, lateral acceleration,
    the curvature jerk terms, (travel yaw) the yaw rate ``kappa_xy v`` and the climb and
    descent rates ``v dz/ds``."""
    d1, d2, d3 = path.derivatives(s_m, 3, min_order=1)
    kappa = np.linalg.norm(d2, axis=1)
    c3 = np.linalg.norm(d3, axis=1)
    a_max, j_max = cfg.margin * lim.max_accel_m_s2, cfg.margin * lim.max_jerk_m_s3
    tilt_a, drag = tilt_budget(lim, cfg)
    a_lat = min(a_max, math.sqrt(max(tilt_a**2 - (drag * v_max) ** 2, 1e-12)))
    with np.errstate(divide="ignore"):
        caps = [np.full(len(s_m), v_max),
                np.sqrt(cfg.lateral_share * a_lat / kappa),
                np.cbrt(cfg.jerk_share_curvature * j_max / c3)]
        if yaw_capped:
            kxy = np.abs(heading_curvature(d1, d2))
            caps.append(cfg.margin * lim.max_yaw_rate_rad_s / kxy)
        caps.append(cfg.margin * lim.max_climb_rate_m_s / np.maximum(d1[:, 2], 0.0))
        caps.append(cfg.margin * lim.max_descent_rate_m_s / np.maximum(-d1[:, 2], 0.0))
    return np.min(caps, axis=0)


def tilt_budget(lim: VehicleLimits, cfg: TimingConfig, *, margined: bool = True
                ) -> tuple[float, float]:
    """The planned tilt budget: the horizontal specific force ``A = margin g tan(max_tilt) - D``
    (m/s^2), ``D`` the tracking allowance (``mission.timing.tilt_allowance``: the flown overshoot at
    the jerk limit), and the drag allowance ``k`` (1/s); the path keeps ``|a_h + k v_h| <= A``.
    ``margined=False``: without ``cfg.margin`` (the lower bound's limit)."""
    f = cfg.margin if margined else 1.0
    return f * lim.tilt_accel_m_s2() - tracking_allowance_m_s2(lim, cfg), lim.drag_per_mass_1_s


def tracking_allowance_m_s2(lim: VehicleLimits, cfg: TimingConfig) -> float:
    """``D`` (m/s^2): the flown tilt's overshoot of the plan at the vehicle's jerk limit, for
    an acceleration ramp to ``min(a_max, g tan(max_tilt))`` (0 without ``cfg.tracking``)."""
    if cfg.tracking is None:
        return 0.0
    return tilt_overshoot_m_s2(cfg.tracking, cfg.margin * lim.max_jerk_m_s3,
                               min(lim.max_accel_m_s2, lim.tilt_accel_m_s2()))


def lower_bound_s(path: ArcLengthPath, v_max: float, a_max: float, *, grid_m: float = 0.05,
                  norm: bool = True, tilt: tuple[float, float] = (math.inf, 0.0),
                  vz: tuple[float, float] = (math.inf, math.inf),
                  tilt_3d: tuple[float, float, float] | None = None,
                  grid_derivatives: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
                  ) -> float:
    """Time-optimal traversal (s) from rest to rest with ``|v| <= v_max`` and ``|a| <= a_max``
    (jerk ignored), stopping at corners: a forward-backward pass over ``b = v^2``.

    ``norm=True`` (default): the acceleration *norm* is limited, ``(kappa v^2)^2 + (dv/dt)^2 <=
    a_max^2`` (the friction circle: in a curve less is left for speeding up or braking).
    ``norm=False``: the tangential and the lateral part each ``<= a_max`` (a relaxation, up to
    ``sqrt(2) a_max``; the bound before 2026-12). Every step is taken optimistically (the
    smaller curvature of its two grid points, the tangential acceleration available at the
    step's lower speed, the cap at the grid points only), so the result stays a lower bound.
    ``tilt = (A m/s^2, k 1/s)``: also the tilt circle of a level path, ``(kappa v^2)^2 + (dv/dt
    + k v)^2 <= A^2`` (speeding up at the step's lower speed; braking with the drag's help at
    ``v_max``, both optimistic). ``vz = (climb, descent)`` m/s: the vertical speed of a path
    whose height changes, ``v dz/ds``, within them (at the grid points).
    ``tilt_3d = (tan(max_tilt), D m/s^2, k 1/s)``: the tilt budget of a path whose height
    changes (``tilt`` is then not used; a level path keeps the level circle ``tilt``):
    ``|a_h + k v_h| <= tan(max_tilt) (g + a_z + k max(v_z, 0)) - D`` at every grid point, the
    thrust tilted from the vertical by at most ``max_tilt`` with the drag's vertical part taken
    in the thrust's favour (``_TiltGeometry``), each step again optimistically (at its end
    of known, lower speed; braking with the drag at ``v_max`` as well).
    ``grid_derivatives``: ``(q', q'')``
    (each (N, 3)) on the bound's grid, if the caller has them.
    """
    n = max(3, int(np.ceil(path.length_m / grid_m)) + 1)
    s = np.linspace(0.0, path.length_m, n)
    if grid_derivatives is not None and len(grid_derivatives[0]) == n:
        d1, d2 = grid_derivatives
    else:
        d1, d2 = path.derivatives(s, 2, min_order=1)
    kappa = np.linalg.norm(d2, axis=1)
    # (a level path: the slope and the vertical curvature vanish everywhere)
    climbs = tilt_3d is not None and bool(np.any(np.abs(d1[:, 2]) > 1e-9)
                                          or np.any(np.abs(d2[:, 2]) > 1e-9))
    if climbs:
        tilt = (math.inf, 0.0)
    with np.errstate(divide="ignore"):
        cap2 = np.minimum.reduce([np.full(n, v_max**2), min(a_max, tilt[0]) / kappa,
                                  (vz[0] / np.maximum(d1[:, 2], 0.0)) ** 2,
                                  (vz[1] / np.maximum(-d1[:, 2], 0.0)) ** 2])
    cap2[[0, -1]] = 0.0
    for c in path.corner_s_m:
        cap2[int(np.argmin(np.abs(s - c)))] = 0.0
    ds = np.diff(s)
    k_step = np.minimum(kappa[:-1], kappa[1:]) if norm else np.zeros(len(ds))
    if climbs:
        assert tilt_3d is not None
        geo = _TiltGeometry.of(d1, d2, *tilt_3d)
        cap2 = np.minimum(cap2, geo.lateral_cap_b(cap2))
        v2 = _forward_backward(cap2, ds, a_max, k_step, tilt, v_max, geo)
    else:
        v2 = _forward_backward(cap2, ds, a_max, k_step, tilt, v_max)
    v = np.sqrt(v2)
    return float(np.sum(2.0 * ds / np.maximum(v[:-1] + v[1:], 1e-12)))


def _forward_backward(cap2: NDArray[np.float64], ds: NDArray[np.float64], a: float,
                      kappa_step: NDArray[np.float64] | None = None,
                      tilt: tuple[float, float] = (math.inf, 0.0), v_max: float = 0.0,
                      geo: _TiltGeometry | None = None) -> NDArray[np.float64]:
    """Greatest ``v^2`` (N,) under ``cap2`` (N,) with the tangential acceleration
    ``sqrt(a^2 - (kappa v^2)^2)`` per step (``kappa_step`` (N - 1,) 1/m; None: ``a``), and
    within the tilt circle ``tilt`` or (a path whose height changes) the tilt cone ``geo``
    (see ``lower_bound_s``). Speeding up forwards, then braking backwards (a forward sweep of
    the reversed arrays), each by ``mission.timing.sweep.capped_sweep``."""
    steps = _Steps(ds, a, np.zeros(len(ds)) if kappa_step is None else kappa_step, tilt,
                   v_max, geo)
    fwd = capped_sweep(cap2, steps.speeding_up, steps.speeding_up_all(cap2[:-1]))
    rev = fwd[::-1].copy()
    back = capped_sweep(rev, steps.braking_reversed, steps.braking_all(fwd[1:])[::-1].copy())
    return back[::-1].copy()


class _Steps:
    """The steps of ``_forward_backward``: the speed a step reaches from ``b = v^2`` at its
    start, one step at a time (for the sequential sweep; floats) or for every step at once
    (arrays; the same operations in the same order, so the same numbers)."""

    def __init__(self, ds: NDArray[np.float64], a: float, kappa: NDArray[np.float64],
                 tilt: tuple[float, float], v_max: float, geo: _TiltGeometry | None) -> None:
        """``ds`` (N - 1,) m the steps, ``kappa`` (N - 1,) 1/m each step's (optimistic)
        curvature; ``a``, ``tilt``, ``v_max``, ``geo`` as ``_forward_backward``'s."""
        self.ds, self.a, self.kappa, self.tilt, self.v_max, self.geo = (ds, a, kappa, tilt,
                                                                        v_max, geo)
        self._dsl: list[float] = ds.tolist()
        self._kl: list[float] = kappa.tolist()
        self._nodes = None if geo is None else geo.as_lists()

    def speeding_up(self, i: int, b: float) -> float:
        """``b`` after step ``i`` (from node ``i`` to ``i + 1``) speeding up from ``b``."""
        lat = self._kl[i] * b
        room = math.sqrt(max(self.a * self.a - lat * lat, 0.0))
        t_a, drag = self.tilt
        if math.isfinite(t_a):
            room = min(room, math.sqrt(max(t_a * t_a - lat * lat, 0.0)) - drag * math.sqrt(b))
        if self.geo is not None:   # the cone at the step's start (its lower speed)
            room = min(room, _cone(self._nodes, self.geo, i, b, math.sqrt(b))[1])
        return b + 2.0 * self._dsl[i] * max(room, 0.0)

    def speeding_up_all(self, b: NDArray[np.float64]) -> NDArray[np.float64]:
        """``speeding_up(i, b[i])`` for every step (``b`` (N - 1,))."""
        room = self._planar_room_all(b, -np.sqrt(b))
        if self.geo is not None:
            room = np.minimum(room, self.geo.intervals(b, np.sqrt(b), at=slice(0, -1))[1])
        return b + 2.0 * self.ds * np.maximum(room, 0.0)

    def _planar_room_all(self, b: NDArray[np.float64], drag_speed: float | NDArray[np.float64]
                         ) -> NDArray[np.float64]:
        """The tangential acceleration left at every step (``b`` (N - 1,)) by the friction
        circle and the tilt budget, the drag allowance taken at ``drag_speed`` (signed: minus
        the step's speed when speeding up, ``v_max`` when braking)."""
        lat = self.kappa * b
        room = np.sqrt(np.maximum(self.a * self.a - lat * lat, 0.0))
        t_a, drag = self.tilt
        if math.isfinite(t_a):
            room = np.minimum(room, np.sqrt(np.maximum(t_a * t_a - lat * lat, 0.0))
                              + drag * drag_speed)
        return room

    def braking(self, i: int, b: float) -> float:
        """``b`` before step ``i`` (node ``i + 1`` back to ``i``) braking to ``b`` at its end."""
        lat = self._kl[i] * b
        room = math.sqrt(max(self.a * self.a - lat * lat, 0.0))
        t_a, drag = self.tilt
        if math.isfinite(t_a):
            room = min(room, math.sqrt(max(t_a * t_a - lat * lat, 0.0)) + drag * self.v_max)
        if self.geo is not None:   # braking: at the step's end (its lower speed), the drag also
            #                        at v_max (the higher speed is not known yet)
            nodes = self._nodes
            room = min(room, -min(_cone(nodes, self.geo, i + 1, b, math.sqrt(b))[0],
                                  _cone(nodes, self.geo, i + 1, b, self.v_max)[0]))
        return b + 2.0 * self._dsl[i] * max(room, 0.0)

    def braking_reversed(self, j: int, b: float) -> float:
        """``braking`` numbered from the end (step ``N - 2 - j``)."""
        return self.braking(len(self.ds) - 1 - j, b)

    def braking_all(self, b: NDArray[np.float64]) -> NDArray[np.float64]:
        """``braking(i, b[i])`` for every step (``b`` (N - 1,): the speeds at the steps' ends)."""
        room = self._planar_room_all(b, self.v_max)
        if self.geo is not None:
            at = slice(1, None)
            low = np.minimum(self.geo.intervals(b, np.sqrt(b), at=at)[0],
                             self.geo.intervals(b, np.full(len(b), self.v_max), at=at)[0])
            room = np.minimum(room, -low)
        return b + 2.0 * self.ds * np.maximum(room, 0.0)


def _cone(nodes: tuple[list[float], ...], geo: _TiltGeometry, i: int, b: float, v: float
          ) -> tuple[float, float]:
    """``geo.interval(i, b, v)`` on ``geo.as_lists()`` (the sweep's inner loop)."""
    hh, ht, tt, zpp, zp = nodes
    k, tan, z1 = geo.drag, geo.tan, zp[i]
    c = tan * (G_M_S2 + zpp[i] * b + k * max(z1, 0.0) * v) - geo.allowance
    d = tan * z1
    pp = hh[i] * b * b + 2.0 * k * v * b * ht[i] + k * k * v * v * tt[i]
    pw = ht[i] * b + k * v * tt[i]
    qa, qb, qc = tt[i] - d * d, pw - c * d, pp - c * c
    if qa <= 1e-9:
        return -math.inf, math.inf
    disc = qb * qb - qa * qc
    if disc < 0.0:
        return math.inf, -math.inf
    r = math.sqrt(disc)
    lo, hi = (-qb - r) / qa, (-qb + r) / qa
    if c + d * 0.5 * (lo + hi) < 0.0:   # the mirrored cone (thrust pointing down)
        return math.inf, -math.inf
    return lo, hi


@dataclass(frozen=True)
class _TiltGeometry:
    """The tilt cone along a path whose height changes, per grid point (N,): with
    ``a = q'' b + q' u`` (``u = dv/dt``) and ``v = q' v``, the tilt
    ``|F_h| <= tan(theta) (g + F_z) - D``, ``F_h = a_h + k v_h``, ``F_z = a_z + k max(v_z, 0)``
    (the drag's vertical part only where it helps: a relaxation for the bound), is
    ``|p + u w| <= c + d u`` with ``p = q''_h b + k v t_h``, ``w = t_h``,
    ``c = tan (g + z'' b + k max(z', 0) v) - D``, ``d = tan z'``."""

    hh: NDArray[np.float64]     # |q''_h|^2
    ht: NDArray[np.float64]     # q''_h . t_h
    tt: NDArray[np.float64]     # |t_h|^2
    zpp: NDArray[np.float64]    # z''
    zp: NDArray[np.float64]     # z'
    tan: float
    allowance: float
    drag: float

    @classmethod
    def of(cls, d1: NDArray[np.float64], d2: NDArray[np.float64], tan: float, allowance: float,
           drag: float) -> _TiltGeometry:
        """From the arc-length derivatives ``d1``, ``d2`` (N, 3) at the grid points."""
        return cls(hh=np.einsum("ij,ij->i", d2[:, :2], d2[:, :2]),
                   ht=np.einsum("ij,ij->i", d2[:, :2], d1[:, :2]),
                   tt=np.einsum("ij,ij->i", d1[:, :2], d1[:, :2]),
                   zpp=d2[:, 2].copy(), zp=d1[:, 2].copy(), tan=tan,
                   allowance=allowance, drag=drag)

    def as_lists(self) -> tuple[list[float], ...]:
        """``(hh, ht, tt, zpp, zp)`` as lists of floats (the sequential sweep's)."""
        return (self.hh.tolist(), self.ht.tolist(), self.tt.tolist(), self.zpp.tolist(),
                self.zp.tolist())

    def interval(self, i: int, b: float, v: float) -> tuple[float, float]:
        """The tangential accelerations ``(u_lo, u_hi)`` m/s^2 within the cone at grid point
        ``i`` at ``b = v^2`` (lateral) and drag speed ``v``; ``(inf, -inf)`` if none; the
        whole line where the cone is too steep to bound ``u`` (``|z'| >= cos(theta)``)."""
        nodes = tuple([float(x[i])] for x in (self.hh, self.ht, self.tt, self.zpp, self.zp))
        return _cone(nodes, self, 0, float(b), float(v))

    def intervals(self, b: NDArray[np.float64], v: NDArray[np.float64],
                  at: slice | NDArray[np.int64] | None = None
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``interval`` at the grid points ``at`` (default: all) at once: ``(u_lo, u_hi)`` for
        ``b``, ``v`` (one value a point)."""
        sel = slice(None) if at is None else at
        hh, ht, tt, zpp, zp = self.hh[sel], self.ht[sel], self.tt[sel], self.zpp[sel], self.zp[sel]
        k, tan = self.drag, self.tan
        c = tan * (G_M_S2 + zpp * b + k * np.maximum(zp, 0.0) * v) - self.allowance
        d = tan * zp
        qa = tt - d * d
        qb = ht * b + k * v * tt - c * d
        qc = hh * b * b + 2.0 * k * v * b * ht + k * k * v * v * tt - c * c
        disc = qb * qb - qa * qc
        steep = qa <= 1e-9
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.sqrt(np.maximum(disc, 0.0))
            lo, hi = (-qb - r) / qa, (-qb + r) / qa
        none = (disc < 0.0) | (c + d * 0.5 * (lo + hi) < 0.0)
        lo = np.where(steep, -np.inf, np.where(none, np.inf, lo))
        hi = np.where(steep, np.inf, np.where(none, -np.inf, hi))
        return lo, hi

    def lateral_cap_b(self, cap2: NDArray[np.float64]) -> NDArray[np.float64]:
        """Greatest ``b <= cap2`` (N,) at which some ``u`` is within the cone (drag at ``b``'s
        speed; bisection on ``b``, 40 halvings, at the points where ``cap2`` is outside)."""
        top = np.where(np.isfinite(cap2), np.maximum(cap2, 0.0), 1e6)
        u0, u1 = self.intervals(top, np.sqrt(top))
        bad = np.flatnonzero(u0 > u1)
        out = cap2.copy()
        if not len(bad):
            return out
        lo, hi = np.zeros(len(bad)), top[bad]
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            m0, m1 = self.intervals(mid, np.sqrt(mid), at=bad)
            ok = m0 <= m1
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        out[bad] = lo
        return out


def level_tilt(path: ArcLengthPath, lim: VehicleLimits, cfg: TimingConfig
                ) -> tuple[float, float]:
    """The lower bound's tilt circle (unmargined budget less the tracking allowance) for a
    level path; a path that climbs gets none (the circle there is not the level one)."""
    z = path(np.linspace(0.0, path.length_m, 16))[:, 2]
    if float(np.ptp(z)) > 1e-6:
        return math.inf, 0.0
    return tilt_budget(lim, cfg, margined=False)


def cone_tilt(lim: VehicleLimits, cfg: TimingConfig) -> tuple[float, float, float]:
    """The lower bound's tilt cone for a path whose height changes (``lower_bound_s``'s
    ``tilt_3d``): ``(tan(max_tilt), D m/s^2, k 1/s)``, unmargined, ``D`` the tracking
    allowance."""
    return (lim.tilt_accel_m_s2() / G_M_S2, tracking_allowance_m_s2(lim, cfg),
            lim.drag_per_mass_1_s)


def norm_violations(path: ArcLengthPath, prof: Profile1D, a_max: float, j_max: float,
                     yaw_rate_max: float, tilt: tuple[float, float, float] = (np.inf, 0.0, 0.0),
                     vz: tuple[float, float] = (np.inf, np.inf), *, dt_s: float = 0.005
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64], str]:
    """Arc lengths (K,) m where |a|, |j|, the travel yaw rate, the tilt or the climb / descent
    rate (``vz`` m/s) exceeds its limit, speeds (K,) m/s that would bring each back within it
    (the speed flown there, scaled down), and the worst excess in words. The tilt, ``tilt =
    (tan(max_tilt), D m/s^2, k 1/s)``: the horizontal specific force ``F_h = a_h + k v_h``
    within ``tan(max_tilt) (g + a_z) - D`` (level: ``|F_h| <= g tan(max_tilt) - D``; the budget
    is positive, ``tilt_budget`` refuses one that is not)."""
    # every dt_s exactly, and the end (a smoothed profile evaluates a uniform run at one part
    # evaluation a sample)
    t = np.append(np.arange(0.0, prof.duration_s, dt_s), prof.duration_s)
    sv, sd, sdd, sddd = prof.evaluate(t)
    q1, q2, q3 = path.derivatives(sv, 3, min_order=1)
    acc = q2 * (sd**2)[:, None] + q1 * sdd[:, None]
    jerk = q3 * (sd**3)[:, None] + q2 * (3 * sd * sdd)[:, None] + q1 * sddd[:, None]
    ratios = {"|a|": np.linalg.norm(acc, axis=1) / a_max,
              "|j|": np.linalg.norm(jerk, axis=1) / j_max,
              "yaw rate": np.abs(heading_curvature(q1, q2) * sd) / yaw_rate_max}
    tan, allowance, drag = tilt
    f_h = np.linalg.norm(acc[:, :2] + drag * q1[:, :2] * sd[:, None], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        f_z = np.minimum(acc[:, 2], acc[:, 2] + drag * q1[:, 2] * sd)
        room = tan * (G_M_S2 + f_z) - allowance
        ratios["tilt"] = np.where(room > 0.0, f_h / np.maximum(room, 1e-12), np.inf)
        ratios["climb rate"] = q1[:, 2] * sd / vz[0]
        ratios["descent rate"] = -q1[:, 2] * sd / vz[1]
    peak = {k: float(np.max(r)) for k, r in ratios.items()}
    worst = max(ratios, key=lambda k: peak[k])
    what = f"{worst} {peak[worst]:.3f} x its limit"
    bad = np.zeros(len(sv), dtype=bool)
    for r in ratios.values():
        bad |= r > 1 + 1e-6
    if not bad.any():   # (the usual case: nothing to fix)
        return sv[bad], sd[bad], what
    # Speed factor that would fix each: a ~ v^2, j ~ v^3, yaw rate ~ v (at fixed dv/dt), at
    # the samples over a limit only
    pw = {"|a|": 0.5, "|j|": 1.0 / 3.0, "yaw rate": 1.0, "tilt": 0.5, "climb rate": 1.0,
          "descent rate": 1.0}
    n_bad = int(np.count_nonzero(bad))
    fix = np.minimum.reduce([np.ones(n_bad)] + [np.maximum(r[bad], 1e-12) ** -pw[k]
                                                for k, r in ratios.items()])
    return sv[bad], sd[bad] * fix, what


def heading_curvature(d1: NDArray[np.float64], d2: NDArray[np.float64]) -> NDArray[np.float64]:
    """d(heading)/ds (N,) rad/m of the horizontal projection (0 where the tangent is vertical)."""
    h2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    return np.where(h2 > 1e-12, cross / np.maximum(h2, 1e-12), 0.0)
