"""The command's process skips scipy's docstring notes and nothing else (mission.core.scipydocs).

Each scipy import runs in a fresh interpreter (the hook acts at import): with the hook as
``mission.cli.main.entry`` installs it, the scipy functions the planner calls give bit-identical
results and a whole plan writes byte-identical files; with any file or version it was not
checked against the hook leaves scipy alone; ``import mission`` and ``main()`` never install it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import scipy
from hookcases import assert_too_late_and_never_on_import_or_main, plan_through_the_program

from mission.core.scipydocs import CHECKED, _DocAsIs

ROOT = Path(__file__).resolve().parents[3]
NOTE = "Array API Standard Support"  # the note xp_capabilities adds to scipy.ndimage.label
CHECKED_HERE = scipy.__version__ in CHECKED
TARGETS = sorted(CHECKED.get(scipy.__version__, {}))

_CALLS = r'''
import hashlib, json, sys
import numpy as np
HOOK = sys.argv[1]
hook = None
if HOOK == "as-entry":
    from mission.core.scipydocs import skip_scipy_doc_notes
    hook = skip_scipy_doc_notes()
elif HOOK == "changed-file":
    from mission.core.scipydocs import CHECKED, skip_scipy_doc_notes
    hook = skip_scipy_doc_notes({v: {m: "0" * 64 for m in files} for v, files in CHECKED.items()})
elif HOOK == "other-version":
    from mission.core.scipydocs import CHECKED, skip_scipy_doc_notes
    hook = skip_scipy_doc_notes({"0.0.0": next(iter(CHECKED.values()))})

import scipy.sparse as sp
from scipy.interpolate import BSpline
from scipy.linalg import cholesky_banded
from scipy.ndimage import distance_transform_edt, find_objects, label
from scipy.optimize import least_squares, linprog
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

rng = np.random.default_rng(7)
out = []
grid = rng.random((40, 50)) > 0.7
lab, n = label(grid)
out += [lab, np.array([n]), distance_transform_edt(~grid, sampling=(0.5, 0.25))]
out += [np.array([[s.start, s.stop] for sl in find_objects(lab) for s in sl])]
w = rng.random(300) + 0.1
i, j = rng.integers(0, 60, 300), rng.integers(0, 60, 300)
graph = sp.coo_matrix((w, (i, j)), shape=(60, 60)).tocsr()
d, pred = dijkstra(graph, directed=False, indices=[0, 5, 9], return_predecessors=True)
out += [d, pred]
pts = rng.random((200, 2))
dist, idx = cKDTree(pts).query(rng.random((30, 2)), k=3)
out += [dist, idx]
knots = np.r_[[0.0] * 3, np.linspace(0, 1, 8), [1.0] * 3]
spline = BSpline(knots, rng.random((10, 2)), 3)
u = np.linspace(0, 1, 101)
out += [spline(u), spline.derivative(2)(u), BSpline.design_matrix(u, knots, 3).toarray()]
ab = np.vstack([np.full(8, 0.5), np.full(8, 4.0)])
out += [cholesky_banded(ab)]
target = rng.random(20)
res = least_squares(lambda x: np.r_[x - target, 0.1 * np.diff(x) ** 2], np.zeros(20),
                    jac_sparsity=sp.eye(39, 20, format="csr") + sp.eye(39, 20, k=-19),
                    method="trf", tr_solver="lsmr")
out += [res.x, np.array([res.nfev])]
lp = linprog(rng.random(6), A_ub=rng.random((4, 6)), b_ub=np.ones(4), bounds=(0, 1),
             method="highs")
out += [lp.x, np.array([lp.fun])]
digest = hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in out)).hexdigest()
import scipy._lib._array_api as aa, scipy._lib._docscrape as ds
print(json.dumps({"digest": digest, "patched": None if hook is None else hook.patched,
                  "real_scraper": aa.FunctionDoc is ds.FunctionDoc,
                  "noted": "Array API Standard Support" in (label.__doc__ or "")}))
'''


def _calls(hook: str) -> dict:
    out = subprocess.run([sys.executable, "-c", _CALLS, hook], cwd=ROOT, capture_output=True,
                         text=True, timeout=300, check=True).stdout
    return json.loads(out)


def test_doc_as_is_gives_the_decorators_the_docstring_back():
    def f():
        """Summary.

        Parameters
        ----------
        x : float
        """

    doc = _DocAsIs(f)
    doc["Notes"].append("a note")
    doc["Extended Summary"] += ["an admonition"]
    assert doc["Notes"] == [] and doc["Parameters"] == []
    # what xp_capabilities, _apply_over_batch and _deprecate_positional_args then assign
    assert str(doc).split("\n", 1)[1].lstrip(" \n") == f.__doc__
    assert str(_DocAsIs(len, doc="  text")).split("\n", 1)[1].lstrip(" \n") == "text"
    assert str(_DocAsIs(f, doc=None)) == "\n" + f.__doc__
    f.__doc__ = None
    assert str(_DocAsIs(f)).split("\n", 1)[1] == ""


def test_the_planners_scipy_calls_are_bit_identical_with_the_hook():
    plain, hooked = _calls("none"), _calls("as-entry")
    assert hooked["digest"] == plain["digest"]
    assert plain["real_scraper"] and plain["noted"]
    if not CHECKED_HERE:
        pytest.skip(f"scipy {scipy.__version__} not checked: the hook stays inert")
    assert sorted(hooked["patched"]) == TARGETS
    assert not hooked["real_scraper"] and not hooked["noted"]


@pytest.mark.parametrize("hook", ["changed-file", "other-version"])
def test_the_hook_leaves_other_scipy_files_alone(hook):
    got = _calls(hook)
    assert got["patched"] == [] and got["real_scraper"] and got["noted"]
    assert got["digest"] == _calls("none")["digest"]


def test_too_late_once_scipy_imported_and_never_on_import_or_main():
    assert_too_late_and_never_on_import_or_main("mission.core.scipydocs", "skip_scipy_doc_notes",
                                                "_SkipDocNotes")


def test_a_plan_through_the_program_writes_the_same_files(tmp_path):
    got = plan_through_the_program(tmp_path, "_SkipDocNotes", "patched")
    assert sorted(got) == (TARGETS if CHECKED_HERE else [])
