"""The ordering stage: a scenario's POIs -> the visiting order, its length, cost and legs.

Nodes are numbered ``0`` = start, ``1..n`` = the POIs in file order, ``n + 1`` = end (open
routes only). A closed scenario (no ``end``) is a closed tour from ``start``; an open one is a
path with fixed ends, solved as the closed tour whose edge end -> start is fixed.

Distances are straight lines (``metric = "euclidean"``, the paper's choice; no grid is built) or
obstacle-aware shortest paths around the obstacles inflated by the safety distance
(``"geodesic"``, ``mission.world.geodesic.shortest_paths``). ``"auto"`` is geodesic exactly when the
scenario has obstacles. A 3-D scenario (issue 16) orders over 3-D points with the 2.5-D metric of
``mission.world.geodesic3d`` (over low obstacles when that is shorter); its legs are (K, 3).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from mission.core.errors import ScenarioError
from mission.ordering.memetic import MemeticConfig, solve_closed
from mission.ordering.paper_ga import PaperGaConfig, solve_paper_ga
from mission.ordering.tour import check_matrix, euclidean_matrix, path_length, route_cost
from mission.scenario.model import Scenario
from mission.world.geodesic import shortest_paths
from mission.world.geodesic3d import shortest_paths_3d
from mission.world.heights import is_3d, poi_xyz_m

log = logging.getLogger(__name__)

SOLVERS = ("memetic", "paper-ga")
METRICS = ("auto", "euclidean", "geodesic")


@dataclass(frozen=True, eq=False)
class OrderResult:
    """The visiting order and what the next stage needs from it.

    Attributes
    ----------
    order_ids : POI ids in visiting order (start and end excluded).
    poi_index_order : (n,) int64 indices into ``scenario.pois`` in visiting order.
    node_path : (n + 2,) int64 the full route over nodes 0 = start, 1..n = POIs, n + 1 = end;
        for a closed tour the last entry is 0 again.
    tour_length_m : route length start -> POIs -> end (or back to start), m, under ``metric``.
    cost : the paper's eq. 2 cost, ``tour_length_m * (energy_factor + time_factor)``.
    time_s : wall time of the ordering (distances and solver), s.
    solver : "memetic" or "paper-ga".
    metric : "euclidean" or "geodesic" (never "auto").
    legs : n + 1 polylines (K, 2) ENU m ((K, 3) in 3-D), start -> first POI, ..., last POI ->
        end (or start): the geodesic paths, or the two end points for straight lines.
    dist_m : (m, m) the node distance matrix used, m.
    """

    order_ids: tuple[str, ...]
    poi_index_order: np.ndarray
    node_path: np.ndarray
    tour_length_m: float
    cost: float
    time_s: float
    solver: str
    metric: str
    legs: tuple[np.ndarray, ...] = field(repr=False)
    dist_m: np.ndarray = field(repr=False)


def resolve_metric(scenario: Scenario, metric: str | None = None) -> str:
    """``metric`` (or the scenario's ``planner.metric``) with "auto" resolved."""
    m = metric or scenario.planner.metric
    if m not in METRICS:
        raise ScenarioError.at(scenario.source, "planner.metric", m,
                               f"must be one of {', '.join(METRICS)}")
    if m == "auto":
        return "geodesic" if scenario.obstacles else "euclidean"
    return m


def route_points_m(scenario: Scenario) -> np.ndarray:
    """The node points (m, 2) ENU m: start, the POIs, then end unless the route is closed.

    In a 3-D scenario (m, 3): start and end at ``altitude_m``, each POI at its own height.
    """
    if is_3d(scenario):
        z = scenario.altitude_m
        pts = [np.array([[*scenario.start_m, z]]), poi_xyz_m(scenario).reshape(-1, 3)]
        if not scenario.closed:
            pts.append(np.array([[*scenario.end_m, z]]))
        return np.vstack(pts)
    pts = [np.asarray(scenario.start_m, dtype=float)[None, :], scenario.poi_xy_m.reshape(-1, 2)]
    if not scenario.closed:
        pts.append(np.asarray(scenario.end_m, dtype=float)[None, :])
    return np.vstack(pts)


def order_pois(scenario: Scenario, *, solver: str | None = None, metric: str | None = None,
               progress: Callable[..., None] | None = None,
               memetic: MemeticConfig | None = None,
               solve: Callable[..., np.ndarray] | None = None) -> OrderResult:
    """Order the scenario's POIs: start -> every POI once -> end (or back to start).

    Parameters
    ----------
    scenario : a validated scenario; ``planner.seed``, ``solver``, ``metric`` and the ``ga_*``
        fields are used.
    solver : "memetic" (default) or "paper-ga"; overrides ``planner.solver``.
    metric : "auto", "euclidean" or "geodesic"; overrides ``planner.metric``.
    progress : optional callback, called as ``progress(fraction_done, best_length_m=...)``.
    memetic : the memetic solver's budget (``MemeticConfig()`` by default).
    solve : what runs the memetic solve, with ``mission.ordering.memetic.solve_closed``'s
        arguments and result (the default); e.g. ``mission.ordering.kernelhost.KernelHost``'s,
        which solves in a process that loaded the compiled kernels meanwhile (the same tour).

    Raises
    ------
    ScenarioError : a bad solver or metric name, a POI that cannot be reached.
    """
    t0 = time.perf_counter()
    pc = scenario.planner
    name = solver or pc.solver
    if name not in SOLVERS:
        raise ScenarioError.at(scenario.source, "planner.solver", name,
                               f"must be one of {', '.join(SOLVERS)}")
    how = resolve_metric(scenario, metric)
    pts = route_points_m(scenario)
    n = len(scenario.pois)
    end = 0 if scenario.closed else n + 1
    paths = None
    if how == "geodesic":
        paths = shortest_paths_3d(scenario, pts) if is_3d(scenario) else shortest_paths(scenario,
                                                                                        pts)
        raw = np.asarray(paths.dist_m, dtype=float)
        _check_reached(scenario, raw)
    else:
        raw = euclidean_matrix(pts)
    dist = check_matrix(raw, "distance matrix")
    t_dist = time.perf_counter() - t0
    if name == "memetic":
        memetic_solve = solve or solve_closed
        if scenario.closed:
            tour = memetic_solve(dist, seed=pc.seed, config=memetic, progress=progress)
            node_path = np.append(tour, 0)
        else:
            node_path = memetic_solve(dist, seed=pc.seed, fix_a=end, fix_b=0, config=memetic,
                                      progress=progress)
    else:
        cfg = PaperGaConfig(population=pc.ga_population, generations=pc.ga_generations,
                            selection=pc.ga_selection, mutation_rate=pc.ga_mutation_rate)
        node_path = solve_paper_ga(dist, 0, end, seed=pc.seed, config=cfg, progress=progress)
    node_path = np.asarray(node_path, dtype=np.int64)
    length = path_length(dist, node_path)
    pairs = [(int(a), int(b)) for a, b in zip(node_path[:-1], node_path[1:], strict=True)]
    if paths is not None:
        legs = tuple(paths.path(a, b) for a, b in pairs)
    else:
        legs = tuple(pts[[a, b]].copy() for a, b in pairs)
    idx = node_path[1:-1] - 1
    ids = scenario.poi_ids
    dt = time.perf_counter() - t0
    log.info("ordered %d POIs with %s (%s): %.1f m in %.3f s (distances %.3f s)", n, name, how,
             length, dt, t_dist)
    return OrderResult(order_ids=tuple(ids[i] for i in idx), poi_index_order=idx,
                       node_path=node_path, tour_length_m=length,
                       cost=route_cost(length, pc.energy_factor, pc.time_factor), time_s=dt,
                       solver=name, metric=how, legs=legs, dist_m=dist)


def _check_reached(scenario: Scenario, dist: np.ndarray) -> None:
    bad = np.flatnonzero(~np.isfinite(dist[0]))
    if len(bad):
        k = int(bad[0])
        n = len(scenario.pois)
        if 1 <= k <= n:
            raise ScenarioError.at(scenario.source, f"pois[{k - 1}]", scenario.pois[k - 1].id,
                                   "cannot be reached from start around the obstacles")
        raise ScenarioError.at(scenario.source, "end", list(scenario.end_m),
                               "cannot be reached from start around the obstacles")
