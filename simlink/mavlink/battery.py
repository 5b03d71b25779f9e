"""A simple battery: 4S LiPo whose charge drains by the motors' electrical power.

Open-circuit voltage falls linearly from 4.2 V to 3.3 V per cell with state of charge, minus an
internal-resistance drop; current = power / voltage. Enough for BATTERY_STATUS and SYS_STATUS to
move the way a real pack does (voltage sags under load, remaining % falls with energy used) —
not a cell chemistry model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from simlink.errors import ParameterError


@dataclass(frozen=True)
class BatteryParams:
    """Pack parameters (SI units)."""

    cells: int = 4
    capacity_mah: float = 5000.0
    cell_full_v: float = 4.2
    cell_empty_v: float = 3.3
    internal_resistance_ohm: float = 0.02
    #: avionics draw, always on (flight controller, GPS, radio).
    idle_power_w: float = 3.0
    #: electrical power = mechanical (rotor) power / efficiency.
    efficiency: float = 0.7

    def __post_init__(self) -> None:
        for name in ("capacity_mah", "cell_full_v", "cell_empty_v", "efficiency"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ParameterError(f"BatteryParams.{name} = {v!r}: must be > 0")
        if not 1 <= self.cells <= 14:
            raise ParameterError(f"BatteryParams.cells = {self.cells!r}: must be 1..14")
        if self.cell_empty_v >= self.cell_full_v:
            raise ParameterError(f"BatteryParams.cell_empty_v = {self.cell_empty_v!r}: must be "
                                 f"below cell_full_v = {self.cell_full_v!r}")


class Battery:
    """Integrates the pack's charge; call :meth:`step` once per control tick."""

    def __init__(self, params: BatteryParams | None = None):
        self.params = params or BatteryParams()
        self.consumed_mah = 0.0
        self.energy_j = 0.0
        self.current_a = 0.0
        self._power_w = 0.0

    @property
    def remaining(self) -> float:
        """State of charge in [0, 1]."""
        return max(0.0, 1.0 - self.consumed_mah / self.params.capacity_mah)

    @property
    def voltage_v(self) -> float:
        """Terminal voltage under the present load."""
        p = self.params
        ocv = p.cells * (p.cell_empty_v + (p.cell_full_v - p.cell_empty_v) * self.remaining)
        return max(0.0, ocv - self.current_a * p.internal_resistance_ohm)

    def step(self, rotor_power_w: float, dt_s: float) -> None:
        """Drain the pack by ``rotor_power_w`` (mechanical, W) for ``dt_s`` seconds."""
        if not math.isfinite(rotor_power_w) or rotor_power_w < 0:
            rotor_power_w = 0.0
        p = self.params
        self._power_w = rotor_power_w / p.efficiency + p.idle_power_w
        v = max(1.0, self.voltage_v)
        self.current_a = self._power_w / v
        self.consumed_mah += self.current_a * dt_s / 3.6
        self.energy_j += self._power_w * dt_s

    def time_remaining_s(self) -> float:
        """Seconds left at the present current (0 if unknown)."""
        if self.current_a <= 0:
            return 0.0
        left_mah = self.params.capacity_mah - self.consumed_mah
        return max(0.0, left_mah * 3.6 / self.current_a)
