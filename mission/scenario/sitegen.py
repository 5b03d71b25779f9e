"""Random inspection sites for benchmarks, tests and the bundled examples.

``random_site`` returns a scenario *dict* (the file format), so whatever it makes goes through
the same validation as a user's file. Obstacles keep a free gap between each other so that every
POI stays reachable; POIs keep clear of obstacles by the safety distance plus a margin.

``heights=True`` makes the site 3-D without moving anything: the same footprints and POI positions
as the 2-D site of the same seed (heights come from a second random stream), obstacles given a
height (low equipment, tall gantries) or left unbounded (walls), POIs at their own heights.

``random_site_3d`` is the hidden-style 3-D site of issue 16: the same 2-D layout, obstacles either
walls (unbounded, or taller than ``max_altitude_m``: never overflown) or low boxes (1-6 m, over
which the path may climb), POIs from 1 to 15 m, some of them on top of a low box (inspection points
sit on the equipment), the band 1-20 m. The hand-made 3-D sites of the tests and benchmarks sit
here too: :func:`low_box_site` (one box across the way) and :func:`box_row_site` (a row of them);
:func:`unbounded` and :func:`flat` turn any 3-D site into its walls-only and 2-D counterparts.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

from mission.core.geometry import Circle, Polygon, signed_distance


def random_site(n_pois: int, *, seed: int = 0, width_m: float | None = None,
                height_m: float | None = None, n_obstacles: int | None = None,
                closed: bool = False, name: str | None = None, gap_m: float = 4.0,
                safety_distance_m: float = 1.0, coverage_radius_m: float = 3.0,
                heights: bool = False) -> dict[str, Any]:
    """A random site with ``n_pois`` POIs; area and obstacle count grow with ``n_pois`` by default.

    Parameters
    ----------
    n_pois : number of POIs.
    seed : random seed (the result is a pure function of the arguments).
    width_m, height_m : site size; default about 150 m^2 per POI, at least 60 x 45 m.
    n_obstacles : default 1.5 per POI.
    closed : omit ``end`` (the route returns to ``start``).
    gap_m : the least free gap between two obstacles.
    heights : a 3-D site (default off: the 2-D site, as before): each obstacle unbounded (a wall,
        probability ``WALL_FRACTION``), tall (``TALL_M``) or low (``LOW_M``); each POI at ``z_m``
        in ``POI_Z_M``; the band ``SITE_BAND_M``. Footprints and POI positions are those of the
        2-D site with the same arguments.
    """
    rng = np.random.default_rng(seed)
    if width_m is None or height_m is None:
        area = max(60.0 * 45.0, 150.0 * n_pois)
        width_m = math.sqrt(area * 4 / 3)
        height_m = area / width_m
    if n_obstacles is None:
        n_obstacles = int(round(1.5 * n_pois))
    start = (5.0, 5.0)
    end = (width_m - 5.0, height_m - 5.0)
    keep_free = [start, end]
    obstacles: list[Circle | Polygon] = []
    raw: list[dict[str, Any]] = []
    centres = np.empty((0, 2))
    reaches = np.empty(0)
    free = np.array(keep_free)
    tries = 0
    while len(obstacles) < n_obstacles and tries < 50 * n_obstacles:
        tries += 1
        cx = rng.uniform(8.0, width_m - 8.0)
        cy = rng.uniform(8.0, height_m - 8.0)
        if rng.random() < 0.5:
            r = rng.uniform(0.8, 3.0)
            obs: Circle | Polygon = Circle(f"C{len(obstacles) + 1}", (cx, cy), r)
            rec = {"id": obs.id, "type": "circle", "x_m": round(cx, 2), "y_m": round(cy, 2),
                   "radius_m": round(r, 2)}
            reach = r
        else:
            w, h = rng.uniform(2.0, 8.0), rng.uniform(2.0, 6.0)
            ang = rng.uniform(0, math.pi)
            c, s = math.cos(ang), math.sin(ang)
            corners = [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]
            verts = tuple((round(cx + c * x - s * y, 2), round(cy + s * x + c * y, 2))
                          for x, y in corners)
            obs = Polygon(f"B{len(obstacles) + 1}", verts)
            rec = {"id": obs.id, "type": "polygon", "vertices_m": [list(v) for v in verts]}
            reach = math.hypot(w, h) / 2
        # bounding circles keep the gap: cheap, vectorised, and conservative
        if len(reaches) and np.min(np.hypot(*(centres - (cx, cy)).T) - reaches) < reach + gap_m:
            continue
        if np.min(np.hypot(*(free - (cx, cy)).T)) < reach + 6.0:
            continue
        obstacles.append(obs)
        raw.append(rec)
        centres = np.vstack([centres, [cx, cy]])
        reaches = np.append(reaches, reach)
    pois: list[dict[str, Any]] = []
    pts: list[tuple[float, float]] = []
    tries = 0
    while len(pois) < n_pois and tries < 200 * n_pois:
        tries += 1
        x = rng.uniform(3.0, width_m - 3.0)
        y = rng.uniform(3.0, height_m - 3.0)
        if len(reaches):
            near = np.hypot(*(centres - (x, y)).T) - reaches < safety_distance_m + 1.5
            if np.any(near) and signed_distance([obstacles[k] for k in np.flatnonzero(near)],
                                                np.array([[x, y]]))[0] < safety_distance_m + 1.5:
                continue
        if pts and np.min(np.hypot(*(np.array(pts) - (x, y)).T)) < 2.0:
            continue
        pts.append((x, y))
        pois.append({"id": f"P{len(pois) + 1}", "x_m": round(x, 2), "y_m": round(y, 2)})
    site: dict[str, Any] = {
        "name": name or f"random-{n_pois}-seed{seed}",
        "origin": {"lat_deg": 22.5431, "lon_deg": 114.0579, "alt_amsl_m": 12.0},
        "bounds": {"x_min_m": 0, "x_max_m": round(width_m, 2), "y_min_m": 0,
                   "y_max_m": round(height_m, 2)},
        "altitude_m": 5.0,
        "start": {"x_m": start[0], "y_m": start[1]},
        "coverage_radius_m": coverage_radius_m,
        "pois": pois,
        "obstacles": raw,
        "vehicle": {"safety_distance_m": safety_distance_m},
        "planner": {"seed": seed},
    }
    if not closed:
        site["end"] = {"x_m": round(end[0], 2), "y_m": round(end[1], 2)}
    if heights:
        _add_heights(site, seed)
    return site


#: ``random_site(heights=True)``: the share of unbounded obstacles (walls never overflown), the
#: ranges of tall and low obstacle heights (the rest split evenly), of POI heights, and the band.
WALL_FRACTION = 0.25
TALL_M = (12.0, 15.0)
LOW_M = (1.5, 6.0)
POI_Z_M = (1.0, 15.0)
SITE_BAND_M = (1.0, 20.0)


def _add_heights(site: dict[str, Any], seed: int) -> None:
    """Heights on ``site``'s obstacles and POIs, from a stream of their own (the 2-D layout of
    the same seed is untouched). POIs were placed clear of every footprint, so any height is
    clear of every prism."""
    rng = np.random.default_rng([seed, 3])
    for rec in site["obstacles"]:
        u = rng.random()
        if u < WALL_FRACTION:
            continue
        lo, hi = TALL_M if u < WALL_FRACTION + (1 - WALL_FRACTION) / 2 else LOW_M
        rec["height_m"] = round(float(rng.uniform(lo, hi)), 2)
    for rec in site["pois"]:
        rec["z_m"] = round(float(rng.uniform(*POI_Z_M)), 2)
    site["min_altitude_m"], site["max_altitude_m"] = SITE_BAND_M


#: ``random_site_3d``: the share of walls, half of them unbounded and half given a height in
#: ``WALL_ABOVE_BAND_M`` (above the band's top: a wall too, and a geofence exclusion); the rest
#: are low boxes of ``BOX_M``; the share of low boxes with a POI on top (``ON_TOP_CLEAR_M`` above
#: the top, plus the safety distance); the band ``BAND_3D_M``. POIs elsewhere at ``POI_Z_M``.
WALL_SHARE_3D = 0.35
WALL_ABOVE_BAND_M = (22.0, 30.0)
BOX_M = (1.0, 6.0)
ON_TOP_SHARE = 0.3
ON_TOP_CLEAR_M = 1.0
BAND_3D_M = (1.0, 20.0)


def random_site_3d(seed: int, n_pois: int = 10, *, wall_share: float = WALL_SHARE_3D,
                   on_top_share: float = ON_TOP_SHARE, name: str | None = None,
                   **layout: Any) -> dict[str, Any]:
    """A hidden-style 3-D site (issue 16): tall walls, low boxes, POIs from 1 to 15 m.

    Parameters
    ----------
    seed : random seed; the result is a pure function of the arguments.
    n_pois : POIs placed beside the obstacles (the 2-D layout of ``random_site(n_pois,
        seed=seed, **layout)``), each at ``z_m`` in ``POI_Z_M``; the POIs on top of low boxes come
        in addition (id ``<box id>top``, e.g. ``B3top``).
    wall_share : the share of obstacles that are walls (never overflown): unbounded or taller
        than the band; the others are low boxes with ``height_m`` in ``BOX_M``.
    on_top_share : the share of low boxes (polygons only) with a POI above their centroid, at
        the box's top + safety distance + ``ON_TOP_CLEAR_M`` (at most 15 m).
    layout : passed to :func:`random_site` (``width_m``, ``n_obstacles``, ``gap_m``, ...).
    """
    site = random_site(n_pois, seed=seed, name=name or f"site3d-{n_pois}-seed{seed}", **layout)
    rng = np.random.default_rng([seed, 16])
    safety = float(site["vehicle"]["safety_distance_m"])
    tops: list[dict[str, Any]] = []
    for rec in site["obstacles"]:
        u = rng.random()
        if u < wall_share / 2:
            continue  # unbounded
        if u < wall_share:
            rec["height_m"] = round(float(rng.uniform(*WALL_ABOVE_BAND_M)), 2)
            continue
        rec["height_m"] = round(float(rng.uniform(*BOX_M)), 2)
        z = rec["height_m"] + safety + ON_TOP_CLEAR_M
        if rec["type"] == "polygon" and rng.random() < on_top_share and z <= POI_Z_M[1]:
            cx, cy = np.mean(np.array(rec["vertices_m"], dtype=float), axis=0)
            tops.append({"id": f"{rec['id']}top", "x_m": round(float(cx), 2),
                         "y_m": round(float(cy), 2), "z_m": round(z, 2)})
    for rec in site["pois"]:
        rec["z_m"] = round(float(rng.uniform(*POI_Z_M)), 2)
    site["pois"] += tops
    site["min_altitude_m"], site["max_altitude_m"] = BAND_3D_M
    return site


#: :func:`low_box_site`: two POIs at 3 m either side of a 10 m x 30 m box across the way, band
#: 1-20 m (the box's top is the argument)
_LOW_BOX = {
    "name": "lowbox", "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
    "bounds": {"x_min_m": 0, "x_max_m": 60, "y_min_m": 0, "y_max_m": 40},
    "altitude_m": 5.0, "min_altitude_m": 1.0, "max_altitude_m": 20.0,
    "start": {"x_m": 5.0, "y_m": 20.0}, "end": {"x_m": 55.0, "y_m": 20.0},
    "coverage_radius_m": 2.0,
    "pois": [{"id": "A", "x_m": 15.0, "y_m": 20.0, "z_m": 3.0},
             {"id": "B", "x_m": 45.0, "y_m": 20.0, "z_m": 3.0}],
    "obstacles": [{"id": "box", "type": "polygon",
                   "vertices_m": [[25, 5], [35, 5], [35, 35], [25, 35]], "height_m": 4.0}]}


def low_box_site(height_m: float | None = 4.0) -> dict[str, Any]:
    """Two POIs at 3 m either side of a 10 m x 30 m box across the way (band 1-20 m), the box's
    top at ``height_m`` (None: unbounded, a wall)."""
    d = copy.deepcopy(_LOW_BOX)
    if height_m is None:
        del d["obstacles"][0]["height_m"]
    else:
        d["obstacles"][0]["height_m"] = height_m
    return d


def box_row_site() -> dict[str, Any]:
    """Four low boxes (3-4.5 m) across a 100 m corridor, POIs (2-6 m) between them, a wall at
    one side."""
    d = low_box_site()
    d["name"] = "box-row"
    d["bounds"] = {"x_min_m": 0, "x_max_m": 100, "y_min_m": 0, "y_max_m": 50}
    d["start"], d["end"] = {"x_m": 5.0, "y_m": 25.0}, {"x_m": 95.0, "y_m": 25.0}
    d["pois"] = [{"id": f"P{k}", "x_m": 12.0 + 20.0 * k, "y_m": 25.0, "z_m": 2.0 + k}
                 for k in range(5)]
    d["obstacles"] = [{"id": f"B{k}", "type": "polygon", "height_m": 3.0 + 0.5 * k,
                       "vertices_m": [[18 + 20 * k, 8], [26 + 20 * k, 8], [26 + 20 * k, 42],
                                      [18 + 20 * k, 42]]} for k in range(4)]
    d["obstacles"].append({"id": "W", "type": "polygon",
                           "vertices_m": [[60, 0], [62, 0], [62, 6], [60, 6]]})
    return d


def unbounded(site: dict[str, Any]) -> dict[str, Any]:
    """``site`` with every obstacle unbounded (a wall): the same footprints, POIs and band."""
    u = copy.deepcopy(site)
    for o in u.get("obstacles", []):
        o.pop("height_m", None)
    return u


def flat(site: dict[str, Any]) -> dict[str, Any]:
    """The paper's 2-D case of ``site``: no heights, no ``z_m``, no band."""
    u = unbounded(site)
    for p in u.get("pois", []):
        p.pop("z_m", None)
    u.pop("min_altitude_m", None)
    u.pop("max_altitude_m", None)
    return u
