"""The command's processes skip matplotlib's property lists and nothing else (mission.core.mpldocs).

Each matplotlib import runs in a fresh interpreter (the hook acts at import). With the hook as
``mission.cli.main.entry`` installs it, every object of matplotlib and mpl_toolkits that the
figure worker imports has the same name, type and signature (``set()``'s included), only
docstrings holding a property list differ, and a whole plan writes byte-identical files (PNGs
included), its figure worker and the worker's twin holding the patched matplotlib. A copy of
``matplotlib/artist.py`` with one byte changed, or another version, is left alone; ``import
mission`` and ``main()`` never install the hook.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import matplotlib
import pytest
from planoutputs import differing_files

from mission.core.mpldocs import CHECKED, NOTE, _no_property_list

ROOT = Path(__file__).resolve().parents[3]
CHECKED_HERE = matplotlib.__version__ in CHECKED
LIST = "Properties:\n"   # how matplotlib's own property list starts (artist.kwdoc)

_OBJECTS = r'''
import inspect, json, re, sys
HOOK, COPY = sys.argv[1], sys.argv[2]
if COPY:
    sys.path.insert(0, COPY)   # a copy of the matplotlib package comes first
hook = None
if HOOK == "as-entry":
    from mission.core.mpldocs import skip_matplotlib_kwdoc
    hook = skip_matplotlib_kwdoc()
elif HOOK == "other-version":
    from mission.core.mpldocs import CHECKED, skip_matplotlib_kwdoc
    hook = skip_matplotlib_kwdoc({"0.0.0": next(iter(CHECKED.values()))})
import numpy as np
import mission.plots.figures, mission.plots.figures_timing, mission.plots.elevation
import matplotlib, matplotlib.artist, matplotlib._docstring

def signature(obj):
    try:
        text = str(inspect.signature(obj))
    except (TypeError, ValueError):
        return None
    return re.sub(r" at 0x[0-9a-f]+", "", text)   # default values' reprs name addresses

objects = {}
def record(key, obj):
    doc = obj.__doc__ if isinstance(obj.__doc__, str) else None
    objects[key] = [type(obj).__name__, signature(obj) if callable(obj) else None, doc]

for name in sorted(m for m in sys.modules if m.split(".")[0] in ("matplotlib", "mpl_toolkits")):
    module = sys.modules[name]
    for attr, obj in sorted(vars(module).items()):
        if getattr(obj, "__module__", None) != name:
            continue   # imported from elsewhere: recorded there
        if inspect.isfunction(obj):
            record(f"{name}:{attr}", obj)
        elif inspect.isclass(obj):
            record(f"{name}:{attr}", obj)
            for member, value in sorted(vars(obj).items()):
                if isinstance(value, (staticmethod, classmethod)):
                    value = value.__func__
                if inspect.isfunction(value) or isinstance(value, property):
                    record(f"{name}:{attr}.{member}", value)
rc = re.sub(r" at 0x[0-9a-f]+", "", repr(sorted(matplotlib.rcParams.items())))
print(json.dumps({
    "objects": objects, "rc": rc, "fields": sorted(matplotlib._docstring.interpd.params),
    "file": matplotlib.artist.__file__,
    "real_kwdoc": matplotlib.artist.kwdoc.__module__ == "matplotlib.artist",
    "patched": None if hook is None else hook.patched}))
'''


def _objects(hook: str, copy: Path | None = None) -> dict:
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}   # nothing written next to a copy
    out = subprocess.run([sys.executable, "-c", _OBJECTS, hook, str(copy or "")], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=300, check=True).stdout
    return json.loads(out)


@pytest.fixture(scope="module")
def plain() -> dict:
    return _objects("none")


def test_the_stub_is_one_line_a_field_can_hold():
    assert _no_property_list(object()) == NOTE == _no_property_list([1, 2])
    assert "%" not in NOTE and "\n" not in NOTE and not NOTE.startswith(LIST)


def test_only_the_property_lists_differ_with_the_hook(plain):
    hooked = _objects("as-entry")
    assert plain["real_kwdoc"] and plain["patched"] is None
    if not CHECKED_HERE:
        pytest.skip(f"matplotlib {matplotlib.__version__} not checked: the hook stays inert")
    assert hooked["patched"] == ["matplotlib.artist"] and not hooked["real_kwdoc"]
    a, b = dict(plain["objects"]), hooked["objects"]
    assert set(a) - set(b) == {"matplotlib.artist:kwdoc"}   # rebound: the stub's, not recorded
    assert set(b) <= set(a)
    del a["matplotlib.artist:kwdoc"]
    # names, types and signatures (every Artist's generated set() among them) the same
    assert {k: v[:2] for k, v in a.items()} == {k: v[:2] for k, v in b.items()}
    assert sum(k.endswith(".set") and "agg_filter=" in (v[1] or "") for k, v in a.items()) > 50
    assert plain["rc"] == hooked["rc"] and plain["fields"] == hooked["fields"]
    changed = [k for k in a if a[k][2] != b[k][2]]
    for key in changed:   # a list in matplotlib's docstring, the note in the hooked one
        assert LIST in a[key][2] and NOTE in b[key][2] and NOTE not in a[key][2], key
    assert all(k in changed for k, v in b.items() if v[2] and NOTE in v[2])
    sets = [k for k in changed if k.endswith(".set")]
    assert len(sets) > 50 and len(changed) - len(sets) > 20   # set() and the filled fields


def test_a_changed_file_or_another_version_is_left_alone(plain, tmp_path):
    real = Path(matplotlib.__file__).parent
    copy = tmp_path / "matplotlib"
    copy.mkdir()
    for entry in real.iterdir():
        if entry.name not in ("artist.py", "__pycache__"):
            (copy / entry.name).symlink_to(entry)
    text = (real / "artist.py").read_text()
    edited = text.replace("# We defer this", "# we defer this", 1)   # one byte, a comment
    assert edited != text
    (copy / "artist.py").write_text(edited)
    changed, other = _objects("as-entry", tmp_path), _objects("other-version")
    assert changed["file"] == str(copy / "artist.py") and other["file"] == plain["file"]
    for got in (changed, other):
        assert got["patched"] == [] and got["real_kwdoc"]
        assert got["objects"] == plain["objects"] and got["rc"] == plain["rc"]


def _printed(code: str) -> list[str]:
    """The words ``code`` prints, run in a fresh interpreter."""
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, check=True).stdout.split()


def test_too_late_once_matplotlib_imported_and_never_on_import_or_main():
    assert _printed("import matplotlib; from mission.core.mpldocs import skip_matplotlib_kwdoc;"
                    "print(skip_matplotlib_kwdoc())") == ["None"]
    words = _printed("import sys, mission, mission.pipeline.run, mission.plots.figures;"
                     "from mission.cli.main import main; rc = main(['--version']);"
                     "import matplotlib.artist as a;"
                     "print(any(type(f).__name__ == '_SkipKwdoc' for f in sys.meta_path),"
                     " a.kwdoc.__module__)")
    assert words[-2:] == ["False", "matplotlib.artist"]


# the program as the console script runs it, its figure processes reporting what they imported:
# every figure job (in the worker and in its twin, forks of this process) writes a file
_ENTRY = r'''
import json, os, sys
import mission.cli.main as m
REPORTS = sys.argv.pop(1)
real = m.main
def main():
    import mission.plots.figurejobs as jobs
    work = jobs._work
    def reporting_work(job, done, skeleton=None):
        from matplotlib.lines import Line2D
        hook = [f for f in sys.meta_path if type(f).__name__ == "_SkipKwdoc"]
        with open(os.path.join(REPORTS, f"{os.getpid()}.json"), "w") as f:
            json.dump({"ppid": os.getppid(), "patched": hook[0].patched if hook else None,
                       "note": "mission.core.mpldocs" in Line2D.set.__doc__}, f)
        return work(job, done, skeleton)
    jobs._work = reporting_work   # before the worker is forked
    return real()
m.main = main
sys.argv = ["mission", *sys.argv[1:]]
m.entry()
'''
_MAIN = "import sys; from mission.cli.main import main; sys.exit(main(sys.argv[1:]))"


def test_a_plan_through_the_program_draws_with_it_and_writes_the_same_files(tmp_path):
    args = ["plan", str(ROOT / "missions" / "small.json"), "--quiet", "--out"]
    reports = tmp_path / "reports"
    reports.mkdir()
    run = subprocess.run([sys.executable, "-c", _ENTRY, str(reports), *args,
                          str(tmp_path / "entry")], cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr
    subprocess.run([sys.executable, "-c", _MAIN, *args, str(tmp_path / "main")], cwd=ROOT,
                   capture_output=True, text=True, timeout=600, check=True)
    seen = {int(p.stem): json.loads(p.read_text()) for p in reports.iterdir()}
    if sys.platform.startswith("linux"):   # forked: the worker, and its twin (a fork of it)
        assert len(seen) == 2
        worker = next(pid for pid, s in seen.items() if pid in {t["ppid"] for t in seen.values()})
        assert {s["ppid"] for pid, s in seen.items() if pid != worker} == {worker}
        want = ["matplotlib.artist"] if CHECKED_HERE else []
        assert all(s["patched"] == want and s["note"] == CHECKED_HERE for s in seen.values())
    pngs = [p.name for p in (tmp_path / "main").iterdir() if p.suffix == ".png"]
    assert len(pngs) >= 6
    assert differing_files(tmp_path / "main", tmp_path / "entry") == []

