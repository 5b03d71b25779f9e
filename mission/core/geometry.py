"""Exact obstacle geometry (circles and polygons in the ENU plane): the judge of every plan.

An obstacle is a footprint here; its ``height_m`` makes it a prism (``mission.core.prisms`` measures
in 3-D). The functions of this module measure footprints only, as if every obstacle were unbounded.

Signed distance: positive outside an obstacle, negative inside, in metres. The occupancy grid and
its distance transform (``worldmap``) are for optimisation; this module is for verification.

NaN means "unknown", never "far away". A shape with a non-finite coordinate has a NaN distance;
``clearance`` keeps a NaN from any obstacle (``np.minimum``'s rule, not ``<``'s, which would let
the obstacle drop out), and every judge built on it (scenario placement, the world map,
``mission.smooth.verify``, the flight report, simlink's collision check) treats NaN as a failure:
write ``not d >= limit``, never ``d < limit``. Scenario validation
(``mission.scenario.polygon_check``) keeps degenerate polygons out in the first place; a zero-length
edge, which once made a polygon's distance NaN everywhere, is measured as the point it is.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

_CHUNK = 65536


@dataclass(frozen=True)
class Circle:
    """A circular obstacle: ``center_m`` (x, y) ENU, ``radius_m`` > 0; the prism from the ground
    to ``height_m`` (None: unbounded, never overflown)."""

    id: str
    center_m: tuple[float, float]
    radius_m: float
    height_m: float | None = None

    @property
    def top_m(self) -> float:
        """The prism's top above the ground, m (+inf when unbounded)."""
        return float("inf") if self.height_m is None else float(self.height_m)

    def signed_distance(self, pts_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """Signed distance (N,) from points (N, 2)."""
        d = pts_m - np.asarray(self.center_m)
        return np.hypot(d[:, 0], d[:, 1]) - self.radius_m

    def bbox_m(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max)."""
        cx, cy = self.center_m
        r = self.radius_m
        return (cx - r, cy - r, cx + r, cy + r)


@dataclass(frozen=True)
class Polygon:
    """A simple polygon obstacle: ``vertices_m`` ((x, y), ...) ENU, either winding, not closed;
    the prism from the ground to ``height_m`` (None: unbounded, never overflown)."""

    id: str
    vertices_m: tuple[tuple[float, float], ...]
    height_m: float | None = None

    @property
    def top_m(self) -> float:
        """The prism's top above the ground, m (+inf when unbounded)."""
        return float("inf") if self.height_m is None else float(self.height_m)

    def signed_distance(self, pts_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """Signed distance (N,) from points (N, 2): distance to the boundary, negative inside.

        The nearest point of each edge ``a + t (b - a)``, ``t`` clipped to [0, 1], and an
        even-odd crossing test. The edges' arrays are built once per polygon (``_edges``: the
        polygon is immutable); a call is then some thirty array operations on (K, N) operands
        (the export's thinning measures short legs, hundreds of calls a plan)."""
        e = self._edges()
        # edges along the rows, points along the columns: (K, N) operands, each row a
        # contiguous run of points (the (N, K) layout's inner loops ran over the K edges only)
        px = pts_m[:, 0][None, :]
        py = pts_m[:, 1][None, :]
        ax, ay, abx, aby = e.a_x, e.a_y, e.ab_x, e.ab_y
        # t = (p - a) . ab / |ab|^2 (the numbers of an einsum over the (N, K, 2) offsets, but
        # for the sign of a zero), clipped to [0, 1] (np.clip's values but for the sign of a
        # zero), which the squares below do not see
        t = px - ax
        t *= abx
        ty = py - ay
        ty *= aby
        t += ty
        t /= e.ab2
        np.maximum(t, 0.0, out=t)
        np.minimum(t, 1.0, out=t)
        # |p - (a + t ab)| per axis: the numbers np.linalg.norm gives (sqrt of dx^2 + dy^2),
        # without its (N, K, 2) temporaries
        dx = abx * t
        dx += ax
        np.subtract(px, dx, out=dx)
        dy = t
        dy *= aby
        dy += ay
        np.subtract(py, dy, out=dy)
        dx *= dx
        dy *= dy
        dx += dy
        dist = np.sqrt(np.minimum.reduce(dx, axis=0))
        # even-odd crossing test
        crosses = (ay > py) != (e.b_y > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_int = py - ay
            x_int *= abx
            x_int /= aby
            x_int += ax
        crosses &= px < x_int
        inside = np.logical_xor.reduce(crosses, axis=0)
        return np.negative(dist, out=dist, where=inside)

    def _edges(self) -> _Edges:
        """The edge arrays of ``signed_distance``, built at the first call and kept."""
        e = self.__dict__.get("_edge_arrays")
        if e is None:
            e = _Edges.of(self.vertices_m)
            object.__setattr__(self, "_edge_arrays", e)
        return e

    def bbox_m(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max); NaN if a vertex is."""
        v = np.asarray(self.vertices_m, dtype=float)
        return (float(v[:, 0].min()), float(v[:, 1].min()),
                float(v[:, 0].max()), float(v[:, 1].max()))

    def area_m2(self) -> float:
        """Unsigned area (shoelace)."""
        v = np.asarray(self.vertices_m)
        x, y = v[:, 0], v[:, 1]
        return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2)


@dataclass(frozen=True, eq=False)
class _Edges:
    """A polygon's edges ``a -> b`` (K of them, the last back to the first) as
    ``Polygon.signed_distance`` reads them, each a (K, 1) column to broadcast against a (1, N)
    row of points: ``a_x``, ``a_y``, ``b_y``, ``ab = b - a`` (``ab_x``, ``ab_y``) and ``ab2 =
    |ab|^2``, +inf for a zero-length edge (its nearest point is then ``a``: t = 0)."""

    ab2: NDArray[np.float64]
    a_x: NDArray[np.float64]
    a_y: NDArray[np.float64]
    b_y: NDArray[np.float64]
    ab_x: NDArray[np.float64]
    ab_y: NDArray[np.float64]

    @classmethod
    def of(cls, vertices_m: tuple[tuple[float, float], ...]) -> _Edges:
        a = np.asarray(vertices_m, dtype=float)
        b = np.roll(a, -1, axis=0)
        ab = b - a
        ab2 = np.einsum("ij,ij->i", ab, ab)
        ab2 = np.where(ab2 > 0.0, ab2, np.inf)
        cols = [np.ascontiguousarray(c)[:, None] for c in (ab2, a[:, 0], a[:, 1], b[:, 1],
                                                           ab[:, 0], ab[:, 1])]
        for c in cols:
            c.setflags(write=False)
        return cls(*cols)


Obstacle = Circle | Polygon


@dataclass(frozen=True)
class Clearance:
    """Per-point clearance to the nearest obstacle."""

    distance_m: NDArray[np.float64]  # (N,) signed; +inf where there are no obstacles; NaN where
    #: an obstacle's distance is undefined (a failure for every judge)
    obstacle_index: NDArray[np.int64]  # (N,) index into the obstacle tuple (of the first NaN
    #: one where the distance is NaN); -1 where none


def clearance(obstacles: tuple[Obstacle, ...] | list[Obstacle], pts_m: ArrayLike) -> Clearance:
    """Signed distance of points (N, 2) to the nearest of ``obstacles`` and which one it is.

    A NaN from any obstacle wins (NaN means unknown: a judge must fail it, see the module
    docstring), and ``obstacle_index`` then names the first obstacle that gave it.
    """
    pts = np.atleast_2d(np.asarray(pts_m, dtype=float))[:, :2]
    return nearest_obstacle(obstacles, pts, lambda obs, chunk: obs.signed_distance(chunk))


def nearest_obstacle(obstacles: Sequence[Obstacle], pts: NDArray[np.float64],
                     distance: Callable[[Obstacle, NDArray[np.float64]], NDArray[np.float64]]
                     ) -> Clearance:
    """The nearest of ``obstacles`` to each row of ``pts`` by ``distance(obstacle, rows)``,
    in chunks of rows (bounded memory); a NaN wins (unknown is a failure, never far) and
    ``obstacle_index`` then names the first obstacle that gave it."""
    n = len(pts)
    best = np.full(n, np.inf)
    which = np.full(n, -1, dtype=np.int64)
    for start in range(0, n, _CHUNK):
        chunk = pts[start:start + _CHUNK]
        b = best[start:start + _CHUNK]
        w = which[start:start + _CHUNK]
        for k, obs in enumerate(obstacles):
            d = distance(obs, chunk)
            better = (d < b) | (np.isnan(d) & ~np.isnan(b))
            b[better] = d[better]
            w[better] = k
    return Clearance(best, which)


def signed_distance(obstacles: tuple[Obstacle, ...] | list[Obstacle], pts_m: ArrayLike
                    ) -> NDArray[np.float64]:
    """Signed distance (N,) of points (N, 2) to the nearest obstacle (+inf with none, NaN where
    one is undefined)."""
    return clearance(obstacles, pts_m).distance_m


def box_is_finite(box: tuple[float, float, float, float]) -> bool:
    """True if a bounding box (``bbox_m()``) is finite: a judge that prunes by box must look at an
    obstacle with a non-finite box everywhere (its distance is NaN: a failure), never skip it."""
    return all(np.isfinite(box))


def segment_samples(a_m: ArrayLike, b_m: ArrayLike, spacing_m: float = 0.05) -> NDArray[np.float64]:
    """Points (M, 2) along the straight segment a->b, both ends included, at most ``spacing_m``
    apart."""
    a = np.asarray(a_m, dtype=float)[:2]
    b = np.asarray(b_m, dtype=float)[:2]
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / spacing_m)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return a + t * (b - a)
