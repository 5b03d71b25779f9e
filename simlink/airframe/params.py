"""The simulated airframe's physical parameters, as data with a unit on every value.

The defaults are the paper's quadrotor (optimal-smooth-coverage, Table 1 and eqs. 5-6): mass 0.5 kg,
inertia diag(2.93, 2.32, 4)e-3 kg m^2, wheelbase 0.3 m in X configuration, thrust coefficient
k_F = 6.11e-8 N/rpm^2 and moment coefficient k_M = 1.5e-9 N m/rpm^2. The paper gives no motor
dynamics, rpm limits, drag or size; the values chosen here are documented on each field and in
``docs/simlink-dynamics.md``.

Motor layout (PX4 "Quadrotor X", body FRD): motor 1 front-right CCW, motor 2 rear-left CCW,
motor 3 front-left CW, motor 4 rear-right CW.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from mission.scenario.ranges import AIRFRAME_RADIUS_M
from simlink.errors import ParameterError


@dataclass(frozen=True)
class VehicleParams:
    """A quadrotor's physical parameters (SI units, rpm for rotor speeds).

    Every field must be finite; the checks in ``__post_init__`` raise
    :class:`~simlink.errors.ParameterError` naming the field and the bad value.
    """

    mass_kg: float = 0.5
    inertia_xx_kg_m2: float = 2.93e-3
    inertia_yy_kg_m2: float = 2.32e-3
    inertia_zz_kg_m2: float = 4.0e-3
    #: motor-to-motor diagonal distance; the arm (centre to motor) is half of it.
    wheelbase_m: float = 0.3
    #: thrust per rotor = k_F * rpm^2.
    thrust_coeff_n_rpm2: float = 6.11e-8
    #: reaction (yaw) torque per rotor = k_M * rpm^2.
    moment_coeff_n_m_rpm2: float = 1.5e-9
    #: first-order motor lag. PX4 SIH uses 0.05 s, jMAVSim 0.005 s; 0.02 s is typical of a
    #: 0.5 kg quad on 8-inch props and leaves the rate loop a realistic delay to fight.
    motor_time_constant_s: float = 0.02
    #: armed idle speed (PX4 spins the motors at idle when armed): ~7 % of hover thrust.
    rpm_min: float = 1200.0
    #: full throttle: thrust-to-weight (6400 / 4480)^2 = 2.04.
    rpm_max: float = 6400.0
    #: linear (rotor + body) drag against the air-relative velocity, horizontal and vertical.
    drag_xy_n_s_m: float = 0.08
    drag_z_n_s_m: float = 0.10
    #: angular damping torque per body rate.
    drag_angular_n_m_s_rad: float = 2.0e-4
    #: the collision sphere around the centre of mass: arm 0.15 m + a 0.1 m propeller radius;
    #: the planner's ``mission.scenario.model.AIRFRAME_RADIUS_M`` (safety_distance_m >= it).
    collision_radius_m: float = AIRFRAME_RADIUS_M
    gravity_m_s2: float = 9.81

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(f"VehicleParams.{f.name} = {value!r}: must be a number")
            if not math.isfinite(value):
                raise ParameterError(f"VehicleParams.{f.name} = {value!r}: must be finite")
            if f.name.startswith("drag_") or f.name == "rpm_min":
                if value < 0:
                    raise ParameterError(f"VehicleParams.{f.name} = {value!r}: must be >= 0")
            elif value <= 0:
                raise ParameterError(f"VehicleParams.{f.name} = {value!r}: must be > 0")
        if self.rpm_max <= self.rpm_min:
            raise ParameterError(f"VehicleParams.rpm_max = {self.rpm_max!r}: must be > rpm_min "
                                 f"({self.rpm_min!r})")
        if self.thrust_to_weight <= 1.0:
            raise ParameterError(f"VehicleParams.rpm_max = {self.rpm_max!r}: thrust-to-weight "
                                 f"{self.thrust_to_weight:.2f} must be > 1 to fly")
        if self.rpm_min >= self.hover_rpm:
            raise ParameterError(f"VehicleParams.rpm_min = {self.rpm_min!r}: must be below the "
                                 f"hover speed {self.hover_rpm:.0f} rpm")

    @property
    def arm_length_m(self) -> float:
        """Centre of mass to each motor."""
        return self.wheelbase_m / 2.0

    @property
    def arm_xy_m(self) -> float:
        """The X configuration's moment arm about the body x and y axes (arm / sqrt 2)."""
        return self.arm_length_m / math.sqrt(2.0)

    @property
    def weight_n(self) -> float:
        return self.mass_kg * self.gravity_m_s2

    @property
    def hover_rpm(self) -> float:
        """Rotor speed at which four rotors carry the weight: sqrt(m g / (4 k_F))."""
        return math.sqrt(self.weight_n / (4.0 * self.thrust_coeff_n_rpm2))

    @property
    def max_thrust_n(self) -> float:
        """Total thrust at ``rpm_max``."""
        return 4.0 * self.thrust_coeff_n_rpm2 * self.rpm_max ** 2

    @property
    def min_thrust_n(self) -> float:
        """Total thrust at ``rpm_min`` (armed idle)."""
        return 4.0 * self.thrust_coeff_n_rpm2 * self.rpm_min ** 2

    @property
    def thrust_to_weight(self) -> float:
        return self.max_thrust_n / self.weight_n

    @property
    def hover_power_w(self) -> float:
        """Mechanical shaft power at hover: 4 k_M rpm^3 (2 pi / 60)."""
        return 4.0 * self.moment_coeff_n_m_rpm2 * self.hover_rpm ** 3 * (2.0 * math.pi / 60.0)


#: The paper's quadrotor with the documented choices above.
PAPER_QUAD = VehicleParams()
