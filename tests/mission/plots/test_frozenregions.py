"""Frozen regions: a group of static artists drawn from pixels rendered ahead is the figure drawn
artist by artist, byte for byte; a group whose box is not its own is not frozen, and a figure
whose data reached into a box is drawn whole."""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.transforms import Bbox

from mission.plots.figures import png_bytes
from mission.plots.frozenregions import FrozenFigure, FrozenRegions, Group


def _figure(note_xy=(0.02, 0.5), *, data=True):
    """A figure with a note in its left margin (static) and a line of data in its axes."""
    fig = FrozenFigure(figsize=(4, 3), dpi=80)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.3, 0.15, 0.65, 0.75))
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.tick_params(labelleft=False)   # the margin is the note's
    note = fig.text(*note_xy, "a note\nin the margin", fontsize=9)
    if data:
        ax.plot([0, 1], [0, 1], color="tab:blue")
    return fig, ax, note


def _group(fig, artists, **kw) -> Group:
    def extent(renderer):
        return Bbox.union([a.get_window_extent(renderer) for a in artists])

    return Group(lambda: artists, extent, lambda r: [a.draw(r) for a in artists], **kw)


def test_a_frozen_note_is_the_note_drawn_with_the_figure() -> None:
    fig, _, note = _figure(data=False)
    frozen = FrozenRegions(fig, [_group(fig, [note])])
    assert frozen.freeze() == 1
    fig.frozen = frozen
    fig.axes[0].plot([0, 1], [1, 0])   # the data, after the freeze
    whole, _, _ = _figure(data=False)
    whole.axes[0].plot([0, 1], [1, 0])
    assert png_bytes(fig) == png_bytes(whole) and frozen.pasted
    assert note.get_visible()   # shown again after the draw


def test_a_box_meeting_an_axes_is_not_frozen() -> None:
    fig, _, note = _figure((0.25, 0.5))   # the note runs into the axes
    frozen = FrozenRegions(fig, [_group(fig, [note])])
    assert frozen.freeze() == 0 and frozen.frozen() == []


def test_groups_whose_boxes_overlap_are_not_frozen() -> None:
    fig, _, note = _figure()
    other = fig.text(0.03, 0.52, "over it", fontsize=9)
    frozen = FrozenRegions(fig, [_group(fig, [note]), _group(fig, [other])])
    assert frozen.freeze() == 0


def test_a_group_drawing_beyond_its_extent_freezes_nothing() -> None:
    fig, _, note = _figure()

    def too_small(renderer):
        e = note.get_window_extent(renderer)
        return Bbox.from_extents(e.x0, e.y0, e.x0 + 0.3 * e.width, e.y1)

    frozen = FrozenRegions(fig, [Group(lambda: [note], too_small, note.draw)])
    assert frozen.freeze() == 0


def test_data_reaching_into_a_box_has_the_figure_drawn_whole() -> None:
    fig, _, note = _figure()
    frozen = FrozenRegions(fig, [_group(fig, [note])])
    assert frozen.freeze() == 1
    fig.frozen = frozen
    whole, _, _ = _figure()
    for f in (fig, whole):   # drawn late, over the note: not a clipped artist
        f.text(0.04, 0.55, "late", color="red")
    assert png_bytes(fig) == png_bytes(whole) and not frozen.pasted


def test_a_released_group_is_drawn_by_its_artists() -> None:
    fig, _, note = _figure()
    frozen = FrozenRegions(fig, [_group(fig, [note])])
    frozen.freeze()
    fig.frozen = frozen
    note.set_text("changed after the freeze")
    frozen.release(0)
    whole, _, whole_note = _figure()
    whole_note.set_text("changed after the freeze")
    assert frozen.frozen() == [] and not frozen.applies(fig.canvas.get_renderer())
    assert png_bytes(fig) == png_bytes(whole)
    assert np.asarray(fig.canvas.buffer_rgba()).shape[:2] == (240, 320)


def test_another_artist_s_ink_in_a_box_has_the_figure_drawn_whole() -> None:
    """The axes' own tick labels reach the note's box: seen at the end, drawn whole."""
    fig, ax, note = _figure()
    ax.tick_params(labelleft=True)
    frozen = FrozenRegions(fig, [_group(fig, [note])])
    assert frozen.freeze() == 1
    fig.frozen = frozen
    whole, whole_ax, _ = _figure()
    whole_ax.tick_params(labelleft=True)
    assert png_bytes(fig) == png_bytes(whole) and not frozen.pasted
