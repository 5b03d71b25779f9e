"""The PX4 parameters simlink's autopilot reads and MAVLink clients touch: names, types, defaults.

Names, MAVLink types (PX4 uses only INT32 = 6 and REAL32 = 9), defaults and bounds follow PX4's
parameter definitions (``commander_params.yaml``, ``navigator_params.yaml``,
``mission_params.yaml``, ``rtl_params.yaml``, ``mc_pos_control_params``); the unit is the one
PX4 documents. :class:`ParamStore` is plain data with validation: no protocol, no I/O. It meets
the ``ParamTable`` protocol of :mod:`simlink.mavlink.param_server` (``names``, ``param_type``,
``get``, ``set``), whose errors it raises as ``KeyError`` / ``ValueError`` subclasses.
"""

from __future__ import annotations

import logging
import math
import struct
from collections.abc import Mapping
from dataclasses import dataclass

from mission.mavlink.vocabulary import MavParamType
from simlink.errors import ParameterError, SimlinkError

log = logging.getLogger(__name__)

MAV_PARAM_TYPE_INT32 = int(MavParamType.INT32)
MAV_PARAM_TYPE_REAL32 = int(MavParamType.REAL32)


class UnknownParameterError(SimlinkError, KeyError):
    """A parameter name the store does not have."""

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0]) if self.args else "unknown parameter"


@dataclass(frozen=True)
class ParamSpec:
    """One PX4 parameter: MAVLink type, default, inclusive bounds, unit and meaning."""

    name: str
    param_type: int
    default: float
    min_value: float
    max_value: float
    unit: str
    description: str

    @property
    def is_int(self) -> bool:
        return self.param_type == MAV_PARAM_TYPE_INT32


def _f(name: str, default: float, lo: float, hi: float, unit: str, text: str) -> ParamSpec:
    return ParamSpec(name, MAV_PARAM_TYPE_REAL32, float(default), lo, hi, unit, text)


def _i(name: str, default: int, lo: int, hi: int, unit: str, text: str) -> ParamSpec:
    return ParamSpec(name, MAV_PARAM_TYPE_INT32, int(default), lo, hi, unit, text)


#: Every parameter simlink knows, with the defaults PX4 SITL reports for the SIH quadrotor X
#: (measured on v1.18-dev: PX4's own defaults, those of ``rc.mc_defaults`` — NAV_ACC_RAD 2,
#: RTL_RETURN_ALT 30, RTL_DESCEND_ALT 10 — and of SITL's ``rcS`` — COM_RC_IN_MODE 1,
#: COM_LOW_BAT_ACT 3, SDLOG_MODE 1). Parameters marked "served" are reported to clients
#: (QGroundControl's setup pages, MAVSDK) but not acted on by simlink.
PX4_PARAMS: tuple[ParamSpec, ...] = (
    _i("BAT1_N_CELLS", 4, 1, 14, "", "battery cells in series (served; the battery model has 4)"),
    _f("BAT_CRIT_THR", 0.07, 0.05, 0.5, "", "critical battery level (served)"),
    _f("BAT_EMERGEN_THR", 0.05, 0.03, 0.5, "", "emergency battery level (served)"),
    _f("BAT_LOW_THR", 0.15, 0.12, 0.5, "", "low battery level (served)"),
    _i("COM_ARM_WO_GPS", 1, 0, 2, "", "arming without GPS: 0 allowed, 1 warn, 2 deny (served)"),
    _f("COM_DISARM_LAND", 2.0, -1, 20, "s", "auto-disarm this long after landing (<= 0: off)"),
    _f("COM_DISARM_PRFLT", 10.0, -1, 20, "s", "auto-disarm if armed without takeoff (<= 0: off)"),
    _f("COM_FAIL_ACT_T", 5.0, 0, 25, "s", "hold before a failsafe action while a pilot could "
       "take over (simlink has no manual control: no delay)"),
    _i("COM_LOW_BAT_ACT", 3, 0, 3, "", "low battery action (served)"),
    _i("COM_OBL_RC_ACT", 0, 0, 7, "", "offboard loss action: 0 Position, 1 Altitude, "
       "2 Stabilized (without manual control: NAV_RCL_ACT), 3 Return, 4 Land, 5 Hold, "
       "6 Terminate, 7 Disarm"),
    _f("COM_OF_LOSS_T", 1.0, 0, 60, "s", "offboard setpoint loss timeout (PX4 SITL and "
       "simlink serve: x the speed factor)"),
    _i("COM_RC_IN_MODE", 1, 0, 4, "", "manual control source (PX4 SITL: 1, MAVLink joystick; "
       "simlink has none)"),
    _f("COM_SPOOLUP_TIME", 1.0, 0, 30, "s", "motor spool-up after arming: no takeoff before"),
    _i("GF_ACTION", 2, 0, 5, "", "geofence breach action: 0 none, 1 warning, 2 Hold, 3 Return, "
       "4 Terminate, 5 Land"),
    _f("GF_MAX_HOR_DIST", 0.0, 0, 10000, "m", "max horizontal distance from home (0: off)"),
    _f("GF_MAX_VER_DIST", 0.0, 0, 10000, "m", "max height above home (0: off)"),
    _i("MAV_COMP_ID", 1, 1, 250, "", "MAVLink component id"),
    _i("MAV_SYS_ID", 1, 1, 250, "", "MAVLink system id"),
    _i("MAV_TYPE", 2, 0, 30, "", "MAV_TYPE reported in HEARTBEAT (2 = quadrotor)"),
    _f("MIS_DIST_1WP", 10000.0, -1, 10000, "m", "max distance home - first waypoint (served)"),
    _f("MIS_TAKEOFF_ALT", 2.5, 0, 80, "m", "takeoff altitude above home"),
    _f("MIS_YAW_ERR", 12.0, 0, 90, "deg", "max heading error for a waypoint with a yaw"),
    _f("MPC_ACC_DOWN_MAX", 3.0, 2, 15, "m/s^2", "max downward acceleration in auto modes"),
    _f("MPC_ACC_HOR", 3.0, 2, 15, "m/s^2", "horizontal acceleration in auto modes"),
    _f("MPC_ACC_UP_MAX", 4.0, 2, 15, "m/s^2", "max upward acceleration in auto modes"),
    _f("MPC_JERK_AUTO", 4.0, 1.0, 80.0, "m/s^3", "jerk limit of the auto modes' trajectories"),
    _f("MPC_LAND_ALT1", 10.0, 0, 122, "m", "below this height, slow the descent"),
    _f("MPC_LAND_ALT2", 5.0, 0, 122, "m", "below this height, descend at MPC_LAND_SPEED"),
    _f("MPC_LAND_SPEED", 0.7, 0.6, 4.0, "m/s", "final landing descent speed"),
    _f("MPC_TILTMAX_AIR", 45.0, 20, 89, "deg", "max tilt in the air (served)"),
    _f("MPC_TKO_RAMP_T", 3.0, 0, 10, "s", "takeoff: the climb speed ramps up over this time"),
    _f("MPC_TKO_SPEED", 1.5, 1.0, 5.0, "m/s", "takeoff climb speed"),
    _f("MPC_XY_CRUISE", 5.0, 3.0, 20.0, "m/s", "default horizontal speed in missions"),
    _f("MPC_XY_VEL_MAX", 12.0, 0.0, 20.0, "m/s", "max horizontal speed"),
    _f("MPC_YAWRAUTO_MAX", 60.0, 5.0, 360.0, "deg/s", "max yaw rate in auto modes"),
    _f("MPC_Z_VEL_MAX_DN", 1.5, 0.5, 4.0, "m/s", "max descent speed"),
    _f("MPC_Z_VEL_MAX_UP", 3.0, 0.5, 8.0, "m/s", "max climb speed"),
    _f("NAV_ACC_RAD", 2.0, 0.05, 200.0, "m", "default waypoint acceptance radius"),
    _i("NAV_DLL_ACT", 0, 0, 7, "", "GCS link loss action (not simulated)"),
    _f("NAV_MC_ALT_RAD", 0.8, 0.05, 200.0, "m", "waypoint altitude acceptance (multicopter)"),
    _i("NAV_RCL_ACT", 2, 0, 7, "", "manual control loss action: 0 disabled, 1 Hold, 2 Return, "
       "3 Land, 5 Terminate, 6 Disarm, 7 Hold without failsafe (simlink has no manual "
       "control: the action an offboard loss falls back to)"),
    _f("RTL_DESCEND_ALT", 10.0, 2.0, 100.0, "m", "RTL: descend to this height above home"),
    _f("RTL_LAND_DELAY", 0.0, -1.0, 300.0, "s", "RTL: hover this long before landing (-1: never)"),
    _f("RTL_MIN_DIST", 10.0, 0.5, 100.0, "m", "RTL: closer than this to home, no climb"),
    _f("RTL_RETURN_ALT", 30.0, 0.0, 150.0, "m", "RTL: return at this height above home"),
    _i("SDLOG_MODE", 1, -1, 4, "", "logging mode (served; simlink writes its own flight log)"),
    _i("SYS_AUTOSTART", 10040, 0, 9999999, "", "airframe: PX4's SIH quadrotor X, the airframe "
       "simlink imitates (served)"),
)


def sitl_overrides(speed: float) -> dict[str, float]:
    """What PX4 SITL's ``rcS`` sets when it runs at ``PX4_SIM_SPEED_FACTOR`` = ``speed``: its
    link-loss timeouts x the speed factor, so that a client pacing itself on the wall clock sees
    the same timeout in wall time (COM_OF_LOSS_T = speed x 1 s)."""
    if speed == 1.0:
        return {}
    return {"COM_OF_LOSS_T": min(60.0, round(1.0 * float(speed), 6))}


def encode_bytewise(value: float, param_type: int) -> float:
    """The float a PARAM_VALUE carries for ``value``: INT32 as its bit pattern (PX4 bytewise)."""
    if param_type == MAV_PARAM_TYPE_INT32:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def decode_bytewise(wire: float, param_type: int) -> float:
    """The value inside a PARAM_SET / PARAM_VALUE float (inverse of :func:`encode_bytewise`)."""
    if param_type == MAV_PARAM_TYPE_INT32:
        return struct.unpack("<i", struct.pack("<f", wire))[0]
    return float(wire)


class ParamStore:
    """Current values of :data:`PX4_PARAMS`, validated against type and bounds.

    Parameters
    ----------
    overrides : Mapping[str, float], optional
        Initial values that differ from PX4's defaults (validated like :meth:`set`).

    Notes
    -----
    Index order is alphabetical, as PX4 lists them. :attr:`version` increases on every change
    so readers can cache derived values.
    """

    def __init__(self, overrides: Mapping[str, float] | None = None):
        self._specs = {s.name: s for s in sorted(PX4_PARAMS, key=lambda s: s.name)}
        self._values: dict[str, float] = {n: s.default for n, s in self._specs.items()}
        self.version = 0
        for name, value in (overrides or {}).items():
            self.set(name, value)

    def names(self) -> list[str]:
        """All parameter names, in index order."""
        return list(self._specs)

    def spec(self, name: str) -> ParamSpec:
        """The :class:`ParamSpec` of ``name``; :class:`UnknownParameterError` if there is none."""
        try:
            return self._specs[name]
        except KeyError:
            raise UnknownParameterError(f"parameter {name!r}: unknown") from None

    def index(self, name: str) -> int:
        """``name``'s position in :meth:`names` (PARAM_VALUE.param_index)."""
        self.spec(name)
        return self.names().index(name)

    def param_type(self, name: str) -> int:
        """MAV_PARAM_TYPE of ``name``: 6 (INT32) or 9 (REAL32)."""
        return self.spec(name).param_type

    def get(self, name: str) -> float:
        """Current value (an ``int`` for INT32 parameters)."""
        self.spec(name)
        return self._values[name]

    def set(self, name: str, value: float) -> float:
        """Validate and store ``value``; returns the stored value.

        Raises
        ------
        UnknownParameterError
            (a ``KeyError``) for a name the store does not have.
        ParameterError
            (a ``ValueError``) for NaN, a non-integer INT32 value or one outside the bounds.
        """
        spec = self.spec(name)
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"parameter {name} = {value!r}: must be a number") from None
        if not math.isfinite(number):
            raise ParameterError(f"parameter {name} = {number}: must be finite")
        if spec.is_int and number != int(number):
            raise ParameterError(f"parameter {name} = {number:g}: must be an integer (INT32)")
        if not spec.min_value <= number <= spec.max_value:
            raise ParameterError(f"parameter {name} = {number:g}: must be within "
                                 f"[{spec.min_value:g}, {spec.max_value:g}] {spec.unit}".rstrip())
        stored: float = int(number) if spec.is_int else number
        if stored != self._values[name]:
            log.debug("param %s: %s -> %s", name, self._values[name], stored)
            self._values[name] = stored
            self.version += 1
        return stored

    def reset(self, name: str) -> float:
        """Back to PX4's default; returns it."""
        return self.set(name, self.spec(name).default)

    def as_dict(self) -> dict[str, float]:
        """A snapshot ``{name: value}`` (for flight logs)."""
        return dict(self._values)

    def __contains__(self, name: object) -> bool:
        return name in self._specs

    def __len__(self) -> int:
        return len(self._specs)
