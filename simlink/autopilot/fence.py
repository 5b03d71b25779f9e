"""The uploaded geofence: the polygons and circles of MISSION_TYPE_FENCE in the local frame, and
PX4's rule for a position inside them.

What PX4 does with the fence items (read from PX4's ``navigator/geofence.cpp`` and measured on
PX4 SITL v1.18-dev, SIH, ``docs/simlink-autopilot.md`` "Geofence"):

- the items are read in seq order: a polygon is ``param1`` (its vertex count) consecutive
  NAV_FENCE_POLYGON_VERTEX_INCLUSION / _EXCLUSION items, a circle one NAV_FENCE_CIRCLE_* item
  whose ``param1`` is its radius (PX4 compares squares: a negative radius acts as its
  magnitude, measured: accepted, no text), NAV_FENCE_RETURN_POINT is skipped;
- a shape that does not contain home is discarded when the fence arrives, with the critical
  text "Geofence invalid, doesn't contain Home position" (measured: the upload is still ACKed
  MAV_MISSION_ACCEPTED); so is a shape without the vehicle's position while it flies ("...
  doesn't contain current vehicle position", GF_ACTION not 0). A polygon PX4 cannot read (its
  ``param1`` larger than the items left, or a vertex of another command) or a circle with a NaN
  radius contains nothing, so it is discarded the same way (measured for both);
- a position is inside the fence when every kept shape allows it (PX4 ands them): strictly
  inside each inclusion shape and not strictly inside any exclusion shape. PX4's polygon test
  is a crossing test in latitude / longitude and its circle test ``d^2 < r^2`` in a local
  projection; here both are :mod:`mission.core.geometry`'s shapes in the local ENU frame about
  the origin (metres; the difference is far below a metre on a site), and a point on a boundary
  counts as outside the shape (the circle's strict ``<``).

What the autopilot does with a position outside (the breach, the arming refusal, a mission's
waypoints outside) is :mod:`simlink.autopilot.supervision`'s, :mod:`~simlink.autopilot.autopilot`'s
and :mod:`~simlink.autopilot.feasibility`'s. Uploads the fence cannot use at all (a polygon of
fewer than 3 vertices, a non-finite vertex count) are refused by the mission server
(:mod:`simlink.mavlink.mission_rules`: MAV_MISSION_ERROR, measured).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mission.core.geodesy import GeoOrigin
from mission.core.geometry import Circle, Polygon
from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import MavCmd

log = logging.getLogger(__name__)

POLYGON_INCLUSION = int(MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION)
POLYGON_EXCLUSION = int(MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
CIRCLE_INCLUSION = int(MavCmd.NAV_FENCE_CIRCLE_INCLUSION)
CIRCLE_EXCLUSION = int(MavCmd.NAV_FENCE_CIRCLE_EXCLUSION)
POLYGON_COMMANDS = frozenset({POLYGON_INCLUSION, POLYGON_EXCLUSION})
CIRCLE_COMMANDS = frozenset({CIRCLE_INCLUSION, CIRCLE_EXCLUSION})

#: PX4's texts (verbatim, measured)
NO_HOME_TEXT = "Geofence invalid, doesn't contain Home position"
NO_POSITION_TEXT = "Geofence invalid, doesn't contain current vehicle position"
BREACH_TEXT = "Geofence: approaching or outside geofence"


@dataclass(frozen=True)
class FenceShape:
    """One polygon or circle of the fence.

    ``shape`` is in the local ENU frame about the origin (x east, y north, m); ``seq`` is the
    seq of its first item; ``inclusion``: the vehicle must stay inside (else outside)."""

    shape: Polygon | Circle
    inclusion: bool
    seq: int

    def contains(self, pos_enu_m: ArrayLike) -> bool:
        """``pos_enu_m`` (2,) or (3,) (its height is not looked at) strictly inside the shape;
        False for a non-finite position or shape."""
        p = np.asarray(pos_enu_m, dtype=float)[:2].reshape(1, 2)
        d = float(self.shape.signed_distance(p)[0])
        return d < 0.0          # NaN: not inside

    def allows(self, pos_enu_m: ArrayLike) -> bool:
        """The shape lets the vehicle be at ``pos_enu_m``: inside an inclusion shape, not
        inside an exclusion one."""
        return self.contains(pos_enu_m) == self.inclusion

    @property
    def what(self) -> str:
        kind = "polygon" if isinstance(self.shape, Polygon) else "circle"
        return f"{'inclusion' if self.inclusion else 'exclusion'} {kind} at item {self.seq}"


@dataclass(frozen=True)
class Fence:
    """The shapes PX4 keeps of an uploaded fence (empty: no fence, every position allowed).

    The autopilot asks every control tick: a point outside a shape's bounding box is not inside
    the shape, so only the shapes whose box holds the point are tested exactly (a site's fence
    has one exclusion shape per obstacle: 313 on the bundled large.json)."""

    shapes: tuple[FenceShape, ...] = ()

    def __post_init__(self) -> None:
        boxes = np.array([s.shape.bbox_m() for s in self.shapes], dtype=float).reshape(-1, 4)
        object.__setattr__(self, "_boxes", boxes)
        object.__setattr__(self, "_inclusion", np.array([s.inclusion for s in self.shapes],
                                                        dtype=bool))

    def _candidates(self, pos_enu_m: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Indices of the shapes whose box strictly holds the point, and of the inclusion
        shapes whose box does not (those are breached for sure)."""
        x, y = np.asarray(pos_enu_m, dtype=float)[:2]
        b = self._boxes
        inside = (b[:, 0] < x) & (x < b[:, 2]) & (b[:, 1] < y) & (y < b[:, 3])
        return np.flatnonzero(inside), np.flatnonzero(~inside & self._inclusion)

    def allows(self, pos_enu_m: ArrayLike) -> bool:
        """Every shape allows ``pos_enu_m`` (ENU, m)."""
        return self.breached_by(pos_enu_m) is None

    def breached_by(self, pos_enu_m: ArrayLike) -> FenceShape | None:
        """The first shape (in seq order) that does not allow ``pos_enu_m``, or None."""
        candidates, outside_inclusion = self._candidates(pos_enu_m)
        first = int(outside_inclusion[0]) if outside_inclusion.size else len(self.shapes)
        for k in candidates:
            if k > first:
                break
            if not self.shapes[k].allows(pos_enu_m):
                return self.shapes[k]
        return self.shapes[first] if first < len(self.shapes) else None

    def __len__(self) -> int:
        return len(self.shapes)


def read_shapes(items: Sequence[MissionItem], origin: GeoOrigin) -> list[FenceShape | None]:
    """The fence items as shapes in PX4's reading order; None for a polygon PX4 cannot read
    (its vertex count runs past the items or over an item of another command: PX4 then tests
    against whatever is stored there, which contains nothing useful).

    Vertices are ``x`` = lat_e7, ``y`` = lon_e7; a circle's radius is ``param1`` (m)."""
    out: list[FenceShape | None] = []
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in CIRCLE_COMMANDS:
            centre = origin.to_enu(it.x * 1e-7, it.y * 1e-7)
            out.append(FenceShape(Circle(f"fence{it.seq}", (float(centre[0]), float(centre[1])),
                                         abs(float(it.param1))),
                                  it.command == CIRCLE_INCLUSION, it.seq))
            i += 1
        elif it.command in POLYGON_COMMANDS:
            n = int(it.param1) if math.isfinite(it.param1) else 0
            if n < 1:          # PX4: "Polygon with 0 vertices. Skipping" (one item)
                i += 1
                continue
            group = items[i:i + n]
            if len(group) < max(n, 3) or any(v.command != it.command for v in group):
                out.append(None)
            else:
                enu = origin.to_enu(np.array([v.x for v in group]) * 1e-7,
                                    np.array([v.y for v in group]) * 1e-7)
                verts = tuple((float(e), float(nn)) for e, nn in enu[:, :2])
                out.append(FenceShape(Polygon(f"fence{it.seq}", verts),
                                      it.command == POLYGON_INCLUSION, it.seq))
            i += n
        else:                  # NAV_FENCE_RETURN_POINT, or a command PX4 does not handle
            i += 1
    return out


def load_fence(items: Sequence[MissionItem], origin: GeoOrigin, home_enu_m: ArrayLike,
               flying_pos_enu_m: ArrayLike | None = None) -> tuple[Fence, list[str]]:
    """The fence PX4 keeps of ``items`` and the critical texts it says on loading them.

    Parameters
    ----------
    items : the stored MISSION_TYPE_FENCE items, in seq order
    origin : the local frame's geodetic origin
    home_enu_m : (3,) home, local ENU (m); a shape without it is discarded
    flying_pos_enu_m : (3,) the vehicle's position when it is flying and GF_ACTION is not 0
        (a shape without it is discarded), else None
    """
    kept: list[FenceShape] = []
    texts: list[str] = []
    for shape in read_shapes(items, origin):
        if shape is None or not shape.allows(home_enu_m):
            texts.append(NO_HOME_TEXT)
            log.warning("fence: %s discarded: home outside",
                        "an unreadable polygon" if shape is None else shape.what)
            continue
        if flying_pos_enu_m is not None and not shape.allows(flying_pos_enu_m):
            texts.append(NO_POSITION_TEXT)
            log.warning("fence: %s discarded: the vehicle is outside", shape.what)
            continue
        kept.append(shape)
    if items:
        log.info("fence: %d shapes kept of %d items", len(kept), len(items))
    return Fence(tuple(kept)), texts

