"""The memetic solve in a second process (mission.ordering.kernelhost): the same tour as here,
whether the host solved it, found no compiled kernels, or died."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mission.ordering import _jit
from mission.ordering.kernelhost import KernelHost, worth_a_host
from mission.ordering.memetic import MemeticConfig, solve_closed
from mission.ordering.threeopt import THREEOPT_MAX_NODES
from mission.ordering.tour import euclidean_matrix

ROOT = Path(__file__).resolve().parents[3]
needs_numba = pytest.mark.skipif(not _jit.HAVE_NUMBA, reason="numba not installed")
N = THREEOPT_MAX_NODES + 1   # the smallest instance the memetic solver (and so a host) solves
SMALL = MemeticConfig(population=2, generations=1, init_kicks_per_node=1,
                      child_kicks_per_node=1, best_kicks_per_node=1)   # quick as Python twins


def _dist(n: int, seed: int) -> np.ndarray:
    return euclidean_matrix(np.random.default_rng(seed).uniform(0, 100, (n, 2)))


def _empty_cache_host(monkeypatch, tmp_path) -> None:
    """Hosts started from here on find an empty numba cache. They are spawned: numba reads
    NUMBA_CACHE_DIR once, at its import, so a host forked from this process (single-threaded
    when this test runs without the others) would keep this process's cache directory and its
    kernels."""
    import multiprocessing

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "empty"))
    monkeypatch.setattr("mission.ordering.kernelhost.helper_context",
                        lambda: multiprocessing.get_context("spawn"))


def test_without_compiled_kernels_the_solve_runs_here_with_the_same_tour(monkeypatch, tmp_path):
    _empty_cache_host(monkeypatch, tmp_path)  # the host's cache: empty
    monkeypatch.setattr(_jit, "_known_uncached", False)  # restored after the test
    monkeypatch.setattr("mission.ordering.memetic.use_compiled", lambda n, calls, ahead: False)
    dist = _dist(N, 4)
    seen = []
    with KernelHost() as host:
        tour = host.solve_closed(dist, seed=3, fix_a=N - 1, fix_b=0, config=SMALL,
                                 progress=lambda f, **kw: seen.append(f))
    assert host.solved_in_host == 0
    assert _jit._known_uncached  # what the host found is not probed again here
    assert tour.tolist() == solve_closed(dist, seed=3, fix_a=N - 1, fix_b=0,
                                         config=SMALL).tolist()
    assert seen  # the local solve reported its progress
    assert not list(tmp_path.rglob("*.nbi"))  # the host compiled nothing


def test_a_host_without_kernels_ends_by_itself(monkeypatch, tmp_path):
    """A host that found no compiled kernels says so and ends on its own: close() reaps it."""
    _empty_cache_host(monkeypatch, tmp_path)
    monkeypatch.setattr(_jit, "_known_uncached", False)
    monkeypatch.setattr("mission.ordering.memetic.use_compiled", lambda n, calls, ahead: False)
    host = KernelHost(solves=1)
    proc = host._proc
    host.solve_closed(_dist(12, 2), seed=1)
    proc.join(60.0)
    assert proc.exitcode == 0
    host.close()
    assert host._proc is None


def test_a_host_that_died_leaves_the_solve_here(monkeypatch):
    monkeypatch.setattr(_jit, "_known_uncached", False)
    monkeypatch.setattr("mission.ordering.memetic.use_compiled", lambda n, calls, ahead: False)
    dist = _dist(N, 9)
    with KernelHost() as host:
        host._proc.kill()
        host._proc.join(10)
        tour = host.solve_closed(dist, seed=1, config=SMALL)
        assert host.solved_in_host == 0
    assert tour.tolist() == solve_closed(dist, seed=1, config=SMALL).tolist()


def test_worth_a_host_only_for_compiled_memetic_solves(monkeypatch):
    assert not worth_a_host(8, "memetic")        # enumerated, no kernel runs
    assert not worth_a_host(40, "paper-ga")
    monkeypatch.setattr(_jit, "HAVE_NUMBA", False)
    assert not worth_a_host(40, "memetic")


@needs_numba
@pytest.mark.slow
def test_with_the_kernels_cached_the_host_solves_the_same_tour(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    subprocess.run([sys.executable, "-m", "mission.ordering.warmup"], env=env, cwd=ROOT,
                   check=True, timeout=600)
    code = ("import sys, numpy as np\n"
            "from mission.ordering.kernelhost import KernelHost\n"
            "from mission.ordering.memetic import solve_closed\n"
            "from mission.ordering.tour import euclidean_matrix\n"
            f"n = {N}\n"
            "d = euclidean_matrix(np.random.default_rng(5).uniform(0, 100, (n, 2)))\n"
            "with KernelHost(solves=1) as h:\n"
            "    a = h.solve_closed(d, seed=2, fix_a=n - 1, fix_b=0).tolist()\n"
            "print(h.solved_in_host, 'numba' in sys.modules,"
            " a == solve_closed(d, seed=2, fix_a=n - 1, fix_b=0).tolist())\n")
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, check=True,
                         capture_output=True, text=True, timeout=600).stdout.split()
    # solved over there, without numba here until the local reference solve
    assert out == ["1", "False", "True"]
