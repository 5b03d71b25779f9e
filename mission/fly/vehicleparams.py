"""Vehicle parameters uploaded over MAVLink: PARAM_SET, then the vehicle's PARAM_VALUE echo.

The file format (QGroundControl's ``.params``) and :class:`Param` live in
:mod:`mission.export.paramsfile` (a plan directory's ``mission.params`` is written there too);
they are re-exported here for the vehicle profiles of ``mission fly --vehicle-params``. Upload is
PARAM_SET, then the vehicle's PARAM_VALUE echo must match, resent up to three times (MAVLink
parameter protocol). PX4 encodes integer parameters bytewise in the float field
(MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE); so does :meth:`Param.wire_value`.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from mission.core.errors import LinkError
from mission.export.paramsfile import Param, ParamsFileError, read_params

if TYPE_CHECKING:
    from pymavlink.mavutil import mavfile

    from mission.fly.vehicle import VehicleLink
    from mission.mavlink.flightclock import Clock

log = logging.getLogger(__name__)


class ParamRefusedError(LinkError):
    """The vehicle answered a PARAM_SET with another value, or not at all (names the
    parameter): the link works, the vehicle does not take the value."""


def upload_params(link: VehicleLink, clock: Clock, params: Sequence[Param],
                  timeout_s: float = 3.0) -> None:
    """PARAM_SET every parameter and wait for the vehicle's matching PARAM_VALUE (three tries
    of ``timeout_s / 3`` each); LinkError naming the parameter when the vehicle does not take
    it (unknown name, or out of range and clamped)."""
    for prm in params:
        ok = False
        for _try in range(3):
            link.param_values.pop(prm.name, None)
            link.conn.mav.param_set_send(link.target_system, link.target_component,
                                         prm.name.encode(), prm.wire_value(), prm.ptype)
            t = clock.now_s()
            end = t + timeout_s / 3
            while t < end and prm.name not in link.param_values:
                clock.sleep_until(t + 0.02)
                t = clock.now_s()
                link.pump(t)
            got = link.param_values.get(prm.name)
            if got is not None:
                if not prm.matches(got):
                    raise ParamRefusedError(f"vehicle parameter {prm.name}: set {prm.value:g}, the "
                                    f"vehicle keeps {prm.decode(got):g} (refused: out of its "
                                    "range?)")
                ok = True
                break
        if not ok:
            raise ParamRefusedError(f"vehicle parameter {prm.name}: no PARAM_VALUE answer (unknown "
                            "to this vehicle?)")
        log.info("vehicle parameter %s = %g", prm.name, prm.value)


def set_params(conn: mavfile, params: Sequence[Param], *, timeout_s: float = 3.0) -> None:
    """:func:`upload_params` on a bare connection (``mission upload``): the vehicle is the one
    ``conn`` heard (``open_link`` waited for its heartbeat), on the wall clock."""
    from mission.fly.vehicle import VehicleLink
    from mission.mavlink.flightclock import WallClock

    clock = WallClock()
    link = VehicleLink(conn, target_system=int(getattr(conn, "target_system", 1) or 1),
                       clock=clock)
    upload_params(link, clock, params, timeout_s)


def file_warnings(path: str | Path) -> list[str]:
    """The ``# WARNING:`` comment lines of a parameter file (``mission.params`` says there why
    PX4's Return is not safe from the whole path)."""
    try:
        lines = Path(path).read_text().splitlines()
    except OSError:
        return []
    return [ln[2:].strip() for ln in lines if ln.startswith("# WARNING:")]


__all__ = ["Param", "ParamRefusedError", "ParamsFileError", "file_warnings", "read_params",
           "set_params", "upload_params"]
