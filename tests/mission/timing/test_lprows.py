"""The jerk LP by row generation (``mission.timing.lprows``): the full LP's optimum, every row
of the full LP satisfied, and the full LP solved instead whenever row generation fails."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from timing_cases import figure_eight, scenario

import mission.timing.lprows as lprows
import mission.timing.topp as topp
from mission.smooth.path import ArcLengthPath
from mission.timing.highs import LpResult, solve_lp
from mission.timing.jerk_limited import time_flight
from mission.timing.lprows import solve_lp_rows

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").exists())
FEAS_TOL = 1e-7   # HiGHS's primal feasibility tolerance (its default, kept by both solves)


def full_lp(cost, a, h, lo, hi) -> LpResult:
    csc = sp.csr_matrix(a).tocsc()
    return solve_lp(cost, csc.indptr, csc.indices, csc.data, h, lo, hi)


def assert_same_optimum(got: LpResult, want: LpResult, cost, a, h, lo, hi) -> None:
    """``got`` satisfies every row and bound of the full LP and has ``want``'s objective."""
    assert got.ok and want.ok
    assert np.max(a @ got.x - h) <= FEAS_TOL
    assert np.all((got.x >= lo - FEAS_TOL) & (got.x <= hi + FEAS_TOL))
    assert cost @ got.x == pytest.approx(cost @ want.x, rel=1e-9, abs=1e-12)


def banded_lp(seed: int, n: int = 400, kinds: int = 6):
    """An LP shaped like the jerk LP: ``kinds`` kinds of rows, one per interior node each, on
    the nodes ``i - 1, i, i + 1``, rows in (kind, node) order; costs < 0 over five decades, a
    box ``0 <= x <= cap``; most rows slack at the optimum. Returns the LP and its row keys."""
    rng = np.random.default_rng(seed)
    i = np.arange(1, n - 1)
    rows, cols, vals, rhs, keys = [], [], [], [], []
    for k in range(kinds):
        r0 = sum(len(x) for x in rhs)
        c = rng.normal(size=(3, n - 2)) * rng.uniform(0.2, 5.0)
        for off, coef in zip((-1, 0, 1), c, strict=True):
            rows.append(r0 + np.arange(n - 2))
            cols.append(i + off)
            vals.append(coef)
        # b = 0 is feasible (h >= 0); h spread so that only some rows bind
        rhs.append(rng.uniform(0.05, 1.0, n - 2) * rng.choice([1.0, 30.0], n - 2, p=[0.3, 0.7]))
        keys.append(k * 2 * n + i)
    a = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(sum(len(x) for x in rhs), n))
    cost = -(10.0 ** rng.uniform(-5.0, 0.0, n))
    cap = rng.uniform(0.0, 3.0, n)
    return cost, a, np.concatenate(rhs), np.zeros(n), cap, np.concatenate(keys)


@pytest.mark.parametrize("seed", range(8))
def test_a_random_banded_lp_has_the_full_lps_optimum(seed):
    cost, a, h, lo, hi, key = banded_lp(seed)
    got = solve_lp_rows(cost, a, h, lo, hi, key)
    assert_same_optimum(got, full_lp(cost, a, h, lo, hi), cost, a, h, lo, hi)


@pytest.mark.parametrize("reach", [1, 3, 40])
def test_the_optimum_does_not_depend_on_the_reach(reach):
    cost, a, h, lo, hi, key = banded_lp(3)
    got = lprows._generate(cost, a, h, lo, hi, key, reach, 200)   # no fallback here
    assert_same_optimum(got, full_lp(cost, a, h, lo, hi), cost, a, h, lo, hi)


def capture_jerk_lps(monkeypatch) -> list[tuple]:
    """The arguments of every ``solve_lp_rows`` call ``_jerk_lp`` makes from now on."""
    seen: list[tuple] = []
    real = topp.solve_lp_rows

    def spy(*args, **kw):
        seen.append(args)
        return real(*args, **kw)
    monkeypatch.setattr(topp, "solve_lp_rows", spy)
    return seen


def test_the_substations_jerk_lp_has_the_full_lps_optimum(monkeypatch):
    from mission.pipeline.run import plan
    from mission.scenario.model import Scenario

    seen = capture_jerk_lps(monkeypatch)
    plan(Scenario.from_file(ROOT / "missions" / "substation.json"))
    assert len(seen) == 1
    cost, a, h, lo, hi, key = seen[0]
    assert a.shape[0] > 10 * a.shape[1]   # many more rows than columns: the case it is for
    rounds = []
    real_near = lprows._near
    monkeypatch.setattr(lprows, "_near", lambda *x: rounds.append(1) or real_near(*x))
    got = lprows._generate(cost, a, h, lo, hi, key, lprows.FIRST_REACH, lprows.MAX_ROUNDS)
    want = full_lp(cost, a, h, lo, hi)
    assert_same_optimum(got, want, cost, a, h, lo, hi)
    assert 1 <= len(rounds) < lprows.MAX_ROUNDS
    np.testing.assert_allclose(got.x, want.x, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("speed", [3.0, 8.0])
def test_a_figure_eights_jerk_lp_has_the_full_lps_optimum(monkeypatch, speed):
    seen = capture_jerk_lps(monkeypatch)
    time_flight(scenario(max_speed_m_s=speed), ArcLengthPath.from_curve(figure_eight(15.0),
                                                                         z_m=8.0))
    assert seen
    for cost, a, h, lo, hi, key in seen:
        got = lprows._generate(cost, a, h, lo, hi, key, lprows.FIRST_REACH, lprows.MAX_ROUNDS)
        assert_same_optimum(got, full_lp(cost, a, h, lo, hi), cost, a, h, lo, hi)


def test_a_failed_row_generation_solves_the_full_lp(caplog):
    cost, a, h, lo, hi, key = banded_lp(5)
    assert not lprows._generate(cost, a, h, lo, hi, key, 1, 0).ok   # one round is not enough
    with caplog.at_level(logging.DEBUG, logger="mission.timing.lprows"):
        got = solve_lp_rows(cost, a, h, lo, hi, key, reach=1, max_rounds=0)
    assert "rows still violated after 0 rounds; the full LP" in caplog.text
    assert_same_optimum(got, full_lp(cost, a, h, lo, hi), cost, a, h, lo, hi)


def test_a_flight_times_the_same_when_row_generation_fails(monkeypatch):
    sc = scenario()
    path = ArcLengthPath.from_curve(figure_eight(15.0), z_m=8.0)
    one = time_flight(sc, path)
    calls = []

    def fail(*args):
        calls.append(1)
        return LpResult(None, False, "forced")
    monkeypatch.setattr(lprows, "_generate", fail)
    again = time_flight(sc, path)   # the full LP: refused were any limit broken
    assert calls
    assert again.summary.duration_s == pytest.approx(one.summary.duration_s, rel=1e-9)


def test_an_infeasible_lp_is_reported_by_the_full_lp():
    # x0 + x1 <= -1 with x >= 0: no subset of rows finds an optimum, nor does the full LP
    a = sp.csr_matrix(np.array([[1.0, 1.0], [1.0, 0.0]]))
    got = solve_lp_rows(np.array([-1.0, -1.0]), a, np.array([-1.0, 5.0]), np.zeros(2),
                        np.ones(2), np.array([0, 1]))
    assert not got.ok and got.x is None
    assert "nfeasible" in got.message


def test_row_keys_must_be_ascending_one_per_row():
    a = sp.csr_matrix(np.eye(3))
    args = (-np.ones(3), a, np.ones(3), np.zeros(3), np.ones(3))
    with pytest.raises(ValueError, match="row_key of shape"):
        solve_lp_rows(*args, np.array([2, 1, 0]))
    with pytest.raises(ValueError, match="row_key of shape"):
        solve_lp_rows(*args, np.array([0, 1]))


def test_near_marks_the_rows_within_reach_of_a_key():
    rng = np.random.default_rng(2)
    key = np.sort(rng.integers(0, 300, 200))
    rows = rng.choice(200, 7, replace=False)
    for reach in (0, 2, 11):
        want = np.any(np.abs(key[:, None] - key[None, rows]) <= reach, axis=1)
        np.testing.assert_array_equal(lprows._near(key, rows, reach), want)
