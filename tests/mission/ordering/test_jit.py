"""How the ordering kernels run (mission.ordering._jit): the Python twins of the compiled kernels
give the same tours; a cold cache runs the twins and starts the background compile."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mission.ordering.memetic as memetic
from mission.ordering import _jit
from mission.ordering.crossover import dpx, nearest_neighbour_tour
from mission.ordering.local_search import iterated_local_search, neighbour_lists, optimise
from mission.ordering.tour import euclidean_matrix

needs_numba = pytest.mark.skipif(not _jit.HAVE_NUMBA, reason="numba not installed")


def _solve(monkeypatch, compiled: bool, dist: np.ndarray, **kw) -> list[int]:
    monkeypatch.setattr(memetic, "use_compiled", lambda n, calls, ahead: compiled)
    return memetic.solve_memetic(dist, **kw).tolist()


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

    def ahead():
        started.append(1)

    assert _jit.use_compiled(22, [(optimise, ())], ahead) is False and started == [1]
    # past the size where compiling pays for itself on the first run: compile, no warm-up
    assert _jit.use_compiled(_jit.PYTHON_MAX_NODES + 1, [(optimise, ())], ahead) is True
    assert started == [1]
    # a probe that cannot tell (numba internals changed) leaves it to numba
    monkeypatch.setattr(_jit, "load_cached", lambda kernel, *args: None)
    assert _jit.use_compiled(22, [(optimise, ())], ahead) is True


def test_without_numba_the_twins_always_run(monkeypatch):
    monkeypatch.setattr(_jit, "HAVE_NUMBA", False)
    assert _jit.use_compiled(10_000, [(optimise, ())]) is False
    assert _jit.load_cached(optimise) is None


def test_a_cache_known_to_be_empty_is_not_probed_again(monkeypatch):
    monkeypatch.setattr(_jit, "HAVE_NUMBA", True)
    monkeypatch.setattr(_jit, "_known_uncached", False)
    probed, started = [], []
    monkeypatch.setattr(_jit, "load_cached", lambda kernel, *args: probed.append(1) or True)
    assert _jit.use_compiled(22, [(optimise, ())], lambda: started.append(1)) is True
    assert probed == [1]
    _jit.note_uncached()
    assert _jit.use_compiled(22, [(optimise, ())], lambda: started.append(1)) is False
    assert probed == [1] and started == [1]   # twins and the background compile, no probe
    assert _jit.use_compiled(_jit.PYTHON_MAX_NODES + 1, [(optimise, ())]) is True
