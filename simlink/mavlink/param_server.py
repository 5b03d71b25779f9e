"""MAVLink parameter protocol server (PARAM_REQUEST_LIST / _READ / PARAM_SET → PARAM_VALUE).

Values use PX4's *bytewise* encoding: an INT32 parameter travels as its int32 bit pattern inside
the float field; REAL32 as the float itself (MAVLink devguide ``services/parameter.md``; PX4
advertises PARAM_ENCODE_BYTEWISE in AUTOPILOT_VERSION). Unknown names get a PARAM_ERROR (which
MAVSDK also understands) instead of silence. A list request is answered gradually, a bounded
number of PARAM_VALUEs per server loop iteration, so a list download never stalls physics.
"""

from __future__ import annotations

import logging
import math
import struct
from collections import deque
from typing import Protocol

from pymavlink.dialects.v20 import common as mavlink2

from simlink.mavlink.routing import Outbox, addressed_to

log = logging.getLogger(__name__)

MAV_PARAM_TYPE_INT32 = mavlink2.MAV_PARAM_TYPE_INT32
MAV_PARAM_TYPE_REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
_PARAM_ERROR_DOES_NOT_EXIST = 1
_PARAM_ERROR_VALUE_OUT_OF_RANGE = 2
_PARAM_ERROR_TYPE_MISMATCH = 4


class ParamTable(Protocol):
    """What the parameter server needs from a parameter store (adapter over ``ParamStore``)."""

    def names(self) -> list[str]:
        """All parameter names in index order."""

    def param_type(self, name: str) -> int:
        """MAV_PARAM_TYPE of ``name`` (INT32 6 or REAL32 9). KeyError if unknown."""

    def get(self, name: str) -> float:
        """Current value (int for INT32). KeyError if unknown."""

    def set(self, name: str, value: float) -> float:
        """Set and return the stored value. KeyError if unknown, ValueError if rejected."""


def encode_value(value: float, param_type: int) -> float:
    """The float that carries ``value`` on the wire (bytewise for INT32)."""
    if param_type == MAV_PARAM_TYPE_INT32:
        iv = int(value)
        iv = max(-2**31, min(2**31 - 1, iv))
        return struct.unpack("<f", struct.pack("<i", iv))[0]
    return float(value)


def decode_value(wire: float, param_type: int) -> float:
    """The value a PARAM_SET / PARAM_VALUE float carries (bytewise for INT32)."""
    if param_type == MAV_PARAM_TYPE_INT32:
        return struct.unpack("<i", struct.pack("<f", wire))[0]
    return float(wire)


def _param_id(raw: object) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return str(raw).split("\x00", 1)[0][:16]


class ParamServer:
    """Answers parameter requests addressed to (sysid, compid) from a :class:`ParamTable`.

    Parameters
    ----------
    table : ParamTable
    sysid, compid : int
    per_tick : int
        PARAM_VALUEs sent per :meth:`poll` while a list is being streamed.
    """

    def __init__(self, table: ParamTable, sysid: int = 1, compid: int = 1, per_tick: int = 40):
        self.table = table
        self.sysid = sysid
        self.compid = compid
        self.per_tick = per_tick
        self._pending: deque[tuple[int, Outbox]] = deque()

    def handle(self, msg: mavlink2.MAVLink_message, out: Outbox) -> bool:
        """Handle ``msg`` if it is a parameter message; True if it was one."""
        kind = msg.get_type()
        if kind not in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            return False
        if not addressed_to(msg, self.sysid, self.compid):
            return True
        if kind == "PARAM_REQUEST_LIST":
            self._pending = deque(p for p in self._pending if p[1] is not out)
            self._pending.extend((i, out) for i in range(len(self.table.names())))
        elif kind == "PARAM_REQUEST_READ":
            self._read(msg, out)
        else:
            self._set(msg, out)
        return True

    def poll(self) -> None:
        """Send the next chunk of a running list download."""
        for _ in range(min(self.per_tick, len(self._pending))):
            index, out = self._pending.popleft()
            names = self.table.names()
            if index < len(names):
                out.reply(self.value_message(names[index], index))

    @property
    def busy(self) -> bool:
        return bool(self._pending)

    def value_message(self, name: str, index: int | None = None) -> mavlink2.MAVLink_message:
        """PARAM_VALUE for ``name`` (index looked up if not given)."""
        names = self.table.names()
        if index is None:
            index = names.index(name)
        ptype = self.table.param_type(name)
        wire = encode_value(self.table.get(name), ptype)
        return mavlink2.MAVLink_param_value_message(
            name.encode("ascii"), wire, ptype, len(names), index)

    def _read(self, msg: mavlink2.MAVLink_message, out: Outbox) -> None:
        names = self.table.names()
        index = int(msg.param_index)
        if index >= 0:
            if index < len(names):
                out.reply(self.value_message(names[index], index))
            else:
                out.reply(self._error(f"#{index}", index, _PARAM_ERROR_DOES_NOT_EXIST))
            return
        name = _param_id(msg.param_id)
        if name in names:
            out.reply(self.value_message(name))
        else:
            log.debug("PARAM_REQUEST_READ for unknown %r", name)
            out.reply(self._error(name, -1, _PARAM_ERROR_DOES_NOT_EXIST))

    def _set(self, msg: mavlink2.MAVLink_message, out: Outbox) -> None:
        name = _param_id(msg.param_id)
        if name not in self.table.names():
            log.info("PARAM_SET %s: no such parameter", name)
            out.reply(self._error(name, -1, _PARAM_ERROR_DOES_NOT_EXIST))
            return
        ptype = self.table.param_type(name)
        if int(msg.param_type) not in (ptype, 0):
            log.info("PARAM_SET %s: type %s, expected %s", name, msg.param_type, ptype)
            out.reply(self._error(name, -1, _PARAM_ERROR_TYPE_MISMATCH))
            return
        value = decode_value(float(msg.param_value), ptype)
        if isinstance(value, float) and not math.isfinite(value):
            out.reply(self._error(name, -1, _PARAM_ERROR_VALUE_OUT_OF_RANGE))
            return
        try:
            stored = self.table.set(name, value)
            log.info("param %s = %s", name, stored)
        except (ValueError, TypeError) as e:
            log.info("PARAM_SET %s = %s rejected: %s", name, value, e)
            out.reply(self._error(name, -1, _PARAM_ERROR_VALUE_OUT_OF_RANGE))
            out.reply(self.value_message(name))
            return
        out.broadcast(self.value_message(name))

    def _error(self, name: str, index: int, code: int) -> mavlink2.MAVLink_message:
        return mavlink2.MAVLink_param_error_message(
            0, 0, name.encode("ascii", errors="replace")[:16], index, code)


class DictParamTable:
    """A simple :class:`ParamTable` over ``{name: (type, value)}`` (tests, fallback store)."""

    def __init__(self, params: dict[str, tuple[int, float]]):
        self._params = {k: [t, v] for k, (t, v) in params.items()}

    def names(self) -> list[str]:
        return list(self._params)

    def param_type(self, name: str) -> int:
        return int(self._params[name][0])

    def get(self, name: str) -> float:
        return self._params[name][1]

    def set(self, name: str, value: float) -> float:
        entry = self._params[name]
        entry[1] = int(value) if entry[0] == MAV_PARAM_TYPE_INT32 else float(value)
        return entry[1]
