"""The ordering's geodesic metric over 3-D free space: a layered lattice over the obstacle prisms.

Model (issue 16). The path flies at the cruise height ``altitude_m`` where nothing asks for
another. The lattice (as in 2-D, ``mission.world.geodesic``) has one layer at the cruise height
and one more per height class that can be overflown: at ``top + thr`` (``thr`` the clearance
``safety + margin`` plus the grid's allowance) when that is above cruise and below the band's
usable top; the raised layers exist only over and around low obstacles. A node is free where the
3-D field (``mission.world.prismfield``, conservative cover) clears ``thr`` at its height; level
edges are sampled on the field at their height, as in 2-D; vertical edges join the same cell on
neighbouring levels (clear when both ends are: a prism's distance never falls as z rises). Edges
cost their length, so the metric is the 2-D one at cruise with the option to climb over a low
obstacle for the climb and the descent: it is never longer than the same site with every
obstacle unbounded (that site's lattice is a subgraph of this one). Obstacles that reach above
the band are walls at every level.

Mission points sit at their own heights (POIs at ``z_m``; start and end at ``altitude_m``); they
join the lattice nodes around them (any level) by straight 3-D segments that clear the exact
prisms by the safety distance. Single paths are string-pulled in 3-D against the exact prisms
(``SegmentJudge``), which turns the lattice's staircase climbs into slopes.

The planar route at the points' own heights. Every footprint treated as a wall, the 2-D geodesic
(``mission.world.geodesic``: the same lattice, line of sight and string pulling as a 2-D
scenario) between the points' ``(x, y)`` can be flown with the height going linearly from one
point's ``z`` to the other's: it clears every prism because it clears every footprint, and it
stays in the band because both ends are. Its length is ``hypot(planar, dz)``. The metric is the
lesser of that and the layered lattice's, pair by pair, and ``path`` returns the route it took
(the planar one lifted). So two high POIs out of each other's sight are joined at their height,
not down to cruise and back; and the metric is never longer than the same site with every
obstacle unbounded, whose metric is exactly the planar one (``_walls_only``: a site where nothing
can be overflown runs only the planar search).

The two searches are independent until the layered lattice's first Dijkstra pass is done (it
reads the planar route only to search again the points that route leaves unjoined, and to skip
line-of-sight checks): on Linux the planar route is computed in a forked child meanwhile
(``mission.core.forkcall``; inline where a child cannot be used), the same numbers either way.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from mission.core.errors import PlanningError, ScenarioError
from mission.core.forkcall import ForkCall
from mission.core.prisms import prism_distance
from mission.scenario.model import Scenario
from mission.world.geodesic import (
    _TARGET_NODES,
    MARGIN_M,
    PathSet,
    _conservative_map,
    _lattice_step,
    _map_step,
    _Search,
    shortest_paths,
)
from mission.world.heights import BAND_MARGIN_M, band_m, blocking_obstacles, obstacle_tops_m
from mission.world.lattice import (
    OFFSETS,
    MapSamples,
    lattice_graph,
    lattice_joins,
    layer_moves,
    pull_string,
    undirected_rows,
)
from mission.world.prismfield import PrismField, height_classes
from mission.world.segmentjudge import TOL_M as _TOL_M
from mission.world.segmentjudge import SegmentJudge
from mission.world.worldmap import WorldMap

log = logging.getLogger(__name__)

_JOIN_TOL_M = 0.5  # the judge's tolerance for joining a point to the lattice (see _join_points)
_NEAR_K = 16  # the layered lattice reaches at least each point's 16 nearest neighbours ...
_NEAR_FACTOR = 3.0  # ... three times over (see search_radius_m)


def shortest_paths_3d(scenario: Scenario, points_m: ArrayLike, *, margin_m: float = MARGIN_M
                      ) -> PathSet:
    """Obstacle-aware 3-D shortest paths between every pair of ``points_m`` (n, 3) ENU m.

    The returned ``PathSet`` has (n, 3) points and (K, 3) paths. Raises ``PlanningError`` when two
    points cannot be joined (a POI walled in by tall obstacles is caught before, by
    ``mission.world.geodesic.check_reachable``).
    """
    pts = np.array(points_m, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise ScenarioError.at(scenario.source, "points_m", pts.shape, "must have shape (n, 3)")
    if not np.isfinite(pts).all():
        raise ScenarioError.at(scenario.source, "points_m", pts.tolist(), "must be finite")
    safety = scenario.vehicle.safety_distance_m
    if not scenario.obstacles:
        diff = pts[:, None, :] - pts[None, :, :]
        return PathSet(pts, np.sqrt((diff ** 2).sum(axis=-1)), safety, safety + margin_m, 0.0)
    dz = pts[:, None, 2] - pts[None, :, 2]
    if _walls_only(scenario, margin_m):
        # nothing can be overflown: the planar route at the points' heights is the metric (the
        # 2-D search, with its retries and errors)
        flat = shortest_paths(scenario, pts[:, :2], margin_m=margin_m,
                              search_class=_Planar)
        assert flat._search is not None
        dist = np.hypot(flat.dist_m, dz)
        both = _Routes(pts, flat._search, None, np.ones(dist.shape, dtype=bool))
        return PathSet(pts, dist, safety, flat.clearance_m, flat.lattice_step_m, both)
    # the planar route: the first search of the 2-D metric (the walls site's, number for number),
    # in a forked child (mission.core.forkcall) while this process builds the layered lattice and
    # runs its first pass, which read nothing of the planar route; its map is built here first
    # (the child's part is the longer one: substation 0.23 s against 0.15 s)
    step2 = _lattice_step(scenario, _TARGET_NODES)
    world2 = _conservative_map(scenario, _map_step(scenario, step2 / 4))
    with ForkCall(planar_route, scenario, world2, pts[:, :2], step2, margin_m) as planar_call:
        # the layered lattice, for the overflights (the planar route has the 2-D lattice's
        # accuracy): the 2-D lattice's node count over all its levels together
        tops = tuple(top for top, _ in height_classes(obstacle_tops_m(scenario)))
        n_levels = len(levels_m(scenario.altitude_m, tops, safety + margin_m,
                                band_m(scenario)[1] - BAND_MARGIN_M))
        step = _lattice_step(scenario, int(_TARGET_NODES / n_levels))
        search = _Search3d.begin(scenario, pts, step, margin_m)
        planar = planar_call.result()
    flat_m = np.hypot(planar.dist_m, dz)
    search.finish(flat_m, planar.los)
    if np.isinf(np.minimum(search.dist_m, flat_m)).any() and margin_m > 0:
        log.info("geodesic 3-D: some points are not joined with a %.2f m margin; retrying "
                 "without", margin_m)
        search = _Search3d(scenario, pts, step, 0.0, flat_m, planar.los)
    dist = np.minimum(search.dist_m, flat_m)
    if np.isinf(dist).any():
        i, j = np.argwhere(np.isinf(dist))[0]
        raise PlanningError(f"no collision-free 3-D path from point {i} {_xyz(pts[i])} to point "
                            f"{j} {_xyz(pts[j])} on a {step:.2f} m lattice keeping {safety:g} m "
                            "(vehicle.safety_distance_m) from the obstacle prisms")
    both = _Routes(pts, planar, search, flat_m <= search.dist_m)
    return PathSet(pts, dist, safety, safety + min(search.margin_m, planar.margin_m), step, both)


def planar_route(scenario: Scenario, world: WorldMap, pts_m: NDArray[np.float64],
                 step_m: float, margin_m: float) -> _Planar:
    """The planar route's search between the points ``pts_m`` (n, 2) ENU m on a lattice of
    ``step_m`` over ``world`` (the conservative map); it keeps only what ``path`` reads
    (``_Planar.keep_routes``: 2.1 MB pickled for the substation, 1.5 ms to dump and load; with
    the map it was 4.3 MB), so it crosses from a forked child cheaply."""
    return _Planar(scenario, world, pts_m, step_m, margin_m).keep_routes()


class _Planar(_Search):
    """The 2-D search of the planar route, line of sight looked for between near points only
    (``search_radius_m``; a far pair keeps its lattice distance, a tour joins near points)."""

    def keep_routes(self) -> _Planar:
        """Drop what only the search's construction read (the map, the lattice's grids):
        ``dist_m``, ``los`` and ``path`` stay as they were."""
        del self.world, self.lat_g, self.lat_free, self.node_id
        return self

    def _line_of_sight(self, lattice_m: NDArray[np.float64]) -> NDArray[np.bool_]:
        pts = self.pts
        far = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)) > \
            search_radius_m(pts)
        return super()._line_of_sight(np.where(far, np.inf, lattice_m))


def _walls_only(scenario: Scenario, margin_m: float) -> bool:
    """True when no obstacle can be overflown: each one reaches above the band's usable top
    (``heights.blocking_obstacles``) or is unbounded."""
    return len(blocking_obstacles(scenario, margin_m)) == len(scenario.obstacles)


class _Routes:
    """Per pair, the route the metric took: the planar route lifted to the points' heights
    (``planar[i, j]``) or the layered lattice's 3-D route."""

    def __init__(self, pts: NDArray[np.float64], flat: _Search, layered: _Search3d | None,
                 planar: NDArray[np.bool_]):
        self.pts = pts
        self.flat = flat
        self.layered = layered
        self.planar = planar

    def path(self, i: int, j: int) -> NDArray[np.float64]:
        if self.planar[i, j] or self.layered is None:
            return lift(self.flat.path(i, j), float(self.pts[i, 2]), float(self.pts[j, 2]))
        return self.layered.path(i, j)


def lift(poly_m: NDArray[np.float64], z0_m: float, z1_m: float) -> NDArray[np.float64]:
    """A planar polyline (K, 2) as (K, 3), its height going linearly in planar arc length from
    ``z0_m`` to ``z1_m``."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(poly_m, axis=0).T))])
    f = s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, len(s))
    return np.column_stack([poly_m, z0_m + (z1_m - z0_m) * f])


class _Search3d:
    """The 2.5-D lattice, one multi-source Dijkstra, and 3-D string pulling.

    ``_Search3d(scenario, pts, step_m, margin_m, flat_m, skip_los)`` is the whole search; or in
    two steps, :meth:`begin` (the lattice and the Dijkstra pass to the near points, which read
    nothing of the planar route) and :meth:`finish` with the planar route's ``flat_m`` and
    ``skip_los`` (the points it left unjoined searched again, then line of sight): the same
    numbers, the planar route computed meanwhile.
    """

    def __init__(self, scenario: Scenario, pts: NDArray[np.float64], step_m: float,
                 margin_m: float, flat_m: NDArray[np.float64] | None = None,
                 skip_los: NDArray[np.bool_] | None = None):
        self._begin(scenario, pts, step_m, margin_m, near_only=flat_m is not None)
        self.finish(flat_m, skip_los)

    @classmethod
    def begin(cls, scenario: Scenario, pts: NDArray[np.float64], step_m: float,
              margin_m: float) -> _Search3d:
        """The lattice and its first Dijkstra pass, as for a search with a planar route (to the
        near points only); :meth:`finish` it with that route."""
        search = cls.__new__(cls)
        search._begin(scenario, pts, step_m, margin_m, near_only=True)
        return search

    def _begin(self, scenario: Scenario, pts: NDArray[np.float64], step_m: float,
               margin_m: float, *, near_only: bool) -> None:
        self.pts = pts
        self.step_m = step_m
        self.margin_m = margin_m
        self.safety = scenario.vehicle.safety_distance_m
        self.obstacles = scenario.obstacles
        self.judge = SegmentJudge(scenario)
        self.pt_clear = prism_distance(self.obstacles, pts)
        field = PrismField.build(scenario, step_m=_map_step(scenario, step_m / 4), cover=True)
        self.field = field
        self.footprints = WorldMap.build(scenario, step_m=field.step_m, cover=True)
        sample = 0.5 * field.step_m
        self.target = self.safety + margin_m
        self.thr = self.target + 0.25 * field.step_m + 0.5 * sample
        z_top = band_m(scenario)[1] - BAND_MARGIN_M
        reach = step_m * max(math.hypot(dx, dy) for dx, dy in OFFSETS)
        # the lattice over the bounds (as in 2-D), one layer per level
        b = scenario.bounds
        h = step_m
        nx = int(math.floor(b.width_m / h)) + 1
        ny = int(math.floor(b.height_m / h)) + 1
        xs = b.x_min_m + (b.width_m - h * (nx - 1)) / 2 + h * np.arange(nx)
        ys = b.y_min_m + (b.height_m - h * (ny - 1)) / 2 + h * np.arange(ny)
        gx, gy = np.meshgrid(xs, ys)
        xy = np.column_stack([gx.ravel(), gy.ravel()])
        self.levels_m = levels_m(scenario.altitude_m, field.tops_m, self.thr, z_top)
        low = [(w, top) for w, top in zip(field.maps, field.tops_m, strict=True)
               if top + self.thr <= z_top]
        self.lat_shape = (ny, nx)
        self.lat_origin = (float(xs[0]), float(ys[0]))
        self.lat_g: list[NDArray[np.float64]] = []
        self.lat_free: list[NDArray[np.bool_]] = []
        self.node_id: list[NDArray[np.int64]] = []
        nodes = []
        count = 0
        # values far above thr never decide anything: cap them (and skip classes far below)
        self.level_maps = [field.level_map(z, cap_m=self.thr + 4.0 * reach)
                           for z in self.levels_m]
        for k, z in enumerate(self.levels_m):
            g = self.level_maps[k].distance_m(xy)
            free = g >= self.thr
            if k > 0:
                # a raised layer only where it is for: over and around the obstacles it is the
                # lowest level to clear (the ones below are overflown by the lower layers)
                near = np.zeros(len(xy), dtype=bool)
                for w, top in low:
                    if self.levels_m[k - 1] + 1e-9 < top + self.thr <= z + 1e-9:
                        near |= w.distance_m(xy) < self.thr + 2.0 * reach
                free &= near
            ids = np.full(len(xy), -1, dtype=np.int64)
            ids[free] = count + np.arange(int(free.sum()))
            count += int(free.sum())
            self.lat_g.append(g.reshape(ny, nx))
            self.lat_free.append(free.reshape(ny, nx))
            self.node_id.append(ids.reshape(ny, nx))
            nodes.append(np.column_stack([xy[free], np.full(int(free.sum()), z)]))
        node_xyz = np.vstack(nodes)
        self.node_xyz = node_xyz
        # a lower bound of each node's exact clearance: its map value less a cell (the cover
        # map's bias and the bilinear lookup's error of a 1-Lipschitz field are below that)
        self.node_clear = np.concatenate([g.ravel()[f.ravel()] for g, f in
                                          zip(self.lat_g, self.lat_free, strict=True)])
        self.node_clear -= field.step_m
        kept = self._edges(sample)
        prow, pcol, pw = self._join_points()
        n_nodes = len(node_xyz) + len(pts)
        rises = [z - self.levels_m[k - 1] for k, z in enumerate(self.levels_m) if k > 0]
        graph = lattice_graph(list(zip(self.lat_free, self.node_id, kept, strict=True)), step_m,
                              rises, (prow, pcol, pw), n_nodes)
        self.node_xyz = np.vstack([node_xyz, pts])
        self.src = len(node_xyz) + np.arange(len(pts))
        n = len(pts)
        runs = max(1, n - 1)
        dist = np.full((n, n), np.inf)
        self.pred = np.empty((runs, n_nodes), dtype=np.int32)
        # with a planar route for every pair, the lattice need only reach the near points (a
        # tour's legs join near points; far pairs keep the planar route)
        limit = search_radius_m(pts) if near_only else np.inf
        self._graph = undirected_rows(graph)
        self._limit = limit
        self._dist = self._dijkstra(np.arange(runs), dist, limit)
        self._counts = (len(node_xyz), graph.nnz - len(pw))

    def _dijkstra(self, todo: NDArray[np.int64], dist: NDArray[np.float64], limit: float
                  ) -> NDArray[np.float64]:
        """``dist`` (n, n) with the rows ``todo`` (and their predecessors) searched again up to
        ``limit`` m, made symmetric."""
        for k in range(0, len(todo), 32):
            rows_k = todo[k:k + 32]
            d, p = dijkstra(self._graph, indices=self.src[rows_k],
                            return_predecessors=True, limit=limit)
            dist[rows_k] = d[:, self.src]
            self.pred[rows_k] = p
        if len(self.pts) == 1:
            dist[0, 0] = 0.0
        return np.minimum(dist, dist.T)

    def finish(self, flat_m: NDArray[np.float64] | None = None,
               skip_los: NDArray[np.bool_] | None = None) -> _Search3d:
        """The search's ``dist_m`` and ``los`` once the planar route is known (``flat_m``: its
        lengths (n, n) m; ``skip_los``: its line of sight (n, n); both None for a search without
        one, ``_Search3d(...)`` with no ``flat_m``)."""
        pts, dist, limit = self.pts, self._dist, self._limit
        runs = len(self.pred)
        if flat_m is not None and math.isfinite(limit):
            # a point joined to others by no planar route (ringed by low obstacles): all of it
            lost = np.isinf(np.minimum(dist, flat_m))[:runs].any(axis=1)
            if lost.any():
                dist = self._dijkstra(np.flatnonzero(lost), dist, np.inf)
        del self._graph, self._dist, self._limit
        self.los = self._line_of_sight(dist, skip_los)
        diff = pts[:, None, :] - pts[None, :, :]
        euclid = np.sqrt((diff ** 2).sum(axis=-1))
        self.dist_m = np.where(self.los, euclid, dist)
        np.fill_diagonal(self.dist_m, 0.0)
        (n_nodes, n_edges), self._counts = self._counts, (0, 0)
        log.debug("geodesic 3-D: %d nodes on %d level(s) at %.2f m, %d edges, %d points",
                  n_nodes, len(self.levels_m), self.step_m, n_edges, len(pts))
        return self

    def _edges(self, sample: float) -> list[NDArray[np.bool_]]:
        """Per level, the kept level moves (``lattice.layer_moves``: samples on the 3-D field at
        the level's height); the vertical edges between neighbouring levels are every cell free
        on both (clear when both ends are: the distance to a prism never falls as z rises)."""
        return [layer_moves(free, g, self.lat_origin, self.step_m, MapSamples(level), self.thr,
                            sample)
                for free, g, level in zip(self.lat_free, self.lat_g, self.level_maps,
                                          strict=True)]

    def _join_points(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
        """Edges from each point to the lattice nodes it sees in 3-D (exact, safety)."""
        clear = self.pt_clear

        def judge(k: int, p: NDArray[np.float64], ids: NDArray[np.int64], q: NDArray[np.float64],
                  dd: NDArray[np.float64]) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
            # the balls around both ends that keep the safety distance cover the segment: clear
            # without a look; the others are judged exactly
            length = np.linalg.norm(q - p, axis=1)
            ok = length <= (max(0.0, clear[k] - self.safety)
                            + np.maximum(0.0, self.node_clear[ids] - self.safety))
            # a join need not graze the limit: judged to _JOIN_TOL_M first, exactly only if
            # that leaves none
            for tol in (_JOIN_TOL_M, _TOL_M):
                look = np.flatnonzero(~ok)
                if len(look) == 0 or (ok.any() and tol < _JOIN_TOL_M):
                    break
                ok[look] = self.judge.clear(np.broadcast_to(p, (len(look), 3)), q[look],
                                            self.safety, tol, exact=True)
            return ok, length

        return lattice_joins(self.pts, clear, self.thr, self.step_m, self.lat_origin,
                             self.lat_shape, list(self.node_id), self.node_xyz, judge)

    def _line_of_sight(self, lattice_m: NDArray[np.float64],
                       skip: NDArray[np.bool_] | None = None) -> NDArray[np.bool_]:
        """(n, n) True where the straight 3-D segment clears the prisms (an estimate; ``path``
        checks exactly) as much as its ends or the target. Pairs ``skip`` marks (in planar line
        of sight: the planar route is that segment already) are not looked at.

        Each segment is sampled on one 2-D map: the highest level at or below its lowest point
        (the distance to a prism never falls as z rises, so that map is a lower bound along the
        whole segment), or every footprint (the 2-D walls) when it dips below the cruise level.
        """
        n = len(self.pts)
        g_pts = self.field.distance_m(self.pts)
        maps = [self.footprints, *self.level_maps]
        levels = np.asarray(self.levels_m)
        los = np.eye(n, dtype=bool)
        spacing = max(self.field.step_m, 0.5 * self.step_m)
        ii, jj = np.triu_indices(n, 1)
        length = np.linalg.norm(self.pts[jj] - self.pts[ii], axis=1)
        cand = lattice_m[ii, jj] <= 1.03 * length + 4.0 * self.step_m
        if skip is not None:
            cand &= ~skip[ii, jj]
        ii, jj, length = ii[cand], jj[cand], length[cand]
        order = np.argsort(length)  # chunks of like lengths: like sample counts
        ii, jj, length = ii[order], jj[order], length[order]
        for c in range(0, len(ii), 256):
            a, b = ii[c:c + 256], jj[c:c + 256]
            pa, pb = self.pts[a], self.pts[b]
            m = max(2, int(math.ceil(length[c:c + 256].max() / spacing)) + 1)
            t = np.linspace(0.0, 1.0, m)
            s = pa[:, None, :] + t[None, :, None] * (pb - pa)[:, None, :]
            which = np.searchsorted(levels, np.minimum(pa[:, 2], pb[:, 2]) + 1e-9, side="right")
            d = np.empty((len(a), m))
            for k in np.unique(which):
                rows = which == k
                d[rows] = maps[k].distance_m(s[rows, :, :2].reshape(-1, 2)).reshape(-1, m)
            req = np.minimum(self.thr, np.minimum(g_pts[a], g_pts[b]))
            ok = d.min(axis=1) >= req - 1e-9
            los[a, b] = ok
            los[b, a] = ok
        return los

    def path(self, i: int, j: int) -> NDArray[np.float64]:
        pi, pj = self.pts[i], self.pts[j]
        if self.los[i, j] and self.judge.clear(pi, pj, self.safety)[0]:
            return np.array([pi, pj])
        # i's tree, or j's when i's near-only search stopped short of j and j's was searched
        # again without a limit (``finish``: dist_m[i, j] is then j's)
        root, leaf = i, j
        if self.pred[i][self.src[j]] < 0 and j < len(self.pred):
            root, leaf = j, i
        nodes = [int(self.src[leaf])]
        pred = self.pred[root]
        while nodes[-1] != self.src[root]:
            nxt = int(pred[nodes[-1]])
            if nxt < 0:
                raise PlanningError(f"no path from point {i} {_xyz(pi)} to point {j} {_xyz(pj)}")
            nodes.append(nxt)
        if root == i:
            nodes.reverse()
        poly = self.node_xyz[nodes]
        ends = self.pt_clear[[i, j]]
        keep = self._pull(poly, np.minimum(self.target, ends))
        out = poly[keep]
        ok = self.judge.clear(out[:-1], out[1:], self.safety - 1e-9, exact=True)
        if not ok.all():
            k = int(np.flatnonzero(~ok)[0])
            raise PlanningError(f"3-D path from point {i} {_xyz(pi)} to point {j} {_xyz(pj)} "
                                f"comes closer than {self.safety:g} m to an obstacle near "
                                f"{_xyz((out[k] + out[k + 1]) / 2)}")
        return out

    def _pull(self, poly: NDArray[np.float64], ends_m: NDArray[np.float64]) -> list[int]:
        """Greedy string pulling (galloping + bisection) against the exact prisms, keeping
        ``target`` (safety + margin), or as much as the end points ``ends_m`` (2,) have."""
        k_last = len(poly) - 1

        def sees(a: int, k: int) -> bool:
            req = self.target
            if a == 0:
                req = min(req, float(ends_m[0]))
            if k == k_last:
                req = min(req, float(ends_m[1]))
            return bool(self.judge.clear(poly[a], poly[k], max(self.safety, req - 1e-9))[0])

        return pull_string(k_last, sees)


def search_radius_m(pts_m: NDArray[np.float64]) -> float:
    """The layered lattice's Dijkstra limit, m: ``_NEAR_FACTOR`` times the 95th percentile of
    the points' distance to their ``_NEAR_K``-th nearest neighbour (inf for few points)."""
    if len(pts_m) <= _NEAR_K + 1:
        return math.inf
    d, _ = cKDTree(pts_m).query(pts_m, k=_NEAR_K + 1)
    return _NEAR_FACTOR * float(np.percentile(d[:, -1], 95))


def levels_m(cruise_m: float, tops_m: tuple[float, ...], clear_m: float, z_top_m: float,
             merge_m: float = 1.0) -> tuple[float, ...]:
    """The lattice's flight levels, m: the cruise height, then ``top + clear_m`` of each height
    class that is above cruise and can be overflown below ``z_top_m``; heights within
    ``merge_m`` of a level's lowest merge into it (it takes the highest: conservative)."""
    ups = sorted(t + clear_m for t in tops_m
                 if math.isfinite(t) and cruise_m < t + clear_m <= z_top_m)
    out = [cruise_m]
    start = math.inf  # the lowest height merged into the last level
    for z in ups:
        if len(out) > 1 and z - start < merge_m:
            out[-1] = z
        else:
            out.append(z)
            start = z
    return tuple(out)


def _xyz(p: ArrayLike) -> tuple[float, float, float]:
    q = np.asarray(p, dtype=float)
    return (round(float(q[0]), 2), round(float(q[1]), 2), round(float(q[2]), 2))
