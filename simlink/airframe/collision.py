"""Collision: the vehicle's sphere against the scenario's obstacles and the ground.

Obstacles are the scenario's prisms (``mission.core.geometry`` circles and polygons, ENU plane,
standing from the ground up to their ``height_m``, or with no top when it is None): the sphere hits
one when its centre comes within the sphere radius of the prism in 3-D (``mission.core.prisms``'
exact distance); a vehicle above an obstacle's top plus the radius is clear of it. They are
converted once to the NED plane with ``mission.core.frames`` (a mirror of the plane, which keeps
signed distances; heights stay heights), then checked cheaply: a bounding-box and top test in
floats, the exact signed distance only near an obstacle. A NaN distance (or position) is a hit (an
obstacle with a non-finite box is checked everywhere): never "far away".
The sphere's radius is ``VehicleParams.collision_radius_m``, the planner's airframe radius
(``mission.scenario.model.AIRFRAME_RADIUS_M``).

The ground (NED z = 0) is a crash when touched too hard: downward speed above
``touchdown_max_down_m_s``, horizontal speed above ``touchdown_max_xy_m_s`` or a tilt above
``touchdown_max_tilt_rad``. A gentle touch is a landing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mission.core.frames import enu_to_ned
from mission.core.geometry import Circle, Obstacle, Polygon, box_is_finite


@dataclass(frozen=True)
class Crash:
    """Where and when the vehicle crashed: time (s), position (NED, m) and what it hit."""

    t_s: float
    pos_ned_m: tuple[float, float, float]
    what: str

    def __str__(self) -> str:
        n, e, d = self.pos_ned_m
        return (f"crashed into {self.what} at t = {self.t_s:.2f} s, "
                f"NED ({n:.2f}, {e:.2f}, {d:.2f}) m")


def _to_ned_plane(obs: Obstacle) -> Obstacle:
    if isinstance(obs, Circle):
        c = enu_to_ned([obs.center_m[0], obs.center_m[1], 0.0])
        return Circle(obs.id, (float(c[0]), float(c[1])), obs.radius_m, obs.height_m)
    v = enu_to_ned([[x, y, 0.0] for x, y in obs.vertices_m])
    return Polygon(obs.id, tuple((float(a), float(b)) for a, b in v[:, :2]), obs.height_m)


def _extrude(d_xy_m: float, z_m: float, top_m: float) -> float:
    """``mission.core.prisms.extrude`` for one point, in floats (this runs every physics step);
    NaN in, NaN out (Python's ``min``/``max`` would drop a NaN depending on the argument order)."""
    if top_m == math.inf:
        return d_xy_m
    d_z = z_m - top_m
    if math.isnan(d_xy_m) or math.isnan(d_z):
        return math.nan
    return min(max(d_xy_m, d_z), 0.0) + math.hypot(max(d_xy_m, 0.0), max(d_z, 0.0))


class CollisionChecker:
    """Checks a vehicle sphere of ``radius_m`` against ``obstacles_enu`` and the ground."""

    def __init__(self, obstacles_enu: tuple[Obstacle, ...] | list[Obstacle], radius_m: float, *,
                 touchdown_max_down_m_s: float = 2.0, touchdown_max_xy_m_s: float = 2.0,
                 touchdown_max_tilt_rad: float = math.radians(30.0)):
        self.radius_m = radius_m
        self.obstacles_ned = tuple(_to_ned_plane(o) for o in obstacles_enu)
        self._boxes = []
        for o in self.obstacles_ned:
            x0, y0, x1, y1 = o.bbox_m()
            if not box_is_finite((x0, y0, x1, y1)):  # cannot be located: check it everywhere
                x0 = y0 = -math.inf
                x1 = y1 = math.inf
            self._boxes.append((x0 - radius_m, y0 - radius_m, x1 + radius_m, y1 + radius_m, o))
        self.touchdown_max_down_m_s = touchdown_max_down_m_s
        self.touchdown_max_xy_m_s = touchdown_max_xy_m_s
        self.touchdown_max_tilt_rad = touchdown_max_tilt_rad

    @property
    def has_obstacles(self) -> bool:
        return bool(self._boxes)

    def obstacle_hit(self, north_m: float, east_m: float, down_m: float = 0.0
                     ) -> Obstacle | None:
        """The obstacle (NED-plane copy) the sphere centred at (north, east, down) NED touches, if
        any. ``down_m`` defaults to the ground, where a prism is its footprint."""
        r = self.radius_m
        up_m = -down_m
        for x0, y0, x1, y1, o in self._boxes:
            if x0 <= north_m <= x1 and y0 <= east_m <= y1 and not up_m - r >= o.top_m:
                if isinstance(o, Circle):
                    d = math.hypot(north_m - o.center_m[0], east_m - o.center_m[1]) - o.radius_m
                else:
                    d = float(o.signed_distance(np.array([[north_m, east_m]]))[0])
                d = _extrude(d, up_m, o.top_m)
                if not d >= r:  # NaN (an undefined distance) is a hit, never "far away"
                    return o
        return None

    def touchdown_problem(self, vel_ned_m_s: tuple[float, float, float], tilt_rad: float
                          ) -> str | None:
        """Why a ground contact with this velocity and tilt is a crash, or None for a landing."""
        vn, ve, vd = vel_ned_m_s
        if vd > self.touchdown_max_down_m_s:
            return f"the ground (descending at {vd:.1f} m/s)"
        h = math.hypot(vn, ve)
        if h > self.touchdown_max_xy_m_s:
            return f"the ground (sliding at {h:.1f} m/s)"
        if tilt_rad > self.touchdown_max_tilt_rad:
            return f"the ground (tilted {math.degrees(tilt_rad):.0f} deg)"
        return None
