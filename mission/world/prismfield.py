"""The 3-D world map: signed distance to obstacle prisms, from one 2-D EDT per height class.

An obstacle with a top ``h`` (``obstacles[].height_m``) is the prism ``footprint x [0, h]``; one
without is unbounded. The distance from ``(x, y, z)`` to one prism follows from the footprint's
signed 2-D distance ``d2`` (the paper's EDT, ``mission.world.worldmap``) in closed form:

- ``d2 >= 0`` and ``z <= h``: ``d2`` (beside the prism);
- ``d2 >= 0`` and ``z > h``: ``hypot(d2, z - h)`` (beside and above: the top edge);
- ``d2 < 0``: ``max(d2, z - h)`` (inside: the nearer face; above the footprint: ``z - h``).

For obstacles that share a top the distance to their union is the same formula on the union's
2-D field (the formula is increasing in ``d2``), so one 2-D map per distinct top suffices and the
field is exact in ``z`` (no vertical discretisation at all) and as exact as the 2-D EDT across.

Why not a voxel EDT over the band: at the default 0.25 m step a 100 m x 100 m site and a 2-50 m
band is 400 x 400 x 192 = 31 M voxels (250 MB of float64, and ``distance_transform_edt`` needs
several times that in scratch), against ``n_classes x 160,000`` cells here; and a voxel grid reads
a top to within a voxel, this field exactly. ``bench/plan3d.py`` prints both sizes.

Memory bound: at most ``MAX_CLASSES`` height classes besides the unbounded one; when a site has
more distinct tops, the closest ones are merged upwards (an obstacle is then mapped as tall as
the tallest of its class: conservative). Each class map is a ``WorldMap`` on the same grid, so it
obeys ``planner.max_grid_cells`` as the 2-D map does.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mission.core.geometry import Obstacle
from mission.core.prisms import extrude
from mission.scenario.model import Scenario
from mission.world.gridcells import GridCells
from mission.world.heights import obstacle_tops_m
from mission.world.worldmap import WorldMap

log = logging.getLogger(__name__)

MAX_CLASSES = 8
"""Most height classes mapped (besides the unbounded obstacles)."""
CAP_M = 8.0
"""Default ``cap_m``: beyond this from every footprint the field reads the footprint distance."""


@dataclass(frozen=True, eq=False)
class PrismField:
    """Signed 3-D distance (m) to the obstacle prisms of a scenario.

    Attributes
    ----------
    maps : one 2-D ``WorldMap`` per height class (all on the same grid).
    tops_m : (n_classes,) the class tops, m (``inf`` for the unbounded class).
    members : per class, the indices of its obstacles in ``scenario.obstacles``.
    footprints : the 2-D map of every footprint (None with a single class): where it reads at
        least ``cap_m`` the field returns it, a lower bound of the prism distance that is itself
        at least ``cap_m`` (no obstacle is nearer), and skips the classes. Planning only needs
        exact values near obstacles; ``cap_m = inf`` is exact everywhere.
    cap_m : see ``footprints``.
    """

    maps: tuple[WorldMap, ...]
    tops_m: tuple[float, ...]
    members: tuple[tuple[int, ...], ...]
    footprints: WorldMap | None = None
    cap_m: float = CAP_M

    @classmethod
    def build(cls, scenario: Scenario, *, step_m: float | None = None, cover: bool = False,
              max_classes: int = MAX_CLASSES, cap_m: float = CAP_M) -> PrismField:
        """One 2-D map per height class of ``scenario.obstacles`` (see the module docstring)."""
        classes = height_classes(obstacle_tops_m(scenario), max_classes)
        if not classes:
            empty = WorldMap.build(scenario, step_m=step_m, cover=cover)
            return cls((empty,), (math.inf,), ((),))
        maps, tops, members = [], [], []
        for top, idx in classes:
            obs: tuple[Obstacle, ...] = tuple(scenario.obstacles[k] for k in idx)
            maps.append(WorldMap.build(scenario, step_m=step_m, cover=cover, obstacles=obs))
            tops.append(top)
            members.append(tuple(idx))
        log.debug("prism field: %d height class(es), tops %s m", len(maps),
                  ", ".join(f"{t:g}" for t in tops))
        feet = (WorldMap.build(scenario, step_m=step_m, cover=cover)
                if len(maps) > 1 and math.isfinite(cap_m) else None)
        return cls(tuple(maps), tuple(tops), tuple(members), feet, float(cap_m))

    @property
    def step_m(self) -> float:
        return self.maps[0].step_m

    @property
    def cells(self) -> int:
        """Cells held over all classes (the memory bound: ``cells * 9`` bytes)."""
        return sum(m.sdf_m.size for m in self.maps)

    def distance_m(self, pts_m: ArrayLike) -> NDArray[np.float64]:
        """Signed distance (N,) at points (N, 3) ENU, m (z above the ground)."""
        return FieldLookup(self, pts_m).distance_m

    def level_map(self, z_m: float, *, cap_m: float = math.inf) -> WorldMap:
        """The field at the height ``z_m`` as one 2-D map (the classes' grids combined cell by
        cell; its bilinear lookup is within the grid's error of ``distance_m`` at that height).

        ``cap_m``: the map reads ``min(distance, cap_m)``; classes whose top is more than
        ``cap_m`` below ``z_m`` are skipped (they are at least that far).

        The classes the height is above (their distance a hypot, the costly part) come last,
        nearest top first, each only where it can lower the minimum so far: its distance is at
        least ``max(d2, z - top)`` (a faithfully rounded hypot is at least its larger leg), so
        elsewhere the minimum keeps its value. The same numbers as taking every class
        everywhere (the minimum's order does not matter).
        """
        z = float(z_m)
        sdf = np.full(self.maps[0].shape, cap_m)
        above = []
        for world, top in zip(self.maps, self.tops_m, strict=True):
            if z - top >= cap_m:
                continue
            if math.isinf(top):
                np.minimum(sdf, world.sdf_m, out=sdf)
            elif z - top > 0.0:
                above.append((z - top, world, top))
            else:  # at or below the top: one pass (extrude's form for one height)
                np.minimum(sdf, extrude(world.sdf_m, z, top), out=sdf)
        flat = sdf.ravel()
        for dz, world, top in sorted(above, key=lambda c: c[0]):
            d2 = world.sdf_m.ravel()
            may = np.flatnonzero(~(np.maximum(d2, dz) >= flat))  # NaN: may
            flat[may] = np.minimum(flat[may], extrude(d2[may], z, top))
        if not np.isfinite(sdf).all():
            sdf = np.where(np.isfinite(sdf), sdf, self.maps[0].far_m)
        occ = sdf <= 0.0
        first = self.maps[0]
        return WorldMap._frozen(first.step_m, first.x0_m, first.y0_m, occ, sdf, first.far_m,
                                first.cover)

    @property
    def dim(self) -> int:
        """3: it measures points (N, 3): the prisms in 3-D."""
        return 3

    def distance_and_gradient(self, pts_m: ArrayLike
                              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Signed distance (N,) and its gradient (N, 3) at points (N, 3) ENU, m.

        The gradient is that of the nearest class's closed form (the 2-D part from the bilinear
        interpolant of its map).
        """
        look = FieldLookup(self, pts_m)
        return look.distance_m, look.gradient()

    def lookup(self, pts_m: ArrayLike) -> FieldLookup:
        """The lookup at points (N, 3) ENU, m: its distance now, its gradient when asked
        (:meth:`FieldLookup.gradient`), the numbers of :meth:`distance_and_gradient`. For a
        caller that may not need the gradient: the optimiser asks for it only at the steps the
        solver accepts."""
        return FieldLookup(self, pts_m)

    @cached_property
    def _stack(self) -> NDArray[np.float64]:
        """(ny * nx, n_classes) the class maps' cells, flat, a cell's classes side by side (one
        contiguous gather per corner serves every class)."""
        # the classes as (C, ny * nx), then one transposing copy: numpy's blocked transpose
        # writes it a third faster than stacking the columns one by one
        classes = np.array([m.sdf_m for m in self.maps]).reshape(len(self.maps), -1)
        return np.ascontiguousarray(classes.T)

    @cached_property
    def _tops(self) -> NDArray[np.float64]:
        """(n_classes,) the class tops, m."""
        return np.asarray(self.tops_m, dtype=float)


class FieldLookup:
    """One lookup of a :class:`PrismField` at points (N, 3) ENU, m.

    ``distance_m`` (N,) is computed at once; :meth:`gradient` (N, 3) when first asked, from the
    cells and class values the distance was read from (the numbers of
    ``PrismField.distance_and_gradient``). Far from every footprint (at least ``cap_m``) the
    field reads the footprint map and skips the classes; a point with a NaN/inf coordinate reads
    NaN.
    """

    def __init__(self, field: PrismField, pts_m: ArrayLike) -> None:
        p = np.asarray(pts_m, dtype=float).reshape(-1, 3)
        cells = GridCells(field.maps[0], p[:, :2])
        self._cells = cells
        self._near: NDArray[np.int64] | None = None  # None: every point reads the classes
        self._classes: _ClassValues | None = None
        if field.footprints is None:
            self._classes = _ClassValues(field, cells, p[:, 2])
            best = self._classes.distance_m
        else:
            self._feet = cells.corners(field.footprints.sdf_m.ravel())
            best = cells.value(self._feet)
            self._far = far = best >= field.cap_m
            self._near = near = np.flatnonzero(~far)
            if len(near):
                self._classes = _ClassValues(field, cells.subset(near), p[near, 2])
                best[near] = self._classes.distance_m
        if cells.bad.any():
            fin = np.isfinite(p)
            nan = ~(fin[:, 0] & fin[:, 1] & fin[:, 2])
        else:  # finite cell coordinates: x and y are finite
            nan = ~np.isfinite(p[:, 2])
        self._nan = nan if nan.any() else None
        if self._nan is not None:
            best[nan] = np.nan
        self.distance_m: NDArray[np.float64] = best
        self._gradient: NDArray[np.float64] | None = None

    def gradient(self) -> NDArray[np.float64]:
        """(N, 3) the gradient of ``distance_m`` (computed once; do not modify it)."""
        if self._gradient is None:
            self._gradient = self._compute_gradient()
        return self._gradient

    def _compute_gradient(self) -> NDArray[np.float64]:
        near, cells, classes = self._near, self._cells, self._classes
        if near is None:
            assert classes is not None
            grad = classes.gradient()
        else:
            grad = np.zeros((len(self.distance_m), 3))
            if len(near) < len(grad):  # the footprint's gradient where it is the answer
                feet = self._feet
                if len(near):
                    idx = np.flatnonzero(self._far)
                    grad[idx, :2] = cells.subset(idx).gradient(tuple(c[idx] for c in feet))
                else:
                    grad[:, :2] = cells.gradient(feet)
            if classes is not None:
                grad[near] = classes.gradient()
        if self._nan is not None:
            grad[self._nan] = np.nan
        return grad


class _ClassValues:
    """The nearest class's closed form at the points of ``cells`` (heights ``z_m`` (N,)):
    ``distance_m`` (N,) now, :meth:`gradient` (N, 3) of the nearest class (the first of equals)
    on demand.

    Every class's 2-D value comes from one gather of the stacked maps at the shared cell
    indices; the gradient only for the class that wins at each point.
    """

    def __init__(self, field: PrismField, cells: GridCells, z_m: NDArray[np.float64]) -> None:
        corners = cells.corners(field._stack)
        d2 = cells.value(corners, columns=True)  # (N, C)
        tops = field._tops
        n, m = d2.shape
        dz = np.repeat(z_m, m).reshape(n, m)
        dz -= tops  # -inf for the unbounded class
        # inside a footprint the nearer face: max(d2, dz); beside and above: the top edge
        d = np.where(d2 < 0, np.maximum(d2, dz), d2)
        np.hypot(d2, dz, out=d, where=(dz > 0) & (d2 >= 0))
        win = np.argmin(d, axis=1)
        self._flat = flat = np.arange(len(d)) * d.shape[1] + win
        self.distance_m: NDArray[np.float64] = d.take(flat)
        self._cells, self._corners, self._d2, self._z_m = cells, corners, d2, z_m
        self._top_m = tops[win]

    def gradient(self) -> NDArray[np.float64]:
        flat = self._flat
        mine = tuple(c.take(flat) for c in self._corners)
        return prism_gradient(self._d2.take(flat), self._cells.gradient(mine), self._z_m,
                              self._top_m)


def prism_gradient(d2_m: NDArray[np.float64], grad2: NDArray[np.float64], z_m: NDArray[np.float64],
                   top_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """The gradient (N, 3) of :func:`prism_distance` (the same numbers), with one top per point
    ``top_m`` (N,), without the distance: the prism field's lookup needs only this."""
    dz = z_m - top_m
    above = dz > 0
    corner = above & (d2_m >= 0)
    top_face = (d2_m < 0) & (dz > d2_m)
    g = np.zeros((len(d2_m), 3))
    g[:, :2] = grad2
    if corner.any():
        r = np.hypot(d2_m[corner], dz[corner])
        safe = np.maximum(r, 1e-12)
        g[corner, :2] = grad2[corner] * (d2_m[corner] / safe)[:, None]
        g[corner, 2] = dz[corner] / safe
    if top_face.any():
        g[top_face] = (0.0, 0.0, 1.0)
    return g


def prism_distance(d2_m: NDArray[np.float64], grad2: NDArray[np.float64], z_m: NDArray[np.float64],
                   top_m: float | NDArray[np.float64]
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Signed distance (N,) and gradient (N, 3) to a prism of top ``top_m`` (a float, or (N,)
    one per point; ``inf``: unbounded, the footprint's own) from its footprint's signed 2-D
    distance ``d2_m`` (N,) and gradient ``grad2`` (N, 2) at heights ``z_m`` (N,)."""
    n = len(d2_m)
    g = np.zeros((n, 3))
    g[:, :2] = grad2
    dz = z_m - top_m  # -inf under an unbounded top: neither above nor on the top face
    d = np.array(d2_m, dtype=float)
    above = dz > 0
    corner = above & (d2_m >= 0)
    r = np.hypot(d2_m[corner], dz[corner])
    d[corner] = r
    safe = np.maximum(r, 1e-12)
    g[corner, :2] = grad2[corner] * (d2_m[corner] / safe)[:, None]
    g[corner, 2] = dz[corner] / safe
    inside = d2_m < 0
    top_face = inside & (dz > d2_m)
    d[top_face] = dz[top_face]
    g[top_face] = (0.0, 0.0, 1.0)
    return d, g


def height_classes(tops_m: NDArray[np.float64], max_classes: int = MAX_CLASSES
                   ) -> list[tuple[float, list[int]]]:
    """Group obstacle indices by top: ``[(top_m, [indices]), ...]`` (``inf`` = unbounded).

    At most ``max_classes`` finite tops: the two adjacent classes with the smallest gap merge
    into the higher one until they fit (an obstacle is never mapped lower than it is).
    """
    tops = np.asarray(tops_m, dtype=float)
    if len(tops) == 0:
        return []
    finite = sorted(set(float(t) for t in tops if math.isfinite(t)))
    levels = [[t] for t in finite]
    while len(levels) > max(1, max_classes):
        gaps = [levels[k + 1][0] - levels[k][-1] for k in range(len(levels) - 1)]
        k = int(np.argmin(gaps))
        levels[k:k + 2] = [levels[k] + levels[k + 1]]
    out: list[tuple[float, list[int]]] = []
    for group in levels:
        top = group[-1]
        idx = [i for i, t in enumerate(tops) if math.isfinite(t) and group[0] <= t <= top]
        out.append((top, idx))
    unbounded = [i for i, t in enumerate(tops) if not math.isfinite(t)]
    if unbounded:
        out.append((math.inf, unbounded))
    return out


def distance_field(scenario: Scenario, world: WorldMap | None = None) -> WorldMap | PrismField:
    """The field the smooth-path optimiser measures clearance in: the prisms for a 3-D scenario,
    else the 2-D ``world`` map (built if not given)."""
    if scenario.is_3d:
        return PrismField.build(scenario)
    return world if world is not None else WorldMap.build(scenario)
