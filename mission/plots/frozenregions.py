"""Frozen regions of a figure: pixels that only some of its static artists draw, rendered ahead.

A figure built before its data arrives (the skeletons of ``mission.plots.figurejobs.PREPARERS``)
has artists that no data changes and that sit where nothing else draws: ``profile.png``'s value
axes (tick labels and labels, in the margin left of each panel), ``path_speed.png``'s colour bar
(an axes of its own, right of the map). Their text is the dearest part
of drawing the figure (glyph layout and rendering), and it would be drawn again at the end.
:class:`FrozenRegions` renders each :class:`Group` of them once, ahead
(:meth:`FrozenRegions.freeze`): over the figure's background alone, into a pixel box (the group's
extent, padded by :data:`PAD_PX`); the filled figure is then drawn with the group hidden, and the
box pasted back after that draw (:meth:`FrozenRegions.draw`).

The pasted pixels are the ones the artists would have drawn, byte for byte: the box's pixels are
the background and the group's own drawing operations, the same ones in the same order as in the
whole figure's draw, if nothing else draws into the box. That is checked, not assumed:

- ahead: the group's pixels all lie inside its box (everything outside is still the background),
  the boxes do not overlap each other, and none meets an axes the group does not wholly draw
  (an artist clipped to an axes, such as a data line, cannot reach it);
- at the end: the draw with the frozen groups hidden leaves every box in the background colour
  (no data-driven artist reached into it), else the figure is drawn again, whole, with every
  artist shown (as without freezing; :attr:`FrozenRegions.pasted` says which).

The second check sees any artist whose ink differs from the background; the artists that can
reach a margin (tick labels and marks, titles, axis labels) are drawn in dark colours, and the
pale ones (an axes' face, a legend's frame) are inside an axes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg
from matplotlib.figure import Figure
from matplotlib.transforms import Bbox

#: pixels around a group's extents that its box takes in (antialiasing, glyph overhang)
PAD_PX = 3


@dataclass(frozen=True)
class Group:
    """Static artists drawn from one box of pixels: ``members()``, the artists (hidden while the
    rest of the figure is drawn; asked each time, so tick labels made later are included), and
    ``extent(renderer)``, the display box their pixels lie in (unpadded; None: nothing shown)."""

    members: Callable[[], Sequence[Artist]]
    extent: Callable[[RendererAgg], Bbox | None]
    #: draws the members (nothing else) as the figure's draw does
    draw: Callable[[RendererAgg], None]
    #: axes wholly drawn by the group (its box may cover them)
    own_axes: tuple[Axes, ...] = ()


class FrozenRegions:
    """Groups of static artists of ``fig`` drawn from pixels rendered ahead (see the module's
    docstring)."""

    def __init__(self, fig: Figure, groups: Sequence[Group]) -> None:
        self.fig = fig
        self.groups = list(groups)
        self._boxes: list[tuple[int, int, int, int] | None] = [None] * len(self.groups)
        self._blocks: list[object | None] = [None] * len(self.groups)
        self._background: np.uint32 | None = None
        self._size: tuple[int, int] | None = None
        self._released: set[int] = set()
        #: whether the last :meth:`draw` pasted the frozen pixels (False: drawn whole)
        self.pasted = False

    # -- ahead ---------------------------------------------------------------------------------

    def freeze(self) -> int:
        """Render the groups (on the figure's own Agg canvas, over the figure's background alone)
        and keep each group's box; returns how many groups are frozen. Call when the figure
        looks, apart from its data, as it will (its size and layout final)."""
        canvas = self.fig.canvas if isinstance(self.fig.canvas, FigureCanvasAgg) \
            else FigureCanvasAgg(self.fig)
        renderer = canvas.get_renderer()
        renderer.clear()
        self.fig.patch.draw(renderer)   # what a box shows when nothing else draws there
        px = self._pixels(renderer)
        h, w = px.shape
        background = px[0, 0]
        if not (px == background).all():
            return 0
        for g in self.groups:
            g.draw(renderer)
        boxes = [self._box(g, renderer, w, h) for g in self.groups]
        drawn = px != background
        for b in boxes:
            if b is not None:
                drawn[self._rows(b, h), b[0]:b[2]] = False
        if drawn.any():
            return 0   # a group drew outside its box: nothing frozen
        boxes = [b if b is not None and not self._overlaps(b, boxes[:k] + boxes[k + 1:])
                 else None for k, b in enumerate(boxes)]
        self._boxes = boxes
        self._blocks = [renderer.copy_from_bbox(Bbox.from_extents(*b)) if b is not None
                        else None for b in boxes]
        self._background = background
        self._size = (w, h)
        renderer.clear()
        return sum(b is not None for b in boxes)

    def release(self, k: int) -> None:
        """Draw group ``k`` with its artists after all (what it shows changed)."""
        self._released.add(k)

    def frozen(self) -> list[int]:
        """The groups drawn from their pixels."""
        return [k for k, b in enumerate(self._boxes) if b is not None and k not in self._released]

    # -- at the end ----------------------------------------------------------------------------

    def applies(self, renderer: object) -> bool:
        """Whether a draw by ``renderer`` can use the frozen pixels (Agg, the size frozen at)."""
        if not isinstance(renderer, RendererAgg) or self._size is None or not self.frozen():
            return False
        w, h = renderer.get_canvas_width_height()
        return (round(w), round(h)) == self._size

    def draw(self, draw: Callable[[RendererAgg], None], renderer: RendererAgg) -> bool:
        """Draw the figure by ``draw(renderer)`` with the frozen groups hidden, then paste their
        pixels; if a box was drawn into, draw it all again with every artist. Returns whether
        the frozen pixels were used."""
        frozen = self.frozen()
        saved = self._hide(frozen)
        try:
            draw(renderer)
        finally:
            self._show(saved)
        px = self._pixels(renderer)
        h = px.shape[0]
        clean = all(
            (px[self._rows(self._boxes[k], h), self._boxes[k][0]:self._boxes[k][2]]
             == self._background).all()
            for k in frozen)
        if not clean:
            renderer.clear()
            draw(renderer)
        else:
            for k in frozen:
                renderer.restore_region(self._blocks[k])
        self.pasted = clean
        return clean

    # -- helpers -------------------------------------------------------------------------------

    def _hide(self, groups) -> list[tuple[Artist, bool]]:
        """Hide the artists of ``groups``; returns what :meth:`_show` restores."""
        saved = [(a, a.get_visible()) for k in groups for a in self.groups[k].members()]
        for a, _ in saved:
            a.set_visible(False)
        return saved

    @staticmethod
    def _show(saved: list[tuple[Artist, bool]]) -> None:
        for a, visible in saved:
            a.set_visible(visible)

    @staticmethod
    def _pixels(renderer: RendererAgg) -> np.ndarray:
        """The renderer's pixels (H, W), each RGBA as one uint32 (a view, row 0 at the top)."""
        return np.asarray(renderer.buffer_rgba()).view(np.uint32)[..., 0]

    @staticmethod
    def _rows(box: tuple[int, int, int, int], h: int) -> slice:
        return slice(h - box[3], h - box[1])

    @staticmethod
    def _overlaps(box, others) -> bool:
        return any(o is not None and box[0] < o[2] and o[0] < box[2] and box[1] < o[3]
                   and o[1] < box[3] for o in others)

    def _box(self, group: Group, renderer, w: int, h: int
             ) -> tuple[int, int, int, int] | None:
        """The pixel box (x0, y0, x1, y1; y up) of ``group``, padded, or None (nothing shown,
        off the canvas, or meeting an axes it does not wholly draw)."""
        u = group.extent(renderer)
        if u is None or not (u.width > 0 and u.height > 0):
            return None
        axes_boxes = [ax.bbox for ax in self.fig.axes if ax not in group.own_axes]
        box = (math.floor(u.x0) - PAD_PX, math.floor(u.y0) - PAD_PX,
               math.ceil(u.x1) + PAD_PX, math.ceil(u.y1) + PAD_PX)
        if box[0] < 0 or box[1] < 0 or box[2] > w or box[3] > h:
            return None
        if any(box[0] < a.x1 and a.x0 < box[2] and box[1] < a.y1 and a.y0 < box[3]
               for a in axes_boxes):
            return None
        return box


class FrozenFigure(Figure):
    """A figure drawn by Agg with its :attr:`frozen` regions (if a skeleton froze some) pasted
    in, otherwise as any figure; subclasses draw through :meth:`draw_artists`."""

    frozen: FrozenRegions | None = None

    def draw(self, renderer) -> None:
        if self.frozen is not None and self.frozen.applies(renderer):
            self.frozen.draw(self.draw_artists, renderer)
        else:
            self.draw_artists(renderer)

    def draw_artists(self, renderer) -> None:
        """The figure's own draw (what :meth:`draw` pastes the frozen regions into)."""
        super().draw(renderer)
