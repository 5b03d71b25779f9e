"""simlink's autopilot: PX4 flight modes, arming, offboard, mission executor, failsafes.

A pure state machine over a :class:`~simlink.vehicle.sim.Simulation` (no sockets, no clock);
the MAVLink face in :mod:`simlink.mavlink` drives it. See ``docs/simlink-autopilot.md``. Its
MAVLink enums (``MavResult``, ``MavLandedState``, ``MissionState``, ...) are
:mod:`mission.mavlink.vocabulary`'s.
"""

from simlink.autopilot.autopilot import ARM_FORCE_MAGIC, Autopilot, takeoff_height_from_param7
from simlink.autopilot.events import (
    ArmedChanged,
    CommandOutcome,
    CurrentChanged,
    Event,
    Failsafe,
    ItemReached,
    ModeChanged,
    Photo,
    StatusText,
)
from simlink.autopilot.mission_store import MissionStore, MissionStoreError
from simlink.autopilot.offboard import (
    OffboardSetpoint,
    OffboardSetpointError,
    ProofOfLife,
    setpoint_from_type_mask,
)
from simlink.autopilot.px4_modes import FlightMode

__all__ = [
    "ARM_FORCE_MAGIC", "ArmedChanged", "Autopilot", "CommandOutcome", "CurrentChanged", "Event",
    "Failsafe", "FlightMode", "ItemReached", "MissionStore", "MissionStoreError", "ModeChanged",
    "OffboardSetpoint", "OffboardSetpointError", "Photo", "ProofOfLife", "StatusText",
    "setpoint_from_type_mask", "takeoff_height_from_param7",
]
