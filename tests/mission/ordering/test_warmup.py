"""The background compile of the ordering kernels (mission.ordering.warmup): it fills the cache
the next run loads; a process starts it at most once; one compiler per cache at a time."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from mission.ordering import _jit, warmup

ROOT = Path(__file__).resolve().parents[3]
needs_numba = pytest.mark.skipif(not _jit.HAVE_NUMBA, reason="numba not installed")


def test_a_process_starts_the_compile_at_most_once(monkeypatch, tmp_path):
    started = []

    class FakePopen:
        def __init__(self, args, **kw):
            started.append((args, kw))

        def wait(self):
            return 0

    monkeypatch.setattr(warmup, "_started", False)
    monkeypatch.setattr(subprocess, "Popen", FakePopen)
    # a lock of its own: a real warm-up of the shared cache may be running meanwhile
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    assert warmup.start_warmup() is True
    assert warmup.start_warmup() is False
    assert len(started) == 1
    args, kw = started[0]
    assert args[1:] == ["-m", "mission.ordering.warmup"]
    assert kw["start_new_session"] and kw["stdout"] == subprocess.DEVNULL


def test_each_cache_has_its_own_lock(monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", "/tmp/a")
    a = warmup.lock_path()
    monkeypatch.setenv("NUMBA_CACHE_DIR", "/tmp/b")
    assert warmup.lock_path() != a


def test_a_second_compiler_of_the_same_cache_exits_at_once(tmp_path):
    fcntl = pytest.importorskip("fcntl")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    code = "from mission.ordering.warmup import lock_path; print(lock_path())"
    lock = subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, check=True,
                          capture_output=True, text=True, timeout=120).stdout.strip()
    with open(lock, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        res = subprocess.run([sys.executable, "-m", "mission.ordering.warmup"], env=env,
                             cwd=ROOT, timeout=120)
        probe = ("from mission.ordering.warmup import compiling, start_warmup; "
                 "print(compiling(), start_warmup())")
        out = subprocess.run([sys.executable, "-c", probe], env=env, cwd=ROOT, check=True,
                             capture_output=True, text=True, timeout=120).stdout.split()
    assert res.returncode == 0
    assert not list(tmp_path.rglob("*.nbi"))  # it compiled nothing
    assert out == ["True", "False"]  # and no process is started while one compiles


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
