"""The world map: an occupancy grid of the obstacles and its signed Euclidean distance transform.

This is the paper's Algorithm 2 ("Obstacle Map"): a binary grid ``bw`` of the site at step
``lambda`` (``planner.grid_step_m``), a cell marked occupied when its centre lies in an obstacle,
then ``EDT = lambda * bwdist(bw)``. We compute the transform with
``scipy.ndimage.distance_transform_edt`` and make it **signed** (negative inside obstacles) so that
an optimiser has a gradient that leads out of an obstacle. The grid is for optimisation;
``mission.core.geometry`` (exact circles and polygons) is the judge of every plan.

Half-cell bias. ``bwdist`` measures from a cell centre to the nearest *occupied cell centre*, and
the obstacle's edge lies somewhere between the last occupied and the first free centre. The raw
transform therefore reads about half a cell too far outside (and too deep inside). We subtract
``step_m / 2`` on both sides: ``sdf = step * (edt_free - 1/2)`` in free cells and ``-step *
(edt_occupied - 1/2)`` in occupied ones, so the zero level runs halfway between occupied and free
centres and the field changes by one step per cell across an edge (gradient magnitude ~1).

``cover=True`` rasterises conservatively instead: a cell is occupied when its square touches the
obstacle (circles: exactly, in the max-norm; polygons: centre within ``step * sqrt(2) / 2`` of
the polygon, slightly generous at the cell's corners), so obstacles thinner than a cell cannot
slip between centres and the field never reads more than ~0.21 cells above the true distance.
The geodesic stage uses that form.

A NaN distance is occupied, never free: a cell whose centre's distance to an obstacle is NaN is
marked, and an obstacle with a non-finite bounding box marks the whole grid (with a warning).
Validation keeps such shapes out of scenarios; this is the map's own guard.

Memory bound: a grid larger than ``planner.max_grid_cells`` is coarsened (a warning names the new
step; ``grid_spec`` tells the size without allocating). Grids above ``_TILE**2`` cells get their
transform tile by tile with a ``_HALO`` of context, bounding the scratch memory; the field is then
exact up to the halo's distance from an edge and clamped beyond. With no obstacles the map is a
small constant field and costs nothing.

Repeated builds. A plan maps the same obstacles on the same grid more than once (the prism
field's footprints are the 2-D map; every height class shares the grid with the footprints), so
``build`` keeps its last maps (``_MEMO_CELLS`` cells in all) and each obstacle's raster window per
grid (``_RASTER_CELLS``): a repeated build returns the kept map, and an obstacle already rasterised
on a grid is ORed in from its window. Both give the very numbers a fresh build gives
(``forget_built_maps`` empties them).
"""

from __future__ import annotations

import logging
import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt, find_objects, label

from mission.core.errors import ScenarioError
from mission.core.geometry import Circle, Obstacle, box_is_finite
from mission.scenario.model import Scenario
from mission.world.gridcells import GridCells

log = logging.getLogger(__name__)

_NO_OBSTACLE_CELLS = 32  # cells along the longer side of the map when there is nothing to map
_TILE = 1536  # grids above TILE**2 cells get their distance transform tile by tile
_SCRATCH_VALUES = 4_000_000  # temporaries per chunk of the polygon test (~32 MB)
_EIGHT = np.ones((3, 3), dtype=bool)
_HALO = 192  # cells of context around each tile: exact up to this distance, clamped beyond
_MEMO_CELLS = 3_000_000  # the maps kept for a repeated build (~27 MB)
_RASTER_CELLS = 8_000_000  # the obstacles' raster windows kept (bool, ~8 MB)


@dataclass(frozen=True, eq=False)
class WorldMap:
    """A signed distance field of the obstacles on a regular grid (ENU, metres).

    Attributes
    ----------
    step_m : grid step (cell size), m.
    x0_m, y0_m : ENU position of the centre of cell ``[0, 0]``, m.
    occupied : (ny, nx) bool, row = y index, column = x index; True where the cell is occupied.
    sdf_m : (ny, nx) float, signed distance of each cell centre to the nearest obstacle, m
        (negative inside). With no obstacles it is the constant ``far_m``.
    far_m : the distance reported where no obstacle is near (no obstacles at all), m.
    cover : True if cells touching an obstacle were marked (conservative), False for the
        paper's centre-inside rule.
    """

    step_m: float
    x0_m: float
    y0_m: float
    occupied: NDArray[np.bool_]
    sdf_m: NDArray[np.float64]
    far_m: float
    cover: bool = False

    # --- construction ------------------------------------------------------------------------
    @classmethod
    def build(cls, scenario: Scenario, *, step_m: float | None = None, pad_m: float | None = None,
              cover: bool = False, obstacles: tuple[Obstacle, ...] | None = None) -> WorldMap:
        """Rasterise ``scenario.obstacles`` over ``scenario.bounds`` and take the signed EDT.

        Parameters
        ----------
        scenario : the validated scenario.
        step_m : grid step, m; default ``scenario.planner.grid_step_m``. Coarsened (with a
            warning) if the grid would exceed ``scenario.planner.max_grid_cells``.
        pad_m : margin added around the bounds, m; default ``2 + vehicle.safety_distance_m``.
        cover : mark every cell the obstacle touches (conservative) instead of only cells whose
            centre is inside (the paper's rule).
        obstacles : map these instead of ``scenario.obstacles`` (on the same grid, which
            ``scenario`` decides); the 3-D field maps each height class on its own.
        """
        spec = grid_spec(scenario, step_m=step_m, pad_m=pad_m)
        mapped = scenario.obstacles if obstacles is None else tuple(obstacles)
        step, nx, ny, x0, y0, far = spec.step_m, spec.nx, spec.ny, spec.x0_m, spec.y0_m, spec.far_m
        if not mapped:
            occ = np.zeros((ny, nx), dtype=bool)
            sdf = np.full((ny, nx), far)
            return cls._frozen(step, x0, y0, occ, sdf, far, cover)
        grid = (step, nx, ny, x0, y0, far, cover)
        # a map with an obstacle that cannot be located is not kept (its warning each time)
        key = (grid, mapped) if all(box_is_finite(o.bbox_m()) for o in mapped) else None
        known = None if key is None else _MEMO.get(key)
        if known is not None:
            return known
        occ = np.zeros((ny, nx), dtype=bool)
        for obs in mapped:
            _mark(occ, obs, grid)
        sdf = _signed_edt(occ, step, far)
        log.debug("world map: %d x %d cells at %.3g m, %d occupied", nx, ny, step,
                  int(occ.sum()))
        out = cls._frozen(step, x0, y0, occ, sdf, far, cover)
        if key is not None:
            _MEMO.put(key, out, occ.size)
        return out

    @classmethod
    def _frozen(cls, step: float, x0: float, y0: float, occ: NDArray[np.bool_],
                sdf: NDArray[np.float64], far: float, cover: bool) -> WorldMap:
        occ.setflags(write=False)
        sdf.setflags(write=False)
        return cls(step, x0, y0, occ, sdf, far, cover)

    # --- geometry of the grid ----------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx)."""
        return self.sdf_m.shape  # type: ignore[return-value]

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the cell centres, m ENU."""
        ny, nx = self.shape
        return (self.x0_m, self.y0_m, self.x0_m + (nx - 1) * self.step_m,
                self.y0_m + (ny - 1) * self.step_m)

    def cell_centres_m(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """x (nx,) and y (ny,) ENU coordinates of the cell centres, m."""
        ny, nx = self.shape
        return (self.x0_m + self.step_m * np.arange(nx), self.y0_m + self.step_m * np.arange(ny))

    # --- lookup ------------------------------------------------------------------------------
    def distance_m(self, pts_m: ArrayLike) -> NDArray[np.float64]:
        """Bilinear signed distance (N,) at points (N, 2) ENU, m.

        A point off the grid gets the value at the nearest grid point minus its distance to the
        grid, so leaving the map reads as approaching an obstacle.
        """
        return self._lookup(pts_m, gradient=False)[0]

    @property
    def dim(self) -> int:
        """2: it measures points (N, 2) in the plane."""
        return 2

    def distance_and_gradient(self, pts_m: ArrayLike
                              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Bilinear signed distance (N,) and its analytic gradient (N, 2) at points (N, 2) ENU.

        The gradient is that of the bilinear interpolant (piecewise, exact within each cell). Off
        the grid the clamped axes get the unit vector pointing back onto the grid.
        """
        d, g = self._lookup(pts_m, gradient=True)
        return d, (g if g is not None else np.zeros((len(d), 2)))

    def _lookup(self, pts_m: ArrayLike, *, gradient: bool
                ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        cells = GridCells(self, np.asarray(pts_m, dtype=float).reshape(-1, 2))
        corners = cells.corners(self.sdf_m.reshape(-1))
        d = cells.value(corners)  # NaN/inf in, NaN out (never a wild index)
        if cells.bad.any():
            d[cells.bad] = np.nan
        if not gradient:
            return d, None
        grad = cells.gradient(corners)
        if cells.bad.any():
            grad[cells.bad] = np.nan
        return d, grad


@dataclass(frozen=True)
class GridSpec:
    """The grid ``WorldMap.build`` would allocate (computed without allocating it).

    ``step_m`` cell size (after any coarsening), ``nx, ny`` cell counts, ``x0_m, y0_m`` ENU centre
    of cell [0, 0], ``far_m`` the constant distance used when there are no obstacles,
    ``coarsened`` True if the step had to grow to respect ``planner.max_grid_cells``.
    """

    step_m: float
    nx: int
    ny: int
    x0_m: float
    y0_m: float
    far_m: float
    coarsened: bool

    @property
    def cells(self) -> int:
        return self.nx * self.ny


def grid_spec(scenario: Scenario, *, step_m: float | None = None, pad_m: float | None = None
              ) -> GridSpec:
    """The grid for ``scenario``: bounds plus ``pad_m`` at ``step_m``, coarsened to fit memory.

    With no obstacles the step grows so the longer side has ``_NO_OBSTACLE_CELLS`` cells. When
    ``nx * ny`` would exceed ``scenario.planner.max_grid_cells`` the step grows until it fits and a
    warning names the new step.
    """
    b = scenario.bounds
    pad = (2.0 + scenario.vehicle.safety_distance_m) if pad_m is None else float(pad_m)
    step = float(scenario.planner.grid_step_m if step_m is None else step_m)
    if not (math.isfinite(step) and step > 0):
        raise ScenarioError.at(scenario.source, "planner.grid_step_m", step, "must be > 0")
    width = b.width_m + 2 * pad
    height = b.height_m + 2 * pad
    far = math.hypot(width, height)
    if not scenario.obstacles:
        step = max(step, max(width, height) / _NO_OBSTACLE_CELLS)
    max_cells = scenario.planner.max_grid_cells
    nx, ny = _shape(width, height, step)
    coarsened = nx * ny > max_cells
    if coarsened:
        asked, asked_cells = step, nx * ny
        while nx * ny > max_cells:
            step *= math.sqrt(nx * ny / max_cells) * 1.001
            nx, ny = _shape(width, height, step)
        log.warning("world map: %.0f x %.0f m at %.3g m would need %s cells "
                    "(planner.max_grid_cells = %s); coarsened the grid step to %.3g m "
                    "(%d x %d cells)", width, height, asked, f"{asked_cells:,}",
                    f"{max_cells:,}", step, nx, ny)
    return GridSpec(step, nx, ny, b.x_min_m - pad, b.y_min_m - pad, far, coarsened)


def _shape(width_m: float, height_m: float, step_m: float) -> tuple[int, int]:
    """(nx, ny) cell counts covering width x height with centres on both edges (>= 2 each)."""
    return (max(2, int(math.ceil(width_m / step_m - 1e-9)) + 1),
            max(2, int(math.ceil(height_m / step_m - 1e-9)) + 1))


class _Kept:
    """Values kept by key up to ``max_cells`` grid cells in all, the least recently used dropped
    first (a value larger than the whole budget is not kept)."""

    def __init__(self, max_cells: int):
        self.max_cells = max_cells
        self.items: OrderedDict[Any, tuple[Any, int]] = OrderedDict()
        self.cells = 0

    def get(self, key: Any) -> Any:
        hit = self.items.get(key)
        if hit is None:
            return None
        self.items.move_to_end(key)
        return hit[0]

    def put(self, key: Any, value: Any, cells: int) -> None:
        if cells > self.max_cells or key in self.items:
            return
        self.items[key] = (value, cells)
        self.cells += cells
        while self.cells > self.max_cells:
            _, (_, gone) = self.items.popitem(last=False)
            self.cells -= gone

    def clear(self) -> None:
        self.items.clear()
        self.cells = 0


#: the maps built last (``WorldMap.build``'s results by grid and obstacles): a plan builds the
#: same map more than once (the prism field's footprints are the 2-D map; the 3-D metric's field
#: is built by the search and by its caller). Maps are frozen, so sharing one is safe.
_MEMO = _Kept(_MEMO_CELLS)
#: each obstacle's cells on a grid (its bounding-box window of ``_raster``): the prism field maps
#: every height class and then every footprint on the same grid, so each obstacle is rasterised
#: once per grid, not once per map
_RASTERS = _Kept(_RASTER_CELLS)


def _mark(occ: NDArray[np.bool_], obs: Obstacle, grid: tuple[Any, ...]) -> None:
    """Mark ``obs``'s cells in ``occ`` as ``_rasterise`` does, from its kept window if the obstacle
    was rasterised on this ``grid`` before (ORed in, as rasterising does)."""
    step, _, _, x0, y0, _, cover = grid
    if not box_is_finite(obs.bbox_m()):
        _rasterise(occ, obs, x0, y0, step, cover)  # every cell, with its warning
        return
    key = (grid, obs)
    hit = _RASTERS.get(key)
    if hit is None:
        hit = _raster(obs, occ.shape, x0, y0, step, cover)
        _RASTERS.put(key, hit, hit[1].size)
    (j0, j1, i0, i1), inside = hit
    if inside.size:
        occ[j0:j1 + 1, i0:i1 + 1] |= inside


def forget_built_maps() -> None:
    """Empty ``WorldMap.build``'s memo of maps and obstacle rasters (a benchmark that times the
    builds; the results are the same either way)."""
    _MEMO.clear()
    _RASTERS.clear()


def _rasterise(occ: NDArray[np.bool_], obs: Obstacle, x0: float, y0: float, step: float,
               cover: bool) -> None:
    """Mark the cells of ``obs`` in ``occ`` (in place), testing only the obstacle's bounding box."""
    if not box_is_finite(obs.bbox_m()):
        # an obstacle that cannot be located is everywhere (its distance is NaN: a failure)
        log.warning("world map: obstacle %r has a non-finite bounding box; every cell is "
                    "marked occupied", obs.id)
        occ[:] = True
        return
    (j0, j1, i0, i1), inside = _raster(obs, occ.shape, x0, y0, step, cover)
    if inside.size:
        occ[j0:j1 + 1, i0:i1 + 1] |= inside


def _raster(obs: Obstacle, shape: tuple[int, int], x0: float, y0: float, step: float,
            cover: bool) -> tuple[tuple[int, int, int, int], NDArray[np.bool_]]:
    """The cells of ``obs`` (finite bounding box) on a grid of ``shape``: the window
    ``(j0, j1, i0, i1)`` (inclusive) of its bounding box and the window's occupied cells (empty
    when the box misses the grid)."""
    ny, nx = shape
    reach = step * 0.5 if cover else 0.0
    bx0, by0, bx1, by1 = obs.bbox_m()
    i0 = max(0, int(math.floor((bx0 - reach - x0) / step)))
    i1 = min(nx - 1, int(math.ceil((bx1 + reach - x0) / step)))
    j0 = max(0, int(math.floor((by0 - reach - y0) / step)))
    j1 = min(ny - 1, int(math.ceil((by1 + reach - y0) / step)))
    if i1 < i0 or j1 < j0:
        return (0, -1, 0, -1), np.zeros((0, 0), dtype=bool)
    xs = x0 + step * np.arange(i0, i1 + 1)
    ys = y0 + step * np.arange(j0, j1 + 1)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    if isinstance(obs, Circle):
        if cover:
            # max-norm reach: the nearest point of the cell square to the centre is inside
            cx, cy = obs.center_m
            dx = np.maximum(np.abs(pts[:, 0] - cx) - reach, 0.0)
            dy = np.maximum(np.abs(pts[:, 1] - cy) - reach, 0.0)
            inside = ~(np.hypot(dx, dy) > obs.radius_m)  # NaN: occupied
        else:
            inside = ~(_chunked_distance(obs, pts) > 0.0)
    else:
        # Euclidean reach sqrt(2)/2 covers the cell square (slightly generous at its corners)
        inside = ~(_chunked_distance(obs, pts) > reach * math.sqrt(2.0))
    inside = inside.reshape(gy.shape)
    inside.setflags(write=False)
    return (j0, j1, i0, i1), inside


def _chunked_distance(obs: Obstacle, pts: NDArray[np.float64]) -> NDArray[np.float64]:
    """``obs.signed_distance`` in chunks: a polygon's test holds (N, vertices, 2) temporaries."""
    per = max(1024, _SCRATCH_VALUES // max(1, len(getattr(obs, "vertices_m", ())) * 8))
    if len(pts) <= per:
        return obs.signed_distance(pts)
    return np.concatenate([obs.signed_distance(pts[k:k + per]) for k in range(0, len(pts), per)])


def _signed_edt(occ: NDArray[np.bool_], step: float, far: float, *, tile: int | None = None,
                halo: int | None = None) -> NDArray[np.float64]:
    """Signed distance (ny, nx) m: positive in free cells, negative in occupied ones.

    Both sides are measured centre to centre by ``distance_transform_edt`` and moved half a cell
    toward the edge (see the module docstring). Grids larger than ``tile**2`` cells are done tile
    by tile, each with a ``halo`` of cells around it, to bound the transform's scratch memory
    (~30 bytes a cell); the result is then exact up to ``halo`` cells from an edge and clamped
    to +-(``halo`` - 1/2) cells beyond.
    """
    tile = _TILE if tile is None else tile
    halo = _HALO if halo is None else halo
    if not occ.any():
        return np.full(occ.shape, far)
    if occ.all():
        return np.full(occ.shape, -far)
    ny, nx = occ.shape
    if ny * nx <= tile * tile:
        sdf = _signed_edt_cells(occ)
    else:
        cap = halo - 0.5
        sdf = np.empty(occ.shape)
        for j0 in range(0, ny, tile):
            for i0 in range(0, nx, tile):
                j1, i1 = min(ny, j0 + tile), min(nx, i0 + tile)
                wj0, wi0 = max(0, j0 - halo), max(0, i0 - halo)
                win = occ[wj0:min(ny, j1 + halo), wi0:min(nx, i1 + halo)]
                if not win.any():
                    sdf[j0:j1, i0:i1] = cap
                elif win.all():
                    sdf[j0:j1, i0:i1] = -cap
                else:
                    part = _signed_edt_cells(win)[j0 - wj0:j1 - wj0, i0 - wi0:i1 - wi0]
                    sdf[j0:j1, i0:i1] = np.clip(part, -cap, cap)
    sdf *= step
    return sdf


def _signed_edt_cells(occ: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Signed, half-cell-corrected distance in cells; ``occ`` has both occupied and free cells."""
    sdf = _edt(~occ)  # free cell -> nearest occupied centre, cells
    sdf -= 0.5
    # occupied cell -> nearest free centre, one connected obstacle at a time on its box plus a
    # ring of free cells. Exact: a free cell outside the box is never nearer than its clamp onto
    # the ring, and the first cell off an obstacle on the way to another one is free.
    # labelled on the occupied cells' bounding box: the same obstacles, numbered alike (the
    # same raster order), for the cost of the box rather than the grid
    rows, cols = np.flatnonzero(occ.any(axis=1)), np.flatnonzero(occ.any(axis=0))
    bj, bi = int(rows[0]), int(cols[0])
    labels = np.zeros(occ.shape, dtype=np.int32)
    labels[bj:rows[-1] + 1, bi:cols[-1] + 1], _ = label(occ[bj:rows[-1] + 1, bi:cols[-1] + 1],
                                                        structure=_EIGHT)
    for k, sl in enumerate(find_objects(labels[bj:rows[-1] + 1, bi:cols[-1] + 1]), start=1):
        j0, j1 = max(0, bj + sl[0].start - 1), min(occ.shape[0], bj + sl[0].stop + 1)
        i0, i1 = max(0, bi + sl[1].start - 1), min(occ.shape[1], bi + sl[1].stop + 1)
        mine = labels[j0:j1, i0:i1] == k
        if mine.all():  # fills the grid to its edges: no ring, measure on the whole grid
            j0, j1, i0, i1, mine = 0, occ.shape[0], 0, occ.shape[1], labels == k
        inside = distance_transform_edt(mine)
        view = sdf[j0:j1, i0:i1]
        view[mine] = 0.5 - inside[mine]
    return sdf


def _edt(mask: NDArray[np.bool_]) -> NDArray[np.float64]:
    """``distance_transform_edt(mask)``, number for number, a little cheaper: the feature
    transform, then the squared distances in integers (exact, as scipy's in float64 are) and one
    square root."""
    ft = distance_transform_edt(mask, return_distances=False, return_indices=True)
    ny, nx = mask.shape
    if max(ny, nx) > 30_000:  # 2 * 30000^2 < 2^31: int32 squares would overflow past that
        ft = ft.astype(np.int64)
    dj, di = ft[0], ft[1]
    dj -= np.arange(ny, dtype=dj.dtype)[:, None]
    di -= np.arange(nx, dtype=di.dtype)[None, :]
    np.multiply(dj, dj, out=dj)
    np.multiply(di, di, out=di)
    dj += di
    return np.sqrt(dj, dtype=np.float64)
