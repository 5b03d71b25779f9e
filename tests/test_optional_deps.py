"""The suite without its optional client: with mavsdk absent, the MAVSDK tests skip, never error.

Absence is simulated by a ``mavsdk`` package first on the path whose import raises
ModuleNotFoundError, as a missing package does; the rest of each module still runs.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # a pytest subprocess planning the bundled plans first: 10 s, 50 s loaded
def test_mavsdk_tests_skip_when_mavsdk_is_absent(tmp_path):
    fake = tmp_path / "mavsdk"
    fake.mkdir()
    (fake / "__init__.py").write_text(
        "raise ModuleNotFoundError(\"No module named 'mavsdk' (simulated)\", name='mavsdk')\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), str(ROOT)]))
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", "-o", "addopts=",
         "tests/mission/export/test_qgcplan.py", "-k", "mavsdk",
         "tests/integration/test_docs_example.py", "tests/integration/test_mavsdk_faults.py"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    out = run.stdout + run.stderr
    assert run.returncode == 0, out
    assert "error" not in out.lower().replace("modulenotfounderror", ""), out
    assert "simulated" in out and "skipped" in out, out
