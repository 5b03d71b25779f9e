"""Exact 3-D obstacle geometry: the signed distance from points to obstacle prisms.

An obstacle (``mission.core.geometry.Circle`` or ``Polygon``) with a ``height_m`` is the prism of
its footprint from the ground up to ``height_m``; without one it is unbounded (a wall to the sky,
the paper's 2-D case). The signed distance of a point (x, y, z) to a prism combines the exact
footprint distance ``d_xy`` (negative inside the footprint) with the vertical one
``d_z = z - height_m`` (negative below the top) as for any extrusion:

    d = min(max(d_xy, d_z), 0) + hypot(max(d_xy, 0), max(d_z, 0))

which is exact outside (the Euclidean distance to the nearest point of the prism) and inside (minus
the distance to the nearest face). The prism has no floor: a point below the ground inside a
footprint is inside (the ground is the altitude band's business, not the obstacles').

For an unbounded obstacle ``d_z = -inf`` and ``d = d_xy`` exactly, so in a 2-D scenario
``prism_clearance`` equals ``mission.core.geometry.clearance`` bit for bit. NaN is a failure, never
"far" (see ``mission.core.geometry``): a NaN coordinate or footprint distance gives a NaN distance,
and ``prism_clearance`` keeps a NaN from any obstacle. Since a prism lies inside its footprint's
infinite cylinder, ``d >= d_xy``: a judge may prune by footprint bounding boxes as in 2-D.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mission.core.geometry import Clearance, Obstacle, nearest_obstacle


def extrude(d_xy_m: NDArray[np.float64], z_m: NDArray[np.float64], top_m: float
            ) -> NDArray[np.float64]:
    """Signed distance (N,) to a prism from the footprint distance ``d_xy_m`` (N,), the heights
    ``z_m`` (N,) above the ground and the prism's top ``top_m`` (+inf: unbounded; then the result
    is ``d_xy_m`` itself).

    One height for all (``z_m`` a scalar, e.g. a level of the prism field) is one or two passes
    with the very numbers of the general form: at or below the top (``d_z <= 0``) the sum is
    ``max(d_xy, d_z) + 0`` (the hypot term is ``max(d_xy, 0)``, which the inside term cancels
    or is), above it ``hypot(max(d_xy, 0), d_z)`` (the inside term is 0).
    """
    if top_m == np.inf:
        return d_xy_m
    if np.ndim(z_m) == 0 and math.isfinite(float(z_m) - top_m):
        dz = float(z_m) - top_m
        if dz <= 0.0:
            out = np.maximum(d_xy_m, dz)
            out += 0.0  # -0.0 -> 0.0, as the general form's sum gives
            return out
        return np.hypot(np.maximum(d_xy_m, 0.0), dz)
    d_z = z_m - top_m
    inside = np.minimum(np.maximum(d_xy_m, d_z), 0.0)
    return inside + np.hypot(np.maximum(d_xy_m, 0.0), np.maximum(d_z, 0.0))


def prism_signed_distance(obstacle: Obstacle, pts_enu_m: ArrayLike) -> NDArray[np.float64]:
    """Signed distance (N,), m, from points (N, 3) ENU (z above the ground) to one obstacle's
    prism: positive outside, negative inside, NaN where undefined."""
    pts = _points(pts_enu_m)
    return extrude(obstacle.signed_distance(pts[:, :2]), pts[:, 2], obstacle.top_m)


def prism_clearance(obstacles: Sequence[Obstacle], pts_enu_m: ArrayLike) -> Clearance:
    """Signed distance of points (N, 3) ENU, m, to the nearest obstacle prism and which one.

    ``distance_m`` is +inf and ``obstacle_index`` -1 without obstacles. A NaN from any obstacle
    wins and ``obstacle_index`` names the first obstacle that gave it (as
    ``mission.core.geometry.clearance``, which this equals when every obstacle is unbounded).
    """
    return nearest_obstacle(obstacles, _points(pts_enu_m), lambda obs, chunk: extrude(
        obs.signed_distance(chunk[:, :2]), chunk[:, 2], obs.top_m))


def prism_distance(obstacles: Sequence[Obstacle], pts_enu_m: ArrayLike) -> NDArray[np.float64]:
    """Signed distance (N,), m, of points (N, 3) ENU to the nearest obstacle prism (+inf with
    none, NaN where one is undefined)."""
    return prism_clearance(obstacles, pts_enu_m).distance_m


def _points(pts_enu_m: ArrayLike) -> NDArray[np.float64]:
    pts = np.atleast_2d(np.asarray(pts_enu_m, dtype=float))
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points have shape {pts.shape}: need (N, 3) ENU metres")
    return pts
