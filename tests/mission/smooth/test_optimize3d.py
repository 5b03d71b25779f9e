"""The B-spline in 3-D: over a low box (shorter than the unbounded site), round a tall wall,
verified against the exact prisms, POI spheres and the altitude band."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp
from sites3d import low_box

from mission.ordering import order_pois
from mission.smooth.optimize import optimize_path
from mission.smooth.verify import verify_path
from mission.world.prismfield import PrismField


def _plan(height_m: float | None):
    sc = low_box(height_m)
    path = optimize_path(sc, PrismField.build(sc), order_pois(sc))
    _, xyz = path.sample(0.05)
    return sc, path, xyz


@pytest.fixture(scope="module")
def low():
    return _plan(4.0)


def test_3d_plan_goes_over_the_low_box_and_is_shorter(low):
    sc, path, xyz = low
    _, wall_path, _ = _plan(None)
    assert xyz.shape[1] == 3
    assert path.length_m < 0.8 * wall_path.length_m
    over = (xyz[:, 0] > 25) & (xyz[:, 0] < 35)
    assert over.any()
    assert np.all(np.abs(xyz[over, 1] - 20.0) < 3.0)
    assert xyz[over, 2].min() >= 4.0 + sc.vehicle.safety_distance_m - 1e-6


def test_3d_plan_verifies_exactly(low):
    sc, path, xyz = low
    ver = verify_path(sc, xyz)
    assert ver.ok, ver.failures
    assert ver.min_clearance_m >= sc.vehicle.safety_distance_m
    # covered within the POI spheres (A and B at 3 m), ends at the cruise height
    for p in sc.pois:
        d = np.linalg.norm(xyz - [*p.xy_m, p.z_m], axis=1).min()
        assert d <= p.radius_m
    assert xyz[0, 2] == pytest.approx(sc.altitude_m) and xyz[-1, 2] == pytest.approx(5.0)
    assert xyz[:, 2].min() >= sc.min_altitude_m and xyz[:, 2].max() <= sc.max_altitude_m


def test_tall_wall_is_still_gone_around():
    sc, path, xyz = _plan(19.0)
    across = (xyz[:, 0] > 24) & (xyz[:, 0] < 36)
    assert np.all((xyz[across, 1] > 35) | (xyz[across, 1] < 5))
    assert verify_path(sc, xyz).ok


def test_3d_jacobian_matches_finite_differences_with_every_block_active():
    from scipy.optimize._numdiff import approx_derivative

    from mission.smooth.bspline import BSpline
    from mission.smooth.optimize import _RepairState
    from mission.smooth.residuals import PathProblem, Weights

    sc = low_box(4.0)
    field = PrismField.build(sc)
    rng = np.random.default_rng(4)
    ctrl = np.column_stack([np.linspace(5, 55, 16), 20 + rng.normal(0, 3, 16),
                            5 + rng.normal(0, 1.5, 16)])
    ctrl[0, 2] = ctrl[-1, 2] = sc.altitude_m
    ctrl[6:9, 2] = 4.5  # through the box's top: the obstacle term in 3-D
    ctrl[2:5, 2] = -1.0  # below the band: the altitude hinge
    ctrl[9:14] = np.linspace(ctrl[9], ctrl[9] + [1.0, 0.3, 0.2], 5)  # bunched: parameter speed
    spline = BSpline(ctrl, 5)
    state = _RepairState.fresh(sc, spline)
    problem = PathProblem(sc, field, spline, state.targets(spline), Weights(), 60.0)
    assert problem.dim == 3 and problem.vertical_scale == pytest.approx(5.0)
    x = problem.pack(ctrl, 14.0)
    blocks = problem.blocks(x)
    for name in ("obstacle", "poi", "bounds", "smooth_v", "smooth_j", "boundary", "param_speed"):
        assert np.any(blocks[name] != 0), name
    jac = problem.jacobian(x).toarray()
    num = approx_derivative(problem.residuals, x, method="3-point")
    scale = np.abs(num).max()
    close = np.isclose(jac, num, atol=1e-5 * scale, rtol=1e-4)
    assert close.mean() > 0.999
    assert np.allclose(jac[:, -1], num[:, -1], atol=1e-5 * scale)
    # the pattern's CSR is canonical (rows' columns sorted, no stored zeros): the matrix a dense
    # Jacobian converts to, entry for entry, as the triplet assembly it replaced gave
    sparse = problem.jacobian(x)
    canon = sp.csr_array(jac)
    assert sparse.has_sorted_indices and np.all(sparse.data != 0)
    assert np.array_equal(sparse.indptr, canon.indptr)
    assert np.array_equal(sparse.indices, canon.indices)
    assert np.array_equal(sparse.data, canon.data)
    # a second point with other active rows reuses the pattern
    x2 = x + 0.1 * rng.standard_normal(len(x))
    assert np.array_equal(problem.jacobian(x2).toarray(),
                          _dense_from_pattern(problem, x2))
    # the smoothness rows are read without testing their factors: the same CSR arrays as
    # testing every row (zeros dropped alike: a tau value of 0 at the resting ends)
    pattern = problem._pattern
    assert pattern.dense_rows > 0
    tested = dataclasses.replace(pattern, dense_rows=0, dense_factors=0)
    for point in (x, x2, problem.pack(spline.control_points, 14.0)):
        factors = problem._jacobian_factors(problem._eval(point))
        a, b = pattern.matrix(factors), tested.matrix(factors)
        for name in ("data", "indices", "indptr"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    # the residual vector is its blocks, in order
    assert np.array_equal(problem.residuals(x2), np.concatenate(list(problem.blocks(x2).values())))


def _dense_from_pattern(problem, x):
    """Every pattern entry coef * factor, dense (no row skipped): what matrix() must equal."""
    pattern = problem._pattern
    factors = problem._jacobian_factors(problem._eval(x))
    dense = np.zeros(pattern.shape)
    rows = np.repeat(np.arange(pattern.shape[0]), np.diff(pattern.indptr))
    dense[rows, pattern.indices] = pattern.coef * factors[pattern.source]
    return dense


def test_a_3d_scenario_with_the_2d_map_is_a_clear_error():
    # a library user passing WorldMap for a scenario with heights got a numpy broadcast error
    import json
    from pathlib import Path

    from mission.scenario.model import Scenario
    from mission.world.worldmap import WorldMap

    root = Path(__file__).resolve().parents[3]
    sc = Scenario.from_dict(json.loads((root / "missions" / "substation.json").read_text()),
                            source="substation.json")
    assert sc.is_3d
    with pytest.raises(ValueError, match=r"is 3-D .* pass mission.world.prismfield.PrismField"):
        optimize_path(sc, WorldMap.build(sc), None, initial=None)
