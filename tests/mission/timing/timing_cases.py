"""Shared cases for the timing tests: a small open scenario, an analytic figure-eight curve and
the plain sequential sweep the capped one is held to."""

from __future__ import annotations

import numpy as np

from mission.scenario.model import Scenario


def scenario(**vehicle) -> Scenario:
    """One POI on an obstacle-free 200 x 200 m site at 8 m; ``vehicle`` fields as keywords."""
    d = {"name": "t", "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
         "bounds": {"x_min_m": -100, "x_max_m": 100, "y_min_m": -100, "y_max_m": 100},
         "altitude_m": 8.0, "start": {"x_m": 0, "y_m": 0},
         "pois": [{"id": "A", "x_m": 20, "y_m": 5, "radius_m": 6}], "vehicle": vehicle}
    return Scenario.from_dict(d, "t.json")


def figure_eight(size_m: float):
    """A lemniscate of Gerono scaled to ``size_m``: x = a sin(2 pi u), y = a sin(4 pi u) / 2,
    as ``f(u, order)`` for ``ArcLengthPath.from_curve``."""
    def f(u, k):
        u = np.asarray(u, dtype=float)
        w1, w2 = 2 * np.pi, 4 * np.pi
        d = [np.sin, np.cos, lambda x: -np.sin(x), lambda x: -np.cos(x)][k]
        return size_m * np.column_stack([w1**k * d(w1 * u), 0.5 * w2**k * d(w2 * u)])
    return f


def plain_sweep(cap2: np.ndarray, reach) -> np.ndarray:
    """``v[0] = cap2[0]``, ``v[i + 1] = min(cap2[i + 1], reach(i, v[i]))``, one step at a time."""
    v = cap2.tolist()
    for i in range(len(v) - 1):
        v[i + 1] = min(v[i + 1], reach(i, v[i]))
    return np.array(v)
