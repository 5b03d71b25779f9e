"""The public API of ``mission/__init__``: every name resolves to the object of the module that
defines it, loaded only on first use (``import mission`` stays cheap), and PlanResult's repr is
one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import mission

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", sorted(mission._API))
def test_each_public_name_is_the_defining_modules_object(name):
    import importlib

    value = getattr(mission, name)
    module = importlib.import_module(mission._API[name])
    assert value is (module if name == "fly" else getattr(module, name))
    assert name in dir(mission) and name in mission.__all__


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'plann'"):
        _ = mission.plann
    assert not hasattr(mission, "plann")


def test_the_errors_are_one_family():
    assert issubclass(mission.ScenarioError, mission.MissionError)
    assert issubclass(mission.ScenarioError, ValueError)
    assert issubclass(mission.LinkError, ConnectionError)
    assert issubclass(mission.PlanningError, mission.MissionError)


def test_import_mission_loads_no_stage_numpy_or_simulator():
    code = ("import sys, mission; "
            "print(sorted(m for m in sys.modules if m.startswith(('mission', 'simlink', "
            "'numpy', 'scipy', 'matplotlib', 'numba'))))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True, timeout=60,
                         env={"PYTHONPATH": str(ROOT), "PATH": ""}).stdout
    assert out.strip() == "['mission', 'mission.core', 'mission.core.version']"


def test_plan_result_repr_is_one_short_line():
    scenario = mission.Scenario.from_file(ROOT / "missions" / "small.json")
    result = mission.plan(scenario)
    text = repr(result)
    assert text.startswith("PlanResult('small-yard', 5 POIs, path ")
    ver = result.verification
    assert f"path {ver.path_length_m:.1f} m" in text
    assert f"{result.trajectory.duration_s:.1f} s" in text
    assert f"min clearance {ver.min_clearance_m:.2f} m" in text and text.endswith("verified)")
    assert "\n" not in text and len(text) < 160 and "array" not in text


def test_all_lists_the_api():
    assert sorted(mission.__all__) == sorted([*mission._API, "__version__"])


def test_mission_fly_is_the_folder_and_calls_the_session(monkeypatch):
    import mission.fly.offboard  # noqa: F401 - the folder's modules stay reachable
    from mission.fly import session

    assert mission.fly.offboard.OffboardFlight is not None
    seen = []
    monkeypatch.setattr(session, "fly", lambda *a, **k: seen.append((a, k)) or "report")
    assert mission.fly("scenario.json", "out", connect="udpin:127.0.0.1:14540") == "report"
    assert seen == [(("scenario.json", "out"), {"connect": "udpin:127.0.0.1:14540"})]
