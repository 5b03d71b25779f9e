"""Test helper: a covering, collision-free dense path for a scenario without the optimiser.

Nearest-neighbour POI order from the start, geodesic legs (``mission.world.geodesic``, which keep
the safety distance), densified to 5 cm. Cached per scenario file: several test modules share it.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from mission.scenario.model import Scenario
from mission.smooth.verify import densify
from mission.world.geodesic import shortest_paths
from mission.world.geodesic3d import shortest_paths_3d

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def nearest_neighbour_order(start, pts) -> list[int]:
    left = list(range(len(pts)))
    cur = np.asarray(start, dtype=float)
    order = []
    while left:
        k = min(left, key=lambda i: float(np.hypot(*(pts[i] - cur))))
        order.append(k)
        left.remove(k)
        cur = pts[k]
    return order


def dense_path(scenario: Scenario) -> np.ndarray:
    """(N, 2) ENU m: start -> POIs (nearest neighbour) -> end, 5 cm spacing; (N, 3) for a 3-D
    scenario (the 3-D geodesic legs, start and end at altitude_m, POIs at their heights)."""
    pois = scenario.poi_xy_m
    order = nearest_neighbour_order(scenario.start_m, pois)
    if scenario.is_3d:
        z = scenario.altitude_m
        pts = np.vstack([[*scenario.start_m, z], scenario.poi_xyz_m[order],
                         [*scenario.end_m, z]])
        ps = shortest_paths_3d(scenario, pts)
    else:
        pts = np.vstack([scenario.start_m, pois[order], scenario.end_m])
        ps = shortest_paths(scenario, pts)
    legs = [ps.path(i, i + 1) for i in range(len(pts) - 1)]
    poly = np.vstack([legs[0]] + [leg[1:] for leg in legs[1:]])
    return densify(poly, 0.05)


@functools.cache
def bundled(name: str) -> tuple[Scenario, np.ndarray]:
    sc = Scenario.from_file(MISSIONS / name)
    xy = dense_path(sc)
    xy.setflags(write=False)
    return sc, xy
