"""The two vehicles the conformance sessions run against, behind one interface.

:func:`run_all` starts the vehicle (a served simlink, or PX4 SITL through
:class:`mission.px4_sitl.Px4Sitl`), binds the client ports the vehicle sends to, runs every
session of :mod:`conformance_session` and returns one flat ``dict`` of observed values.
"""

from __future__ import annotations

import contextlib
import logging
import socket
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "integration"))
from conformance_session import (  # noqa: E402
    Recorder,
    flight_session,
    ground_session,
    link_session,
    qgc_mission_session,
)

from mission.link import open_link, wait_heartbeat  # noqa: E402

log = logging.getLogger(__name__)

#: where both vehicles boot (the bundled small.json's origin)
HOME = (22.5431, 114.0579, 12.0)
#: the PX4 GCS link always sends here (one PX4 at a time may use it)
GCS_PORT = 14550


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def port_free(port: int) -> bool:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind(("127.0.0.1", port))
    except OSError:
        return False
    finally:
        s.close()
    return True


def _session(url: str, speed: float) -> Recorder:
    conn = open_link(url, heartbeat_timeout_s=None)
    wait_heartbeat(conn, 20.0, url=url)
    return Recorder(conn, time_scale=speed)


def observe(api_url: str, gcs_url: str | None, speed: float) -> dict[str, Any]:
    """Every session on a vehicle that sends its API link to ``api_url`` (bound here) and its
    GCS link to ``gcs_url`` (None: not measured)."""
    out: dict[str, Any] = {}
    if gcs_url is not None:
        g = _session(gcs_url, speed)
        try:
            out["gcs"] = link_session(g)
        finally:
            g.conn.close()
    r = _session(api_url, speed)
    try:
        out["api"] = link_session(r)
        out["ground"] = ground_session(r)
        out["flight"] = flight_session(r, HOME[0], HOME[1])
        out["qgc_mission"] = qgc_mission_session(r, HOME[0], HOME[1])
    finally:
        r.conn.close()
    return out


@contextlib.contextmanager
def simlink_vehicle(speed: float) -> Iterator[tuple[str, str]]:
    """A served simlink sending its API (onboard) and GCS (normal) links to two free ports."""
    from mission.scenario import Scenario
    from simlink.cmd_serve import build_server
    from simlink.serve import LinkSpec, ServeConfig

    missions = Path(__file__).resolve().parents[2] / "missions"
    sc = Scenario.from_file(missions / "small.json")
    api, gcs = free_udp_port(), free_udp_port()
    config = ServeConfig(links=(LinkSpec(f"udpout:127.0.0.1:{api}"),
                                LinkSpec(f"udpout:127.0.0.1:{gcs}", "normal")), speed=speed)
    server = build_server(sc, config).start()
    try:
        yield f"udpin:127.0.0.1:{api}", f"udpin:127.0.0.1:{gcs}"
    finally:
        server.stop()


@contextlib.contextmanager
def px4_vehicle(speed: float, start: Callable[..., Any]) -> Iterator[tuple[str, str | None]]:
    """A PX4 SITL from ``start(lat, lon, alt, speed_factor=...)`` (the px4_factory fixture,
    or :class:`~mission.px4_sitl.Px4Sitl`); the GCS link only when 14550 is free."""
    sitl = start(*HOME, speed_factor=speed)
    try:
        gcs = f"udpin:127.0.0.1:{GCS_PORT}" if port_free(GCS_PORT) else None
        if gcs is None:
            log.warning("127.0.0.1:%d is busy: PX4's GCS link is not measured", GCS_PORT)
        yield sitl.api_url, gcs
    finally:
        sitl.stop()


def observe_simlink(speed: float = 5.0) -> dict[str, Any]:
    with simlink_vehicle(speed) as (api, gcs):
        return observe(api, gcs, speed)


def observe_px4(speed: float, start: Callable[..., Any]) -> dict[str, Any]:
    with px4_vehicle(speed, start) as (api, gcs):
        return observe(api, gcs, speed)
