"""Photos as the vehicle reports them over MAVLink, for the Mission-mode flight report.

What PX4 SITL sends (measured, v1.18-dev with SIH, on the API link):

- with its camera trigger configured (``TRIG_MODE`` >= 1; SITL sets ``TRIG_INTERFACE`` 3 =
  MAVLink): per photo one ``CAMERA_TRIGGER`` (``seq`` from 0) and one
  ``CAMERA_IMAGE_CAPTURED`` (``image_index`` from 0, ``capture_result`` 1, the position where it
  was taken); simlink sends ``CAMERA_IMAGE_CAPTURED`` the same way;
- stock (``TRIG_MODE`` 0, no camera): neither. PX4 only forwards each mission photo item as a
  ``COMMAND_LONG`` ``DO_DIGICAM_CONTROL`` (203, param5 = 1) to the camera component (100),
  re-sent with ``confirmation`` 1..3 while nobody acknowledges.

:class:`PhotoLog` listens to every message pymavlink parses (``conn.message_hooks``) and counts
from the best source present: distinct captured ``image_index`` (capture_result 1), else

distinct trigger ``seq``, else the camera commands PX4 issued (``confirmation`` 0).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from mission.mavlink.vocabulary import MavCmd, MavComponent

if TYPE_CHECKING:
    from pymavlink.dialects.v20.common import MAVLink_message
    from pymavlink.mavutil import mavfile

    from mission.scenario.model import Scenario

log = logging.getLogger(__name__)

MAV_COMP_ID_CAMERA = int(MavComponent.CAMERA)
DO_DIGICAM_CONTROL, IMAGE_START_CAPTURE = (int(MavCmd.DO_DIGICAM_CONTROL),
                                           int(MavCmd.IMAGE_START_CAPTURE))


@dataclass(frozen=True)
class Photo:
    """One captured image: index, geodetic position (deg, deg, m above home)."""

    index: int
    lat_deg: float
    lon_deg: float
    rel_alt_m: float


@dataclass
class PhotoLog:
    """Photo reports from vehicle ``target_system`` (None: any system)."""

    target_system: int | None = None
    captured: dict[int, Photo] = field(default_factory=dict)
    failed_captures: int = 0
    triggers: set[int] = field(default_factory=set)
    camera_commands: int = 0

    def attach(self, conn: mavfile) -> PhotoLog:
        """Listen on ``conn`` (a pymavlink connection) from now on."""
        conn.message_hooks.append(lambda _conn, msg: self.on_message(msg))
        return self

    def on_message(self, msg: MAVLink_message) -> None:
        mtype = msg.get_type()
        if mtype not in ("CAMERA_IMAGE_CAPTURED", "CAMERA_TRIGGER", "COMMAND_LONG"):
            return
        if self.target_system is not None and msg.get_srcSystem() != self.target_system:
            return
        if mtype == "CAMERA_IMAGE_CAPTURED":
            if int(msg.capture_result) != 1:
                self.failed_captures += 1
                return
            idx = int(msg.image_index)
            if idx not in self.captured:
                self.captured[idx] = Photo(idx, msg.lat / 1e7, msg.lon / 1e7,
                                           msg.relative_alt / 1000.0)
                log.info("photo %d captured at %.7f, %.7f", idx, msg.lat / 1e7, msg.lon / 1e7)
        elif mtype == "CAMERA_TRIGGER":
            self.triggers.add(int(msg.seq))
        elif (int(msg.confirmation) == 0 and int(msg.target_component) == MAV_COMP_ID_CAMERA
              and (msg.command == IMAGE_START_CAPTURE or
                   (msg.command == DO_DIGICAM_CONTROL and msg.param5 == 1))):
            self.camera_commands += 1

    @property
    def source(self) -> str:
        """Which report the count comes from (``none`` when the vehicle reported nothing)."""
        if self.captured:
            return "CAMERA_IMAGE_CAPTURED"
        if self.triggers:
            return "CAMERA_TRIGGER"
        if self.camera_commands:
            return "camera commands (COMMAND_LONG to MAV_COMP_ID_CAMERA)"
        return "none"

    @property
    def count(self) -> int:
        if self.captured:
            return len(self.captured)
        if self.triggers:
            return len(self.triggers)
        return self.camera_commands

    def summary(self, scenario: Scenario | None = None) -> dict[str, Any]:
        """Count, source and (with ``scenario``) how many POIs have a photo inside their disc;
        per photo its nearest POI and whether it lies inside that one's disc."""
        out: dict[str, Any] = {"count": self.count, "source": self.source,
                               "failed_captures": self.failed_captures}
        if scenario is None or not self.captured:
            return out
        origin = scenario.origin
        per_photo, covered = [], set()
        for ph in sorted(self.captured.values(), key=lambda p: p.index):
            e, n, _u = (float(v) for v in origin.to_enu(ph.lat_deg, ph.lon_deg))
            best, best_d, inside = None, math.inf, False
            for poi in scenario.pois:
                d = math.hypot(e - poi.xy_m[0], n - poi.xy_m[1])
                if d <= poi.radius_m:
                    covered.add(poi.id)  # a photo covers every disc it lies in
                if d < best_d:
                    best, best_d, inside = poi.id, d, d <= poi.radius_m
            per_photo.append({"index": ph.index, "x_m": round(float(e), 2),
                              "y_m": round(float(n), 2), "nearest_poi": best,
                              "distance_m": round(best_d, 3), "inside": inside})
        out["photos"] = per_photo
        out["pois_photographed"] = len(covered)
        out["pois"] = len(scenario.pois)
        return out

