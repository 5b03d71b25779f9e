"""The site's vehicle parameters: the fence ceiling and the return height, as ``mission.params``.

A QGroundControl ``.plan`` fence is 2-D (its polygons carry no altitude); PX4 bounds the height
by parameters instead (``navigator/geofence.cpp``: a breach when the altitude above home reaches
``GF_MAX_VER_DIST``, 0 = off; the action is ``GF_ACTION``, default 2 Hold; commander's failsafe
applies it in every mode and it cannot be deferred). So the plan's inclusion fence gets its
ceiling here:

- ``GF_MAX_VER_DIST`` = ``max_altitude_m`` - the home's height. Heights in a scenario are above
  the (flat) ground; PX4 measures from home, the point where it armed, which is the scenario's
  start on the ground (``mission fly`` refuses a home farther than ``--home-tolerance-m`` from
  it), so the home's height is 0 and the ceiling is the band's top.
- ``RTL_RETURN_ALT``: :mod:`mission.export.returnalt` (the tallest obstacle under Return's
  straight lines home, cleared by the safety distance and a metre, below the ceiling by a metre).

:func:`site_params` computes both from the verified path; :meth:`SiteParams.file_text` is the
QGC-loadable file (Parameters > Tools > Load from file), with comments saying where each value
comes from and, when Return cannot be made safe from the whole path, why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from mission.export.returnalt import ReturnAltitude, return_altitude
from mission.scenario.model import Scenario

if TYPE_CHECKING:
    from mission.export.paramsfile import Param

PARAMS_FILE = "mission.params"
"""The file's name in a plan directory."""

HOME_HEIGHT_M = 0.0
"""The home's height above the scenario's ground: PX4 sets home where it arms, on the ground at
the start."""

CEILING_NEAR_M = 1.0
"""A planned point closer than this below the ceiling is reported (a vehicle's vertical tracking
error could breach the fence there)."""


@dataclass(frozen=True)
class SiteParams:
    """``ceiling_m`` (GF_MAX_VER_DIST, m above home), ``ret`` (the return height and what it
    cannot clear), ``path_top_m`` (the planned path's highest point above home)."""

    ceiling_m: float
    ret: ReturnAltitude
    path_top_m: float

    @property
    def ceiling_margin_m(self) -> float:
        return self.ceiling_m - self.path_top_m

    def params(self) -> list[Param]:
        """GF_MAX_VER_DIST and RTL_RETURN_ALT (both REAL32 on PX4), in that order."""
        # MAV_PARAM_TYPE comes with pymavlink: loaded when a file is written, not with the CLI
        from mission.export.paramsfile import REAL32, Param

        return [Param("GF_MAX_VER_DIST", self.ceiling_m, REAL32),
                Param("RTL_RETURN_ALT", self.ret.rtl_return_alt_m, REAL32)]

    def notes(self) -> list[str]:
        """What a user must know: an unsafe Return, a path close under the ceiling."""
        out = []
        if not self.ret.safe:
            out.append(f"PX4's Return is not safe from everywhere: {self.ret.problem()}; "
                       "fly back with the mission, or give the obstacles heights")
        if self.ceiling_margin_m <= 0.0:
            out.append(f"the path reaches the fence ceiling GF_MAX_VER_DIST = {self.ceiling_m:g} m "
                       "(max_altitude_m): PX4 counts a height at the ceiling as outside and "
                       "refuses to start a mission with a waypoint there ('Geofence violation "
                       "for waypoint N'); raise max_altitude_m above altitude_m")
        elif self.ceiling_margin_m < CEILING_NEAR_M:
            out.append(f"the path climbs to {self.path_top_m:.2f} m, {self.ceiling_margin_m:.2f} m "
                       f"under the fence ceiling GF_MAX_VER_DIST = {self.ceiling_m:g} m: a "
                       "vertical tracking error there breaches the fence (GF_ACTION)")
        return out

    def file_text(self, scenario_name: str = "", vehicle_id: int = 1) -> str:
        """``mission.params``: QGroundControl's parameter file for system ``vehicle_id``'s
        autopilot (the scenario's ``vehicle.mav_sys_id``)."""
        r = self.ret
        cleared = len(r.overflown) - len(r.blocked)
        lines = [f"smoothcover: vehicle parameters of the plan {scenario_name}".rstrip(),
                 "Load in QGroundControl (Vehicle Setup > Parameters > Tools > Load from file; "
                 f"the Vehicle-Id column, {vehicle_id}, must be the vehicle's MAV_SYS_ID: "
                 "vehicle.mav_sys_id) or set by",
                 "'mission upload DIR/mission.plan' (PARAM_SET, read back by PARAM_VALUE).",
                 f"GF_MAX_VER_DIST {self.ceiling_m:g} m: the fence ceiling, max_altitude_m above "
                 "home (the start, on the ground); PX4 applies GF_ACTION on a breach.",
                 f"RTL_RETURN_ALT {r.rtl_return_alt_m:g} m: clears the "
                 + (f"{cleared} obstacle(s) it can clear under Return's straight lines home"
                    if r.overflown else "site (no obstacle under Return's lines home)")
                 + f" by the safety distance + 1 m, {r.ceiling_m - r.rtl_return_alt_m:g} m "
                 "below the ceiling."]
        lines += [f"WARNING: {n}" for n in self.notes()]
        from mission.export.paramsfile import params_text

        return params_text(self.params(), lines, vehicle_id=vehicle_id)

    def to_dict(self) -> dict[str, object]:
        return {"file": PARAMS_FILE, "GF_MAX_VER_DIST": self.ceiling_m,
                "RTL_RETURN_ALT": self.ret.rtl_return_alt_m,
                "path_top_m": round(self.path_top_m, 3),
                "ceiling_margin_m": round(self.ceiling_margin_m, 3)}


def site_params(scenario: Scenario, path_enu_m: ArrayLike) -> SiteParams:
    """The site's parameters for the verified path ``path_enu_m`` ((N, 3) ENU m; (N, 2) is
    flown at ``altitude_m``)."""
    pts = np.atleast_2d(np.asarray(path_enu_m, dtype=float))
    ceiling = float(scenario.max_altitude_m) - HOME_HEIGHT_M
    top = float(np.max(pts[:, 2])) if pts.shape[1] >= 3 and len(pts) else scenario.altitude_m
    top = max(top, float(scenario.altitude_m)) - HOME_HEIGHT_M  # the takeoff leg's top
    if not math.isfinite(top):
        top = float(scenario.altitude_m)
    return SiteParams(ceiling, return_altitude(scenario, pts, ceiling_m=ceiling), top)
