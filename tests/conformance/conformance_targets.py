"""The two vehicles the conformance sessions run against, behind one interface.

:func:`run_all` starts the vehicle (a served simlink, or PX4 SITL through
:class:`mission.fly.px4_sitl.Px4Sitl`), binds the client ports the vehicle sends to, runs every
session of :mod:`conformance_session` and returns one flat ``dict`` of observed values.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "integration"))
from conformance_recorder import Recorder  # noqa: E402
from conformance_session import (  # noqa: E402
    armable_session,
    fence_session,
    flight_session,
    geofence_session,
    ground_session,
    link_session,
    qgc_mission_session,
)
from simlink_fixtures import free_udp_port  # noqa: E402

from mission.fly.px4_sitl import udp_port_free  # noqa: E402
from mission.mavlink.link import LinkError, open_link, wait_heartbeat  # noqa: E402

log = logging.getLogger(__name__)

#: where both vehicles boot (the bundled small.json's origin)
HOME = (22.5431, 114.0579, 12.0)
#: the PX4 GCS link always sends here (one PX4 at a time may use it)
GCS_PORT = 14550


def port_free(port: int) -> bool:
    return udp_port_free(port, "127.0.0.1")


def _session(url: str, speed: float, sysid: int) -> Recorder:
    """A Recorder on ``url`` whose target is vehicle ``sysid`` (several PX4s send to 14550)."""
    conn = open_link(url, heartbeat_timeout_s=None)
    wait_heartbeat(conn, 20.0, url=url)
    deadline = time.monotonic() + 10.0
    while conn.target_system != sysid and time.monotonic() < deadline:
        m = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if m is not None and m.get_srcSystem() == sysid and m.get_srcComponent() == 1:
            conn.target_system, conn.target_component = sysid, 1
    if conn.target_system != sysid:
        conn.close()
        raise AssertionError(f"no heartbeat from system {sysid} on {url}")
    return Recorder(conn, time_scale=speed)


def observe_links(api_url: str | None, gcs_url: str | None, speed: float,
                  sysid: int = 1) -> dict[str, Any]:
    """The link sessions: rates on the API link and (``gcs_url`` not None) the GCS link."""
    out: dict[str, Any] = {}
    for key, url in (("gcs", gcs_url), ("api", api_url)):
        if url is None:
            continue
        g = _session(url, speed, sysid)
        try:
            out[key] = link_session(g)
        finally:
            g.conn.close()
    return out


def observe(api_url: str, gcs_url: str | None, speed: float, *,
            links: bool = True, sysid: int = 1) -> dict[str, Any]:
    """Every session on a vehicle just booted that sends its API link to ``api_url`` (bound
    here) and its GCS link to ``gcs_url`` (None: not measured); ``links=False``: not the
    link sessions."""
    out: dict[str, Any] = {}
    r = _session(api_url, speed, sysid)
    try:
        out["arming"] = armable_session(r)
        # the 50 Hz stream at this speed (info: simlink's falls short at speed > 1)
        out["at_speed"] = {"attitude_hz": link_session(r, 2.0)["rates_hz"]["ATTITUDE"]}
        if links:
            out["api"] = link_session(r)
        out["ground"] = ground_session(r)
        out["flight"] = flight_session(r, HOME[0], HOME[1])
        out["qgc_mission"] = qgc_mission_session(r, HOME[0], HOME[1])
        out["geofence"] = geofence_session(r, r.home_xy)
        out["fence"] = fence_session(r)
    finally:
        r.conn.close()
    if links and gcs_url is not None:
        try:
            out.update(observe_links(None, gcs_url, speed, sysid))
        except (OSError, LinkError, AssertionError) as e:   # 14550 taken meanwhile, or silent
            log.warning("GCS link not measured: %s", e)
    return out


@contextlib.contextmanager
def simlink_vehicle(speed: float) -> Iterator[tuple[str, str]]:
    """A served simlink sending its API (onboard) and GCS (normal) links to two free ports."""
    from mission.scenario.model import Scenario
    from simlink.harness.serve import LinkSpec, ServeConfig, build_server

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
def px4_vehicle(speed: float,
                start: Callable[..., Any]) -> Iterator[tuple[str, str | None, int]]:
    """A PX4 SITL from ``start(lat, lon, alt, speed_factor=...)`` (the px4_factory fixture,
    or :class:`~mission.fly.px4_sitl.Px4Sitl`); the GCS link only when 14550 is free."""
    sitl = start(*HOME, speed_factor=speed)
    try:
        gcs = f"udpin:127.0.0.1:{GCS_PORT}" if port_free(GCS_PORT) else None
        if gcs is None:
            log.warning("127.0.0.1:%d is busy: PX4's GCS link is not measured", GCS_PORT)
        yield sitl.api_url, gcs, sitl.instance + 1   # PX4 SITL: MAV_SYS_ID = 1 + instance
    finally:
        sitl.stop()


#: simlink's stream rates are measured at real time: at 5x on a busy 2-core machine its
#: 50 Hz streams fall to 25-47 Hz per vehicle second (measured; row ``at_speed.attitude_hz``)
SIMLINK_LINK_SPEED = 1.0


def observe_simlink(speed: float = 5.0) -> dict[str, Any]:
    with simlink_vehicle(SIMLINK_LINK_SPEED) as (api, gcs):
        out = observe_links(api, gcs, SIMLINK_LINK_SPEED)
    with simlink_vehicle(speed) as (api, _):
        out.update(observe(api, None, speed, links=False))
    return out


def observe_px4(speed: float, start: Callable[..., Any]) -> dict[str, Any]:
    with px4_vehicle(speed, start) as (api, gcs, sysid):
        return observe(api, gcs, speed, sysid=sysid)
