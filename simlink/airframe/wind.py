"""Wind: a constant mean wind plus seeded, Dryden-like gusts and a turbulence torque.

Each gust component is a first-order Gauss-Markov process (filtered white noise, the first-order
approximation of the Dryden spectrum): ``u[k+1] = a u[k] + sigma sqrt(1 - a^2) n[k]``,
``a = exp(-dt / T)``, with ``T = L / V`` the correlation time. The vertical component has half the
horizontal intensity. The wind acts through drag on the air-relative velocity
(``simlink.airframe.dynamics``); a small filtered-noise torque tau_d stands for the uneven load
gusts put on the rotors. Same seed, same gusts.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from simlink.errors import ParameterError


@dataclass(frozen=True)
class WindConfig:
    """Wind settings.

    Attributes
    ----------
    mean_ned_m_s : (3,) steady air velocity, NED, m/s (where the air goes, not where it comes from).
    gust_sigma_m_s : horizontal gust intensity (standard deviation); 0 = no gusts.
    gust_time_s : gust correlation time L / V.
    torque_sigma_n_m : turbulence torque standard deviation per body axis.
    torque_time_s : its correlation time.
    """

    mean_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_sigma_m_s: float = 0.0
    gust_time_s: float = 2.0
    torque_sigma_n_m: float = 0.0
    torque_time_s: float = 0.3

    def __post_init__(self) -> None:
        try:
            mean = tuple(float(x) for x in self.mean_ned_m_s)
        except (TypeError, ValueError) as e:
            raise ParameterError(f"WindConfig.mean_ned_m_s = {self.mean_ned_m_s!r}: must be "
                                 "3 numbers") from e
        if len(mean) != 3 or not all(math.isfinite(x) for x in mean):
            raise ParameterError(f"WindConfig.mean_ned_m_s = {self.mean_ned_m_s!r}: must be "
                                 "3 finite numbers")
        object.__setattr__(self, "mean_ned_m_s", mean)
        for name in ("gust_sigma_m_s", "torque_sigma_n_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"WindConfig.{name} = {v!r}: must be finite and >= 0")
        for name in ("gust_time_s", "torque_time_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"WindConfig.{name} = {v!r}: must be > 0")

    @classmethod
    def from_speed(cls, speed_m_s: float, from_deg: float = 270.0, *, gusts: bool = False
                   ) -> WindConfig:
        """A horizontal wind of ``speed_m_s`` blowing from ``from_deg`` (meteorological: 0 =
        from the north, clockwise; the default 270 is a westerly, blowing east). With ``gusts``
        the intensity is a third of the mean speed (at least 0.5 m/s), turbulence torque 3e-4 N m.
        """
        if not (math.isfinite(speed_m_s) and speed_m_s >= 0):
            raise ParameterError(f"wind speed_m_s = {speed_m_s!r}: must be finite and >= 0")
        if not math.isfinite(from_deg):
            raise ParameterError(f"wind from_deg = {from_deg!r}: must be finite")
        a = math.radians(from_deg)
        mean = (-speed_m_s * math.cos(a), -speed_m_s * math.sin(a), 0.0)
        if not gusts:
            return cls(mean)
        return cls(mean, gust_sigma_m_s=max(speed_m_s / 3.0, 0.5), torque_sigma_n_m=3e-4)


class WindModel:
    """Steps the gust processes; :meth:`step` gives the flat disturbance for the dynamics.

    Parameters
    ----------
    config : the wind settings.
    dt_s : the step (the physics step).
    seed : random seed of the gusts.
    """

    def __init__(self, config: WindConfig, dt_s: float, seed: int = 0):
        self.config = config
        self._rng = random.Random(seed)
        c = config
        self._a_g = math.exp(-dt_s / c.gust_time_s)
        b = math.sqrt(1.0 - self._a_g ** 2)
        self._b_g = (c.gust_sigma_m_s * b, c.gust_sigma_m_s * b, 0.5 * c.gust_sigma_m_s * b)
        self._a_t = math.exp(-dt_s / c.torque_time_s)
        self._b_t = c.torque_sigma_n_m * math.sqrt(1.0 - self._a_t ** 2)
        self._active = c.gust_sigma_m_s > 0 or c.torque_sigma_n_m > 0
        self._gust = [0.0, 0.0, 0.0]
        self._torque = [0.0, 0.0, 0.0]
        m = c.mean_ned_m_s
        self._flat = (m[0], m[1], m[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def step(self) -> tuple[float, ...]:
        """Advance one step; the 9-float disturbance (wind NED, force NED, torque FRD)."""
        if not self._active:
            return self._flat
        g, t, gauss = self._gust, self._torque, self._rng.gauss
        m = self.config.mean_ned_m_s
        for i in range(3):
            g[i] = self._a_g * g[i] + self._b_g[i] * gauss(0.0, 1.0)
            t[i] = self._a_t * t[i] + self._b_t * gauss(0.0, 1.0)
        self._flat = (m[0] + g[0], m[1] + g[1], m[2] + g[2], 0.0, 0.0, 0.0, t[0], t[1], t[2])
        return self._flat

    @property
    def current(self) -> tuple[float, ...]:
        """The disturbance of the last step."""
        return self._flat
