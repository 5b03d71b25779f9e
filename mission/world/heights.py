"""The scenario's vertical facts as the planner reads them: obstacle tops, POI heights, the band.

One place for the 3-D fields of a scenario (``obstacles[].height_m``, ``pois[].z_m``,
``min_altitude_m``, ``max_altitude_m``; issue 16), so that the world map, the ordering and the
smooth path agree on them. A scenario without any of them is the paper's 2-D case: every obstacle
is unbounded (``top_m = inf``) and every POI sits at ``altitude_m``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mission.core.geometry import Obstacle
from mission.scenario.model import Scenario

DEFAULT_MIN_ALTITUDE_M = 2.0
DEFAULT_MAX_ALTITUDE_M = 50.0
BAND_MARGIN_M = 0.5
"""The ordering's paths stay this far inside the altitude band (room for the smooth curve)."""


def obstacle_top_m(obstacle: Obstacle) -> float:
    """Height of the obstacle's top above the ground, m (``inf``: unbounded, never overflown)."""
    h = getattr(obstacle, "height_m", None)
    return math.inf if h is None else float(h)


def obstacle_tops_m(scenario: Scenario) -> NDArray[np.float64]:
    """(n_obstacles,) tops, m; all ``inf`` in a 2-D scenario."""
    if not is_3d(scenario):
        return np.full(len(scenario.obstacles), math.inf)
    return np.array([obstacle_top_m(o) for o in scenario.obstacles], dtype=float)


def is_3d(scenario: Scenario) -> bool:
    """True when the scenario says anything vertical (an obstacle height or a POI height)."""
    flag = getattr(scenario, "is_3d", None)
    if flag is not None:
        return bool(flag)
    return (any(getattr(o, "height_m", None) is not None for o in scenario.obstacles)
            or any(getattr(p, "z_m", None) is not None for p in scenario.pois))


def band_m(scenario: Scenario) -> tuple[float, float]:
    """(min_altitude_m, max_altitude_m): the heights the path must stay between, m."""
    lo = getattr(scenario, "min_altitude_m", None)
    hi = getattr(scenario, "max_altitude_m", None)
    return (DEFAULT_MIN_ALTITUDE_M if lo is None else float(lo),
            DEFAULT_MAX_ALTITUDE_M if hi is None else float(hi))


def poi_z_m(scenario: Scenario) -> NDArray[np.float64]:
    """(n,) POI heights, m (``altitude_m`` where a POI gives none)."""
    out = []
    for p in scenario.pois:
        z = getattr(p, "z_m", None)
        out.append(scenario.altitude_m if z is None else float(z))
    return np.array(out, dtype=float)


def poi_xyz_m(scenario: Scenario) -> NDArray[np.float64]:
    """(n, 3) POI positions ENU, m."""
    return np.column_stack([scenario.poi_xy_m.reshape(-1, 2), poi_z_m(scenario)])


def blocking_obstacles(scenario: Scenario, margin_m: float) -> tuple[Obstacle, ...]:
    """The obstacles no path can overfly: all of them in 2-D; in 3-D the unbounded ones and those
    whose top plus ``vehicle.safety_distance_m`` and ``margin_m`` reaches above the band's top
    less ``BAND_MARGIN_M``."""
    if not is_3d(scenario):
        return tuple(scenario.obstacles)
    top = band_m(scenario)[1] - BAND_MARGIN_M
    need = scenario.vehicle.safety_distance_m + margin_m
    return tuple(o for o in scenario.obstacles if not obstacle_top_m(o) + need <= top)
