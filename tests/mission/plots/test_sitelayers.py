"""Cached layers of the site figures: a figure drawn with them is the figure drawn artist by
artist, whatever was drawn before it in the process, and figures of different sites never share
a layer."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from mission.plots import figures, sitelayers
from mission.plots.figurejobs import SdfGrid
from mission.plots.figures import png_bytes
from mission.scenario.model import Scenario

ROOT = Path(__file__).resolve().parents[3]


def _figures(sc: Scenario) -> dict[str, object]:
    """Every site figure of ``sc`` as a function that draws it (fresh each call)."""
    route = np.vstack([sc.start_m, sc.poi_xy_m, sc.end_m])
    b = sc.bounds
    gx, gy = np.meshgrid(np.arange(b.x_min_m, b.x_max_m, 1.0), np.arange(b.y_min_m, b.y_max_m, 1.0))
    grid = SdfGrid(1.0, b.x_min_m, b.y_min_m, np.hypot(gx - gx.mean(), gy - gy.mean()) - 8.0)
    return {
        "map": lambda: figures.map_figure(sc),
        "costmap": lambda: figures.costmap_figure(sc, grid),
        "order": lambda: figures.order_figure(sc, np.arange(len(sc.pois))[::-1],
                                              tour_length_m=80.0),
        "path": lambda: figures.path_figure(sc, route, path_length_m=90.0,
                                            min_clearance_at_m=tuple(route[1])),
        "path_speed": lambda: figures.path_speed_figure(sc, route,
                                                        np.linspace(0.0, 4.0, len(route))),
    }


def _pixels(png: bytes) -> np.ndarray:
    return imread(io.BytesIO(png), format="png")[..., :3]


def _draw(make, *, layered: bool, monkeypatch) -> np.ndarray:
    monkeypatch.setattr(figures, "LAYERS", layered)
    return _pixels(png_bytes(make()))


def _assert_same_picture(a: np.ndarray, b: np.ndarray, name: str) -> None:
    """Equal up to the rounding of blending a layer instead of its artists one by one."""
    assert a.shape == b.shape, name
    diff = np.abs(a - b).max(axis=2)
    assert diff.max() <= 4 / 255, (name, float(diff.max()))


@pytest.fixture(scope="module")
def two_sites() -> tuple[Scenario, Scenario]:
    """Two sites with the same bounds (so the same figure geometry) and different POIs."""
    path = ROOT / "missions" / "small.json"
    small = Scenario.from_file(path)
    site = json.loads(path.read_text())
    b = small.bounds
    site["name"] = "other-yard"
    site["pois"] = [{**p, "id": f"Q{k}", "x_m": b.x_min_m + 0.5 * b.width_m + 3.0 * k,
                     "y_m": b.y_min_m + 0.3 * b.height_m}
                    for k, p in enumerate(site["pois"][:4])]
    other = Scenario.from_dict(site, "other.json")
    assert other.bounds == small.bounds
    return small, other


def test_layered_figures_are_the_figures_drawn_artist_by_artist(two_sites, monkeypatch) -> None:
    sitelayers.clear_cache()
    small = two_sites[0]
    for name, make in _figures(small).items():
        scratch = _draw(make, layered=False, monkeypatch=monkeypatch)
        first = _draw(make, layered=True, monkeypatch=monkeypatch)   # renders or reuses layers
        again = _draw(make, layered=True, monkeypatch=monkeypatch)   # every layer from the cache
        _assert_same_picture(first, scratch, name)
        assert np.array_equal(first, again), name
    assert sitelayers.cached_keys()  # the layers were used, not bypassed


def test_two_sites_in_one_process_never_share_a_layer(two_sites, monkeypatch) -> None:
    small, other = two_sites
    sitelayers.clear_cache()
    for sc in (small, other):   # small's layers are in the cache when other's figures are drawn
        for name, make in _figures(sc).items():
            _assert_same_picture(_draw(make, layered=True, monkeypatch=monkeypatch),
                                 _draw(make, layered=False, monkeypatch=monkeypatch),
                                 f"{sc.name} {name}")
    # the two sites' pictures differ, so a shared layer would have shown
    a = _draw(_figures(small)["map"], layered=False, monkeypatch=monkeypatch)
    b = _draw(_figures(other)["map"], layered=False, monkeypatch=monkeypatch)
    assert np.mean(np.abs(a - b).max(axis=2) > 0.1) > 0.001
    marks = [k for k in sitelayers.cached_keys() if "pois" in k[0]]
    assert len(marks) == 2  # one POI layer per site


def test_a_layered_figure_saved_at_another_resolution_redraws_its_layers(two_sites,
                                                                          monkeypatch) -> None:
    small = two_sites[0]

    def at_dpi(layered: bool) -> np.ndarray:
        monkeypatch.setattr(figures, "LAYERS", layered)
        buf = io.BytesIO()
        figures.path_figure(small, np.vstack([small.start_m, small.poi_xy_m])).savefig(
            buf, format="png", dpi=60)
        return _pixels(buf.getvalue())

    _assert_same_picture(at_dpi(True), at_dpi(False), "path at 60 dpi")


def test_the_cache_is_bounded(two_sites, monkeypatch) -> None:
    monkeypatch.setattr(sitelayers, "MAX_LAYERS", 2)
    sitelayers.clear_cache()
    for make in _figures(two_sites[0]).values():
        _draw(make, layered=True, monkeypatch=monkeypatch)
    assert len(sitelayers.cached_keys()) == 2


def test_a_tight_or_vector_drawing_draws_the_artists_themselves(two_sites, monkeypatch) -> None:
    """bbox_inches="tight" moves the axes, a vector file has no pixels: the figure's own
    artists are drawn, and the layers are only ever an Agg draw at the laid-out size."""
    small = two_sites[0]

    def tight(layered: bool) -> np.ndarray:
        monkeypatch.setattr(figures, "LAYERS", layered)
        buf = io.BytesIO()
        figures.map_figure(small).savefig(buf, format="png", bbox_inches="tight")
        return _pixels(buf.getvalue())

    a, b = tight(True), tight(False)
    assert a.shape == b.shape and np.array_equal(a, b)
    monkeypatch.setattr(figures, "LAYERS", True)
    fig = figures.map_figure(small)
    svg = io.StringIO()
    fig.savefig(svg, format="svg")
    assert "<image" not in svg.getvalue()  # no layer in it
    # what the figure holds is what it shows: its axes, labels and POI labels are its own
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x east [m]" and ax.xaxis.get_visible()
    assert sorted(t.get_text() for t in ax.texts if t.get_text() in small.poi_ids) == \
        sorted(small.poi_ids)


def test_a_layer_is_not_reused_under_other_matplotlib_settings(two_sites, monkeypatch) -> None:
    import matplotlib as mpl

    small = two_sites[0]
    sitelayers.clear_cache()
    _draw(lambda: figures.map_figure(small), layered=True, monkeypatch=monkeypatch)
    with mpl.rc_context({"font.size": 14}):
        big = _draw(lambda: figures.map_figure(small), layered=True, monkeypatch=monkeypatch)
        scratch = _draw(lambda: figures.map_figure(small), layered=False, monkeypatch=monkeypatch)
    _assert_same_picture(big, scratch, "map at font size 14")


def test_a_layered_figure_pickles(two_sites) -> None:
    import pickle

    fig = figures.map_figure(two_sites[0])
    again = pickle.loads(pickle.dumps(fig))
    assert _pixels(png_bytes(again)).shape == _pixels(png_bytes(fig)).shape


def test_a_layered_figure_leaves_the_backend_unresolved_and_pyplot_unimported() -> None:
    # a fresh interpreter: an unset backend is resolved (importing pyplot) when it is read
    import subprocess
    import sys

    code = (
        "import sys, json, matplotlib as mpl\n"
        "from matplotlib import rcsetup\n"
        "from mission.plots import figures, sitelayers\n"
        "from mission.plots.figures import png_bytes\n"
        "from mission.scenario.model import Scenario\n"
        "sc = Scenario.from_file(sys.argv[1])\n"
        "unset = mpl.rcParams._get('backend') is rcsetup._auto_backend_sentinel\n"
        "png_bytes(figures.map_figure(sc))\n"
        "before = sitelayers._style()\n"
        "with mpl.rc_context({'lines.linewidth': 3.5}):\n"
        "    other = sitelayers._style()\n"
        "print(json.dumps([unset, 'matplotlib.pyplot' in sys.modules,\n"
        "                  mpl.rcParams._get('backend') is rcsetup._auto_backend_sentinel,\n"
        "                  len(sitelayers.cached_keys()), other != before,\n"
        "                  sitelayers._style() == before]))\n")
    out = subprocess.run([sys.executable, "-c", code, str(ROOT / "missions" / "small.json")],
                         cwd=ROOT, capture_output=True, text=True, timeout=300, check=True)
    unset, pyplot, still_unset, layers, differs, same = json.loads(out.stdout)
    if not unset:
        pytest.skip("this matplotlib has a default backend set: nothing to resolve")
    assert layers > 0  # the map was drawn with layers, whose keys read the settings
    assert not pyplot and still_unset
    assert differs and same  # a rendering setting still changes the fingerprint
