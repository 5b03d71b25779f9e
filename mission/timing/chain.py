"""The "chain" time parameterisation (``TimingConfig(method="chain")``, the default before
2026-12-20): ruckig segments between knots along the arc length, then the norm repair.

The 1-DoF profile is a chain of ruckig time-optimal segments between knots at rest (ends,
corners, hairpins whose cap is below ``stop_speed_m_s``) or at the local minima of the cap (zero
acceleration there), with knot speeds from a forward-backward look-ahead pass (the closed-form
jerk-limited distance to change speed). Every segment whose speed rises above the cap is split at
its worst point and the chain recomputed. The exact norms
(``mission.timing.limits.norm_violations``) are then evaluated along the profile and, wherever
one exceeds its limit, the cap is lowered below the speed flown there and the chain is planned
again ("norm repair"): the result is checked, not assumed.
"""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import NDArray

from mission.core.errors import PlanningError
from mission.scenario.model import VehicleLimits
from mission.smooth.path import ArcLengthPath
from mission.timing.config import TimingConfig
from mission.timing.limits import (
    G_M_S2,
    norm_violations,
    speed_cap,
    tilt_budget,
    tracking_allowance_m_s2,
)
from mission.timing.profile1d import Profile1D, max_reachable_m_s, ruckig_segment

log = logging.getLogger(__name__)


def chain_profile(path: ArcLengthPath, s: NDArray[np.float64], lim: VehicleLimits,
                  cfg: TimingConfig, *, yaw_capped: bool) -> tuple[Profile1D, int]:
    """The coverage path's 1-DoF profile on the arc-length grid ``s`` (N,) m, and its number of
    segments: knots, look-ahead speeds, ruckig segments, refinement, and repair.

    After each solve the exact acceleration and jerk norms are evaluated along the profile;
    where either exceeds its (margined) limit the speed cap is lowered below the speed flown
    there, and the chain is solved again.
    """
    v_max = cfg.margin * lim.max_speed_m_s
    cap = _stops(speed_cap(path, s, v_max, lim, cfg, yaw_capped=yaw_capped), cfg.stop_speed_m_s)
    a_max, j_max = cfg.margin * lim.max_accel_m_s2, cfg.margin * lim.max_jerk_m_s3
    tilt_a, drag = tilt_budget(lim, cfg)
    a_t = cfg.tangential_accel_share * min(a_max, tilt_a - drag * v_max)
    if a_t <= 0.0:
        raise PlanningError(f"timing: vehicle.max_tilt_deg = {lim.max_tilt_deg:g} leaves no "
                            f"acceleration at max_speed_m_s = {lim.max_speed_m_s:g} with "
                            f"drag_per_mass_1_s = {drag:g} (raise the tilt or lower the speed)")
    j_t = cfg.tangential_jerk_share * j_max
    for round_ in range(cfg.max_repairs + 1):
        chain = _KnotChain(s, cap, a_t, j_t, v_max, cfg.creep_m_s)
        prof, n_seg = chain.solve(_initial_knots(s, cap, path.corner_s_m), cfg.max_refinements)
        yaw_max = cfg.margin * lim.max_yaw_rate_rad_s if yaw_capped else np.inf
        bad_s, bad_v, _ = norm_violations(
            path, prof, a_max, j_max, yaw_max,
            (cfg.margin * lim.tilt_accel_m_s2() / G_M_S2, tracking_allowance_m_s2(lim, cfg), drag),
            (cfg.margin * lim.max_climb_rate_m_s, cfg.margin * lim.max_descent_rate_m_s))
        if len(bad_s) == 0:
            break
        log.debug("timing: repair round %d: %d samples over the a/j limits near s = %s", round_,
                  len(bad_s), np.unique(np.round(bad_s)))
        if round_ == cfg.max_repairs:
            raise PlanningError(f"timing: acceleration/jerk norms still over the limits after "
                                f"{cfg.max_repairs} repairs (worst near s = {bad_s[0]:.2f} m)")
        # Lower the cap below the speed flown, over a window that widens while a violation
        # persists (a wider slow stretch also removes the dv/dt coupling term of the jerk).
        half = cfg.repair_window_m * (1 + round_)
        for sb, vb in zip(bad_s, bad_v, strict=True):
            lo, hi = np.searchsorted(s, [sb - half, sb + half])
            cap[lo:hi] = np.minimum(cap[lo:hi], max(cfg.repair_factor * vb, 2 * cfg.creep_m_s))
    return prof, n_seg


def _stops(cap: NDArray[np.float64], stop_m_s: float) -> NDArray[np.float64]:
    """Where the cap dips below ``stop_m_s``: a stop (0) at the lowest point of each dip and
    ``stop_m_s`` around it (the norm repair lowers that further where needed)."""
    low = cap < stop_m_s
    if not np.any(low):
        return cap
    out = cap.copy()
    edges = np.flatnonzero(np.diff(np.concatenate([[0], low.astype(np.int8), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        out[a:b] = stop_m_s
        out[a + int(np.argmin(cap[a:b]))] = 0.0
    return out


def _initial_knots(s: NDArray[np.float64], cap: NDArray[np.float64],
                   corners: tuple[float, ...]) -> dict[int, float]:
    """Grid index -> knot speed cap: the ends and corners at rest, local cap minima at the cap."""
    knots = {0: 0.0, len(s) - 1: 0.0}
    for c in corners:
        knots[int(np.argmin(np.abs(s - c)))] = 0.0
    interior = cap[1:-1]
    is_min = (interior <= cap[:-2]) & (interior < cap[2:]) & (interior < 0.999 * cap.max())
    for i in np.flatnonzero(is_min) + 1:
        knots.setdefault(int(i), float(cap[i]))
    return knots


class _KnotChain:
    """Ruckig segments between knots on the arc-length grid, refined until under the cap."""

    def __init__(self, s: NDArray[np.float64], cap: NDArray[np.float64], a_t: float,
                 j_t: float, v_max: float, creep_m_s: float):
        self.s, self.cap, self.a_t, self.j_t, self.v_max = s, cap, a_t, j_t, v_max
        self.creep_m_s = creep_m_s  # speed always allowed (through stops of the cap)
        self._cache: dict[tuple[int, int, float, float, float],
                          tuple[Profile1D, tuple[int, float] | None]] = {}

    def solve(self, knots: dict[int, float], max_refinements: int) -> tuple[Profile1D, int]:
        """Solve, splitting every segment that rises above the cap, until none does."""
        seg_vmax: dict[int, float] = {}
        for _ in range(max_refinements + 1):
            idx, speeds = self._speeds(knots, seg_vmax)
            parts, bad_segments = [], []
            for k in range(len(idx) - 1):
                i0, i1 = idx[k], idx[k + 1]
                vm = seg_vmax.get(i0, self.v_max)
                prof, bad = self._segment(i0, i1, speeds[k], speeds[k + 1], vm)
                parts.append(prof)
                if bad is not None:
                    bad_segments.append((bad[0], i0, i1))
            if not bad_segments:
                return Profile1D.concatenate(parts), len(parts)
            for i_bad, i0, i1 in bad_segments:
                if i_bad in knots:  # split next to the knot instead
                    i_bad = i0 + 1 if i_bad == i0 else i1 - 1
                if i0 < i_bad < i1 and i_bad not in knots:
                    knots[i_bad] = float(self.cap[i_bad])
                else:
                    # One grid step: cap the segment's speed at the larger end cap.
                    seg_vmax[i0] = max(float(self.cap[[i0, i1]].max()), self.creep_m_s)
        raise PlanningError(f"timing: speed profile still above the curvature cap after "
                            f"{max_refinements} refinement rounds")

    def _speeds(self, knots: dict[int, float], seg_vmax: dict[int, float]
                ) -> tuple[list[int], list[float]]:
        """Knot indices and their speeds after the forward-backward look-ahead pass."""
        idx = sorted(knots)
        w = [min(knots[i], self.v_max) for i in idx]
        for k in range(len(idx) - 1):   # a segment's own speed cap bounds both its ends
            vm = seg_vmax.get(idx[k])
            if vm is not None:
                w[k], w[k + 1] = min(w[k], vm), min(w[k + 1], vm)
        dist = [(self.s[idx[k + 1]] - self.s[idx[k]]) * (1 - 1e-9) for k in range(len(idx) - 1)]
        for k in range(len(idx) - 1):
            w[k + 1] = min(w[k + 1], max_reachable_m_s(w[k], dist[k], self.a_t, self.j_t,
                                                       w[k + 1]))
        for k in range(len(idx) - 2, -1, -1):
            w[k] = min(w[k], max_reachable_m_s(w[k + 1], dist[k], self.a_t, self.j_t, w[k]))
        return idx, w

    def _segment(self, i0: int, i1: int, v0: float, v1: float, vm: float
                 ) -> tuple[Profile1D, tuple[int, float] | None]:
        """The ruckig segment between knots and its worst cap violation (cached)."""
        key = (i0, i1, round(v0, 12), round(v1, 12), vm)
        hit = self._cache.get(key)
        if hit is None:
            prof = ruckig_segment(float(self.s[i0]), v0, float(self.s[i1]), v1,
                                  max_velocity=max(vm, v0, v1), max_acceleration=self.a_t,
                                  max_jerk=self.j_t)
            hit = (prof, self._violation(prof, i0, i1))
            self._cache[key] = hit
        return hit

    def _violation(self, prof: Profile1D, i0: int, i1: int) -> tuple[int, float] | None:
        """(grid index, excess m/s) of the worst speed above the cap in a segment, or None."""
        n = max(8, 4 * (i1 - i0))
        t = np.linspace(0.0, prof.duration_s, n)
        sv, v, _, _ = prof.evaluate(t)
        # The cap on a grid interval is the larger of its ends (a stop knot has cap 0).
        seg_cap = self.cap[i0:i1 + 1]
        j = np.clip(np.searchsorted(self.s[i0:i1 + 1], sv, side="right") - 1, 0,
                    max(0, i1 - i0 - 1))
        cap = np.maximum(np.maximum(seg_cap[j], seg_cap[np.minimum(j + 1, i1 - i0)]),
                         self.creep_m_s)
        excess = v - cap
        k = int(np.argmax(excess))
        if excess[k] <= 1e-6 * max(1.0, cap[k]):
            return None
        i = int(np.clip(np.searchsorted(self.s, sv[k]), i0, i1))
        if i in (i0, i1):
            i = int(np.clip(i, i0 + 1, i1 - 1)) if i1 - i0 > 1 else i
        return i, float(excess[k])
