"""The MAVSDK script in docs/simlink-mavlink.md flies a served vehicle, unchanged."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mavsdk")
from simlink_fixtures import free_udp_port, serve  # noqa: E402

pytestmark = pytest.mark.slow  # a loopback flight: 18 s

DOC = Path(__file__).resolve().parents[2] / "docs" / "simlink-mavlink.md"


def _script() -> str:
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    (script,) = [b for b in blocks if "Fly simlink with MAVSDK" in b]
    return script


def test_docs_mavsdk_script_flies(tmp_path):
    path = tmp_path / "fly_simlink.py"
    path.write_text(_script())
    port = free_udp_port()
    srv, _ = serve("small.json", url=f"udpout:127.0.0.1:{port}", speed=4.0)
    try:
        run = subprocess.run([sys.executable, str(path), f"udpin://127.0.0.1:{port}"],
                             capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
        assert "landed at home, disarmed" in run.stdout
        assert "mission done: 3 items" in run.stdout
        assert srv.sim.crashed is None and not srv.sim.armed
    finally:
        srv.stop()
