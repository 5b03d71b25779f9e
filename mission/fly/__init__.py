"""Talking to a vehicle: link state, mission protocol, offboard, Mission mode, the flight report.

The package is also the public ``mission.fly(scenario, out, ...)``: calling it calls
:func:`mission.fly.session.fly` (plan, fly, report; the folder and the function share the name,
so the folder is made callable rather than the function hidden by the folder).
"""

from __future__ import annotations

import sys
import types


class _FlyPackage(types.ModuleType):
    def __call__(self, *args: object, **kwargs: object) -> object:
        from mission.fly.session import fly

        return fly(*args, **kwargs)  # type: ignore[arg-type]


sys.modules[__name__].__class__ = _FlyPackage
