"""The height PX4's Return mode must fly at over a 3-D site: RTL_RETURN_ALT guidance.

PX4's Return (RTL) climbs to ``RTL_RETURN_ALT`` above home (unless already higher), flies a
straight line home and descends (docs/px4.md). Over a 3-D site that line crosses whatever lies
between the vehicle and home, so Return is safe from anywhere only if ``RTL_RETURN_ALT`` clears
the tallest obstacle by the safety distance; an unbounded obstacle (no ``height_m``) cannot be
cleared at any height, and a top above ``max_altitude_m`` means Return leaves the band (and a
geofence ceiling at the band's top would stop it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mission.scenario.model import Scenario

RETURN_MARGIN_M = 1.0
"""Added above the tallest top plus the safety distance (PX4's altitude tracking)."""


@dataclass(frozen=True)
class ReturnAltitude:
    """``rtl_return_alt_m``: the least RTL_RETURN_ALT that clears every bounded obstacle, m
    (at least ``altitude_m``); ``walls``: ids of unbounded obstacles (no height clears them);
    ``above_band``: True when it exceeds ``max_altitude_m``."""

    rtl_return_alt_m: float
    walls: tuple[str, ...]
    above_band: bool

    def to_dict(self) -> dict[str, object]:
        return {"rtl_return_alt_m": self.rtl_return_alt_m, "walls": list(self.walls),
                "above_band": self.above_band}


def return_altitude(scenario: Scenario) -> ReturnAltitude:
    """The RTL_RETURN_ALT guidance for ``scenario`` (see the module docstring)."""
    tops = [o.top_m for o in scenario.obstacles if math.isfinite(o.top_m)]
    walls = tuple(o.id for o in scenario.obstacles if not math.isfinite(o.top_m))
    need = scenario.altitude_m
    if tops:
        need = max(need, max(tops) + scenario.vehicle.safety_distance_m + RETURN_MARGIN_M)
    alt = math.ceil(need * 10.0) / 10.0
    return ReturnAltitude(alt, walls, alt > scenario.max_altitude_m)
