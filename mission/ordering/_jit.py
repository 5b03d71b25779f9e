"""The one place that decides how the ordering kernels run: numba machine code, or plain Python.

A kernel (``@jit``) is written once, in the part of Python that numba compiles and that also runs
on plain lists: ``dist[a][b]``, ``len(tour)``, buffers from :func:`ints` and :func:`flags`. It can
run two ways, with identical results (the same float operations in the same order; the random
generator is our own xorshift64, :func:`rand_below`):

- **compiled**: ``numba.njit(cache=True)``, compiled once and cached (next to the source, or in
  ``NUMBA_CACHE_DIR``). Once cached, a 22-node memetic solve takes ~0.05 s plus ~0.3 s to load
  the kernels; but compiling them costs ~7 s of one core, which a fresh install would pay on its
  first plan (bench/plan_command.py measures it).
- **Python twins** (:func:`python_twins`): the same code objects run with module globals in which
  every kernel name is bound to its twin, on lists (``dist.tolist()``): ~1 s for 22 nodes,
  ~2.5 s for 51, growing linearly with the number of kicks (``bench/order.py``).

:func:`use_compiled` chooses per solve: compiled when the cache holds the kernels, the twins
while it does not (up to ``PYTHON_MAX_NODES`` nodes; beyond that compiling pays for itself on
the first run), and then a background process fills the cache for the next run
(``mission.ordering.warmup``). Without numba (or with ``NUMBA_DISABLE_JIT=1``) the twins always
run, and a warning is logged once.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import sys
import types
from collections.abc import Callable
from typing import Any

import numpy as np

log = logging.getLogger(__name__)

HAVE_NUMBA = (importlib.util.find_spec("numba") is not None
              and os.environ.get("NUMBA_DISABLE_JIT", "0").strip() in ("", "0"))
"""Whether the kernels can be compiled: numba is installed and ``NUMBA_DISABLE_JIT`` is not set.
Known without importing numba (~0.2 s, plus ~0.25 s to set up its compiler on the first kernel):
a process that never runs a compiled kernel (the plan of a small site, a solve handed to
``mission.ordering.kernelhost``) never pays for it."""

PYTHON_MAX_NODES = 120
"""Largest instance solved by the Python twins while the compiled kernels are not cached: the
twins' time grows with n (~0.05 s a node for the memetic defaults, measured on this 2-core machine)
and passes the ~7 s compile near 130 nodes."""

_warned = False
_KERNELS: dict[str, Kernel] = {}
"""``module.name`` -> every ``@jit`` kernel."""


class Kernel:
    """What ``@jit`` returns: a kernel that compiles when first called from Python.

    ``py_func`` is the function as written, ``python`` its Python override (or None). The first
    call of any kernel imports numba and makes every kernel a ``numba.njit(cache=True)``
    dispatcher at once (:func:`compiled`), rebinding the kernels' names in their modules so that
    a kernel calling another calls the dispatcher; without numba the call runs ``py_func``.
    """

    def __init__(self, py_func: Callable[..., Any], python: Callable[..., Any] | None):
        self.py_func = py_func
        self.python = python
        self.dispatcher: Any = None
        self.__name__ = py_func.__name__
        self.__qualname__ = py_func.__qualname__
        self.__doc__ = py_func.__doc__
        self.__module__ = py_func.__module__

    def __call__(self, *args: Any) -> Any:
        return self.compiled()(*args)

    def compiled(self) -> Any:
        """The numba dispatcher (``py_func`` itself without numba)."""
        if not HAVE_NUMBA:
            return self.py_func
        if self.dispatcher is None:
            _compile_all()
        return self.dispatcher

    def __repr__(self) -> str:
        return f"<ordering kernel {self.__module__}.{self.__name__}>"


def jit(fn: Callable[..., Any] | None = None, *,
        python: Callable[..., Any] | None = None) -> Any:
    """A :class:`Kernel`: ``numba.njit(cache=True)`` on first use when numba is importable,
    else the function itself.

    ``@jit(python=f)``: the kernel's Python twin is ``f`` instead of the kernel's own code (for
    what plain Python spells differently: 64-bit wrapping, list buffers).
    """
    def wrap(f: Callable[..., Any]) -> Kernel:
        k = Kernel(f, python)
        _KERNELS[f"{f.__module__}.{f.__name__}"] = k
        return k

    return wrap if fn is None else wrap(fn)


def numba_loaded() -> bool:
    """Whether this process has imported numba (tests and benches ask)."""
    return "numba" in sys.modules


def _compile_all() -> None:
    """Import numba, make every kernel's dispatcher, and bind the dispatchers in the modules
    that define or import kernels (numba resolves a kernel's callees there when it compiles)."""
    import numba

    for k in _KERNELS.values():
        if k.dispatcher is None:
            k.dispatcher = numba.njit(cache=True)(k.py_func)
    by_id = {id(k): k.dispatcher for k in _KERNELS.values()}
    for env in {id(k.py_func.__globals__): k.py_func.__globals__
                for k in _KERNELS.values()}.values():
        for name, value in list(env.items()):
            if id(value) in by_id and isinstance(value, Kernel):
                env[name] = by_id[id(value)]


def warn_if_slow() -> None:
    """Log once that the pure-Python kernels are in use."""
    global _warned
    if not HAVE_NUMBA and not _warned:
        _warned = True
        log.warning("numba is not installed: the ordering kernels run as plain Python (slow); "
                    "install numba for the documented speed")


def python_twins(*kernels: Any) -> tuple[Callable[..., Any], ...]:
    """The plain-Python twins of ``kernels`` (what ``@jit`` returned): the same code, run on
    lists, calling the twins of the kernels they call."""
    twins: dict[int, Callable[..., Any]] = {}
    envs: dict[str, dict[str, Any]] = {}
    for k in _KERNELS.values():
        fn = k.py_func
        if k.python is not None:
            twin = k.python
        else:
            env = envs.setdefault(fn.__module__, dict(fn.__globals__))
            twin = types.FunctionType(fn.__code__, env, fn.__name__, fn.__defaults__,
                                      fn.__closure__)
        twins[id(k)] = twin
        if k.dispatcher is not None:   # a module's name may be bound to the dispatcher now
            twins[id(k.dispatcher)] = twin
    for env in envs.values():
        for name, value in list(env.items()):
            if id(value) in twins:
                env[name] = twins[id(value)]
    missing = [k for k in kernels if id(k) not in twins]
    if missing:
        raise LookupError(f"{missing[0]!r} is not an @jit kernel")
    return tuple(twins[id(k)] for k in kernels)


def load_cached(kernel: Any, *args: Any) -> bool | None:
    """Load ``kernel``'s machine code for ``args``' types from numba's cache, never compiling.

    True: it is loaded (or was already); False: the cache does not hold it; None: unknown (numba
    missing, or its internals changed: then a call compiles as numba always does).
    """
    if not HAVE_NUMBA:
        return None
    if isinstance(kernel, Kernel):
        kernel = kernel.compiled()
    if not hasattr(kernel, "overloads"):
        return None
    try:
        import numba
        from numba.core.compiler_lock import global_compiler_lock

        sig = tuple(numba.typeof(a) for a in args)
        if sig in kernel.overloads:
            return True
        with global_compiler_lock:
            cres = kernel._cache.load_overload(sig, kernel.targetctx)
            if cres is None:
                return False
            # what numba's Dispatcher.compile does on a cache hit
            kernel.targetctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
            kernel.add_overload(cres)
        return True
    except Exception as e:  # noqa: BLE001 - a numba internals change must not break ordering
        log.debug("numba cache probe failed (%s: %s): compiling as usual", type(e).__name__, e)
        return None


_known_uncached = False


def note_uncached() -> None:
    """Record that numba's cache does not hold the kernels (the kernel host probed it): the next
    :func:`use_compiled` decides without probing again, so this process need not import numba
    to learn what is known (twins and the background compile, or compiling above
    ``PYTHON_MAX_NODES``)."""
    global _known_uncached
    _known_uncached = True


def use_compiled(n_nodes: int, calls: list[tuple[Any, tuple[Any, ...]]],
                 compile_ahead: Callable[[], object] | None = None) -> bool:
    """Whether a solve of ``n_nodes`` nodes runs compiled kernels (else their Python twins).

    ``calls``: each kernel the solve calls from Python with example arguments of the real types.
    When the cache does not hold them and ``n_nodes <= PYTHON_MAX_NODES``, the twins run and
    ``compile_ahead()`` is called (``mission.ordering.warmup.start_warmup``: a background
    process compiles the kernels for the next run).
    """
    if not HAVE_NUMBA:
        return False
    found = [False] if _known_uncached else [load_cached(k, *a) for k, a in calls]
    if all(f is not False for f in found):
        return True
    if n_nodes > PYTHON_MAX_NODES:
        log.info("compiling the ordering kernels (once; cached for the next runs)")
        return True
    if compile_ahead is not None:
        compile_ahead()
    log.info("ordering kernels not compiled yet: plain Python this time, compiling in the "
             "background for the next runs")
    return False


_MASK64 = (1 << 64) - 1


def rng_state(seed: int) -> np.ndarray:
    """A xorshift64 state (uint64 array of shape (1,)) from any integer seed (splitmix64 mix)."""
    z = (int(seed) * 0x9E3779B97F4A7C15 + 0x6A09E667F3BCC909) & _MASK64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
    z ^= z >> 31
    return np.array([z or 0x2545F4914F6CDD1D], dtype=np.uint64)


def _rand_below_py(state: list[int], n: int) -> int:
    """:func:`rand_below` on a Python state ``[int]`` (64-bit wrapping spelled out)."""
    x = state[0]
    x ^= (x << 13) & _MASK64
    x ^= x >> 7
    x ^= (x << 17) & _MASK64
    state[0] = x
    return (x >> 11) % n


@jit(python=_rand_below_py)
def rand_below(state: np.ndarray, n: int) -> int:
    """A pseudo-random integer in [0, n) from a xorshift64 ``state`` (advanced in place)."""
    x = state[0]
    x ^= x << np.uint64(13)
    x ^= x >> np.uint64(7)
    x ^= x << np.uint64(17)
    state[0] = x
    return int((x >> np.uint64(11)) % np.uint64(n))


def _ints_py(n: int, fill: int) -> list[int]:
    return [fill] * n


@jit(python=_ints_py)
def ints(n: int, fill: int) -> np.ndarray:
    """A buffer of ``n`` int64 set to ``fill`` (a list in the Python twins)."""
    return np.full(n, fill, dtype=np.int64)


def _flags_py(n: int) -> list[bool]:
    return [False] * n


@jit(python=_flags_py)
def flags(n: int) -> np.ndarray:
    """``n`` booleans, all False (a list in the Python twins)."""
    return np.zeros(n, dtype=np.bool_)
