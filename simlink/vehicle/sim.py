"""The simulated vehicle: dynamics + flight controller + wind + collision, stepped at a fixed rate.

``Simulation`` is the one object the autopilot and the MAVLink face drive (docs/interfaces.md):
set a :class:`~simlink.control.setpoint.Setpoint` (NED, as PX4 offboard takes it), ``step(n)``
physics steps of ``1 / physics_hz`` (RK4, default 500 Hz), read the state. The controller runs
every ``physics_hz / control_hz`` steps (default 250 Hz). No clock: time is the step count.

Arming: disarmed motors are commanded to 0 rpm (they spin down with their lag); armed with no
setpoint they idle at ``rpm_min``. Landed: the vehicle touched the ground within the last
``LANDED_HOLD_S``; while it is on the ground the controller's integrators are held at zero. A crash
(obstacle or hard touchdown) freezes the vehicle where it happened, stops the motors and disarms.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mission.core.frames import enu_to_ned
from mission.core.geometry import Obstacle
from simlink.airframe.collision import CollisionChecker, Crash
from simlink.airframe.dynamics import (
    VehicleState,
    constants,
    euler_flat,
    ground_contact,
    rk4_flat,
    tilt_flat,
)
from simlink.airframe.params import PAPER_QUAD, VehicleParams
from simlink.airframe.wind import WindConfig, WindModel
from simlink.control import DEFAULT_GAINS, Controller, Gains, Setpoint
from simlink.errors import ParameterError

if TYPE_CHECKING:
    from mission.scenario.model import Scenario

__all__ = ["Crash", "Setpoint", "Simulation", "VehicleState"]

log = logging.getLogger(__name__)

#: a touch of the ground keeps the vehicle "landed" this long (debounces a hop at touchdown)
LANDED_HOLD_S = 0.1
_ZERO4 = (0.0, 0.0, 0.0, 0.0)


class Simulation:
    """A quadrotor in a world of obstacles.

    Parameters
    ----------
    params : the airframe.
    gains : the controller's gains.
    start_ned_m : (3,) start position, NED metres about the scenario origin (z = 0: on the ground).
    yaw_ned_rad : initial heading, NED (0 = north, clockwise).
    obstacles : the scenario's obstacles as ``mission.core.geometry`` shapes in the **ENU** plane
        (``Scenario.obstacles``); converted to NED inside with ``mission.core.frames``.
    wind : wind settings, or None for still air.
    physics_hz : the RK4 step rate, >= 250 Hz.
    seed : the gusts' random seed.
    control_hz : the controller rate (rounded to a whole number of physics steps).
    initial_state : start from this state instead of at rest at ``start_ned_m``.
    """

    def __init__(self, params: VehicleParams = PAPER_QUAD, gains: Gains = DEFAULT_GAINS, *,
                 start_ned_m: ArrayLike = (0.0, 0.0, 0.0), yaw_ned_rad: float = 0.0,
                 obstacles: Sequence[Obstacle] = (), wind: WindConfig | None = None,
                 physics_hz: float = 500.0, seed: int = 0, control_hz: float = 250.0,
                 initial_state: VehicleState | None = None):
        if not (math.isfinite(physics_hz) and physics_hz >= 250.0):
            raise ParameterError(f"physics_hz = {physics_hz!r}: must be >= 250")
        if not (math.isfinite(control_hz) and 0 < control_hz <= physics_hz):
            raise ParameterError(f"control_hz = {control_hz!r}: must be in (0, physics_hz]")
        if not math.isfinite(yaw_ned_rad):
            raise ParameterError(f"yaw_ned_rad = {yaw_ned_rad!r}: must be finite")
        self.params = params
        self.gains = gains
        self.physics_hz = float(physics_hz)
        self.dt_s = 1.0 / self.physics_hz
        self._ctrl_div = max(1, round(physics_hz / control_hz))
        self.control_dt_s = self._ctrl_div * self.dt_s
        state = initial_state or VehicleState.at_rest(start_ned_m, yaw_ned_rad)
        if state.pos_ned_m[2] > 0:
            raise ParameterError(f"start_ned_m = {tuple(state.pos_ned_m)}: z must be <= 0 "
                                 "(NED, the ground is z = 0)")
        self._s: list[float] = list(state.to_flat())
        self._c = constants(params)
        self.controller = Controller(params, gains)
        self.controller.reset(euler_flat(self._s)[2])
        self.collision = CollisionChecker(tuple(obstacles), params.collision_radius_m)
        self.wind = WindModel(wind, self.dt_s, seed) if wind is not None else None
        self._zero_dist = (0.0,) * 9
        self._steps = 0
        self._armed = False
        self._setpoint: Setpoint | None = None
        self._cmd: tuple[float, float, float, float] = _ZERO4
        self._crash: Crash | None = None
        self._acc = (0.0, 0.0, 0.0)
        on_ground = self._s[2] >= -1e-9
        self._on_ground = on_ground
        self._last_contact_s = 0.0 if on_ground else -math.inf
        hit = self.collision.obstacle_hit(self._s[0], self._s[1], self._s[2])
        if hit is not None:
            raise ParameterError(f"start_ned_m = {tuple(state.pos_ned_m)}: the vehicle starts "
                                 f"inside obstacle {hit.id!r}")

    @classmethod
    def from_scenario(cls, scenario: Scenario, **kw: Any) -> Simulation:
        """Landed at the scenario's start, with its obstacles; ``kw`` as the constructor's."""
        x, y = scenario.start_m
        kw.setdefault("start_ned_m", tuple(float(v) for v in enu_to_ned([x, y, 0.0])))
        kw.setdefault("obstacles", scenario.obstacles)
        return cls(**kw)

    # --- state -------------------------------------------------------------------------------
    @property
    def t_s(self) -> float:
        return self._steps * self.dt_s

    @property
    def state(self) -> VehicleState:
        return VehicleState.from_flat(self._s)

    @property
    def flat_state(self) -> tuple[float, ...]:
        """The 17-float state (``simlink.airframe.dynamics`` layout), cheaper than :attr:`state`."""
        return tuple(self._s)

    @property
    def pos_ned_m(self) -> NDArray[np.float64]:
        return np.array(self._s[0:3])

    @property
    def vel_ned_m_s(self) -> NDArray[np.float64]:
        return np.array(self._s[3:6])

    @property
    def acc_ned_m_s2(self) -> NDArray[np.float64]:
        """Acceleration over the last physics step, NED, m/s^2 (0 at rest on the ground)."""
        return np.array(self._acc)

    @property
    def euler_rad(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw_ned) radians, ZYX."""
        return euler_flat(self._s)

    @property
    def tilt_rad(self) -> float:
        return tilt_flat(self._s)

    @property
    def motor_power_w(self) -> float:
        """Mechanical rotor power, sum of k_M rpm^3 (2 pi / 60), watts."""
        k = self.params.moment_coeff_n_m_rpm2 * (2.0 * math.pi / 60.0)
        return k * sum(abs(w) ** 3 for w in self._s[13:17])

    @property
    def motor_cmd_rpm(self) -> tuple[float, float, float, float]:
        return self._cmd

    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def landed(self) -> bool:
        return self.t_s - self._last_contact_s <= LANDED_HOLD_S + 1e-9

    @property
    def crashed(self) -> Crash | None:
        return self._crash

    @property
    def setpoint(self) -> Setpoint | None:
        return self._setpoint

    # --- commands ----------------------------------------------------------------------------
    def arm(self) -> bool:
        """Arm (False after a crash: a wreck does not arm). Integrators start from zero."""
        if self._crash is not None:
            return False
        if not self._armed:
            self._armed = True
            self.controller.reset(euler_flat(self._s)[2])
            log.debug("armed at t = %.3f s", self.t_s)
        return True

    def disarm(self) -> None:
        """Disarm: the motors are commanded to 0 rpm."""
        if self._armed:
            log.debug("disarmed at t = %.3f s", self.t_s)
        self._armed = False
        self._cmd = _ZERO4

    def set_setpoint(self, setpoint: Setpoint | None) -> None:
        """The setpoint the controller flies from the next control tick on (None: idle)."""
        if setpoint is not None and not isinstance(setpoint, Setpoint):
            raise ParameterError(f"setpoint = {setpoint!r}: must be a Setpoint or None")
        self._setpoint = setpoint

    # --- stepping ----------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps of ``1 / physics_hz`` seconds."""
        s = self._s
        c = self._c
        dt = self.dt_s
        div = self._ctrl_div
        wind = self.wind
        zero = self._zero_dist
        check = self.collision.has_obstacles
        for i in range(n):
            if self._crash is not None:  # a wreck: time passes, nothing moves
                self._steps += n - i
                break
            if self._steps % div == 0:
                self._cmd = self._control()
            d = wind.step() if wind is not None else zero
            new = rk4_flat(s, self._cmd, c, d, dt)
            self._steps += 1
            if new[2] >= 0.0:
                if not self._on_ground:
                    why = self.collision.touchdown_problem((new[3], new[4], new[5]),
                                                           tilt_flat(new))
                    if why is not None:
                        self._wreck(new, why)
                        s = self._s
                        continue
                else:
                    new[0] = s[0]  # static friction: a vehicle resting on the ground stays put
                    new[1] = s[1]
                ground_contact(new)
                self._on_ground = True
                self._last_contact_s = self._steps * dt
            else:
                self._on_ground = False
            self._acc = ((new[3] - s[3]) / dt, (new[4] - s[4]) / dt, (new[5] - s[5]) / dt)
            s[:] = new
            if check:
                hit = self.collision.obstacle_hit(s[0], s[1], s[2])
                if hit is not None:
                    self._wreck(s, f"obstacle {hit.id}")

    def _control(self) -> tuple[float, float, float, float]:
        if not self._armed:
            return _ZERO4
        s = self._s
        ctrl = self.controller
        if self._setpoint is None:
            ctrl.reset(euler_flat(s)[2])
            m = self.params.rpm_min
            return (m, m, m, m)
        if self._on_ground:
            ctrl.position.reset()
            ctrl.rate.reset()
        return ctrl.update(s, self._setpoint, self.control_dt_s)

    def _wreck(self, s: list[float], what: str) -> None:
        pos = (s[0], s[1], min(s[2], 0.0))
        self._crash = Crash(self.t_s, pos, what)
        log.info("%s", self._crash)
        self._s = list(s)
        self._s[2] = pos[2]
        for i in (3, 4, 5, 10, 11, 12, 13, 14, 15, 16):
            self._s[i] = 0.0
        self._acc = (0.0, 0.0, 0.0)
        self._armed = False
        self._cmd = _ZERO4
