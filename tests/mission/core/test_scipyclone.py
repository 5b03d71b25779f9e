"""scipy's array-API numpy namespace takes numpy's unloaded submodules on first use, and is
otherwise the same namespace (mission.core.scipyclone).

The clone is tested on a stand-in numpy (names, values, first use) and, in fresh interpreters
(the hook acts at import), on the real one: the same ``__all__``, the same object under every
name, the planner's scipy calls bit-identical, a whole plan byte-identical; any file or version
it was not checked against leaves scipy alone.
"""

from __future__ import annotations

import json
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import scipy
from hookcases import assert_too_late_and_never_on_import_or_main, plan_through_the_program

from mission.core.scipyclone import CHECKED, NUMPY_CHECKED, clone_numpy, unloaded_submodules

ROOT = Path(__file__).resolve().parents[3]
CHECKED_HERE = scipy.__version__ in CHECKED and np.__version__ in NUMPY_CHECKED


def _fake_numpy(loads: list[str]) -> types.ModuleType:
    mod = types.ModuleType("numpy")
    mod.__numpy_submodules__ = {"linalg", "random", "testing"}
    mod.__all__ = ["zeros", "pi", "linalg", "random", "testing"]
    mod.zeros, mod.pi, mod.extra = np.zeros, 3.14, "not in __all__"
    mod.linalg = types.ModuleType("numpy.linalg")  # already loaded
    sub = {n: types.ModuleType(f"numpy.{n}") for n in ("random", "testing")}

    def first_access(name):
        if name in sub:
            loads.append(name)
            setattr(mod, name, sub[name])
            return sub[name]
        raise AttributeError(name)

    mod.__getattr__ = first_access
    mod.__dir__ = lambda: sorted(set(mod.__dict__) | mod.__numpy_submodules__)
    return mod


def _clone_as_scipy(numpy: types.ModuleType, globals_: dict) -> list[str]:
    """``array_api_compat._internal.clone_module`` of scipy 1.17.1, on a given module."""
    objs: dict = {}
    exec("from numpy import *", objs)
    for n in dir(numpy):
        if not n.startswith("_") and hasattr(numpy, n):
            objs[n] = getattr(numpy, n)
    globals_.update(objs)
    return list(objs)


def test_the_clone_has_the_same_names_and_loads_a_submodule_at_first_use(monkeypatch):
    loads: list[str] = []
    fake = _fake_numpy(loads)
    monkeypatch.setitem(sys.modules, "numpy", fake)
    assert unloaded_submodules(fake) == {"random", "testing"}
    module = types.ModuleType("ns")
    lazy_ns = module.__dict__
    names = clone_numpy(lazy_ns)
    assert loads == []
    assert module.zeros is np.zeros and module.extra == "not in __all__"
    assert module.linalg is fake.linalg
    assert module.random is fake.random and loads == ["random"]  # imported now, kept
    assert module.random is fake.random and loads == ["random"]
    with pytest.raises(AttributeError, match="'ns' has no attribute 'nothing'"):
        module.nothing  # noqa: B018
    eager_numpy = _fake_numpy([])
    monkeypatch.setitem(sys.modules, "numpy", eager_numpy)
    eager_ns = types.ModuleType("ns").__dict__
    eager = _clone_as_scipy(eager_numpy, eager_ns)
    assert sorted(names) == sorted(eager)
    assert set(lazy_ns) - {"__getattr__"} == set(eager_ns) - {"testing"}
    assert lazy_ns["__builtins__"] is eager_ns["__builtins__"]


_NAMESPACE = r'''
import hashlib, json, sys
import numpy as np
HOOK = sys.argv[1]
hook = None
from mission.core.scipyclone import CHECKED, clone_numpy_lazily
if HOOK == "as-entry":
    hook = clone_numpy_lazily()
elif HOOK == "changed-file":
    hook = clone_numpy_lazily({v: {m: "0" * 64 for m in f} for v, f in CHECKED.items()})
elif HOOK == "other-version":
    hook = clone_numpy_lazily({"0.0.0": next(iter(CHECKED.values()))})
import scipy.sparse as sp
from scipy.interpolate import BSpline
from scipy.ndimage import distance_transform_edt, label
from scipy.optimize import least_squares
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree
import scipy._lib.array_api_compat.numpy as ns
loaded = sorted(m for m in ("numpy.f2py", "numpy.testing", "numpy.char") if m in sys.modules)
rng = np.random.default_rng(3)
grid = rng.random((30, 40)) > 0.7
out = [label(grid)[0], distance_transform_edt(~grid, sampling=(0.5, 0.25))]
w = rng.random(200) + 0.1
i, j = rng.integers(0, 50, 200), rng.integers(0, 50, 200)
out += list(dijkstra(sp.coo_matrix((w, (i, j)), shape=(50, 50)).tocsr(), directed=False,
                     indices=[0, 7], return_predecessors=True))
out += list(cKDTree(rng.random((100, 2))).query(rng.random((20, 2)), k=2))
knots = np.r_[[0.0] * 3, np.linspace(0, 1, 6), [1.0] * 3]
out += [BSpline(knots, rng.random((8, 2)), 3).derivative(1)(np.linspace(0, 1, 51))]
target = rng.random(12)
out += [least_squares(lambda x: x - target, np.zeros(12), method="trf", tr_solver="lsmr").x]
digest = hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in out)).hexdigest()
same = {n: (getattr(ns, n) is getattr(np, n, None)) for n in ns.__all__ if n[:1] != "_"}
kinds = {n: type(getattr(ns, n)).__name__ for n in ns.__all__}
print(json.dumps({"digest": digest, "all": sorted(ns.__all__), "same": same, "kinds": kinds,
                  "loaded": loaded, "ns_testing": ns.testing is np.testing,
                  "lazy": None if hook is None else hook.lazy_clones}))
'''


def _namespace(hook: str) -> dict:
    out = subprocess.run([sys.executable, "-c", _NAMESPACE, hook], cwd=ROOT,
                         capture_output=True, text=True, timeout=300, check=True).stdout
    return json.loads(out)


def test_the_namespace_and_the_planners_scipy_calls_are_the_same_with_the_hook():
    plain, hooked = _namespace("none"), _namespace("as-entry")
    for key in ("digest", "all", "same", "kinds"):
        assert hooked[key] == plain[key], key
    assert plain["loaded"] == ["numpy.char", "numpy.f2py", "numpy.testing"]
    assert hooked["ns_testing"] and plain["ns_testing"]
    if not CHECKED_HERE:
        pytest.skip(f"scipy {scipy.__version__} / numpy {np.__version__} not checked: inert")
    assert hooked["lazy"] == 1 and hooked["loaded"] == []


@pytest.mark.parametrize("hook", ["changed-file", "other-version"])
def test_the_hook_leaves_other_scipy_files_alone(hook):
    got = _namespace(hook)
    assert got["lazy"] == 0
    assert got["loaded"] == ["numpy.char", "numpy.f2py", "numpy.testing"]


def test_too_late_once_scipy_imported_and_never_on_import_or_main():
    assert_too_late_and_never_on_import_or_main("mission.core.scipyclone", "clone_numpy_lazily",
                                                "_CloneLazily")


def test_a_plan_through_the_program_writes_the_same_files(tmp_path):
    got = plan_through_the_program(tmp_path, "_CloneLazily", "lazy_clones")
    assert got == (1 if CHECKED_HERE else 0)
