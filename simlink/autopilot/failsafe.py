"""What PX4's failsafes decide: the action for an offboard loss and for a geofence breach.

Pure functions of the PX4 parameters and the vehicle's position (local NED, m); the autopilot
keeps the state (when a breach started, the mode it switches to). Measured on PX4 SITL
v1.18-dev and read from PX4's ``commander/failsafe`` (facts only, see ``docs/conformance.md``):

- offboard loss: COM_OBL_RC_ACT 3 Return, 4 Land, 5 Hold, 6 Terminate, 7 Disarm; 0 Position,
  1 Altitude and 2 Stabilized need manual control, which simlink (like PX4 SITL without a
  joystick) has not, so PX4 takes the manual-control-loss action NAV_RCL_ACT (1 Hold,
  2 Return, 3 Land, 5 Terminate, 6 Disarm; 0 and 7 leave a mode that cannot run: Return);
- geofence: outside the uploaded fence's shapes (:mod:`simlink.autopilot.fence`; PX4 says
  "Geofence: approaching or outside geofence"), GF_MAX_HOR_DIST or more from home, or
  GF_MAX_VER_DIST or more above it (0: no limit; PX4 ``navigator/geofence.cpp``,
  ``isBelowMaxAltitude``: the height above home's altitude) → GF_ACTION 2 Hold, 3 Return,
  4 Terminate, 5 Land (1: a warning only, 0: none, and PX4 then checks nothing).

Actions are named as in :class:`~simlink.autopilot.events.Failsafe` ("Hold", "Return", "Land",
"Terminate", "Disarm"); :data:`ACTION_MODE` maps the flying ones to their mode.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from simlink.autopilot.params_px4 import ParamStore
from simlink.autopilot.px4_modes import FlightMode

#: NAV_RCL_ACT → the action of a failsafe that needed manual control
RCL_ACTION = {1: "Hold", 2: "Return", 3: "Land", 5: "Terminate", 6: "Disarm"}
#: COM_OBL_RC_ACT values that need no manual control
OBL_ACTION = {3: "Return", 4: "Land", 5: "Hold", 6: "Terminate", 7: "Disarm"}
#: GF_ACTION → action (0 none, 1 warning only)
GF_ACTION = {2: "Hold", 3: "Return", 4: "Terminate", 5: "Land"}
#: the actions that fly a mode (the others stop the motors)
ACTION_MODE = {"Hold": FlightMode.HOLD, "Return": FlightMode.RTL, "Land": FlightMode.LAND}


def offboard_loss_action(params: ParamStore) -> str:
    """The action an offboard loss ends in (without manual control), e.g. "Return"."""
    obl = int(params.get("COM_OBL_RC_ACT"))
    return OBL_ACTION.get(obl) or RCL_ACTION.get(int(params.get("NAV_RCL_ACT")), "Return")


def geofence_breach(params: ParamStore, pos_ned_m: NDArray[np.float64],
                    home_ned_m: NDArray[np.float64]) -> str | None:
    """Which limit ``pos_ned_m`` (3,) breaks about ``home_ned_m`` (3,): "maximum distance to
    Home", "maximum altitude above Home" (PX4's words), or None (inside, or no limit set)."""
    max_hor, max_ver = params.get("GF_MAX_HOR_DIST"), params.get("GF_MAX_VER_DIST")
    # PX4 (navigator/geofence.cpp): inside while the distance is < the limit
    if max_hor > 0 and math.hypot(pos_ned_m[0] - home_ned_m[0],
                                  pos_ned_m[1] - home_ned_m[1]) >= max_hor:
        return "maximum distance to Home"
    if max_ver > 0 and float(home_ned_m[2] - pos_ned_m[2]) >= max_ver:
        return "maximum altitude above Home"
    return None


def geofence_action_set(params: ParamStore) -> bool:
    """GF_ACTION is not 0: PX4's navigator checks the fence at all (0: it never does)."""
    return int(params.get("GF_ACTION")) != 0


def geofence_action(params: ParamStore) -> str | None:
    """GF_ACTION's action, or None for a warning only (1) or nothing (0)."""
    return GF_ACTION.get(int(params.get("GF_ACTION")))
