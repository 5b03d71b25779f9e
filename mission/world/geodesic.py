"""Obstacle-aware shortest paths between mission points (the geodesic metric) and reachability.

Method (chosen for speed; see ``docs/worldmap.md``):

1. A conservative world map (``WorldMap.build(cover=True)``: every cell an obstacle touches is
   occupied, so its signed distance never reads much more than the truth).
2. A coarse lattice over ``scenario.bounds`` (about ``_TARGET_NODES`` nodes, never finer than the
   map) keeps the nodes whose clearance is at least ``safety + margin`` plus the grid's error
   allowance; 32-connected edges (king, knight and (3, 1) / (3, 2) moves) are kept when samples
   along them stay that clear.
3. Each mission point is joined to the free nodes around it by segments that clear the *exact*
   geometry by the safety distance (points may sit closer to obstacles than the margin).
4. One ``scipy.sparse.csgraph.dijkstra`` run with ``indices=`` the mission points gives the
   full distance matrix; pairs in plain line of sight get their straight-line length instead.
5. ``PathSet.path(i, j)`` (lazy) walks the predecessor tree and pulls the string: it shortcuts the
   lattice polyline wherever the shortcut keeps ``safety + margin`` from the exact geometry (or as
   much as the end points themselves have), then verifies the result. Every check is a
   closed-form segment-to-obstacle distance (``_Exact``), not a sampling.

The lattice metric overestimates a straight run by at most 1.3 % (32-connected); string pulling
removes most of that, so ``dist_m`` is an upper estimate of ``length_m``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import label
from scipy.sparse.csgraph import dijkstra

from mission.core.errors import PlanningError, ScenarioError
from mission.core.geometry import Circle, Obstacle, Polygon, clearance
from mission.scenario.model import Scenario
from mission.world.heights import blocking_obstacles, is_3d
from mission.world.lattice import (
    MapSamples,
    lattice_graph,
    lattice_joins,
    layer_moves,
    pull_string,
    undirected_rows,
)
from mission.world.worldmap import WorldMap

log = logging.getLogger(__name__)

MARGIN_M = 0.25  # clearance kept beyond vehicle.safety_distance_m, room for the smooth curve
_TARGET_NODES = 25_000  # first lattice: fast (one Dijkstra ~5-10 ms)
_MAX_NODES = 400_000  # fallback lattice for narrow passages ...
_WORK_BUDGET = 12_000_000  # ... and at most this many (points x nodes)
_MAX_REACH_CELLS = 2_000_000  # reachability map
_CHUNK_SOURCES = 32
_PAIR_CHUNK = 250_000  # segment x edge pairs per vectorised exact check


@dataclass(frozen=True, eq=False)
class PathSet:
    """Shortest collision-free paths between every pair of ``points_m``.

    Attributes
    ----------
    points_m : (n, 2) the mission points, ENU m ((n, 3) for ``geodesic3d``, whose paths are
        (K, 3)).
    dist_m : (n, n) obstacle-aware path lengths, m (symmetric, zero diagonal; an upper estimate
        of ``length_m(i, j)``; straight-line length for pairs in line of sight).
    safety_m : the clearance every path keeps from the exact geometry, m
        (``vehicle.safety_distance_m``).
    clearance_m : the clearance paths keep away from their end points, m (safety + margin).
    lattice_step_m : the search lattice's step, m (0 when there are no obstacles).
    """

    points_m: NDArray[np.float64]
    dist_m: NDArray[np.float64]
    safety_m: float
    clearance_m: float
    lattice_step_m: float
    _search: _Search | None = field(default=None, repr=False)
    _cache: dict[tuple[int, int], NDArray[np.float64]] = field(default_factory=dict, repr=False)

    def path(self, i: int, j: int) -> NDArray[np.float64]:
        """The polyline (K, 2) ENU m from point ``i`` to point ``j`` (both included)."""
        n = len(self.points_m)
        for name, k in (("i", i), ("j", j)):
            if not 0 <= k < n:
                raise IndexError(f"PathSet.path: {name} = {k}: must be in 0..{n - 1}")
        if i == j:
            return self.points_m[[i]].copy()
        key = (min(i, j), max(i, j))
        if key not in self._cache:
            if self._search is None:
                poly = self.points_m[list(key)].copy()
            else:
                poly = self._search.path(*key)
            poly.setflags(write=False)
            self._cache[key] = poly
        poly = self._cache[key]
        return poly.copy() if i < j else poly[::-1].copy()

    def length_m(self, i: int, j: int) -> float:
        """Length of ``path(i, j)``, m."""
        p = self.path(i, j)
        if len(p) < 2:
            return 0.0
        d = np.diff(p, axis=0)
        if d.shape[1] == 3:  # a 3-D path set (mission.world.geodesic3d)
            return float(np.sum(np.linalg.norm(d, axis=1)))
        return float(np.sum(np.hypot(*d.T)))


def shortest_paths(scenario: Scenario, points_m: ArrayLike, *, margin_m: float = MARGIN_M,
                   search_class: type[_Search] | None = None) -> PathSet:
    """Obstacle-aware shortest paths between every pair of ``points_m``.

    Parameters
    ----------
    scenario : the validated scenario (obstacles, bounds, ``vehicle.safety_distance_m``).
    points_m : (n, 2) ENU m, e.g. start, the POIs, end.
    margin_m : clearance kept beyond the safety distance away from the end points, m.
    search_class : the search (``_Search`` or a subclass: ``geodesic3d``'s planar route).

    Returns
    -------
    PathSet with the full ``dist_m`` matrix; paths are built on demand.

    Raises
    ------
    ScenarioError if a scenario point is walled in (see ``check_reachable``); PlanningError if
    two points cannot be joined for another reason (a passage too narrow for the lattice).
    """
    pts = np.array(points_m, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0:
        raise ScenarioError.at(scenario.source, "points_m", pts.shape, "must have shape (n, 2)")
    if not np.isfinite(pts).all():
        raise ScenarioError.at(scenario.source, "points_m", pts.tolist(), "must be finite")
    safety = scenario.vehicle.safety_distance_m
    if not scenario.obstacles:
        diff = pts[:, None, :] - pts[None, :, :]
        return PathSet(pts, np.hypot(diff[..., 0], diff[..., 1]), safety, safety + margin_m, 0.0)
    make = _Search if search_class is None else search_class
    step = _lattice_step(scenario, _TARGET_NODES)
    world = _conservative_map(scenario, _map_step(scenario, step / 4))
    search = make(scenario, world, pts, step, margin_m)
    if np.isinf(search.dist_m).any():
        check_reachable(scenario)  # a walled-in POI is the user's error: say which
    if np.isinf(search.dist_m).any() and margin_m > 0:
        log.info("geodesic: some points are not joined on the %.2f m lattice with a %.2f m margin;"
                 " retrying without margin", step, margin_m)
        search = make(scenario, world, pts, step, 0.0)
    if np.isinf(search.dist_m).any():
        # finer, within a work budget: n Dijkstra runs over the lattice
        nodes = int(min(_MAX_NODES, max(_TARGET_NODES, _WORK_BUDGET / max(1, len(pts)))))
        fine = _lattice_step(scenario, nodes)
        world = _conservative_map(scenario, _map_step(scenario, fine / 2))
        fine = max(fine, world.step_m)
        if fine < step:
            log.info("geodesic: some points are still not joined; retrying on a %.2f m lattice",
                     fine)
            search = make(scenario, world, pts, fine, 0.0)
        if np.isinf(search.dist_m).any():
            i, j = np.argwhere(np.isinf(search.dist_m))[0]
            raise PlanningError(f"no collision-free path from point {i} {_xy(pts[i])} to point "
                                f"{j} {_xy(pts[j])} on a {search.step_m:.2f} m lattice keeping "
                                f"{safety:g} m (vehicle.safety_distance_m) from obstacles (a "
                                f"passage too narrow for the lattice?)")
    return PathSet(pts, search.dist_m, safety, safety + search.margin_m, search.step_m, search)


def check_reachable(scenario: Scenario) -> None:
    """Raise ``ScenarioError`` naming the first POI (or the end) that start cannot reach at all.

    In 3-D only the obstacles that cannot be overflown (``heights.blocking_obstacles``) wall in.

    Free space is where the conservative map's clearance is at least the safety distance (less
    half a cell, the map's bias), inside the bounds (the map's padding around them is no way
    round a wall that meets them); a point belongs to the free components within two cells of it.
    """
    if not scenario.obstacles:
        return
    step = _map_step(scenario, 0.0, _MAX_REACH_CELLS)
    if is_3d(scenario):
        # low obstacles can be overflown: only the ones reaching above the band wall a POI in
        walls = blocking_obstacles(scenario, 0.0)
        if not walls:
            return
        world = WorldMap.build(scenario, step_m=step, cover=True, obstacles=walls)
    else:
        world = _conservative_map(scenario, step)
    safety = scenario.vehicle.safety_distance_m
    free = world.sdf_m >= safety - 0.5 * world.step_m
    # the path must stay inside the bounds: the map's padding is no way round a wall
    b = scenario.bounds
    xs, ys = world.cell_centres_m()
    free &= (((ys >= b.y_min_m - 1e-9) & (ys <= b.y_max_m + 1e-9))[:, None]
             & ((xs >= b.x_min_m - 1e-9) & (xs <= b.x_max_m + 1e-9))[None, :])
    labels, _ = label(free, structure=np.ones((3, 3), dtype=bool))
    start = _labels_near(world, labels, scenario.start_m)
    named = [(f"pois[{k}] ({p.id})", p.xy_m) for k, p in enumerate(scenario.pois)]
    if not scenario.closed:
        named.append(("end", scenario.end_m))
    for name, xy in named:
        if not start & _labels_near(world, labels, xy):
            raise ScenarioError.at(
                scenario.source, name, _xy(xy),
                f"cannot be reached from start (enclosed by obstacles inflated by "
                f"vehicle.safety_distance_m = {safety:g} and the site bounds)")


# --- internals -------------------------------------------------------------------------------
@lru_cache(maxsize=3)
def _conservative_map(scenario: Scenario, step_m: float) -> WorldMap:
    return WorldMap.build(scenario, step_m=step_m, cover=True)


def _lattice_step(scenario: Scenario, nodes: int) -> float:
    """The lattice step giving about ``nodes`` nodes over the bounds, never below the map step."""
    b = scenario.bounds
    return max(scenario.planner.grid_step_m, math.sqrt(b.width_m * b.height_m / nodes))


def _map_step(scenario: Scenario, wanted_m: float, max_cells: int | None = None) -> float:
    """``planner.grid_step_m``, or ``wanted_m`` if coarser, or coarser still to fit max_cells."""
    b = scenario.bounds
    step = max(scenario.planner.grid_step_m, wanted_m)
    if max_cells is not None:
        step = max(step, math.sqrt(b.width_m * b.height_m / max_cells))
    return step


def _labels_near(world: WorldMap, labels: NDArray[np.int32], xy: tuple[float, float]
                 ) -> set[int]:
    ny, nx = labels.shape
    u = (xy[0] - world.x0_m) / world.step_m
    v = (xy[1] - world.y0_m) / world.step_m
    i0, i1 = max(0, int(u) - 2), min(nx, int(u) + 4)
    j0, j1 = max(0, int(v) - 2), min(ny, int(v) + 4)
    ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1))
    near = np.hypot(ii - u, jj - v) <= 2.0
    found = labels[jj[near], ii[near]]
    return set(int(k) for k in found[found > 0])


def _xy(p: ArrayLike) -> tuple[float, float]:
    q = np.asarray(p, dtype=float)
    return (round(float(q[0]), 2), round(float(q[1]), 2))


class _Exact:
    """Exact distance from segments to the obstacles, in closed form (no sampling).

    Circles: centre-to-segment distance minus the radius. Polygons: the least segment-to-edge
    distance (0 where they cross), and 0 for a segment that starts inside (even-odd test). Only
    obstacles whose bounding box comes within ``reach_m`` of the segments are looked at.
    """

    def __init__(self, obstacles: tuple[Obstacle, ...]):
        circles = [o for o in obstacles if isinstance(o, Circle)]
        polys = [o for o in obstacles if isinstance(o, Polygon)]
        self.cc = np.array([c.center_m for c in circles], dtype=float).reshape(-1, 2)
        self.cr = np.array([c.radius_m for c in circles], dtype=float)
        verts = [np.asarray(p.vertices_m, dtype=float) for p in polys]
        self.ea = np.vstack(verts) if verts else np.zeros((0, 2))
        self.eb = np.vstack([np.roll(v, -1, axis=0) for v in verts]) if verts else np.zeros((0, 2))
        self.owner = np.repeat(np.arange(len(verts)), [len(v) for v in verts]).astype(np.int64)
        box = np.array([p.bbox_m() for p in polys], dtype=float).reshape(-1, 4)
        self.pc = (box[:, :2] + box[:, 2:]) / 2
        self.ph = np.hypot(box[:, 2] - box[:, 0], box[:, 3] - box[:, 1]) / 2

    def distance_m(self, a: NDArray[np.float64], b: NDArray[np.float64], reach_m: float
                   ) -> NDArray[np.float64]:
        """Least distance (S,) from each segment a[s]-b[s] (S, 2) to the obstacles, 0 if it
        touches or enters one; obstacles farther than ``reach_m`` from all segments are skipped
        (+inf if none is near)."""
        out = np.full(len(a), np.inf)
        lo = np.minimum(a.min(axis=0), b.min(axis=0))
        hi = np.maximum(a.max(axis=0), b.max(axis=0))
        if len(self.cr):
            if len(a) == 1:
                near = ~(_point_segment(self.cc, a[0], b[0]) - self.cr > reach_m)  # NaN: near
            else:
                near = ~(_box_gap(self.cc, lo, hi) - self.cr > reach_m)
            if near.any():
                cc, cr = self.cc[near], self.cr[near]
                d = _point_segment(cc[None], a[:, None], b[:, None]) - cr[None]
                out = np.minimum(out, np.maximum(d.min(axis=1), 0.0))
        if len(self.pc):
            if len(a) == 1:
                near = ~(_point_segment(self.pc, a[0], b[0]) - self.ph > reach_m)
            else:
                near = ~(_box_gap(self.pc, lo, hi) - self.ph > reach_m)
            if near.any():
                mask = near[self.owner]
                ea, eb, own = self.ea[mask], self.eb[mask], self.owner[mask]
                starts = np.flatnonzero(np.r_[True, own[1:] != own[:-1]])
                per = max(1, _PAIR_CHUNK // len(ea))
                for k in range(0, len(a), per):
                    out[k:k + per] = np.minimum(
                        out[k:k + per], _polygons(a[k:k + per], b[k:k + per], ea, eb, starts))
        return out

    def clear(self, a: NDArray[np.float64], b: NDArray[np.float64], req_m: float) -> bool:
        """True if the whole segment a-b keeps at least ``req_m`` from every obstacle."""
        return bool(self.distance_m(a[None], b[None], req_m + 1e-6)[0] >= req_m)


def _polygons(a: NDArray[np.float64], b: NDArray[np.float64], ea: NDArray[np.float64],
              eb: NDArray[np.float64], starts: NDArray[np.int64]) -> NDArray[np.float64]:
    """Least distance (S,) from segments a-b to polygon edges ea-eb (M, 2), grouped at starts."""
    ea, eb = ea[None], eb[None]  # (1, M, 2)
    pa, pb = a[:, None], b[:, None]  # (S, 1, 2)
    d = np.minimum(np.minimum(_point_segment(pa, ea, eb), _point_segment(pb, ea, eb)),
                   np.minimum(_point_segment(ea, pa, pb), _point_segment(eb, pa, pb)))
    o1, o2 = _orient(pa, pb, ea), _orient(pa, pb, eb)
    o3, o4 = _orient(ea, eb, pa), _orient(ea, eb, pb)
    d[(o1 * o2 < 0) & (o3 * o4 < 0)] = 0.0
    # even-odd: does the segment start inside a polygon?
    py, px = pa[..., 1], pa[..., 0]
    ya, yb = ea[..., 1], eb[..., 1]
    spans = (ya > py) != (yb > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = ea[..., 0] + (py - ya) * (eb[..., 0] - ea[..., 0]) / (yb - ya)
    crossings = np.add.reduceat((spans & (px < x_cross)).astype(np.int32), starts, axis=1)
    dist = d.min(axis=1)
    dist[(crossings % 2 == 1).any(axis=1)] = 0.0
    return dist


def _point_segment(p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
                   ) -> NDArray[np.float64]:
    """Distance from points p to segments a-b (broadcast over leading axes; last axis = 2)."""
    abx, aby = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    apx, apy = p[..., 0] - a[..., 0], p[..., 1] - a[..., 1]
    den = np.maximum(abx * abx + aby * aby, 1e-300)
    t = np.clip((apx * abx + apy * aby) / den, 0.0, 1.0)
    return np.hypot(apx - t * abx, apy - t * aby)


def _box_gap(p: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
             ) -> NDArray[np.float64]:
    """Distance (K,) from points p (K, 2) to the box lo..hi (0 inside)."""
    gx = np.maximum(np.maximum(lo[0] - p[:, 0], p[:, 0] - hi[0]), 0.0)
    gy = np.maximum(np.maximum(lo[1] - p[:, 1], p[:, 1] - hi[1]), 0.0)
    return np.hypot(gx, gy)


def _orient(a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64]
            ) -> NDArray[np.float64]:
    return ((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
            - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))


class _Search:
    """The lattice graph, one multi-source Dijkstra, and string pulling for single paths."""

    def __init__(self, scenario: Scenario, world: WorldMap, pts: NDArray[np.float64],
                 step_m: float, margin_m: float):
        self.pts = pts
        self.step_m = step_m
        self.margin_m = margin_m
        self.safety = scenario.vehicle.safety_distance_m
        self.target = self.safety + margin_m
        self.exact = _Exact(scenario.obstacles)
        self.world = world
        sample = 0.5 * world.step_m
        # the map reads at most ~0.21 cells above the truth; samples miss at most half a spacing
        self.thr = self.target + 0.25 * world.step_m + 0.5 * sample
        self._lattice(scenario, sample)
        self.pt_clear = clearance(scenario.obstacles, pts).distance_m
        kept = self._edges(sample)
        prow, pcol, pw = self._join_points()
        n_nodes = len(self.node_xy) + len(pts)
        graph = lattice_graph([(self.lat_free, self.node_id, kept)], step_m, [],
                              (prow, pcol, pw), n_nodes)
        self.node_xy = np.vstack([self.node_xy, pts])
        src = len(self.node_xy) - len(pts) + np.arange(len(pts))
        n = len(pts)
        # the last point needs no run of its own: its row is the others' column, and path(i, j)
        # walks the tree of min(i, j)
        runs = max(1, n - 1)
        dist = np.full((n, n), np.inf)
        pred = np.empty((runs, n_nodes), dtype=np.int32)
        both_ways = undirected_rows(graph)
        for k in range(0, runs, _CHUNK_SOURCES):
            stop = min(runs, k + _CHUNK_SOURCES)
            d, p = dijkstra(both_ways, indices=src[k:stop], return_predecessors=True)
            dist[k:stop] = d[:, src]
            pred[k:stop] = p
        if n == 1:
            dist[0, 0] = 0.0
        self.pred = pred
        self.src = src
        dist = np.minimum(dist, dist.T)
        self.los = self._line_of_sight(dist)
        diff = pts[:, None, :] - pts[None, :, :]
        euclid = np.hypot(diff[..., 0], diff[..., 1])
        self.dist_m = np.where(self.los, euclid, dist)
        np.fill_diagonal(self.dist_m, 0.0)
        log.debug("geodesic: %d lattice nodes at %.2f m, %d edges, %d points",
                  len(self.node_xy) - n, step_m, graph.nnz - len(pw), n)

    # --- graph -------------------------------------------------------------------------------
    def _lattice(self, scenario: Scenario, sample: float) -> None:
        b = scenario.bounds
        h = self.step_m
        nx = int(math.floor(b.width_m / h)) + 1
        ny = int(math.floor(b.height_m / h)) + 1
        xs = b.x_min_m + (b.width_m - h * (nx - 1)) / 2 + h * np.arange(nx)
        ys = b.y_min_m + (b.height_m - h * (ny - 1)) / 2 + h * np.arange(ny)
        gx, gy = np.meshgrid(xs, ys)
        g = self.world.distance_m(np.column_stack([gx.ravel(), gy.ravel()])).reshape(ny, nx)
        free = g >= self.thr
        self.lat_shape = (ny, nx)
        self.lat_origin = (float(xs[0]), float(ys[0]))
        self.lat_g = g
        self.lat_free = free
        self.node_id = np.full((ny, nx), -1, dtype=np.int64)
        self.node_id[free] = np.arange(int(free.sum()))
        self.node_xy = np.column_stack([gx[free], gy[free]])

    def _edges(self, sample: float) -> NDArray[np.bool_]:
        """The kept lattice moves (``lattice.layer_moves``)."""
        return layer_moves(self.lat_free, self.lat_g, self.lat_origin, self.step_m,
                           MapSamples(self.world), self.thr, sample)

    def _join_points(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
        """Edges from each point to the free lattice nodes it sees (exact check, safety)."""
        def judge(k: int, p: NDArray[np.float64], ids: NDArray[np.int64], q: NDArray[np.float64],
                  dd: NDArray[np.float64]) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
            return self._segments_clear(p, q, self.safety), dd

        return lattice_joins(self.pts, self.pt_clear, self.thr, self.step_m, self.lat_origin,
                             self.lat_shape, [self.node_id], self.node_xy, judge)

    def _segments_clear(self, p: NDArray[np.float64], q: NDArray[np.float64], req_m: float
                        ) -> NDArray[np.bool_]:
        """For segments p -> q[k], whether each keeps ``req_m`` from the exact geometry."""
        a = np.broadcast_to(p, q.shape)
        return self.exact.distance_m(a, q, req_m + 1e-6) >= req_m

    def _line_of_sight(self, lattice_m: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(n, n) True where the straight segment stays as clear as its ends or the target.

        Judged on the map (an estimate; ``path`` checks exactly). Only pairs whose lattice
        distance is within the lattice's error of the straight line can be in line of sight.
        """
        n = len(self.pts)
        g_pts = self.world.distance_m(self.pts)
        los = np.eye(n, dtype=bool)
        spacing = max(self.world.step_m, 0.5 * self.step_m)  # an estimate: path() checks exactly
        ii, jj = np.triu_indices(n, 1)
        length = np.hypot(*(self.pts[jj] - self.pts[ii]).T)
        cand = lattice_m[ii, jj] <= 1.03 * length + 4.0 * self.step_m
        ii, jj, length = ii[cand], jj[cand], length[cand]
        order = np.argsort(length)
        ii, jj, length = ii[order], jj[order], length[order]
        for c in range(0, len(ii), 256):
            a, b = ii[c:c + 256], jj[c:c + 256]
            pa, pb = self.pts[a], self.pts[b]
            m = max(2, int(math.ceil(length[c:c + 256].max() / spacing)) + 1)
            t = np.linspace(0.0, 1.0, m)
            s = pa[:, None, :] + t[None, :, None] * (pb - pa)[:, None, :]
            d = self.world.distance_m(s.reshape(-1, 2)).reshape(len(a), m)
            req = np.minimum(self.thr, np.minimum(g_pts[a], g_pts[b]))
            ok = d.min(axis=1) >= req - 1e-9
            los[a, b] = ok
            los[b, a] = ok
        return los

    # --- single paths ------------------------------------------------------------------------
    def path(self, i: int, j: int) -> NDArray[np.float64]:
        pi, pj = self.pts[i], self.pts[j]
        if self.los[i, j] and self.exact.clear(pi, pj, self.safety):
            return np.array([pi, pj])
        nodes = [int(self.src[j])]
        pred = self.pred[i]
        while nodes[-1] != self.src[i]:
            nxt = int(pred[nodes[-1]])
            if nxt < 0:
                raise PlanningError(f"no path from point {i} {_xy(pi)} to point {j} {_xy(pj)}")
            nodes.append(nxt)
        nodes.reverse()
        poly = self.node_xy[nodes]
        is_pt = np.asarray(nodes) >= len(self.node_xy) - len(self.pts)
        clr = np.full(len(nodes), self.target)
        clr[is_pt] = np.minimum(self.target,
                                self.pt_clear[np.asarray(nodes)[is_pt] - self.src[0]])
        keep = self._pull(poly, clr)
        out = poly[keep]
        for a, b in zip(out[:-1], out[1:], strict=True):
            if not self.exact.clear(a, b, self.safety - 1e-9):
                raise PlanningError(f"path from point {i} {_xy(pi)} to point {j} {_xy(pj)} "
                                    f"comes closer than {self.safety:g} m to an obstacle "
                                    f"near {_xy((a + b) / 2)}")
        return out

    def _pull(self, poly: NDArray[np.float64], clr: NDArray[np.float64]) -> list[int]:
        """Indices of the vertices kept by greedy string pulling (galloping + bisection)."""
        def sees(a: int, k: int) -> bool:
            return self.exact.clear(poly[a], poly[k], min(clr[a], clr[k]) - 1e-9)

        return pull_string(len(poly) - 1, sees)
