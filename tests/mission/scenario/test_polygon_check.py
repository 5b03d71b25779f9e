"""Polygon validation: every degenerate ring is named (vertex and reason), every simple one passes,
and the vectorised edge test agrees with a brute-force one on random rings."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.cli.main import main
from mission.scenario.polygon_check import _crossing, polygon_problem

SQUARE = [[0, 0], [10, 0], [10, 10], [0, 10]]


@pytest.mark.parametrize(("verts", "vertex", "needle"), [
    (SQUARE + [[0, 0]], 4, "repeats vertex 0 (a closed ring"),
    ([[0, 0], [10, 0], [10, 0], [10, 10], [0, 10]], 2, "repeats vertex 1 (a zero-length edge"),
    ([[0, 0], [10, 0], [5, 5], [10, 10], [0, 10], [5, 5]], 5, "repeats vertex 2 (the boundary "
                                                             "touches itself"),
    ([[0, 0], [1, 1], [2, 2]], None, "zero area"),
    ([[0, 0], [5, 0], [10, 0], [3, 0]], None, "zero area"),
    ([[0, 0], [10, 0], [10, 10], [10, 4], [0, 10]], 2, "doubles back on itself at vertex 2"),
    ([[0, 0], [10, 10], [10, 0], [0, 10]], 0, "edge 0 -> 1 touches or crosses edge 2 -> 3"),
    # a vertex lying on a non-neighbouring edge: touching, not a proper crossing
    ([[0, 0], [10, 0], [10, 10], [5, 0.0], [0, 10]], 0, "touches or crosses edge 2 -> 3"),
    ([[0, 0], [10, 0], [float("nan"), 10], [0, 10]], 2, "must be finite"),
    ([[0, 0], [10, 0]], None, "at least 3 vertices"),
    ([[0, 0], [1e300, 0], [0, 1e300]], 1, "must be within 1e+07 m of the origin"),
])
def test_degenerate_rings_are_named(verts, vertex, needle) -> None:
    bad = polygon_problem(verts)
    assert bad is not None
    assert bad.vertex == vertex
    assert needle in bad.message


@pytest.mark.parametrize("verts", [
    SQUARE,
    [[0, 0], [10, 0], [5, 1e-3]],  # a thin sliver is still a polygon
    [[0, 0], [5, 0], [10, 0], [10, 10], [0, 10]],  # a straight-through vertex is harmless
    [[0, 0], [10, 0], [10, 10], [6, 10], [6, 2], [4, 2], [4, 10], [0, 10]],  # a U (concave)
    [[1e6, 1e6], [1e6 + 10, 1e6], [1e6 + 10, 1e6 + 10]],  # far from the origin
])
def test_simple_rings_pass(verts) -> None:
    assert polygon_problem(verts) is None


def _brute_crossing(v: np.ndarray) -> bool:
    """Every non-neighbouring edge pair with the closed orientation test, in Python."""
    n = len(v)

    def orient(a, b, c):
        return np.sign((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    def on(a, b, c):  # c on segment a-b, given collinear
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and \
            min(a[1], b[1]) <= c[1] <= max(a[1], b[1])

    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue
            p1, p2, p3, p4 = v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]
            d1, d2, d3, d4 = orient(p3, p4, p1), orient(p3, p4, p2), orient(p1, p2, p3), \
                orient(p1, p2, p4)
            if d1 * d2 < 0 and d3 * d4 < 0:
                return True
            if (d1 == 0 and on(p3, p4, p1)) or (d2 == 0 and on(p3, p4, p2)) or \
                    (d3 == 0 and on(p1, p2, p3)) or (d4 == 0 and on(p1, p2, p4)):
                return True
    return False


@given(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=3, max_size=9))
def test_vectorised_check_agrees_with_brute_force(pts) -> None:
    """Small integer grids make repeats, spikes, collinear runs and touching edges common."""
    v = np.asarray(pts, dtype=float)
    bad = polygon_problem(v)
    distinct = len({tuple(p) for p in pts}) == len(pts)
    if not distinct:
        assert bad is not None and "repeats vertex" in bad.message
        return
    if bad is None:
        assert not _brute_crossing(v)
    elif "touches or crosses" in bad.message:
        assert _brute_crossing(v)
    # the numpy and the compiled pair tests find the same least pair, exactly when brute force
    # finds one
    found = _crossing(v, "numpy")
    assert _crossing(v, "jit") == found
    assert (found is not None) == _brute_crossing(v)


def test_sun_of_thin_rays_is_simple_and_a_crossing_in_it_is_found() -> None:
    """n / 2 long thin rays: every edge's box overlaps the others' along both axes."""
    n = 1000
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    r = np.where(np.arange(n) % 2 == 0, 50.0, 1.0)
    v = np.column_stack([r * np.cos(a), r * np.sin(a)])
    assert polygon_problem(v) is None
    assert _crossing(v, "jit") is None
    v[250] = -v[250]  # one ray tip flipped across the centre: crosses many rays
    bad = polygon_problem(v)
    assert bad is not None and "touches or crosses" in bad.message
    assert _crossing(v, "jit") == _crossing(v, "numpy")


def test_big_ring_is_simple_and_a_crossing_in_it_is_found() -> None:
    n = 10_000
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    r = 10.0 + 2.0 * np.sin(7.0 * a)
    v = np.column_stack([r * np.cos(a), r * np.sin(a)])
    assert polygon_problem(v) is None
    v[5000] = v[0] + (0.5, 0.0)  # a long spike across the ring
    bad = polygon_problem(v)
    assert bad is not None and "touches or crosses" in bad.message


WALL_SITE = {"name": "wall", "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
             "bounds": {"x_min_m": 0, "x_max_m": 40, "y_min_m": 0, "y_max_m": 30},
             "altitude_m": 5, "start": {"x_m": 5, "y_m": 15}, "end": {"x_m": 35, "y_m": 15},
             "pois": [{"id": "P1", "x_m": 30, "y_m": 15}], "planner": {"metric": "euclidean"},
             "obstacles": [{"id": "W", "type": "polygon",
                            "vertices_m": [[18, 5], [22, 5], [22, 25], [18, 25], [18, 5]]}]}


@pytest.mark.parametrize("command", ["plan", "fly", "fly-trajectory"])
def test_closed_ring_through_the_clis_exits_2_naming_the_vertex(tmp_path, capsys,
                                                                write_scenario, command) -> None:
    """The issue's wall: last vertex = first used to vanish, so `mission plan` exited 0 through
    it and `mission fly --sim` reported COMPLETED, collision False."""
    from simlink.cli.main import main as simlink_main
    from simlink.vehicle.trajectories import hops

    src = write_scenario(WALL_SITE, "site.json")
    out = tmp_path / "out"
    if command == "plan":
        rc = main(["plan", str(src), "--out", str(out)])
    elif command == "fly":
        rc = main(["fly", str(src), "--sim", "--out", str(out)])
    else:
        traj = tmp_path / "trajectory.csv"
        hops([(5, 15, 0), (5, 15, 5), (35, 15, 5)], [3.0, 5.0]).to_csv(traj, 50)
        rc = simlink_main(["fly-trajectory", str(traj), "--scenario", str(src),
                           "--log", str(out / "flight.csv")])
    assert rc == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "site.json: obstacles[0].vertices_m[4] = [18, 5]: repeats vertex 0" in err
    assert "Traceback" not in err
    assert not out.exists()
