"""Independent verification of a planned path against the exact scenario geometry.

The optimiser works on a gridded distance map; this module is the judge and uses only the true
obstacle shapes (``mission.core.prisms``: each obstacle the prism of its footprint up to its
``height_m``, unbounded without one), the site bounds, the altitude band and the POI spheres. The
path, (N, 3) ENU with z above the ground, or (N, 2) flown at ``altitude_m`` (the 2-D planner's
path), is densified to at most 5 cm between samples in 3-D (linear interpolation between the given
points, so a polyline is verified exactly and a densely sampled curve to within its chord error)
and checked for:

- clearance: every sample at least ``vehicle.safety_distance_m`` from every obstacle prism (a NaN
  distance, from an obstacle that validation would have refused, fails: it is never "far");
- bounds: every sample inside ``bounds``;
- altitude: every sample inside [``min_altitude_m``, ``max_altitude_m``] (the path verified here
  is the cruise path: the takeoff and landing legs are not part of it);
- coverage: every POI (at its ``z_m``, default ``altitude_m``) within its ``radius_m`` of the path,
  in 3-D;
- endpoints: the path starts above ``start`` and ends above ``end`` (horizontal distance).

In the 2-D case (a 2-D path, or every point at ``altitude_m`` with no heights and no ``z_m``) the
numbers are those of the planar check bit for bit: the vertical terms are exact zeros.

It also reports, per POI, the closest distance and the arc length ``s`` where it happens, the order
in which the coverage discs are first entered (the visiting order actually flown; the paper notes
it can differ from the planned order), the path length and where the minimum clearance occurs.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from mission.core.errors import PlanningError
from mission.core.geometry import box_is_finite
from mission.core.prisms import extrude, prism_clearance
from mission.scenario.model import Scenario

log = logging.getLogger(__name__)

MAX_SPACING_M = 0.05
ENDPOINT_TOL_M = 0.01


@dataclass(frozen=True)
class Issue:
    """One failed check: what (``kind``), which element (``id``), where, and by how much.

    ``kind`` is ``"clearance"`` (``id`` = obstacle id), ``"bounds"`` (``id`` = ``"bounds"``),
    ``"altitude"`` (``id`` = ``"min_altitude_m"`` / ``"max_altitude_m"``), ``"coverage"`` (``id`` =
    POI id) or ``"endpoint"`` (``id`` = ``"start"`` / ``"end"``). ``xy_m`` is the worst point of
    the path (ENU) and ``z_m`` its height, ``s_m`` its arc length (3-D), ``shortfall_m`` how far
    from passing it is (> 0).
    """

    kind: str
    id: str
    xy_m: tuple[float, float]
    s_m: float
    shortfall_m: float
    message: str
    z_m: float = float("nan")

    def __str__(self) -> str:
        return self.message


@dataclass(frozen=True)
class Verification:
    """The verdict on one path. ``ok`` only if ``failures`` is empty.

    Attributes
    ----------
    min_clearance_m : least signed distance (m) from the path to any obstacle (+inf without any).
    min_clearance_at_m : (x, y) ENU where it occurs (``min_clearance_z_m`` its height).
    min_clearance_obstacle : the id of that obstacle, or None without obstacles.
    coverage : POI id -> (closest distance m, s_m along the path where it happens).
    order_flown : POI ids in the order their coverage discs are first entered (covered ones only).
    path_length_m : length of the verified polyline.
    failures : one message per failed check, naming the id, the position and the shortfall.
    """

    ok: bool
    min_clearance_m: float
    min_clearance_at_m: tuple[float, float]
    min_clearance_obstacle: str | None
    min_clearance_s_m: float
    coverage: dict[str, tuple[float, float]]
    order_flown: tuple[str, ...]
    path_length_m: float
    failures: tuple[str, ...]
    issues: tuple[Issue, ...] = field(default=())
    n_samples: int = 0
    min_clearance_z_m: float = float("nan")
    #: (lowest, highest) z of the path, m above the ground
    altitude_range_m: tuple[float, float] = (float("nan"), float("nan"))

    def raise_if_failed(self, what: str = "path") -> None:
        """Raise ``PlanningError`` listing every failure, if there is any."""
        if not self.ok:
            raise PlanningError(f"{what} failed verification: " + "; ".join(self.failures))


def densify(xy_m: ArrayLike, spacing_m: float = MAX_SPACING_M) -> NDArray[np.float64]:
    """Points (N', D) on the polyline through ``xy_m`` (N, D), D = 2 or 3, at most ``spacing_m``
    apart (in D dimensions).

    Every input point is kept; segments longer than ``spacing_m`` get evenly spaced points added.
    """
    pts = np.asarray(xy_m, dtype=float)
    seg = np.diff(pts, axis=0)
    n_sub = np.maximum(1, np.ceil(_norm(seg) / spacing_m).astype(np.int64))
    if np.all(n_sub == 1):
        return pts
    start_idx = np.repeat(np.arange(len(seg)), n_sub)
    frac = np.arange(n_sub.sum()) - np.repeat(np.cumsum(n_sub) - n_sub, n_sub)
    frac = frac / np.repeat(n_sub, n_sub)
    out = pts[start_idx] + frac[:, None] * seg[start_idx]
    return np.vstack([out, pts[-1:]])


def as_path_3d(scenario: Scenario, path_m: ArrayLike) -> NDArray[np.float64]:
    """A path as (N, 3) ENU, m: (N, 3) as given, (N, 2) flown at ``scenario.altitude_m``."""
    raw = np.asarray(path_m, dtype=float)
    if raw.ndim != 2 or raw.shape[1] not in (2, 3) or len(raw) < 2:
        raise PlanningError(f"path to verify has shape {raw.shape}: need (N >= 2, 2 or 3)")
    if raw.shape[1] == 3:
        return raw
    return np.column_stack([raw, np.full(len(raw), scenario.altitude_m)])


def verify_path(scenario: Scenario, xy_m: ArrayLike, *, spacing_m: float = MAX_SPACING_M
                ) -> Verification:
    """Check a path against the scenario's exact 3-D geometry.

    Parameters
    ----------
    scenario : the scenario (obstacle prisms, bounds, band, POIs, start/end, safety distance).
    xy_m : (N, 3) points along the cruise path in flight order, N >= 2 (ENU, metres, z above the
        ground), or (N, 2) flown at ``scenario.altitude_m``.
    spacing_m : densify the polyline to at most this spacing before checking (<= 5 cm).
    """
    raw = as_path_3d(scenario, xy_m)
    if not np.all(np.isfinite(raw)):
        raise PlanningError("path to verify has non-finite points")
    spacing = min(float(spacing_m), MAX_SPACING_M)
    pts = densify(raw, spacing)
    steps = _norm(np.diff(pts, axis=0))
    s_m = np.concatenate([[0.0], np.cumsum(steps)])
    fmt = _fmt3 if scenario.is_3d else _fmt
    issues: list[Issue] = []
    issues += _check_endpoints(scenario, pts, s_m)
    issues += _check_bounds(scenario, pts, s_m, fmt)
    issues += _check_band(scenario, pts, s_m)
    dist, which = _clearance(scenario, pts)
    clear_issues, best = _check_clearance(scenario, pts, s_m, dist, which, fmt)
    issues += clear_issues
    coverage, order, cov_issues = _check_coverage(scenario, pts, s_m, fmt)
    issues += cov_issues
    if best is None:
        min_c, k, oid = float("inf"), 0, None
    else:
        k = best
        min_c = float(dist[k])
        oid = scenario.obstacles[int(which[k])].id
    at = (float(pts[k, 0]), float(pts[k, 1]))
    s_at = float(s_m[k]) if best is not None else 0.0
    result = Verification(
        ok=not issues, min_clearance_m=min_c, min_clearance_at_m=at,
        min_clearance_obstacle=oid, min_clearance_s_m=s_at, coverage=coverage,
        order_flown=order, path_length_m=float(s_m[-1]),
        failures=tuple(i.message for i in issues), issues=tuple(issues), n_samples=len(pts),
        min_clearance_z_m=float(pts[k, 2]),
        altitude_range_m=(float(pts[:, 2].min()), float(pts[:, 2].max())))
    log.debug("verified %d samples: ok=%s, min clearance %.3f m, %d failures",
              len(pts), result.ok, min_c, len(issues))
    return result


# --- the checks --------------------------------------------------------------------------------
def _check_endpoints(sc: Scenario, pts: NDArray, s_m: NDArray) -> list[Issue]:
    out = []
    for name, target, k in (("start", sc.start_m, 0), ("end", sc.end_m, len(pts) - 1)):
        gap = float(np.hypot(*(pts[k, :2] - np.asarray(target))))
        if gap > ENDPOINT_TOL_M:
            xy = _xy(pts[k])
            out.append(Issue("endpoint", name, xy, float(s_m[k]), gap,
                             f"{name}: path {'starts' if k == 0 else 'ends'} at {_fmt(xy)}, "
                             f"{gap:.2f} m from {name} {_fmt(target)}", float(pts[k, 2])))
    return out


def _check_band(sc: Scenario, pts: NDArray, s_m: NDArray) -> list[Issue]:
    z = pts[:, 2]
    out = []
    for name, limit, excess in (("min_altitude_m", sc.min_altitude_m, sc.min_altitude_m - z),
                                ("max_altitude_m", sc.max_altitude_m, z - sc.max_altitude_m)):
        for lo, hi in _runs(~(excess <= 0)):
            k = lo + int(np.argmax(excess[lo:hi]))
            xy = _xy(pts[k])
            side = "below" if name == "min_altitude_m" else "above"
            out.append(Issue("altitude", name, xy, float(s_m[k]), float(excess[k]),
                             f"altitude: path flies at {z[k]:.2f} m at {_fmt(xy)} "
                             f"(s = {s_m[k]:.1f} m), {excess[k]:.2f} m {side} {name} "
                             f"{limit:g}", float(z[k])))
    return out


def _check_bounds(sc: Scenario, pts: NDArray, s_m: NDArray, fmt: Callable[[ArrayLike], str]
                  ) -> list[Issue]:
    b = sc.bounds
    excess = np.maximum.reduce([b.x_min_m - pts[:, 0], pts[:, 0] - b.x_max_m,
                                b.y_min_m - pts[:, 1], pts[:, 1] - b.y_max_m])
    out = []
    for lo, hi in _runs(excess > 0):
        k = lo + int(np.argmax(excess[lo:hi]))
        xy = _xy(pts[k])
        out.append(Issue("bounds", "bounds", xy, float(s_m[k]), float(excess[k]),
                         f"bounds: path leaves the site at {fmt(pts[k])} (s = {s_m[k]:.1f} m) "
                         f"by {excess[k]:.2f} m; bounds x {b.x_min_m:g}..{b.x_max_m:g}, "
                         f"y {b.y_min_m:g}..{b.y_max_m:g}", float(pts[k, 2])))
    return out


def _clearance(sc: Scenario, pts: NDArray) -> tuple[NDArray, NDArray]:
    """Exact signed clearance (N,) to the prisms, points (N, 3), and obstacle index (N,); +inf /
    -1 beyond a search radius.

    Only points within ``reach`` of an obstacle's footprint bounding box are measured against it
    (every point closer than ``reach`` to an obstacle is: a prism is never closer than its
    footprint); if no point is within ``reach`` of anything, every point is measured against every
    obstacle, so the minimum is always exact.
    """
    n = len(pts)
    dist = np.full(n, np.inf)
    which = np.full(n, -1, dtype=np.int64)
    if not sc.obstacles:
        return dist, which
    reach = max(2.0 * sc.vehicle.safety_distance_m, sc.vehicle.safety_distance_m + 2.0)
    order = np.argsort(pts[:, 0], kind="stable")
    xs = pts[order, 0]
    for k, obs in enumerate(sc.obstacles):
        box = obs.bbox_m()
        if box_is_finite(box):  # else: measure every point (NaN: a failure, never skipped)
            x0, y0, x1, y1 = box
            lo, hi = np.searchsorted(xs, [x0 - reach, x1 + reach])
            if hi <= lo:
                continue
            cand = order[lo:hi]
            y = pts[cand, 1]
            cand = cand[(y >= y0 - reach) & (y <= y1 + reach)]
            if not len(cand):
                continue
        else:
            cand = np.arange(n)
        d = extrude(obs.signed_distance(pts[cand, :2]), pts[cand, 2], obs.top_m)
        better = (d < dist[cand]) | (np.isnan(d) & ~np.isnan(dist[cand]))
        dist[cand[better]] = d[better]
        which[cand[better]] = k
    if np.isnan(dist).any():
        return dist, which
    if not np.min(dist) <= reach:  # nothing within reach: the true minimum may be elsewhere
        full = prism_clearance(sc.obstacles, pts)
        return full.distance_m, full.obstacle_index
    return dist, which


def _check_clearance(sc: Scenario, pts: NDArray, s_m: NDArray, dist: NDArray, which: NDArray,
                     fmt: Callable[[ArrayLike], str]) -> tuple[list[Issue], int | None]:
    if not sc.obstacles:
        return [], None
    best = int(np.argmin(dist))  # the first NaN if there is one
    safety = sc.vehicle.safety_distance_m
    bad = ~(dist >= safety)  # NaN (an undefined distance) fails
    out = []
    for lo, hi in _runs(bad):
        # one issue per obstacle touched in this run
        for k_obs in np.unique(which[lo:hi]):
            idx = lo + np.flatnonzero(which[lo:hi] == k_obs)
            k = int(idx[np.argmin(dist[idx])])
            oid = sc.obstacles[int(k_obs)].id
            d = float(dist[k])
            xy = _xy(pts[k])
            z = float(pts[k, 2])
            if np.isnan(d):
                out.append(Issue("clearance", oid, xy, float(s_m[k]), float("inf"),
                                 f"obstacle {oid!r}: the path's distance to it is undefined "
                                 f"(NaN: a degenerate obstacle) at {fmt(pts[k])} "
                                 f"(s = {s_m[k]:.1f} m)", z))
                continue
            where = f"{-d:.2f} m inside it" if d < 0 else f"{d:.2f} m from it"
            out.append(Issue("clearance", oid, xy, float(s_m[k]), safety - d,
                             f"obstacle {oid!r}: path passes {where} at {fmt(pts[k])} "
                             f"(s = {s_m[k]:.1f} m); needs >= {safety:g} m "
                             f"(vehicle.safety_distance_m), short by {safety - d:.2f} m", z))
    return out, best


def _check_coverage(sc: Scenario, pts: NDArray, s_m: NDArray, fmt: Callable[[ArrayLike], str]
                    ) -> tuple[dict[str, tuple[float, float]], tuple[str, ...], list[Issue]]:
    tree = cKDTree(pts)
    poi_xy = sc.poi_xyz_m
    radii = sc.poi_radii_m
    _, nearest = tree.query(poi_xy)
    coverage: dict[str, tuple[float, float]] = {}
    issues: list[Issue] = []
    for i, poi in enumerate(sc.pois):
        d, s_at, xy_at = _closest_on_polyline(pts, s_m, int(nearest[i]), poi_xy[i])
        coverage[poi.id] = (d, s_at)
        if not d <= radii[i]:
            xy = _xy(xy_at)
            issues.append(Issue("coverage", poi.id, xy, s_at, d - float(radii[i]),
                                f"POI {poi.id!r} at {fmt(poi_xy[i])}: path passes {d:.2f} m "
                                f"from it at best, at {fmt(xy_at)} (s = {s_at:.1f} m); needs <= "
                                f"{radii[i]:g} m (radius_m), short by {d - radii[i]:.2f} m",
                                float(xy_at[2])))
    entries = tree.query_ball_point(poi_xy, radii)
    first = [(min(e), poi.id) for e, poi in zip(entries, sc.pois, strict=True) if len(e)]
    order = tuple(pid for _, pid in sorted(first))
    return coverage, order, issues


def _closest_on_polyline(pts: NDArray, s_m: NDArray, k: int, target: NDArray
                         ) -> tuple[float, float, NDArray]:
    """Distance from ``target`` to the polyline segments next to vertex ``k``, with s and point."""
    best = (float(_norm(pts[k] - target)), float(s_m[k]), pts[k])
    for j in (k - 1, k):
        if j < 0 or j + 1 >= len(pts):
            continue
        a, b = pts[j], pts[j + 1]
        ab = b - a
        den = float(ab @ ab)
        if den <= 0:
            continue
        t = min(1.0, max(0.0, float((target - a) @ ab) / den))
        q = a + t * ab
        d = float(_norm(q - target))
        if d < best[0]:
            best = (d, float(s_m[j] + t * (s_m[j + 1] - s_m[j])), q)
    return best


def _runs(mask: NDArray) -> list[tuple[int, int]]:
    """[lo, hi) index ranges where ``mask`` is True."""
    if not mask.any():
        return []
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(m))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def _xy(p: ArrayLike) -> tuple[float, float]:
    a = np.asarray(p, dtype=float)
    return (float(a[0]), float(a[1]))


def _fmt(xy: ArrayLike) -> str:
    a = np.asarray(xy, dtype=float)
    return f"({a[0]:.2f}, {a[1]:.2f})"


def _fmt3(xyz: ArrayLike) -> str:
    a = np.asarray(xyz, dtype=float)
    return f"({a[0]:.2f}, {a[1]:.2f}, {a[2]:.2f})"


def _norm(v: NDArray) -> NDArray:
    """Euclidean norm over the last axis (2 or 3 components): ``hypot(hypot(x, y), z)``, which is
    ``hypot(x, y)`` exactly when z = 0 (the 2-D case keeps its numbers bit for bit)."""
    d = np.hypot(v[..., 0], v[..., 1])
    return np.hypot(d, v[..., 2]) if v.shape[-1] > 2 else d
