"""Thin the verified dense path into the few waypoints PX4 flies in Mission mode.

In Mission mode PX4 flies *straight legs* between waypoints, not the smooth curve. This module
picks waypoints among the dense samples of the verified path so that every straight leg keeps the
safety distance from every obstacle on the exact geometry (``mission.core.geometry``, legs sampled
every 5 cm), with as few waypoints as a greedy search finds:

- from the current waypoint, take the next forced point if it is in sight, else gallop forward
  (1, 2, 4, ... samples) while the straight leg stays clear, then bisect between the last clear
  and the first blocked sample (the "farthest visible" sample up to a bisection's resolution);
- a leg is clear when its sampled clearance is at least ``safety + spacing / 2`` (clearance is
  1-Lipschitz along the leg, so the continuous leg then keeps ``safety``); legs are first tried
  with the extra ``corner_margin_m`` so PX4's corner cut inside the acceptance radius stays safe,
  then with ``TRACK_MARGIN_M`` (PX4 overshoots a leg after a turn), then plain; a tier counts
  only if its leg is at least ``MIN_LEG_M`` long; the dense path's own samples are the fallback
  when even the next sample fails;
- a waypoint is forced at each POI's closest approach on the dense path (the photo is taken
  there), ``approach_m`` before it along the path (the slow ROI leg of the .plan starts there),
  at the start and at the end; the straight legs pass through those points, so the coverage of
  every POI holds for the straight-leg route too.

Acceptance radius (NAV_WAYPOINT param2) per waypoint: PX4 switches to the next leg within it,
cutting the corner by at most that radius, so
``r = min(sdf(wp), clearance of the legs in and out) - safety - margin``, and at a POI waypoint
also ``r <= poi.radius - closest distance`` (the photo is taken inside the coverage disc),
clamped to ``[MIN_ACCEPTANCE_M, MAX_ACCEPTANCE_M]`` = [1, 3] m (0 would mean PX4's NAV_ACC_RAD;
PX4 SITL missed 0.3 m radii, reached 1 m ones), at a POI's waypoint down to
``POI_MIN_ACCEPTANCE_M`` (the photo is taken where PX4 accepts the waypoint);
then halved while the corner cut (the straight line from one radius before the waypoint to the
next waypoint) would come closer than the safety distance, down to the minimum.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mission.core.closest import closest_samples
from mission.core.errors import PlanningError, ScenarioError
from mission.core.geometry import Obstacle, segment_samples, signed_distance
from mission.core.prisms import extrude, prism_distance
from mission.scenario.model import Scenario

log = logging.getLogger(__name__)

LEG_SPACING_M = 0.05
"""Sample spacing of the straight-leg clearance check [m]."""

MIN_ACCEPTANCE_M = 1.0
POI_MIN_ACCEPTANCE_M = 0.5
MAX_ACCEPTANCE_M = 3.0
ACCEPTANCE_MARGIN_M = 0.1
"""Acceptance radius clamp and the margin kept beyond the safety distance [m]."""

CORNER_MARGIN_M = MIN_ACCEPTANCE_M + ACCEPTANCE_MARGIN_M
"""Extra clearance legs are first searched with, so the least acceptance radius is safe [m]."""

TRACK_MARGIN_M = 0.3
"""Extra clearance legs are searched with next, before the plain safety distance [m]: PX4's
turn onto a leg overshoots it (measured on PX4 SITL, paper airframe: up to 0.6 m off the
polyline just after a corner), so a leg that can keep this much more does."""

APPROACH_M = 3.0
"""A waypoint is forced this far [m] (along the dense path) before each POI's closest approach:
the .plan flies the leg from it into the POI's waypoint slowly with the ROI on (PX4 accepts the
POI's waypoint only once its heading points at the ROI), so the slow part stays short."""

MIN_LEG_M = 1.6
"""A leg shorter than this is taken only when no clearance tier gives a longer one [m] (more
than the acceptance radius; 1.6 m keeps the substation's tighter legs, 2 m loses them)."""

MAX_REFINE_PASSES = 8
"""Passes that add waypoints where a corner cut is unsafe even at the least radius."""


@dataclass(frozen=True)
class Waypoint:
    """One waypoint of the straight-leg route.

    Attributes
    ----------
    xy_m : (x, y) ENU [m], a sample of the dense path.
    path_index : index of that sample in the dense path.
    acceptance_radius_m : NAV_WAYPOINT param2 [m].
    poi_ids : POIs photographed here (their closest approach on the dense path), in path order.
    clearance_m : signed distance of the waypoint to the nearest obstacle [m] (+inf without any).
    """

    xy_m: tuple[float, float]
    path_index: int
    acceptance_radius_m: float
    poi_ids: tuple[str, ...] = ()
    clearance_m: float = float("inf")
    z_m: float | None = None  # height above the ground [m] on a 3-D path; None: altitude_m


@dataclass(frozen=True)
class WaypointRoute:
    """The thinned route.

    Attributes
    ----------
    waypoints : start, ..., end (the end equals the start on a closed route).
    leg_clearance_m : (len(waypoints) - 1,) least sampled clearance of each straight leg [m].
    min_leg_clearance_m : the least of them (+inf without obstacles) [m].
    corner_clearance_m : least sampled clearance of the corner cuts [m]: at each interior
        waypoint, the straight line from the point one acceptance radius before it on the
        incoming leg to the next waypoint (what PX4 flies after switching legs early).
    n_dense : number of dense samples the route was thinned from.
    """

    waypoints: tuple[Waypoint, ...]
    leg_clearance_m: NDArray[np.float64]
    min_leg_clearance_m: float
    corner_clearance_m: float
    n_dense: int

    @property
    def xy_m(self) -> NDArray[np.float64]:
        """Waypoint positions (K, 2) ENU [m]."""
        return np.array([w.xy_m for w in self.waypoints], dtype=float).reshape(-1, 2)

    @property
    def length_m(self) -> float:
        """Length of the straight-leg route [m]."""
        return float(np.sum(np.hypot(*np.diff(self.xy_m, axis=0).T)))


def leg_clearance_m(obstacles: tuple[Obstacle, ...], a_m: ArrayLike, b_m: ArrayLike,
                    spacing_m: float = LEG_SPACING_M) -> float:
    """Least signed distance [m] of the straight leg a -> b (ENU, (2,)) to ``obstacles``,
    sampled at most ``spacing_m`` apart (+inf without obstacles)."""
    if not obstacles:
        return float("inf")
    pts = _leg_samples(np.asarray(a_m, dtype=float), np.asarray(b_m, dtype=float), spacing_m)
    return _least(float(_distance(o, pts).min()) for o in obstacles)


def _leg_samples(a: NDArray, b: NDArray, spacing_m: float) -> NDArray[np.float64]:
    """The samples of the leg a -> b, at most ``spacing_m`` apart: (M, 3) when both ends are
    3-D (checked against the prisms), else (M, 2) (``geometry.segment_samples``)."""
    if a.shape[-1] == 3 and b.shape[-1] == 3:
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / spacing_m)) + 1)
        return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    return segment_samples(a, b, spacing_m)


def _distance(obstacle: Obstacle, pts: NDArray[np.float64]) -> NDArray[np.float64]:
    """Signed distance (M,) of ``_leg_samples`` to one obstacle: its prism for (M, 3) samples
    (``prisms.extrude``), its footprint for (M, 2)."""
    if pts.shape[1] == 3:
        return extrude(obstacle.signed_distance(pts[:, :2]), pts[:, 2], obstacle.top_m)
    return obstacle.signed_distance(pts)


def _least(minima: Iterable[float]) -> float:
    """The least of the obstacles' least distances along a leg (the minimum of
    ``prisms.prism_distance`` / ``geometry.signed_distance`` over its samples, without their
    per-point nearest-obstacle bookkeeping); -inf if any is NaN (an undefined distance is
    never "clear")."""
    c = math.inf
    for m in minima:
        if math.isnan(m):
            return -math.inf
        c = min(c, m)
    return c


class _Legs:
    """Leg clearance with obstacles pre-filtered by bounding box (fast on large sites), each
    leg computed once: the search asks again for the same legs at each of its clearances and
    in each refinement pass (1000 POIs: 57 000 asks). ``prefetch`` measures several legs at
    once (one distance call per obstacle instead of one per leg and obstacle)."""

    def __init__(self, obstacles: tuple[Obstacle, ...], reach_m: float, spacing_m: float):
        self.obstacles = obstacles
        self.boxes = np.array([o.bbox_m() for o in obstacles], dtype=float).reshape(-1, 4)
        self._unboxed = ~np.isfinite(self.boxes).all(axis=1)   # near everything
        self.reach_m = reach_m
        self.spacing_m = spacing_m
        self._known: dict[bytes, float] = {}

    def clearance(self, a: NDArray, b: NDArray) -> float:
        if not self.obstacles:
            return float("inf")
        key = np.concatenate([a, b]).astype(float).tobytes()
        c = self._known.get(key)
        if c is None:
            c = self._known[key] = self._clearance(a, b)
        return c

    def prefetch(self, legs: Iterable[tuple[NDArray, NDArray]]) -> None:
        """Measure the legs ``(a, b)`` not yet known, together: each obstacle once over the
        samples of every leg it is near, each leg's clearance then the least over its own
        near obstacles (the distances are point by point: the numbers ``clearance`` gives)."""
        if not self.obstacles:
            return
        todo: dict[bytes, tuple[NDArray, NDArray]] = {}
        for a, b in legs:
            key = np.concatenate([a, b]).astype(float).tobytes()
            if key not in self._known:
                todo.setdefault(key, (a, b))
        if len(todo) < 2:
            return   # one leg: ``clearance`` measures it when asked
        keys, samples, near_of = [], [], []
        for key, (a, b) in todo.items():
            near = self._near(a, b)
            if not near:
                self._known[key] = self.reach_m
                continue
            keys.append(key)
            samples.append(_leg_samples(a, b, self.spacing_m))
            near_of.append(near)
        by_obstacle: dict[int, list[int]] = {}
        for n, near in enumerate(near_of):
            for k in near:
                by_obstacle.setdefault(k, []).append(n)
        minima: dict[tuple[int, int], float] = {}
        for k, legs_k in by_obstacle.items():
            d = _distance(self.obstacles[k], np.concatenate([samples[n] for n in legs_k]))
            starts = np.cumsum([0] + [len(samples[n]) for n in legs_k[:-1]])
            for n, m in zip(legs_k, np.minimum.reduceat(d, starts).tolist(), strict=True):
                minima[(n, k)] = m
        for n, key in enumerate(keys):
            c = _least(minima[(n, k)] for k in near_of[n])   # in obstacle order, as clearance
            self._known[key] = float(min(c, self.reach_m))

    def _near(self, a: NDArray, b: NDArray) -> list[int]:
        """Indices of the obstacles whose box comes within ``reach_m`` of the leg's box."""
        lo = np.minimum(a, b) - self.reach_m
        hi = np.maximum(a, b) + self.reach_m
        bx = self.boxes
        near = (((bx[:, 0] <= hi[0]) & (bx[:, 2] >= lo[0])
                 & (bx[:, 1] <= hi[1]) & (bx[:, 3] >= lo[1]))
                | self._unboxed)  # a non-finite box is near everything
        return np.flatnonzero(near).tolist()

    def _clearance(self, a: NDArray, b: NDArray) -> float:
        near = self._near(a, b)
        if not near:
            return self.reach_m  # nothing within reach: at least that clear
        # the few near ones by index (a generator over every obstacle cost 12 s of 56 s on
        # 1000 POIs, 57 000 legs)
        obs = tuple(self.obstacles[k] for k in near)
        return float(min(leg_clearance_m(obs, a, b, self.spacing_m), self.reach_m))


def thin_path(scenario: Scenario, path_xy_m: ArrayLike, *,
              corner_margin_m: float = CORNER_MARGIN_M,
              spacing_m: float = LEG_SPACING_M,
              approach_m: float = APPROACH_M) -> WaypointRoute:
    """Waypoints whose straight legs keep the safety distance; one at each POI's closest approach.

    Parameters
    ----------
    scenario : the scenario (obstacles, POIs, ``vehicle.safety_distance_m``).
    path_xy_m : (N, 2) ENU [m], the verified dense path (e.g. 5 cm samples), start to end;
        (N, 3) for a 3-D scenario's path: legs are then checked against the obstacle prisms in
        3-D, POIs are judged in their spheres and every waypoint keeps its own height.
    corner_margin_m : extra leg clearance tried first, for PX4's corner cut [m].
    spacing_m : leg sample spacing of the clearance check [m].
    approach_m : a waypoint is forced this far along the path before each POI's closest
        approach (0: none) [m].

    Returns
    -------
    WaypointRoute

    Raises
    ------
    ScenarioError : ``path_xy_m`` is not (N >= 2, 2) finite, or an argument is out of range.
    PlanningError : a POI is not covered by the dense path, or a step of the dense path itself
        violates the safety distance (the path was not verified).
    """
    pts = np.asarray(path_xy_m, dtype=float)
    src = scenario.source or scenario.name
    dims = (2, 3) if scenario.is_3d else (2,)
    if pts.ndim != 2 or pts.shape[1] not in dims or len(pts) < 2:
        raise ScenarioError.at(src, "path_xy_m", pts.shape,
                               "must have shape (N >= 2, 2)" if len(dims) == 1
                               else "must have shape (N >= 2, 2 or 3)")
    if not np.isfinite(pts).all():
        raise ScenarioError.at(src, "path_xy_m", "non-finite", "must be finite")
    if not (0 < spacing_m <= 0.5):
        raise ScenarioError.at(src, "spacing_m", spacing_m, "must be in (0, 0.5] m")
    if not (corner_margin_m >= 0):
        raise ScenarioError.at(src, "corner_margin_m", corner_margin_m, "must be >= 0")
    if not (approach_m >= 0):
        raise ScenarioError.at(src, "approach_m", approach_m, "must be >= 0")
    safety = scenario.vehicle.safety_distance_m
    hard = safety + spacing_m / 2
    soft = hard + corner_margin_m
    mid = hard + min(TRACK_MARGIN_M, corner_margin_m)
    legs = _Legs(scenario.obstacles, soft + MAX_ACCEPTANCE_M + ACCEPTANCE_MARGIN_M, spacing_m)

    poi_at = _poi_closest(scenario, pts)
    forced = {0, len(pts) - 1, *poi_at.values()}
    forced |= _approach_points(pts, sorted(forced), set(poi_at.values()), approach_m)
    for _ in range(MAX_REFINE_PASSES):
        idx = _greedy(pts, sorted(forced), legs, (soft, mid, hard))
        waypoints, leg_c, corner, unsafe = _assign(scenario, pts, idx, poi_at, legs, hard)
        # a corner whose cut is unsafe even at the least radius: force the dense sample halfway
        # along its outgoing leg, so the polyline follows the curve more closely there
        extra = {(idx[n] + idx[n + 1]) // 2 for n in unsafe if idx[n + 1] - idx[n] > 1}
        if not extra - forced:
            break
        forced |= extra
    route = WaypointRoute(tuple(waypoints), leg_c, float(leg_c.min()) if len(leg_c) else np.inf,
                          float(corner), len(pts))
    if route.min_leg_clearance_m < safety:
        raise PlanningError(f"{src}: straight legs keep only {route.min_leg_clearance_m:.3f} m "
                            f"from obstacles, less than vehicle.safety_distance_m = {safety:g}")
    log.info("thinned %d path samples into %d waypoints (least leg clearance %.2f m, corner "
             "cut %.2f m)", len(pts), len(waypoints), route.min_leg_clearance_m, corner)
    return route


def _approach_points(pts: NDArray, forced: list[int], poi_idx: set[int], approach_m: float
                     ) -> set[int]:
    """Dense-sample indices ``approach_m`` of arc length before each POI's closest approach,
    kept only when at least ``approach_m / 2`` after the forced point before it."""
    if approach_m <= 0:
        return set()
    s = np.concatenate([[0.0], np.cumsum(_norms(np.diff(pts, axis=0)))])
    out = set()
    for prev, k in zip(forced[:-1], forced[1:], strict=True):
        if k not in poi_idx:
            continue
        j = int(np.searchsorted(s, s[k] - approach_m, side="right")) - 1
        if j > prev and s[j] - s[prev] >= approach_m / 2:
            out.add(j)
    return out


def _greedy(pts: NDArray, forced: list[int], legs: _Legs, needs: tuple[float, ...]
            ) -> NDArray[np.int64]:
    """Indices of the chosen samples: greedy farthest-visible between the forced ones."""
    chosen = [forced[0]]
    for target in forced[1:]:
        i = chosen[-1]
        while i < target:
            i = _farthest(pts, i, target, legs, needs)
            chosen.append(i)
    return np.array(chosen)


def _assign(scenario: Scenario, pts: NDArray, idx: NDArray, poi_at: dict[str, int],
            legs: _Legs, hard: float
            ) -> tuple[list[Waypoint], NDArray[np.float64], float, list[int]]:
    """Waypoints with acceptance radii, leg clearances, the least corner-cut clearance and the
    positions (into ``idx``) of corners whose cut is unsafe even at the least radius."""
    safety = scenario.vehicle.safety_distance_m
    leg_c = np.array([legs.clearance(pts[a], pts[b]) for a, b in zip(idx[:-1], idx[1:],
                                                                      strict=True)])
    if not scenario.obstacles:
        wp_c = np.full(len(idx), np.inf)
    elif pts.shape[1] == 3:
        wp_c = prism_distance(scenario.obstacles, pts[idx])
    else:
        wp_c = signed_distance(scenario.obstacles, pts[idx])
    by_index: dict[int, list[str]] = {}
    for pid, k in poi_at.items():
        by_index.setdefault(k, []).append(pid)
    radius = {p.id: p.radius_m for p in scenario.pois}
    radii, poi_ids = [], []
    for n, k in enumerate(idx):
        near = [leg_c[n - 1]] if n > 0 else []
        if n < len(leg_c):
            near.append(leg_c[n])
        c = min([float(wp_c[n]), *near])
        r = c - safety - ACCEPTANCE_MARGIN_M
        ids = tuple(sorted(by_index.get(int(k), [])))
        for pid in ids:
            d = float(_norms((pts[k] - _poi_at(scenario, pid, pts.shape[1]))[None])[0])
            r = min(r, radius[pid] - d - ACCEPTANCE_MARGIN_M)
        # PX4 takes the photo where it accepts the waypoint: at a POI's waypoint (flown slowly,
        # see mission.export.qgcplan) the radius may go below MIN_ACCEPTANCE_M to keep it in the
        # disc
        radii.append(float(np.clip(r, POI_MIN_ACCEPTANCE_M if ids else MIN_ACCEPTANCE_M,
                                   MAX_ACCEPTANCE_M)))
        poi_ids.append(ids)
    # every corner's first cut at once (most need no second)
    legs.prefetch((_cut_start(pts[idx[n - 1]], pts[idx[n]], radii[n]), pts[idx[n + 1]])
                  for n in range(1, len(idx) - 1))
    waypoints = []
    corner = np.inf
    unsafe = []
    for n, k in enumerate(idx):
        r, ids = radii[n], poi_ids[n]
        if 0 < n < len(idx) - 1:
            r, cut = _corner_cut(pts[idx[n - 1]], pts[k], pts[idx[n + 1]], r, legs, hard,
                                 min(r, MIN_ACCEPTANCE_M))
            corner = min(corner, cut)
            if cut < hard:
                unsafe.append(n)
        waypoints.append(Waypoint((float(pts[k, 0]), float(pts[k, 1])), int(k), round(r, 2),
                                  ids, float(wp_c[n]),
                                  float(pts[k, 2]) if pts.shape[1] == 3 else None))
    return waypoints, leg_c, float(corner), unsafe


def _corner_cut(prev: NDArray, wp: NDArray, nxt: NDArray, r: float, legs: _Legs, need: float,
                r_min: float = MIN_ACCEPTANCE_M) -> tuple[float, float]:
    """Shrink the acceptance radius ``r`` (halving, down to ``r_min``) until the corner
    cut - the straight line from the point ``r`` before ``wp`` on the incoming leg to ``nxt`` -
    is clear by ``need``; return (r, the cut's sampled clearance)."""
    while True:
        cut = legs.clearance(_cut_start(prev, wp, r), nxt)
        if cut >= need or r <= r_min:
            return r, cut
        r = max(r_min, r / 2)


def _cut_start(prev: NDArray, wp: NDArray, r: float) -> NDArray:
    """Where PX4 leaves the leg prev -> wp for the next one: ``r`` before ``wp`` on it (``wp``
    itself on a zero-length leg)."""
    leg = wp - prev
    length = float(_norms(leg[None])[0])
    return wp - leg / length * min(r, length) if length > 0 else wp


def _farthest(pts: NDArray, i: int, target: int, legs: _Legs, needs: tuple[float, ...]) -> int:
    """The farthest sample j in (i, target] the search finds with a leg i -> j clear by the
    first of ``needs`` (decreasing clearances; the last is the hard one) that gives a leg of at
    least ``MIN_LEG_M`` (else the farthest any gives): a leg shorter than the acceptance radius
    would make PX4 accept its end at once and fly an unchecked chord."""
    hard = needs[-1]
    best = None
    if target > i + 1:   # the first two legs every search measures, together
        legs.prefetch([(pts[i], pts[i + 1]), (pts[i], pts[target])])
    for need in needs:
        if legs.clearance(pts[i], pts[i + 1]) < need:
            continue
        if target > i + 1 and legs.clearance(pts[i], pts[target]) >= need:
            return target  # the next forced point is in sight
        good, step = i + 1, 1
        bad = None
        while good < target:
            j = min(target, i + 2 * step)
            step *= 2
            if legs.clearance(pts[i], pts[j]) >= need:
                good = j
            else:
                bad = j
                break
        if bad is not None:
            while bad - good > 1:
                mid = (good + bad) // 2
                if legs.clearance(pts[i], pts[mid]) >= need:
                    good = mid
                else:
                    bad = mid
        if good == target or float(_norms((pts[good] - pts[i])[None])[0]) >= MIN_LEG_M:
            return good
        best = good if best is None else max(best, good)
    if best is not None:
        return best
    c = legs.clearance(pts[i], pts[i + 1])
    if c < hard - legs.spacing_m / 2:
        raise PlanningError(f"the dense path step {i} -> {i + 1} at {_fmt(pts[i])} keeps only "
                            f"{c:.3f} m from obstacles: the path was not verified")
    return i + 1  # the verified path's own step (its samples keep the safety distance)


def _poi_closest(scenario: Scenario, pts: NDArray) -> dict[str, int]:
    """POI id -> index of the dense sample closest to it; PlanningError if outside its disc."""
    out: dict[str, int] = {}
    # (a k-d tree: the full scan per POI took 5.6 s of the export on 1000 POIs)
    at = np.array([_poi_at(scenario, p.id, pts.shape[1]) for p in scenario.pois])
    idx, dist = closest_samples(pts, at)
    for p, k, d_k in zip(scenario.pois, idx.tolist(), dist.tolist(), strict=True):
        if d_k > p.radius_m:
            raise PlanningError(f"{scenario.source or scenario.name}: pois[{p.id}] at "
                                f"{_fmt(p.xy_m)}: the path passes {d_k:.2f} m away, outside "
                                f"its radius_m = {p.radius_m:g}")
        out[p.id] = k
    return out


def _poi_at(scenario: Scenario, pid: str, dim: int) -> NDArray:
    """The POI's (x, y), or (x, y, z) for ``dim`` 3 (its ``z_m``, else ``altitude_m``)."""
    p = next(p for p in scenario.pois if p.id == pid)
    if dim == 3:
        z = scenario.altitude_m if p.z_m is None else p.z_m
        return np.array([*p.xy_m, z], dtype=float)
    return np.asarray(p.xy_m, dtype=float)


def _norms(v: NDArray) -> NDArray[np.float64]:
    """Row norms of (N, 2) (``np.hypot``, as the 2-D code always did) or (N, 3)."""
    if v.shape[1] == 2:
        return np.hypot(v[:, 0], v[:, 1])
    return np.sqrt(np.einsum("ij,ij->i", v, v))


def _fmt(xy: ArrayLike) -> str:
    x, y = np.asarray(xy, dtype=float)[:2]
    return f"({x:.2f}, {y:.2f})"
