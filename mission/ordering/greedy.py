"""The nearest-neighbour route: a fast, deterministic stand-in for the ordering stage.

Greedy order from the start (the closest unvisited POI by geodesic distance next), then the end,
with the geodesic legs between them: what the smooth-path and timing stages need from an order
(``legs``, ``poi_index_order``), for tests and benchmarks that exercise those stages on many
sites without paying for the memetic solver.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mission.scenario.model import Scenario
from mission.world.geodesic import shortest_paths


@dataclass(frozen=True)
class GreedyRoute:
    """``legs``: the (k, 2) geodesic polylines start -> POIs -> end [m, ENU];
    ``poi_index_order``: the POIs' indices in visiting order."""

    legs: list[np.ndarray]
    poi_index_order: np.ndarray


def nearest_neighbour_route(scenario: Scenario) -> GreedyRoute:
    """The greedy route of ``scenario`` (ties: the lower POI index)."""
    pts = np.vstack([scenario.start_m, scenario.poi_xy_m, scenario.end_m])
    paths = shortest_paths(scenario, pts)
    n = len(scenario.pois)
    left, cur, order = list(range(1, n + 1)), 0, []
    while left:
        nxt = min(left, key=lambda k: paths.dist_m[cur, k])
        order.append(nxt)
        left.remove(nxt)
        cur = nxt
    seq = [0, *order, n + 1]
    legs = [paths.path(a, b) for a, b in zip(seq[:-1], seq[1:], strict=True)]
    return GreedyRoute(legs=legs, poi_index_order=np.array(order, dtype=int) - 1)
