"""PX4-like multicopter flight control: setpoints, gains, and the control cascade."""

from simlink.control.cascade import Controller
from simlink.control.gains import DEFAULT_GAINS, Gains
from simlink.control.setpoint import Setpoint

__all__ = ["DEFAULT_GAINS", "Controller", "Gains", "Setpoint"]
