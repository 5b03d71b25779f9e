"""Cached layers of the site figures: what several PNGs of one site share, rendered once.

``map.png``, ``costmap.png``, ``order.png``, ``path.png`` and ``path_speed.png`` draw the same
axes over the same site: the frame (ticks, tick labels, axis labels, grid) and the marks on top
(POI dots and their id labels, start and end with theirs). That is mostly text, the dearest part
of an Agg draw (glyph layout and rendering), and it was drawn anew in every figure. A
:class:`Layer` is an artist that draws such a group as one pre-rendered RGBA image: the group is
built by a ``build(ax)`` function on a private figure of the same size, resolution and axes
geometry as the figure it is drawn into, rendered once, and reused by every figure whose
``key`` (the content the group shows) and geometry are the same. Drawing a layer is one image
blend (~2 ms) instead of the group's artists (~50 ms of tick labels, ~40 ms of POI labels on
the substation).

The cache is per process and bounded (:data:`MAX_LAYERS`, least recently used first out); its
key is the caller's content key plus the figure's size in pixels, resolution, axes position and
limits and matplotlib's settings (``rcParams``), so figures of different sites (or of one site
at another resolution, or in another style) never share a layer. The pixels are the ones the
group would have drawn itself, blended at the layer's place in the draw order (its ``zorder``).

A layer stands in for artists the figure really has: a :class:`LayeredFigure` holds the group's
own artists as any figure would (what a reader of the figure, ``get_tightbbox`` or a vector file
sees) and swaps the layers in for them only while it is drawn by Agg at the size it was laid
out for (any resolution); any other drawing (``bbox_inches="tight"``, which moves the axes; a
vector backend) draws the artists themselves.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable

import matplotlib as mpl
import numpy as np
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg
from matplotlib.figure import Figure
from matplotlib.transforms import Bbox
from numpy.typing import NDArray

from mission.plots.frozenregions import FrozenFigure

MAX_LAYERS = 16
"""Most rendered layers a process keeps."""

_cache: OrderedDict[Hashable, tuple[NDArray[np.uint8], int, int]] = OrderedDict()
_lock = threading.Lock()


def clear_cache() -> None:
    """Forget every rendered layer."""
    with _lock:
        _cache.clear()


def cached_keys() -> list[Hashable]:
    """The keys of the layers rendered so far, oldest first (for tests and diagnostics)."""
    with _lock:
        return list(_cache)


def _style() -> int:
    """A fingerprint of matplotlib's settings (fonts, line widths, colours: what a layer is
    rendered with), so that a layer rendered under other settings is not reused.

    Every setting but ``backend``, read as stored (``rcParams._get``): reading ``backend`` the
    ordinary way resolves an unset backend, which imports ``matplotlib.pyplot`` (~25 ms of the
    figure worker's first layer, a module nothing here uses), and a layer is rendered on its
    own Agg canvas whatever the backend is.
    """
    params = mpl.rcParams
    return hash(repr(sorted((k, params._get(k)) for k in params if k != "backend")))


class Layer(Artist):
    """Draws the artists ``build(ax)`` adds to an axes like the one this layer is in, as one image.

    Parameters
    ----------
    key : what the built artists show (hashable; equal keys must mean equal pictures).
    build : adds the artists to the axes it is given (of a private figure with the same size,
        resolution, axes position and limits); called once per key and geometry.
    opaque : keep the private figure's face and the axes background (a layer under everything
        else); otherwise both are transparent and only the built artists are kept (cropped to
        the pixels they cover).
    zorder : the layer's place in its axes' or figure's draw order.
    """

    def __init__(self, key: Hashable, build: Callable[[object], None], *, opaque: bool,
                 zorder: float) -> None:
        super().__init__()
        self._key = key
        self._build = build
        self._opaque = opaque
        self.set_zorder(zorder)
        self.set_in_layout(False)
        self.set_visible(False)   # until a LayeredFigure swaps it in for a draw

    def _geometry(self, renderer) -> tuple:
        fig = self.figure.figure if self.figure is not None else None
        if fig is None:
            raise ValueError("a Layer must be in a figure (add it to an axes or a figure)")
        ax = self._mirrored_axes()
        w, h = renderer.get_canvas_width_height()
        pos = tuple(float(v) for v in ax.get_position(original=True).bounds)
        return (round(w), round(h), float(fig.dpi), tuple(float(v) for v in fig.get_size_inches()),
                pos, tuple(map(float, ax.get_xlim())), tuple(map(float, ax.get_ylim())),
                ax.get_aspect(), ax.get_anchor())

    def _mirrored_axes(self):
        ax = self.axes if self.axes is not None else getattr(self, "_layer_axes", None)
        if ax is None:
            raise ValueError("a Layer needs the axes it mirrors (add it to an axes, or pass "
                             "it to add_to_figure)")
        return ax

    def add_to_figure(self, ax) -> Layer:
        """Put this layer in ``ax``'s figure (under the axes, at the figure level), mirroring
        ``ax``'s geometry."""
        self._layer_axes = ax
        ax.figure.add_artist(self)
        return self

    def _render(self, geometry: tuple) -> tuple[NDArray[np.uint8], int, int]:
        _, _, dpi, size_in, pos, xlim, ylim, aspect, anchor = geometry
        fig = Figure(figsize=size_in, dpi=dpi)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_axes(pos)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_aspect(aspect)
        ax.set_anchor(anchor)
        if not self._opaque:
            fig.patch.set_visible(False)
            ax.set_axis_off()
        self._build(ax)
        canvas.draw()
        # the canvas buffer's row 0 is the top of the figure; draw_image's is the bottom
        px = np.asarray(canvas.buffer_rgba())[::-1]
        if self._opaque:
            return np.ascontiguousarray(px), 0, 0
        rows = np.flatnonzero(px[..., 3].any(axis=1))
        cols = np.flatnonzero(px[..., 3].any(axis=0))
        if not rows.size:
            return np.zeros((0, 0, 4), np.uint8), 0, 0
        r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        return np.ascontiguousarray(px[r0:r1, c0:c1]), int(c0), int(r0)

    def _image(self, renderer) -> tuple[NDArray[np.uint8], int, int]:
        geometry = self._geometry(renderer)
        key = (self._key, self._opaque, geometry, _style())
        with _lock:
            hit = _cache.get(key)
            if hit is not None:
                _cache.move_to_end(key)
                return hit
        made = self._render(geometry)
        with _lock:
            _cache[key] = made
            while len(_cache) > MAX_LAYERS:
                _cache.popitem(last=False)
        return made

    def draw(self, renderer) -> None:
        if not self.get_visible():
            return
        px, x0, y0 = self._image(renderer)
        if px.size:
            gc = renderer.new_gc()
            renderer.draw_image(gc, x0, y0, px)
            gc.restore()
        self.stale = False

    def get_window_extent(self, renderer=None) -> Bbox:
        return self.figure.figure.bbox if self.figure is not None else Bbox.null()


class LayeredFigure(FrozenFigure):
    """A figure some of whose artists a :class:`Layer` stands in for when Agg draws it at the
    size it was laid out for (see the module's docstring); otherwise a plain ``Figure`` (with
    any regions a skeleton froze: :class:`~mission.plots.frozenregions.FrozenFigure`)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._layers: list[tuple[Layer, list[Artist]]] = []
        self._laid_out_in = tuple(float(v) for v in self.get_size_inches())

    def add_layer(self, layer: Layer, ax, replaces: list[Artist], *, under_axes: bool = False
                  ) -> Layer:
        """Let ``layer`` (mirroring ``ax``) stand in for the artists ``replaces``; in ``ax``
        (drawn in its order) or, ``under_axes``, in the figure before every axes."""
        if under_axes:
            layer.add_to_figure(ax)
        else:
            ax.add_artist(layer)
        self._layers.append((layer, list(replaces)))
        return layer

    def _layered_draw(self, renderer) -> bool:
        return (isinstance(renderer, RendererAgg) and bool(self._layers)
                and tuple(float(v) for v in self.get_size_inches()) == self._laid_out_in)

    def draw_artists(self, renderer) -> None:
        if not self._layered_draw(renderer):
            super().draw_artists(renderer)
            return
        shown = [(a, a.get_visible()) for _, group in self._layers for a in group]
        try:
            for layer, group in self._layers:
                layer.set_visible(True)
                for a in group:
                    a.set_visible(False)
            super().draw_artists(renderer)
        finally:
            for layer, _ in self._layers:
                layer.set_visible(False)
            for a, visible in shown:
                a.set_visible(visible)
