"""smoothcover's planning library: scenario -> world map -> ordering -> spline -> timing -> outputs.

The public API (each name loads its module on first use, so ``import mission`` stays cheap)::

    import mission
    scenario = mission.Scenario.from_file("missions/small.json")
    result = mission.plan(scenario)            # a PlanResult: every stage's result
    mission.write_outputs(result, "out/small")  # report.json, path.csv, mission.plan, PNGs
    report = mission.fly(scenario, "out/small")  # a FlightReport (simlink in this process)

``plan``, ``write_outputs``: :mod:`mission.pipeline.run`; ``fly``: :mod:`mission.fly.session`
(``connect="udpin:127.0.0.1:14540"`` flies a PX4 vehicle instead); ``FlightReport``:
:mod:`mission.fly.report`; the errors: :mod:`mission.core.errors`. docs/architecture.md shows
the folders and the data between them.
"""

from __future__ import annotations

import importlib
import logging

from mission.core.version import __version__

TYPE_CHECKING = False  # typing.TYPE_CHECKING, without importing typing at startup

logging.getLogger(__name__).addHandler(logging.NullHandler())

#: public name -> the module that defines it
_API = {
    "Scenario": "mission.scenario.model",
    "plan": "mission.pipeline.run",
    "write_outputs": "mission.pipeline.run",
    "PlanResult": "mission.pipeline.result",
    "StageEvent": "mission.pipeline.result",
    "fly": "mission.fly",  # the folder, callable: mission.fly(...) is mission.fly.session.fly
    "FlightReport": "mission.fly.report",
    "MissionError": "mission.core.errors",
    "ScenarioError": "mission.core.errors",
    "PlanningError": "mission.core.errors",
    "OutputError": "mission.core.errors",
    "LinkError": "mission.core.errors",
}

__all__ = ["FlightReport", "LinkError", "MissionError", "OutputError", "PlanResult",
           "PlanningError", "Scenario", "ScenarioError", "StageEvent", "__version__", "fly",
           "plan", "write_outputs"]

if TYPE_CHECKING:
    from mission.core.errors import (
        LinkError,
        MissionError,
        OutputError,
        PlanningError,
        ScenarioError,
    )
    from mission.fly.report import FlightReport
    from mission.fly.session import fly
    from mission.pipeline.result import PlanResult, StageEvent
    from mission.pipeline.run import plan, write_outputs
    from mission.scenario.model import Scenario


def __getattr__(name: str) -> object:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'mission' has no attribute {name!r}")
    value = (importlib.import_module(module) if name == "fly"
             else getattr(importlib.import_module(module), name))
    globals()[name] = value  # the next access is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
