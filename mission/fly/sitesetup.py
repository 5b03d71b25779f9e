"""The site's safety net, set on the vehicle before arming in either flight mode.

What a failsafe flies depends on what the vehicle holds, not on the mode it was in: PX4's
navigator checks the geofence (its polygons and circles, GF_MAX_VER_DIST) in every mode while
armed (``navigator_main.cpp`` ``geofence_breach_check``, the action GF_ACTION applied by
commander's failsafe, which cannot be deferred), and its Return (offboard loss COM_OBL_RC_ACT,
RC loss, low battery) climbs to RTL_RETURN_ALT and may head for a rally point. So before
arming, an OFFBOARD flight gets what a Mission-mode flight gets:

- the plan's site parameters (``mission.params``: GF_MAX_VER_DIST, RTL_RETURN_ALT,
  :mod:`mission.export.siteparams`), then ``--vehicle-params`` (which may override them);
- the plan's geofence and rally items (``mission_type`` 1 and 2, and in Mission mode the
  mission too), uploaded, downloaded back and compared item by item
  (:meth:`mission.fly.mission_client.MissionClient.upload_and_verify`). A vehicle without room
  for the obstacles' exclusion shapes (MAV_MISSION_NO_SPACE: PX4 SITL holds 64 fence items;
  large.json's fence has 589) gets the inclusion fence only, and the note says so.

A plan that leaves the fence it uploads would breach it in flight: :meth:`SiteSetup.check_inside`
refuses it before anything is connected. PX4 SITL (v1.18-dev, SIH) took the fence and rally
points with no mission stored, and breached the fence in OFFBOARD: docs/fly.md has the
measurements.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mission.export.planfence import FenceLimits, fence_breach
from mission.fly.flighttypes import PreflightError
from mission.fly.mission_client import (
    MAV_MISSION_NO_SPACE,
    TYPE_NAMES,
    MissionClient,
    MissionNackError,
)
from mission.mavlink.vocabulary import MavMissionType

if TYPE_CHECKING:
    from mission.core.geodesy import GeoOrigin
    from mission.export.qgcplan import QgcPlan
    from mission.fly.vehicle import VehicleLink
    from mission.fly.vehicleparams import Param
    from mission.mavlink.flightclock import Clock
    from mission.mavlink.missionitem import MissionItem

log = logging.getLogger(__name__)

FENCE = MavMissionType.FENCE
SAFETY_TYPES = (FENCE, MavMissionType.RALLY)
"""What an OFFBOARD flight uploads of the plan: its geofence and rally points."""
ALL_TYPES = (MavMissionType.MISSION, *SAFETY_TYPES)
"""What a Mission-mode flight uploads: the mission as well."""
SITE_SOURCE = "mission.params"
FILE_SOURCE = "--vehicle-params"


@dataclass
class SiteSetup:
    """What goes up before arming, and afterwards what went up.

    Parameters
    ----------
    plan : the plan's ``.plan`` document (None: nothing to upload, e.g. a build without the
        export).
    types : the ``mission_type`` values to upload (:data:`SAFETY_TYPES` or :data:`ALL_TYPES`).
    site_params : the plan's site parameters (empty: ``--no-params``).
    vehicle_params : ``--vehicle-params``, set after the site's (so they override them).
    """

    plan: QgcPlan | None
    types: tuple[int, ...] = SAFETY_TYPES
    site_params: Sequence[Param] = ()
    vehicle_params: Sequence[Param] = ()
    uploaded: dict[int, int] = field(default_factory=dict)
    fence_note: str = ""

    @property
    def params(self) -> list[Param]:
        """Every parameter to set, in order: the site's, then the file's."""
        return [*self.site_params, *self.vehicle_params]

    def items(self) -> dict[int, list[MissionItem]]:
        """The plan's items of :attr:`types`, by ``mission_type`` (empty without a plan)."""
        if self.plan is None:
            return {}
        every = self.plan.items_by_type()
        return {t: every[t] for t in self.types}

    def upload(self, link: VehicleLink, clock: Clock) -> dict[int, list[MissionItem]]:
        """Upload and verify :meth:`items` on the vehicle behind ``link``; the items that went
        up. A lockstep simulator runs on its own meanwhile (its clock's ``running()``).

        Raises
        ------
        LinkError : the vehicle refused a plan (but for the fence's NO_SPACE, retried with the
            inclusion fence) or stopped answering; MissionItemError : an item not to send.
        """
        plans = self.items()
        if not plans:
            return plans
        background = getattr(clock, "running", None) or contextlib.nullcontext
        client = MissionClient(link.conn, target_system=link.target_system)
        with background():
            try:
                client.upload_and_verify(plans)
            except MissionNackError as e:
                if (e.mission_type, e.result) != (FENCE, MAV_MISSION_NO_SPACE) \
                        or FENCE not in plans:
                    raise
                plans[FENCE] = self._small_fence(len(plans[FENCE]))
                client.upload_and_verify(plans)
        self.uploaded = {t: len(v) for t, v in plans.items()}
        n_fence = self.uploaded.get(FENCE)
        if n_fence is not None and not self.fence_note:
            self.fence_note = f"{n_fence} fence items (the plan's fence)"
        log.info("uploaded %s (verified by download)",
                 ", ".join(f"{n} {TYPE_NAMES[t]}" for t, n in self.uploaded.items()))
        return plans

    def _small_fence(self, n_plan: int) -> list[MissionItem]:
        """The plan's inclusion shapes only (the bounds), for a vehicle without room for the
        obstacles' exclusion shapes."""
        doc = self.plan
        if doc is None:
            return []
        small = replace(doc, polygons=tuple(p for p in doc.polygons if p.inclusion),
                        circles=tuple(c for c in doc.circles if c.inclusion)).fence_items()
        self.fence_note = (f"{len(small)} fence items: the inclusion fence only; the vehicle "
                           f"had no space (MAV_MISSION_NO_SPACE) for the plan's {n_plan}")
        log.warning("fence: %s", self.fence_note)
        return small

    def check_inside(self, origin: GeoOrigin, t_s: ArrayLike, pos_enu_m: ArrayLike) -> None:
        """Refuse a flight that would breach the fence it uploads: every point of the timed
        path ``pos_enu_m`` ((N, 3) ENU m about ``origin``, at ``t_s`` (N,) s; its takeoff and
        landing included) must be allowed by the plan's fence as PX4 decides it (inside every
        inclusion shape, outside every exclusion shape, below the GF_MAX_VER_DIST and within
        the GF_MAX_HOR_DIST the vehicle will keep: :mod:`mission.export.planfence`).

        Raises
        ------
        PreflightError : naming the first point outside, its time and the shape.
        """
        if self.plan is None or FENCE not in self.types:
            return
        t = np.asarray(t_s, dtype=float).reshape(-1)
        pos = np.asarray(pos_enu_m, dtype=float).reshape(-1, 3)
        hit = fence_breach(self.plan, origin, pos, FenceLimits.of(self.params))
        if hit is not None:
            self._refuse(t, pos, hit.index, hit.what)

    @staticmethod
    def _refuse(t: NDArray[np.float64], pos: NDArray[np.float64], k: int, what: str) -> None:
        p = pos[k]
        raise PreflightError(f"the plan at t = {t[k]:.1f} s ({p[0]:.1f}, {p[1]:.1f}, "
                             f"{p[2]:.1f}) m is {what} (the fence it uploads): the vehicle "
                             "would breach its own fence (GF_ACTION); refusing to fly")

    def to_dict(self) -> dict[str, Any]:
        """``flight.json`` ``vehicle_setup``: the parameters set (the value the vehicle keeps,
        and where it came from), the items uploaded per type, the fence note."""
        params: dict[str, float] = {}
        source: dict[str, str] = {}
        for src, group in ((SITE_SOURCE, self.site_params), (FILE_SOURCE, self.vehicle_params)):
            for p in group:
                params[p.name] = p.value
                source[p.name] = src
        return {"params": params, "params_from": source,
                "uploaded": {TYPE_NAMES[t]: n for t, n in sorted(self.uploaded.items())},
                "fence": self.fence_note,
                "verified": "downloaded back and compared item by item" if self.uploaded
                else ""}


__all__ = ["ALL_TYPES", "SAFETY_TYPES", "SiteSetup"]
