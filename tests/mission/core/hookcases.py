"""Shared checks of the program's import hooks (mission.core.checkedpatch's CheckedPatch users:
scipydocs, scipyclone), each run in fresh interpreters since a hook acts at import: installed
too late it does nothing, a library import or ``main()`` never installs it, and a plan through
the program (``entry``) writes the same files as one through ``main()``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

from planoutputs import differing_files

ROOT = Path(__file__).resolve().parents[3]

_ENTRY = r'''
import json, sys
import mission.cli.main as m
real = m.main
def main():
    rc = real()
    hooks = [f for f in sys.meta_path if type(f).__name__ == HOOK]
    print(json.dumps(getattr(hooks[0], ATTR) if hooks else None))
    return rc
m.main = main
sys.argv = ["mission", *sys.argv[1:]]
m.entry()
'''
_MAIN = "import sys; from mission.cli.main import main; sys.exit(main(sys.argv[1:]))"


def _stdout(code: str, *args: str) -> str:
    return subprocess.run([sys.executable, "-c", code, *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=600, check=True).stdout


def assert_too_late_and_never_on_import_or_main(module: str, install: str, hook: str) -> None:
    """``module.install()`` after scipy is imported installs nothing (returns None); importing
    mission and calling ``main()`` leaves no ``hook`` class instance on ``sys.meta_path``."""
    code = f"import scipy.ndimage; from {module} import {install}; print({install}())"
    assert _stdout(code).split() == ["None"]
    code = ("import sys, mission, mission.pipeline.run; from mission.cli.main import main;"
            "rc = main(['--version']);"
            f"print(any(type(f).__name__ == {hook!r} for f in sys.meta_path))")
    assert _stdout(code).split()[-1] == "False"


def plan_through_the_program(tmp_path: Path, hook: str, attr: str) -> Any:
    """Plan small.json (no figures) through ``entry`` and through ``main()``; assert the same
    files; return the ``hook`` instance's ``attr`` after the entry run (None: not installed)."""
    args = ["plan", str(ROOT / "missions" / "small.json"), "--quiet", "--no-figures", "--out"]
    entry = f"HOOK, ATTR = {hook!r}, {attr!r}\n" + _ENTRY
    got = json.loads(_stdout(entry, *args, str(tmp_path / "entry")))
    _stdout(_MAIN, *args, str(tmp_path / "main"))
    assert any((tmp_path / "main").iterdir())
    assert differing_files(tmp_path / "main", tmp_path / "entry") == []
    return got
