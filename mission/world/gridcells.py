"""Bilinear cells of a world map's grid: where points fall and with what weights, once for any
number of maps on that grid (the 2-D map's distance, a prism field's height classes)."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray


class Grid(Protocol):
    """What a grid is here (``mission.world.worldmap.WorldMap`` is one): the cell size, the
    (ny, nx) shape and the ENU centre of cell [0, 0], m."""

    @property
    def step_m(self) -> float: ...
    @property
    def shape(self) -> tuple[int, int]: ...
    @property
    def x0_m(self) -> float: ...
    @property
    def y0_m(self) -> float: ...


_ON_GRID = np.zeros(0)
_ON_GRID.setflags(write=False)
"""``GridCells.ox/oy/off`` when no point is off the grid (``any_off`` False: never read)."""


class GridCells:
    """Bilinear interpolation at points (N, 2) on the grid of ``world``: the cell indices and
    weights once, for any map on that grid (``WorldMap``'s own lookup and every height class of a
    ``PrismField``). ``bad``: the points with a NaN/inf coordinate (read at cell 0; the caller
    NaNs them)."""

    def __init__(self, world: Grid, xy_m: NDArray[np.float64]) -> None:
        self.h = h = world.step_m
        self.nx = world.shape[1]
        ny, nx = world.shape
        u = (xy_m[:, 0] - world.x0_m) / h
        v = (xy_m[:, 1] - world.y0_m) / h
        self.bad = bad = ~(np.isfinite(u) & np.isfinite(v))
        if bad.any():
            u, v = np.where(bad, 0.0, u), np.where(bad, 0.0, v)
        # clipped onto the grid (np.clip's values, without its wrapper's overhead)
        uc = np.minimum(np.maximum(0.0, u), nx - 1.0)
        vc = np.minimum(np.maximum(0.0, v), ny - 1.0)
        i = np.minimum(uc.astype(np.int64), nx - 2)
        j = np.minimum(vc.astype(np.int64), ny - 2)
        self.k = j * nx + i
        self.fx = uc - i
        self.fy = vc - j
        self.gx = 1 - self.fx  # the other corners' weights (kept: every lookup uses them)
        self.gy = 1 - self.fy
        # offsets off the grid, m: only when some point is off it (every use asks any_off)
        self.any_off = not (np.array_equal(u, uc) and np.array_equal(v, vc))
        self.ox = self.oy = self.off = _ON_GRID
        if self.any_off:
            self.ox = (u - uc) * h
            self.oy = (v - vc) * h
            self.off = np.hypot(self.ox, self.oy)

    def subset(self, idx: NDArray[np.int64]) -> GridCells:
        """The same lookups at the points ``idx`` only."""
        out = object.__new__(GridCells)
        out.h, out.nx, out.bad = self.h, self.nx, self.bad[idx]
        out.k, out.fx, out.fy = self.k[idx], self.fx[idx], self.fy[idx]
        out.gx, out.gy = self.gx[idx], self.gy[idx]
        out.ox = out.oy = out.off = _ON_GRID
        out.any_off = False
        if self.any_off:
            out.ox, out.oy, out.off = self.ox[idx], self.oy[idx], self.off[idx]
            out.any_off = bool(np.any(out.off > 0))
        return out

    def corners(self, flat: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """The four corner values (a, b, c, e) of each point's cell in the flat map(s)
        ``flat`` ((ny * nx,) or (ny * nx, C)): each (N,) or (N, C)."""
        k, nx = self.k, self.nx
        # ``take`` along the cells: the same values as ``flat[k]``, several times faster for a
        # 2-D ``flat`` (a contiguous row copy per point)
        return (flat.take(k, axis=0), flat.take(k + 1, axis=0), flat.take(k + nx, axis=0),
                flat.take(k + nx + 1, axis=0))

    def value(self, corners: tuple[NDArray[np.float64], ...], *, columns: bool = False
              ) -> NDArray[np.float64]:
        """The interpolated values (N,), or (N, C) with ``columns`` (corners (N, C))."""
        a, b, c, e = corners
        fx, fy, gx, gy, off = self.fx, self.fy, self.gx, self.gy, self.off
        if columns:  # each point's weights repeated across its columns: contiguous operands
            n, m = a.shape
            fx, fy, gx, gy = (np.repeat(w, m).reshape(n, m) for w in (fx, fy, gx, gy))
            off = off[:, None]
        # (a (1 - fx) + b fx) (1 - fy) + (c (1 - fx) + e fx) fy - off, in place (the same
        # operations in the same order: the same numbers)
        d = a * gx
        d += b * fx
        d *= gy
        top = c * gx
        top += e * fx
        top *= fy
        d += top
        if self.any_off:
            d -= off
        return d

    def gradient(self, corners: tuple[NDArray[np.float64], ...]) -> NDArray[np.float64]:
        """(N, 2) the bilinear interpolant's gradient (off the grid: back onto it)."""
        a, b, c, e = corners
        fx, fy, h, ox, oy, off = self.fx, self.fy, self.h, self.ox, self.oy, self.off
        out = np.empty((len(a), 2))
        np.divide((b - a) * self.gy + (e - c) * fy, h, out=out[:, 0])
        np.divide((c - a) * self.gx + (e - b) * fx, h, out=out[:, 1])
        if self.any_off:  # else every offset is 0: nothing to replace
            outside = off > 0
            safe = np.where(outside, off, 1.0)
            out[:, 0] = np.where(ox != 0, -ox / safe, out[:, 0])
            out[:, 1] = np.where(oy != 0, -oy / safe, out[:, 1])
        return out
