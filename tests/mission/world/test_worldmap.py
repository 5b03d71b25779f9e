"""World map: occupancy grid, signed EDT (vs brute force), bilinear lookup, memory bound."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mission.core.errors import ScenarioError
from mission.core.geometry import signed_distance
from mission.scenario.model import Scenario
from mission.world.worldmap import WorldMap, _edt, _signed_edt, forget_built_maps, grid_spec


def _scenario(obstacles: list[dict], *, width: float = 40.0, height: float = 30.0,
              planner: dict | None = None) -> Scenario:
    return Scenario.from_dict({
        "name": "t",
        "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
        "bounds": {"x_min_m": 0, "x_max_m": width, "y_min_m": 0, "y_max_m": height},
        "altitude_m": 5.0,
        "start": {"x_m": 1.0, "y_m": 1.0},
        "pois": [{"id": "P1", "x_m": width - 1.0, "y_m": height - 1.0}],
        "obstacles": obstacles,
        "planner": planner or {},
    }, source="t.json")


_OBSTACLES = [
    {"id": "C1", "type": "circle", "x_m": 12.0, "y_m": 14.0, "radius_m": 4.0},
    {"id": "B1", "type": "polygon", "vertices_m": [[22, 6], [33, 9], [30, 22], [24, 18]]},
]


@pytest.fixture(scope="module")
def site() -> Scenario:
    return _scenario(_OBSTACLES)


@pytest.fixture(scope="module")
def world(site: Scenario) -> WorldMap:
    return WorldMap.build(site)


def _brute_sdf(occ: np.ndarray, step: float) -> np.ndarray:
    jj, ii = np.indices(occ.shape)
    cells = np.column_stack([jj.ravel(), ii.ravel()]).astype(float)
    flat = occ.ravel()
    d = np.hypot(*(cells[:, None, :] - cells[None, :, :]).transpose(2, 0, 1))
    to_occ = np.where(flat[None, :], d, np.inf).min(axis=1)
    to_free = np.where(~flat[None, :], d, np.inf).min(axis=1)
    out = np.where(flat, -(to_free - 0.5), to_occ - 0.5) * step
    return out.reshape(occ.shape)


@settings(max_examples=60, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(1, 9), st.integers(1, 9))),
       st.sampled_from([0.1, 0.25, 1.0]))
def test_signed_edt_equals_brute_force(occ: np.ndarray, step: float) -> None:
    sdf = _signed_edt(occ.copy(), step, far=1e3)
    if not occ.any():
        assert np.all(sdf == 1e3)
    elif occ.all():
        assert np.all(sdf == -1e3)
    else:
        np.testing.assert_allclose(sdf, _brute_sdf(occ, step), atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.0, 0.2))
def test_tiled_edt_is_exact_within_the_halo(seed: int, density: float) -> None:
    rng = np.random.default_rng(seed)
    occ = rng.random((37, 29)) < density
    occ[rng.integers(0, 37), rng.integers(0, 29)] = True
    whole = _signed_edt(occ.copy(), 0.5, far=1e3, tile=1000, halo=1000)
    tiled = _signed_edt(occ.copy(), 0.5, far=1e3, tile=8, halo=5)
    cap = (5 - 0.5) * 0.5
    np.testing.assert_allclose(tiled, np.clip(whole, -cap, cap), atol=1e-9)


def test_sign_inside_and_outside(world: WorldMap) -> None:
    inside = np.array([[12.0, 14.0], [10.0, 12.5], [27.0, 13.0], [25.0, 16.0]])
    outside = np.array([[3.0, 3.0], [20.0, 25.0], [36.0, 5.0], [12.0, 22.0]])
    assert np.all(world.distance_m(inside) < 0)
    assert np.all(world.distance_m(outside) > 0)
    assert world.occupied[_cell(world, (12.0, 14.0))]
    assert not world.occupied[_cell(world, (3.0, 3.0))]


def _cell(world: WorldMap, xy: tuple[float, float]) -> tuple[int, int]:
    return (int(round((xy[1] - world.y0_m) / world.step_m)),
            int(round((xy[0] - world.x0_m) / world.step_m)))


def test_lookup_at_cell_centres_is_the_grid(world: WorldMap) -> None:
    xs, ys = world.cell_centres_m()
    gx, gy = np.meshgrid(xs[::7], ys[::5])
    d = world.distance_m(np.column_stack([gx.ravel(), gy.ravel()]))
    np.testing.assert_allclose(d, world.sdf_m[::5, ::7].ravel(), atol=1e-9)


def test_within_a_cell_of_exact_geometry(site: Scenario, world: WorldMap) -> None:
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(0, 40, 4000), rng.uniform(0, 30, 4000)])
    exact = signed_distance(site.obstacles, pts)
    near = np.abs(exact) < 8.0
    err = world.distance_m(pts)[near] - exact[near]
    assert np.max(np.abs(err)) <= world.step_m
    assert abs(np.mean(err)) < 0.25 * world.step_m  # the half-cell bias is corrected


def test_cover_map_is_conservative(site: Scenario) -> None:
    cover = WorldMap.build(site, cover=True)
    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(0, 40, 4000), rng.uniform(0, 30, 4000)])
    exact = signed_distance(site.obstacles, pts)
    err = cover.distance_m(pts) - exact
    near = np.abs(exact) < 8.0
    assert np.max(err[near]) <= 0.25 * cover.step_m
    assert np.min(err[near]) >= -1.5 * cover.step_m


def test_thin_wall_is_not_lost_with_cover() -> None:
    wall = [{"id": "W", "type": "polygon",
             "vertices_m": [[10.0, 2.0], [10.05, 2.0], [30.05, 28.0], [30.0, 28.0]]}]
    sc = _scenario(wall)
    cover = WorldMap.build(sc, cover=True)
    # along the wall every sample reads occupied-or-touching
    t = np.linspace(0.0, 1.0, 400)[:, None]
    on_wall = np.array([10.025, 2.0]) + t * np.array([20.0, 26.0])
    assert np.all(cover.distance_m(on_wall) <= 0.25 * cover.step_m)
    assert cover.occupied.sum() >= 26.0 / cover.step_m


@settings(max_examples=40, deadline=None)
@given(st.floats(0.05, 0.95), st.floats(0.05, 0.95), st.integers(0, 10_000))
def test_gradient_matches_finite_differences(fx: float, fy: float, k: int) -> None:
    world = _WORLD
    ny, nx = world.shape
    i, j = 1 + k % (nx - 3), 1 + (k * 7919) % (ny - 3)
    p = np.array([[world.x0_m + (i + fx) * world.step_m, world.y0_m + (j + fy) * world.step_m]])
    _, g = world.distance_and_gradient(p)
    eps = 1e-5 * world.step_m
    num = [(world.distance_m(p + e) - world.distance_m(p - e))[0] / (2 * eps)
           for e in (np.array([[eps, 0.0]]), np.array([[0.0, eps]]))]
    np.testing.assert_allclose(g[0], num, atol=1e-5)


_WORLD = WorldMap.build(_scenario(_OBSTACLES))


def test_off_grid_points_clamp_and_point_back_inside(world: WorldMap) -> None:
    x_min, y_min, x_max, y_max = world.extent_m
    probes = np.array([[x_min - 5.0, 10.0], [x_max + 3.0, 12.0], [20.0, y_min - 2.0],
                       [x_max + 4.0, y_max + 4.0]])
    edge = np.column_stack([np.clip(probes[:, 0], x_min, x_max),
                            np.clip(probes[:, 1], y_min, y_max)])
    d, g = world.distance_and_gradient(probes)
    d_edge = world.distance_m(edge)
    np.testing.assert_allclose(d, d_edge - np.hypot(*(probes - edge).T))
    inward = edge - probes
    assert np.all(np.einsum("ij,ij->i", g, inward) > 0)
    assert np.all(np.isfinite(g))


def test_no_obstacles_is_tiny_and_flat() -> None:
    sc = _scenario([], width=3000.0, height=3000.0)
    w = WorldMap.build(sc)
    assert w.occupied.size <= 40 * 40
    assert not w.occupied.any()
    d, g = w.distance_and_gradient(np.array([[10.0, 10.0], [1500.0, 2000.0]]))
    assert np.all(d == w.far_m) and w.far_m > 3000.0
    np.testing.assert_array_equal(g, 0.0)


def test_two_km_site_coarsens_and_stays_bounded(caplog: pytest.LogCaptureFixture) -> None:
    sc = _scenario([{"id": "C", "type": "circle", "x_m": 1000, "y_m": 1000, "radius_m": 10}],
                   width=2000.0, height=2000.0)
    with caplog.at_level(logging.WARNING, logger="mission.world.worldmap"):
        spec = grid_spec(sc)
    assert spec.coarsened and spec.cells <= sc.planner.max_grid_cells
    assert spec.step_m > 0.25
    assert f"{spec.step_m:.3g} m" in caplog.text and "coarsened" in caplog.text
    # build it for real with a smaller cap: bounded and still sees the obstacle
    small = _scenario([{"id": "C", "type": "circle", "x_m": 1000, "y_m": 1000, "radius_m": 10}],
                      width=2000.0, height=2000.0, planner={"max_grid_cells": 250_000})
    w = WorldMap.build(small)
    assert w.occupied.size <= 250_000
    assert w.step_m == pytest.approx(grid_spec(small).step_m)
    assert w.distance_m(np.array([[1000.0, 1000.0]]))[0] < -5.0
    assert w.distance_m(np.array([[1030.0, 1000.0]]))[0] == pytest.approx(20.0, abs=w.step_m)


def test_arrays_are_read_only(world: WorldMap) -> None:
    with pytest.raises(ValueError):
        world.sdf_m[0, 0] = 1.0
    with pytest.raises(ValueError):
        world.occupied[0, 0] = True


def test_bad_step_is_a_scenario_error(site: Scenario) -> None:
    with pytest.raises(ScenarioError, match="grid_step_m"):
        WorldMap.build(site, step_m=-1.0)


@pytest.mark.parametrize("name", ["small.json", "substation.json", "large.json"])
def test_bundled_missions_build(name: str) -> None:
    from pathlib import Path
    sc = Scenario.from_file(Path(__file__).parents[3] / "missions" / name)
    w = WorldMap.build(sc)
    assert w.step_m == pytest.approx(sc.planner.grid_step_m)
    d = w.distance_m(sc.poi_xy_m)
    assert np.all(d > sc.vehicle.safety_distance_m - w.step_m)
    assert math.isfinite(float(w.sdf_m.min()))


def test_big_many_sided_polygon_is_rasterised_in_chunks() -> None:
    ang = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
    verts = [[40 + 30 * math.cos(a), 40 + 30 * math.sin(a)] for a in ang]
    sc = _scenario([{"id": "G", "type": "polygon", "vertices_m": verts}], width=80.0,
                   height=80.0)
    w = WorldMap.build(sc)
    xs, ys = w.cell_centres_m()
    gx, gy = np.meshgrid(xs, ys)
    centres = np.column_stack([gx.ravel(), gy.ravel()])
    exact_inside = signed_distance(sc.obstacles, centres) <= 0.0
    np.testing.assert_array_equal(w.occupied.ravel(), exact_inside)


def test_non_finite_points_give_nan_not_a_wild_index(world: WorldMap) -> None:
    pts = np.array([[np.nan, 3.0], [5.0, np.inf], [5.0, 5.0]])
    d, g = world.distance_and_gradient(pts)
    assert np.isnan(d[:2]).all() and np.isnan(g[:2]).all()
    assert np.isfinite(d[2]) and np.isfinite(g[2]).all()


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 10_000), st.booleans())
def test_kept_maps_and_rasters_give_a_fresh_builds_numbers(seed: int, cover: bool) -> None:
    # the prism field's pattern: each height class, then every footprint, on one grid; then the
    # same builds again (kept maps); every map equals the one built with nothing kept
    rng = np.random.default_rng(seed)
    obstacles = []
    for k in range(6):
        x, y = rng.uniform(4, 36), rng.uniform(4, 26)
        if k % 2:
            obstacles.append({"id": f"C{k}", "type": "circle", "x_m": x, "y_m": y,
                              "radius_m": float(rng.uniform(0.5, 3))})
        else:
            w, h = rng.uniform(0.3, 6, size=2)
            obstacles.append({"id": f"B{k}", "type": "polygon",
                              "vertices_m": [[x, y], [x + w, y], [x + w, y + h], [x, y + h]]})
    sc = _scenario(obstacles)
    groups = [sc.obstacles[:2], sc.obstacles[2:5], sc.obstacles[5:], None]
    step = float(rng.choice([0.25, 0.3, 0.5]))
    forget_built_maps()
    kept = [WorldMap.build(sc, step_m=step, cover=cover, obstacles=g) for g in groups]
    again = [WorldMap.build(sc, step_m=step, cover=cover, obstacles=g) for g in groups]
    for a, b in zip(kept, again, strict=True):
        assert a is b
    for g, a in zip(groups, kept, strict=True):
        forget_built_maps()
        fresh = WorldMap.build(sc, step_m=step, cover=cover, obstacles=g)
        assert fresh is not a
        assert np.array_equal(fresh.occupied, a.occupied)
        assert np.array_equal(fresh.sdf_m, a.sdf_m)
    # another grid (step or cover) is another map
    other = WorldMap.build(sc, step_m=step, cover=not cover)
    assert other is not kept[-1] and other.cover is not cover


def test_a_map_with_an_unlocatable_obstacle_is_not_kept(caplog: pytest.LogCaptureFixture
                                                        ) -> None:
    from mission.core.geometry import Circle

    sc = _scenario(_OBSTACLES)
    bad = (Circle("X", (float("nan"), 3.0), 1.0),)
    with caplog.at_level(logging.WARNING, logger="mission.world.worldmap"):
        a = WorldMap.build(sc, obstacles=bad)
        b = WorldMap.build(sc, obstacles=bad)
    assert a is not b and a.occupied.all()
    assert sum("non-finite bounding box" in r.getMessage() for r in caplog.records) == 2


@settings(max_examples=20, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(1, 40), st.integers(1, 40))))
def test_edt_is_scipys_number_for_number(mask: np.ndarray) -> None:
    from scipy.ndimage import distance_transform_edt

    assert np.array_equal(_edt(mask), distance_transform_edt(mask))
