"""Every geometric judge fails a NaN distance, and all of them agree on random polygons.

The judges: scenario validation and placement (``mission.scenario.model``), the world map
(``mission.world.worldmap``), verification (``mission.smooth.verify``), the flown clearance of the
flight report (``mission.fly.flyreport.flown_clearance``) and simlink's collision check
(``simlink.airframe.collision``). A repeated vertex once made a polygon's distance NaN everywhere
and every one of them let the obstacle vanish (issue 12). Here each is fed NaN-producing geometry
directly (validation would refuse it first), then the property test draws star-shaped polygons,
degenerate ones included (closed ring, repeated vertex, flat, NaN vertex, swapped vertices), and
probe points, and checks every judge against an independent oracle (winding number and point-segment
distances written here) with the threshold they share: the airframe radius, used as the safety
distance. The world map agrees within two cells; its paper (centre-inside) rule is held to that only
for rings validation accepts, as it cannot see a zero-width ring between cell centres
(``cover=True``, checked on every ring, can).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.core.errors import ScenarioError
from mission.core.frames import enu_to_ned
from mission.core.geometry import Polygon, clearance
from mission.fly.flyreport import flown_clearance
from mission.scenario.model import Poi, Scenario, check_placement
from mission.scenario.ranges import AIRFRAME_RADIUS_M
from mission.smooth.verify import verify_path
from mission.world.worldmap import WorldMap
from simlink.airframe.collision import CollisionChecker

T = AIRFRAME_RADIUS_M  # the shared threshold: safety distance = airframe radius
STEP = 0.1  # world map grid step in the property test
CENTRE = (20.0, 15.0)


def _site(vertices, safety: float = T) -> dict:
    return {"name": "judges", "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
            "bounds": {"x_min_m": 0, "x_max_m": 40, "y_min_m": 0, "y_max_m": 30},
            "altitude_m": 5, "start": {"x_m": 1, "y_m": 1}, "end": {"x_m": 39, "y_m": 1},
            "pois": [{"id": "P", "x_m": 38, "y_m": 28}], "vehicle": {"safety_distance_m": safety},
            "planner": {"grid_step_m": STEP},
            "obstacles": [{"id": "O", "type": "polygon", "vertices_m": vertices}]}


BASE = Scenario.from_dict(_site([[18, 13], [22, 13], [22, 17], [18, 17]]), source="site.json")


class _NanPolygon(Polygon):
    """A located polygon (finite box) whose distance is NaN everywhere, as a repeated vertex
    used to make it."""

    def signed_distance(self, pts_m):
        return np.full(len(pts_m), np.nan)


NAN_BOXED = _NanPolygon("N", ((18.0, 13.0), (22.0, 13.0), (22.0, 17.0), (18.0, 17.0)))
NAN_VERTEX = Polygon("V", ((18.0, 13.0), (22.0, 13.0), (math.nan, 17.0), (18.0, 17.0)))
FAR = (5.0, 25.0)  # 14 m from the obstacles' box


def _with(obstacle, **kw) -> Scenario:
    return dataclasses.replace(BASE, obstacles=(obstacle,), **kw)


# --- each judge fails a NaN distance ---------------------------------------------------------
def test_clearance_keeps_a_nan_from_any_obstacle() -> None:
    good = BASE.obstacles[0]
    for obs in ((good, NAN_BOXED), (NAN_BOXED, good)):
        c = clearance(obs, [FAR, CENTRE])
        assert np.isnan(c.distance_m).all()
        assert [obs[k].id for k in c.obstacle_index] == ["N", "N"]


@pytest.mark.parametrize("obstacle", [NAN_BOXED, NAN_VERTEX], ids=["nan-distance", "nan-vertex"])
def test_placement_fails_a_nan_distance(obstacle) -> None:
    sc = _with(obstacle, pois=(Poi("Q", FAR, 3.0),))
    with pytest.raises(ScenarioError, match=r"start = \(1.0, 1.0\): its distance to obstacle "
                                            r"'[NV]' is undefined \(NaN"):
        check_placement(sc)


@pytest.mark.parametrize("cover", [False, True])
def test_world_map_marks_a_nan_distance_occupied(cover) -> None:
    boxed = WorldMap.build(_with(NAN_BOXED), cover=cover)
    assert boxed.occupied.sum() >= (4 / STEP) ** 2  # at least its 4 m x 4 m box
    assert boxed.distance_m([CENTRE])[0] < 0
    everywhere = WorldMap.build(_with(NAN_VERTEX), cover=cover)
    assert everywhere.occupied.all()
    assert everywhere.distance_m([FAR])[0] < 0


@pytest.mark.parametrize("obstacle", [NAN_BOXED, NAN_VERTEX], ids=["nan-distance", "nan-vertex"])
def test_verification_fails_a_nan_distance(obstacle) -> None:
    sc = _with(obstacle)
    v = verify_path(sc, [sc.start_m, FAR, sc.end_m])
    assert not v.ok
    clear = [i for i in v.issues if i.kind == "clearance"]
    assert clear and "undefined (NaN" in clear[0].message and clear[0].id == obstacle.id


@pytest.mark.parametrize("obstacle", [NAN_BOXED, NAN_VERTEX], ids=["nan-distance", "nan-vertex"])
def test_flown_clearance_counts_a_nan_distance_as_a_collision(obstacle) -> None:
    rep = flown_clearance(_with(obstacle), np.array([[FAR[0], FAR[1], 5.0],
                                                      [FAR[0] + 1, FAR[1], 5.0]]))
    assert rep["collision"] is True and rep["obstacle"] == obstacle.id
    assert rep["distance_m"] is None and "NaN" in rep["undefined"]


# --- they all agree on random polygons ---------------------------------------------------------
def _oracle(v: np.ndarray, q: np.ndarray) -> float:
    """Signed distance of q to the ring v, written independently: the least point-segment
    distance over the edges (zero-length ones included) and the winding number for the sign."""
    if not np.isfinite(v).all():
        return math.nan
    best = math.inf
    wind = 0.0
    n = len(v)
    for k in range(n):
        a, b = v[k], v[(k + 1) % n]
        ab = b - a
        den = float(ab @ ab)
        t = 0.0 if den == 0 else min(1.0, max(0.0, float((q - a) @ ab) / den))
        best = min(best, float(np.hypot(*(a + t * ab - q))))
        u, w = a - q, b - q
        wind += math.atan2(u[0] * w[1] - u[1] * w[0], float(u @ w))
    inside = abs(round(wind / (2 * math.pi))) % 2 == 1
    return -best if inside else best


@st.composite
def _rings(draw):
    """A star-shaped simple ring about CENTRE (gaps < 180 deg), then perhaps made degenerate."""
    n = draw(st.integers(4, 7))
    ang = [(k + draw(st.floats(0.0, 0.8))) * 2 * math.pi / n for k in range(n)]
    rad = [draw(st.floats(1.0, 5.0)) for _ in range(n)]
    v = [[round(CENTRE[0] + r * math.cos(a), 2), round(CENTRE[1] + r * math.sin(a), 2)]
         for a, r in zip(ang, rad, strict=True)]
    kind = draw(st.sampled_from(["simple", "closed", "repeat", "flat", "nan", "swap"]))
    k = draw(st.integers(0, n - 1))
    if kind == "closed":
        v = v + [list(v[0])]
    elif kind == "repeat":
        v = v[:k + 1] + [list(v[k])] + v[k + 1:]
    elif kind == "flat":
        v = [[x, CENTRE[1]] for x, _ in v]
    elif kind == "nan":
        v[k] = [math.nan, v[k][1]]
    elif kind == "swap":
        j = (k + 2) % n
        v[k], v[j] = v[j], v[k]
    return kind, v


_PROBES = st.lists(st.tuples(st.floats(13.0, 27.0), st.floats(8.0, 22.0)), min_size=1,
                   max_size=6)


@settings(max_examples=60, deadline=None)
@given(ring=_rings(), probes=_PROBES)
def test_every_judge_agrees_on_random_polygons(ring, probes) -> None:
    kind, verts = ring
    v = np.asarray(verts, dtype=float)
    # validation: degenerate rings are refused naming a vertex (or the ring); simple ones pass
    try:
        Scenario.from_dict(_site(verts), source="site.json")
        refused = None
    except ScenarioError as e:
        refused = str(e)
    if kind in ("closed", "repeat", "flat", "nan"):
        assert refused is not None and refused.startswith("site.json: obstacles[0].vertices_m")
    if kind == "simple":
        assert refused is None
    # every other judge sees the raw ring as it is (bypassing validation)
    raw = Polygon("O", tuple((float(x), float(y)) for x, y in v))
    sc = _with(raw)
    maps = [WorldMap.build(sc, cover=c) for c in (False, True)]
    checker = CollisionChecker((raw,), T)
    sure = refused is None or kind in ("closed", "repeat", "flat", "nan")  # oracle defined
    for qx, qy in probes:
        q = np.array([qx, qy])
        d = _oracle(v, q)
        exact = float(raw.signed_distance(q[None])[0])
        if sure and not math.isnan(d):
            assert exact == pytest.approx(d, abs=1e-9)
        ref = d if sure else exact
        if not math.isnan(ref) and abs(ref - T) < 1e-6:
            continue  # a tie at the threshold: rounding may decide either way
        close = not ref >= T  # NaN: too close
        try:
            check_placement(dataclasses.replace(sc, pois=(Poi("Q", (qx, qy), 3.0),)))
            placed = True
        except ScenarioError as e:
            assert "pois[0] (Q)" in str(e) or math.isnan(ref)  # NaN: start fails first
            placed = False
        ver = verify_path(sc, [q, q])
        flown = flown_clearance(sc, np.array([[qx, qy, 5.0]]))
        n_m, e_m = enu_to_ned([qx, qy, 0.0])[:2]
        hit = checker.obstacle_hit(float(n_m), float(e_m)) is not None
        verdicts = {"placement": not placed,
                    "verification": any(i.kind == "clearance" for i in ver.issues),
                    "flown clearance": flown["collision"], "simlink collision": hit}
        assert verdicts == dict.fromkeys(verdicts, close), (kind, verts, (qx, qy), ref)
        for w in maps:  # within the grid's resolution
            if not w.cover and refused is not None:
                continue  # the paper's centre rule cannot see a zero-width (flat) ring; cover can
            if math.isnan(ref) or abs(ref - T) > 2 * STEP:
                assert (w.distance_m([q])[0] < T) == close, (w.cover, kind, verts, (qx, qy), ref)
