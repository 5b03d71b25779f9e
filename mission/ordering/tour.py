"""Tour lengths and the paper's route cost (eq. 2), for open paths and closed tours.

A *path* is a sequence of node indices visited in order (an open path with fixed first and last
node); a *tour* is closed (it returns from the last node to the first). The paper's cost of a
route S is C(S) = sum_i d(s_i, s_i+1) * E_f + d(s_i, s_i+1) * T_f (Section II-A, eq. 2), i.e. the
length times (E_f + T_f): the energy and time factors weight every metre alike.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import numpy as np

from mission.core.errors import MissionError


class OrderingError(MissionError, ValueError):
    """An ordering input is unusable: a bad distance matrix, solver name or option."""


def path_length(dist: np.ndarray, path: np.ndarray) -> float:
    """Length of the open path ``path (k,)`` (node indices) under ``dist (n, n)``."""
    p = np.asarray(path, dtype=np.int64)
    if len(p) < 2:
        return 0.0
    return float(np.sum(dist[p[:-1], p[1:]]))


def tour_length(dist: np.ndarray, tour: np.ndarray) -> float:
    """Length of the closed tour ``tour (k,)``, including the edge back to ``tour[0]``."""
    t = np.asarray(tour, dtype=np.int64)
    if len(t) < 2:
        return 0.0
    return float(np.sum(dist[t, np.roll(t, -1)]))


def route_cost(length_m: float, energy_factor: float, time_factor: float) -> float:
    """The paper's cost C (eq. 2) of a route of length ``length_m``: d * E_f + d * T_f summed."""
    return float(length_m * energy_factor + length_m * time_factor)


def euclidean_matrix(xy_m: np.ndarray) -> np.ndarray:
    """Straight-line distances (n, n) float64 in metres between points ``xy_m (n, 2)`` ENU (or
    (n, 3): 3-D distances)."""
    p = np.asarray(xy_m, dtype=np.float64)
    diff = p[:, None, :] - p[None, :, :]
    if p.shape[-1] == 3:
        return np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    return np.hypot(diff[..., 0], diff[..., 1])


def check_matrix(dist: np.ndarray, what: str = "distance matrix") -> np.ndarray:
    """A contiguous float64 copy of a square, finite, non-negative matrix, made symmetric.

    An asymmetric input (a geodesic solver's rounding) is replaced by the mean of it and its
    transpose; the local search assumes symmetry.
    """
    d = np.asarray(dist, dtype=np.float64)
    if d.ndim != 2 or d.shape[0] != d.shape[1]:
        raise OrderingError(f"{what}: shape {d.shape}: must be square (n, n)")
    if not np.all(np.isfinite(d)):
        i, j = np.argwhere(~np.isfinite(d))[0]
        raise OrderingError(f"{what}[{i}, {j}] = {d[i, j]}: must be finite")
    if np.any(d < 0):
        i, j = np.argwhere(d < 0)[0]
        raise OrderingError(f"{what}[{i}, {j}] = {d[i, j]}: must be >= 0")
    if not np.array_equal(d, d.T):
        d = 0.5 * (d + d.T)
    return np.ascontiguousarray(d)


class ProgressLog:
    """Progress of a long solver run: the caller's callback every time, an INFO log line at
    most every ``every_s`` seconds (so short runs stay quiet and long ones show they live).

    Called as ``ticker(fraction_done, best_length)``; the callback receives
    ``progress(fraction_done, best_length_m=best_length)``.
    """

    def __init__(self, logger: logging.Logger, what: str,
                 progress: Callable[..., None] | None = None, every_s: float = 2.0):
        self.logger = logger
        self.what = what
        self.progress = progress
        self.every_s = every_s
        self.t0 = time.perf_counter()
        self.last = self.t0

    def __call__(self, fraction: float, best_length: float) -> None:
        frac = min(1.0, max(0.0, float(fraction)))
        if self.progress is not None:
            self.progress(frac, best_length_m=float(best_length))
        now = time.perf_counter()
        if now - self.last >= self.every_s:
            self.last = now
            self.logger.info("%s: %3.0f %% after %.1f s, best %.6g", self.what, 100 * frac,
                             now - self.t0, best_length)
