"""The simulated camera's distance trigger: DO_SET_CAM_TRIGG_DIST (206) as PX4's camera_trigger.

PX4's ``camera_trigger`` in distance mode takes a photo each time the vehicle has moved
``param1`` metres horizontally since the last one; ``param1`` 0 stops it; ``param3`` 1 takes one
photo at once. simlink keeps that in simulation: each trigger is a
:class:`~simlink.autopilot.events.Photo` (as IMAGE_START_CAPTURE makes), recorded in
``events.json``. The trigger lives in the autopilot's :class:`~simlink.autopilot.modes.NavContext`
so it keeps running after the mission item (and in other modes), as PX4's does.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import NDArray

log = logging.getLogger(__name__)

#: PX4's camera_trigger does not trigger closer than this (TRIG_MIN_INTERVA is time-based; a
#: distance below 0.1 m would photograph every tick).
MIN_DISTANCE_M = 0.1


class DistanceTrigger:
    """Photos every ``distance_m`` of horizontal travel (None: off)."""

    def __init__(self) -> None:
        self.distance_m: float | None = None
        self._last_ne: NDArray[np.float64] | None = None

    def configure(self, distance_m: float, pos_ned_m: NDArray[np.float64]) -> None:
        """DO_SET_CAM_TRIGG_DIST param1: > 0 starts (from here), 0 / NaN / negative stops."""
        if math.isfinite(distance_m) and distance_m >= MIN_DISTANCE_M:
            self.distance_m = float(distance_m)
            self._last_ne = np.array(pos_ned_m[:2], dtype=float)
            log.info("camera trigger every %.2f m", self.distance_m)
        else:
            if self.distance_m is not None:
                log.info("camera trigger off")
            self.distance_m = None
            self._last_ne = None

    def due(self, pos_ned_m: NDArray[np.float64]) -> bool:
        """True once per ``distance_m`` travelled (call once per control tick)."""
        if self.distance_m is None or self._last_ne is None:
            return False
        here = np.asarray(pos_ned_m[:2], dtype=float)
        if float(np.linalg.norm(here - self._last_ne)) >= self.distance_m:
            self._last_ne = here
            return True
        return False
