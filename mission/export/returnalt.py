"""The height PX4's Return mode must fly at over a site, and what no height can clear.

PX4's Return (multicopter, RTL_TYPE 0 to home) climbs to ``RTL_RETURN_ALT`` above home unless it
is already higher, flies a **straight line** home at that height and descends (PX4
``navigator/rtl_direct.cpp``; docs/px4.md). From a point of the path, what it can hit is
whatever stands under the segment from that point to home. The union of those segments (the
*return fan*) is checked exactly against each obstacle's footprint (a segment crossing a polygon
edge, a vertex or a circle within the distance): an obstacle the fan passes within the safety
distance of is *overflown by Return*. ``RTL_RETURN_ALT`` must clear the tallest of those by the
safety distance and ``RETURN_MARGIN_M``; it must also stay ``CEILING_MARGIN_M`` below the fence
ceiling (GF_MAX_VER_DIST, the band's top: a Return above it breaches the fence and PX4's
GF_ACTION stops it). An overflown obstacle without a height (a wall to the sky), or one whose
clearing height is above that, cannot be cleared: Return from the part of the path whose line
home crosses it is not safe, and :class:`ReturnAltitude` names it.

The fan is sampled at the path's points ``FAN_SPACING_M`` apart: a point between two sampled
segments is within half that spacing of one of them, which the threshold adds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mission.core.geometry import Circle, Obstacle
from mission.scenario.model import Scenario

RETURN_MARGIN_M = 1.0
"""Added above the tallest overflown top plus the safety distance (PX4's height tracking)."""

CEILING_MARGIN_M = 1.0
"""RTL_RETURN_ALT stays this far below the fence ceiling (PX4 overshoots a climb a little, and a
height at or above GF_MAX_VER_DIST breaches the fence)."""

FAN_SPACING_M = 1.0
"""Spacing of the path points whose straight lines home are checked [m]."""


@dataclass(frozen=True)
class Blocked:
    """An obstacle under Return's line that no allowed height clears: ``id``, its ``top_m``
    (inf: no ``height_m``), the ``fraction`` of the path from which Return crosses it and the
    arc-length range ``s_m`` (first, last) of that part."""

    id: str
    top_m: float
    fraction: float
    s_m: tuple[float, float]

    def to_dict(self) -> dict[str, object]:
        return {"id": self.id, "top_m": self.top_m if math.isfinite(self.top_m) else None,
                "path_fraction": round(self.fraction, 4),
                "s_m": [round(self.s_m[0], 2), round(self.s_m[1], 2)]}


@dataclass(frozen=True)
class ReturnAltitude:
    """``rtl_return_alt_m``: the RTL_RETURN_ALT to set, m above home (clears every overflown
    obstacle that can be cleared, at least ``altitude_m``, at most the ceiling less
    ``CEILING_MARGIN_M``); ``overflown``: ids of the obstacles under Return's lines;
    ``blocked``: those no allowed height clears; ``safe``: none is blocked."""

    rtl_return_alt_m: float
    ceiling_m: float
    overflown: tuple[str, ...]
    blocked: tuple[Blocked, ...]

    @property
    def safe(self) -> bool:
        return not self.blocked

    @property
    def walls(self) -> tuple[str, ...]:
        """The blocked obstacles without a height."""
        return tuple(b.id for b in self.blocked if not math.isfinite(b.top_m))

    def problem(self) -> str:
        """One sentence saying why Return is not safe from everywhere ("" when it is)."""
        if self.safe:
            return ""
        parts = []
        for b in self.blocked[:5]:
            what = ("has no height_m" if not math.isfinite(b.top_m) else
                    f"top {b.top_m:g} m needs more than the {self.ceiling_m:g} m ceiling allows")
            parts.append(f"{b.id} ({what}; from {100 * b.fraction:.0f} % of the path, "
                         f"s = {b.s_m[0]:.0f}-{b.s_m[1]:.0f} m)")
        more = f" and {len(self.blocked) - 5} more" if len(self.blocked) > 5 else ""
        return ("no RTL_RETURN_ALT below the ceiling clears every obstacle under Return's "
                "straight line home: " + "; ".join(parts) + more)

    def to_dict(self) -> dict[str, object]:
        return {"rtl_return_alt_m": self.rtl_return_alt_m, "ceiling_m": self.ceiling_m,
                "safe": self.safe, "overflown": list(self.overflown),
                "blocked": [b.to_dict() for b in self.blocked], "walls": list(self.walls)}


def return_altitude(scenario: Scenario, path_enu_m: ArrayLike, *, ceiling_m: float,
                    home_xy_m: ArrayLike | None = None) -> ReturnAltitude:
    """The RTL_RETURN_ALT for a flight along ``path_enu_m`` ((N, 2) or (N, 3) ENU m, the
    verified path) returning to ``home_xy_m`` (default the scenario's start) under a fence
    ceiling of ``ceiling_m`` above home (see the module docstring)."""
    pts = np.atleast_2d(np.asarray(path_enu_m, dtype=float))[:, :2]
    home = np.asarray(scenario.start_m if home_xy_m is None else home_xy_m, dtype=float)[:2]
    s_m = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    keep = _thin(s_m, FAN_SPACING_M)
    pts, s_m = pts[keep], s_m[keep]
    reach = scenario.vehicle.safety_distance_m + 0.5 * FAN_SPACING_M
    top_allowed = ceiling_m - CEILING_MARGIN_M
    clear_need = scenario.vehicle.safety_distance_m + RETURN_MARGIN_M
    need = float(scenario.altitude_m)
    overflown: list[str] = []
    blocked: list[Blocked] = []
    candidates = _candidates(scenario.obstacles, pts, home, reach)
    for obs, rows in zip(scenario.obstacles, candidates, strict=True):
        if not len(rows):
            continue
        hit = np.zeros(len(pts), dtype=bool)
        hit[rows] = fan_distance(obs, pts[rows], home, within_m=reach) < reach
        if not hit.any():
            continue
        overflown.append(obs.id)
        top = obs.top_m if scenario.is_3d else math.inf
        if top + clear_need <= top_allowed:
            need = max(need, top + clear_need)
        else:
            blocked.append(Blocked(obs.id, top, float(hit.mean()),
                                   (float(s_m[hit][0]), float(s_m[hit][-1]))))
    alt = min(math.ceil(need * 10.0) / 10.0, math.floor(top_allowed * 10.0) / 10.0)
    return ReturnAltitude(max(alt, 0.0), float(ceiling_m), tuple(overflown), tuple(blocked))


def fan_distance(obstacle: Obstacle, pts_m: NDArray[np.float64], home_m: NDArray[np.float64],
                 within_m: float = math.inf) -> NDArray[np.float64]:
    """Distance (N,) from each segment ``pts_m[i]`` -> ``home_m`` (2-D, m) to the obstacle's
    footprint (0 where the segment enters it); exact below ``within_m``, elsewhere a lower bound
    >= ``within_m`` (a polygon's segments farther than that from its bounding circle are not
    looked at closely)."""
    a = np.atleast_2d(pts_m)[:, :2]
    if isinstance(obstacle, Circle):
        c = np.asarray(obstacle.center_m, dtype=float)
        return np.maximum(_point_segment(c[None, :], a, home_m)[:, 0] - obstacle.radius_m, 0.0)
    v = np.asarray(obstacle.vertices_m, dtype=float)
    centre = v.mean(axis=0)
    bound = np.maximum(_point_segment(centre[None, :], a, home_m)[:, 0]
                       - float(np.max(np.linalg.norm(v - centre, axis=1))), 0.0)
    near = bound < within_m
    out = bound.copy()
    if not near.any():
        return out
    a = a[near]
    ends = np.minimum(obstacle.signed_distance(a), obstacle.signed_distance(home_m[None, :])[0])
    d = np.minimum(ends, _point_segment(v, a, home_m).min(axis=1))
    crossing = np.zeros(len(a), dtype=bool)
    for p, q in zip(v, np.roll(v, -1, axis=0), strict=True):
        crossing |= _crosses(a, home_m, p, q)
    out[near] = np.where(crossing | (ends <= 0.0), 0.0, np.maximum(d, 0.0))
    return out


def _candidates(obstacles: tuple[Obstacle, ...], pts: NDArray[np.float64],
                home: NDArray[np.float64], reach_m: float) -> list[NDArray[np.int64]]:
    """For each obstacle, the rows ``i`` whose segment ``pts[i]`` -> ``home`` may pass within
    ``reach_m`` of it: those pointing from home into the angle its bounding circle (grown by
    ``reach_m``) subtends and long enough to get there (a necessary condition; the segments
    sorted by bearing once, each obstacle an interval of them)."""
    rel = pts - home[None, :]
    bearing = np.arctan2(rel[:, 1], rel[:, 0])
    length = np.hypot(rel[:, 0], rel[:, 1])
    order = np.argsort(bearing, kind="stable")
    sorted_bearing = bearing[order]
    everything = np.arange(len(pts))
    out: list[NDArray[np.int64]] = []
    for obs in obstacles:
        if isinstance(obs, Circle):
            c, r = np.asarray(obs.center_m, dtype=float), float(obs.radius_m)
        else:
            v = np.asarray(obs.vertices_m, dtype=float)
            c = v.mean(axis=0)
            r = float(np.max(np.linalg.norm(v - c, axis=1)))
        r += reach_m
        d = c - home
        rho = float(np.hypot(d[0], d[1]))
        if rho <= r:
            out.append(everything)  # around home: every line home may pass it
            continue
        phi, half = math.atan2(d[1], d[0]), math.asin(r / rho)
        parts = []
        for lo, hi in _wrapped(phi - half, phi + half):
            i0 = int(np.searchsorted(sorted_bearing, lo, side="left"))
            i1 = int(np.searchsorted(sorted_bearing, hi, side="right"))
            parts.append(order[i0:i1])
        rows = np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
        out.append(np.sort(rows[length[rows] >= rho - r]))
    return out


def _wrapped(lo: float, hi: float) -> list[tuple[float, float]]:
    """The bearing interval [lo, hi] (rad, width < pi) as intervals inside [-pi, pi]."""
    if lo < -math.pi:
        return [(-math.pi, hi), (lo + 2 * math.pi, math.pi)]
    if hi > math.pi:
        return [(lo, math.pi), (-math.pi, hi - 2 * math.pi)]
    return [(lo, hi)]


def _point_segment(pts: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
                   ) -> NDArray[np.float64]:
    """(N, K): distance from each of ``pts`` (K, 2) to each segment a[i] (N, 2) -> b (2,)."""
    ab = b[None, :] - a                                   # (N, 2)
    den = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    ap = pts[None, :, :] - a[:, None, :]                  # (N, K, 2)
    t = np.clip(np.einsum("nkj,nj->nk", ap, ab) / den[:, None], 0.0, 1.0)
    return np.linalg.norm(ap - t[:, :, None] * ab[:, None, :], axis=2)


def _crosses(a: NDArray[np.float64], b: NDArray[np.float64], p: NDArray[np.float64],
             q: NDArray[np.float64]) -> NDArray[np.bool_]:
    """(N,): whether segment a[i] -> b properly crosses the edge p -> q."""
    def orient(u: NDArray, v: NDArray, w: NDArray) -> NDArray:
        return (v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) \
            - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])
    d1, d2 = orient(p, q, a), orient(p, q, b)
    d3, d4 = orient(a, b[None, :], p[None, :]), orient(a, b[None, :], q[None, :])
    return (d1 * d2 < 0) & (d3 * d4 < 0)


def _thin(s_m: NDArray[np.float64], spacing_m: float) -> NDArray[np.int64]:
    """Indices of samples about ``spacing_m`` apart along ``s_m``, both ends kept."""
    if len(s_m) < 2:
        return np.arange(len(s_m))
    marks = np.arange(0.0, s_m[-1], spacing_m)
    idx = np.unique(np.searchsorted(s_m, marks).clip(0, len(s_m) - 1))
    return np.unique(np.append(idx, len(s_m) - 1))
