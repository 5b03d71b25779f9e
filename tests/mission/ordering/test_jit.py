"""How the ordering kernels run (mission.ordering._jit, .warmup): the Python twins of the compiled
kernels give the same tours; a cold cache runs the twins and starts the background compile;
the compile fills the cache the next run loads."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mission.ordering.memetic as memetic
from mission.ordering import _jit
from mission.ordering.crossover import dpx, nearest_neighbour_tour
from mission.ordering.local_search import iterated_local_search, neighbour_lists, optimise
from mission.ordering.tour import euclidean_matrix

ROOT = Path(__file__).resolve().parents[3]
needs_numba = pytest.mark.skipif(not _jit.HAVE_NUMBA, reason="numba not installed")


def _solve(monkeypatch, compiled: bool, dist: np.ndarray, **kw) -> list[int]:
    monkeypatch.setattr(memetic, "use_compiled", lambda n, calls: compiled)
    return memetic.solve_closed(dist, **kw).tolist()


@needs_numba
@settings(max_examples=12, deadline=None)
@given(n=st.integers(9, 45), seed=st.integers(0, 10_000), fixed=st.booleans())
def test_the_python_twins_find_the_same_tour_as_the_compiled_kernels(n, seed, fixed):
    with pytest.MonkeyPatch.context() as mp:
        dist = euclidean_matrix(np.random.default_rng(seed).uniform(0, 100, (n, 2)))
        kw = {"seed": seed, "fix_a": n - 1, "fix_b": 0} if fixed else {"seed": seed}
        twins = _solve(mp, False, dist, **kw)
        assert twins == _solve(mp, True, dist, **kw)
        assert sorted(twins) == list(range(n))


@needs_numba
def test_each_twin_matches_its_kernel_on_the_same_inputs():
    n = 30
    dist = euclidean_matrix(np.random.default_rng(3).uniform(0, 100, (n, 2)))
    nbr = neighbour_lists(dist, 10)
    rand, nn, opt, ils, cross = _jit.python_twins(_jit.rand_below, nearest_neighbour_tour,
                                                  optimise, iterated_local_search, dpx)
    rng, rng_py = _jit.rng_state(7), [int(_jit.rng_state(7)[0])]
    assert [_jit.rand_below(rng, 1000 + k) for k in range(500)] == \
        [rand(rng_py, 1000 + k) for k in range(500)]
    tour = nearest_neighbour_tour(dist, 4, n - 1, 0)
    tour_py = nn(dist.tolist(), 4, n - 1, 0)
    assert tour.tolist() == tour_py
    assert opt(dist.tolist(), nbr.tolist(), tour_py, n - 1, 0) == optimise(dist, nbr, tour,
                                                                          n - 1, 0)
    length = iterated_local_search(dist, nbr, tour, n - 1, 0, 200, 30, rng)
    assert ils(dist.tolist(), nbr.tolist(), tour_py, n - 1, 0, 200, 30, rng_py) == length
    assert tour.tolist() == tour_py and int(rng[0]) == rng_py[0]
    other = nearest_neighbour_tour(dist, 9, -1, -1)
    assert dpx(dist, nbr, tour, other, 5).tolist() == cross(dist.tolist(), nbr.tolist(), tour_py,
                                                            other.tolist(), 5)


def test_a_twin_is_plain_python_and_calls_twins():
    (ils,) = _jit.python_twins(iterated_local_search)
    assert type(ils).__name__ == "function"
    assert type(ils.__globals__["local_search"]).__name__ == "function"
    assert type(ils.__globals__["ints"]).__name__ == "function"
    with pytest.raises(LookupError):
        _jit.python_twins(len)


def test_a_cold_cache_runs_the_twins_and_starts_the_compile(monkeypatch):
    monkeypatch.setattr(_jit, "HAVE_NUMBA", True)
    monkeypatch.setattr(_jit, "load_cached", lambda kernel, *args: False)
    started = []
    import mission.ordering.warmup as warmup

    monkeypatch.setattr(warmup, "start_warmup", lambda: started.append(1) or True)
    assert _jit.use_compiled(22, [(optimise, ())]) is False and started == [1]
    # past the size where compiling pays for itself on the first run: compile, no warm-up
    assert _jit.use_compiled(_jit.PYTHON_MAX_NODES + 1, [(optimise, ())]) is True
    assert started == [1]
    # a probe that cannot tell (numba internals changed) leaves it to numba
    monkeypatch.setattr(_jit, "load_cached", lambda kernel, *args: None)
    assert _jit.use_compiled(22, [(optimise, ())]) is True


def test_without_numba_the_twins_always_run(monkeypatch):
    monkeypatch.setattr(_jit, "HAVE_NUMBA", False)
    assert _jit.use_compiled(10_000, [(optimise, ())]) is False
    assert _jit.load_cached(optimise) is None


def _probe_code() -> str:
    return ("import numpy as np\n"
            "from mission.ordering import _jit\n"
            "from mission.ordering.crossover import dpx, nearest_neighbour_tour\n"
            "from mission.ordering.local_search import iterated_local_search, optimise,"
            " neighbour_lists\n"
            "n = 20\n"
            "d = np.ascontiguousarray(np.random.default_rng(1).uniform(1, 9, (n, n)))\n"
            "nbr = neighbour_lists(d, 10); rng = _jit.rng_state(0)\n"
            "t = np.arange(n, dtype=np.int64)\n"
            "calls = [(_jit.rand_below, (rng, n)), (nearest_neighbour_tour, (d, 0, n - 1, 0)),"
            " (optimise, (d, nbr, t, n - 1, 0)),"
            " (iterated_local_search, (d, nbr, t, n - 1, 0, 1, 1, rng)),"
            " (dpx, (d, nbr, t, t, 0))]\n"
            "print(' '.join(str(_jit.load_cached(k, *a)) for k, a in calls))\n")


@needs_numba
@pytest.mark.slow
def test_the_warmup_fills_the_cache_the_solver_loads(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))

    def probe() -> str:
        return subprocess.run([sys.executable, "-c", _probe_code()], env=env, cwd=ROOT,
                              check=True, capture_output=True, text=True,
                              timeout=300).stdout.split()

    assert probe() == ["False"] * 5
    subprocess.run([sys.executable, "-m", "mission.ordering.warmup"], env=env, cwd=ROOT,
                   check=True, timeout=600)
    assert probe() == ["True"] * 5
