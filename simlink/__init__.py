"""simlink: a quadrotor dynamics simulator that speaks MAVLink like a PX4 autopilot."""

import logging

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())
