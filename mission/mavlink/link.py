"""A MAVLink link to a vehicle from a pymavlink-style URL: the one place ``mission`` parses URLs.

URLs (pymavlink's convention): ``udpin:HOST:PORT`` (listen; the vehicle sends to us),
``udpout:HOST:PORT`` (send to the vehicle; we speak first), ``tcp:HOST:PORT`` (connect),
``tcpin:HOST:PORT`` (listen for one TCP client). MAVLink 2 is selected here (``MAVLINK20``, the
``common`` dialect) before pymavlink connects, since ``mission_type`` is a MAVLink 2 extension.
"""

from __future__ import annotations

import contextlib
import ipaddress
import logging
import os
import re
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from mission.core.errors import LinkError
from mission.mavlink.vocabulary import MavAutopilot, MavType

if TYPE_CHECKING:
    from types import ModuleType

    from pymavlink.dialects.v20.common import MAVLink_message
    from pymavlink.mavutil import mavfile

log = logging.getLogger(__name__)

KINDS = ("udpin", "udpout", "tcp", "tcpin")
_URL_RE = re.compile(r"^(?P<kind>[a-z]+):(?://)?(?:(?P<host>[^:/\s]*):)?(?P<port>\d{1,5})$")

MAV_TYPE_GCS = MavType.GCS
MAV_AUTOPILOT_INVALID = MavAutopilot.INVALID


@dataclass(frozen=True)
class LinkUrl:
    """A parsed endpoint: ``kind`` (udpin / udpout / tcp / tcpin), ``host``, ``port``."""

    kind: str
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"


def parse_url(url: str, *, kinds: tuple[str, ...] = KINDS, default_host: str | None = None
              ) -> LinkUrl:
    """Parse a pymavlink-style URL; LinkError naming the URL and the problem.

    ``KIND:HOST:PORT``, also ``KIND://HOST:PORT`` and ``KIND:PORT``. ``kinds`` limits the kinds
    accepted (simlink serves UDP only). A missing HOST is ``default_host``, or by pymavlink's rule
    0.0.0.0 for listening kinds and 127.0.0.1 for the others.
    """
    if not isinstance(url, str):
        raise LinkError(f"connection URL = {url!r}: must be a string like udpin:127.0.0.1:14550")
    m = _URL_RE.match(url.strip())
    if not m:
        raise LinkError(f"connection URL = {url!r}: expected KIND:HOST:PORT with KIND one of "
                        f"{', '.join(kinds)} (e.g. udpin:127.0.0.1:14550)")
    kind, host, port = m.group("kind"), m.group("host") or "", int(m.group("port"))
    if kind not in kinds:
        raise LinkError(f"connection URL = {url!r}: unknown kind {kind!r} (use "
                        f"{', '.join(kinds)})")
    if not host:
        host = default_host or ("0.0.0.0" if kind in ("udpin", "tcpin") else "127.0.0.1")
    elif host != "localhost":
        try:
            ipaddress.ip_address(host)
        except ValueError:
            if not re.fullmatch(r"[A-Za-z0-9.-]+", host):
                raise LinkError(f"connection URL = {url!r}: bad host {host!r}") from None
    listening = kind in ("udpin", "tcpin")
    if not (0 if listening else 1) <= port <= 65535:
        raise LinkError(f"connection URL = {url!r}: port {port} out of range "
                        f"({0 if listening else 1}..65535)")
    return LinkUrl(kind, host, port)


def _mavutil() -> ModuleType:
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil  # lazy: MAVLINK20 must be set before mavutil loads a dialect

    mavutil.set_dialect("common")
    return mavutil


def open_link(url: str, source_system: int = 255, source_component: int = 190, *,
              heartbeat_timeout_s: float | None = 5.0) -> mavfile:
    """Open a pymavlink connection and (by default) wait for the vehicle's heartbeat.

    Parameters
    ----------
    url : pymavlink-style URL (see the module docstring).
    source_system, source_component : our MAVLink ids (255 / 190 = a ground station).
    heartbeat_timeout_s : wait this long for a vehicle HEARTBEAT (sending our own every
        0.5 s, so a ``udpout`` vehicle learns our address); None: do not wait.

    Returns
    -------
    A ``mavutil`` connection with ``target_system`` / ``target_component`` set from the
    vehicle's heartbeat.

    Raises
    ------
    LinkError : a bad URL, a socket that cannot be opened, or no heartbeat in time.
    """
    parsed = parse_url(url)
    for name, v in (("source_system", source_system), ("source_component", source_component)):
        if not (isinstance(v, int) and 1 <= v <= 255):
            raise LinkError(f"{name} = {v!r}: must be an integer in 1..255")
    mavutil = _mavutil()
    try:
        conn = mavutil.mavlink_connection(str(parsed), source_system=source_system,
                                          source_component=source_component,
                                          dialect="common", autoreconnect=False,
                                          retries=0)  # tcp: one connect attempt, no prints
    except OSError as e:
        raise LinkError(f"cannot open {url}: {e}") from e
    if heartbeat_timeout_s is not None:
        try:
            wait_heartbeat(conn, heartbeat_timeout_s, url=url)
        except BaseException:
            conn.close()
            raise
    return conn


def send_heartbeat(conn: mavfile) -> None:
    """Our GCS heartbeat (MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID)."""
    conn.mav.heartbeat_send(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, 0)


def wait_heartbeat(conn: mavfile, timeout_s: float, *, url: str = "") -> MAVLink_message:
    """Wait for a vehicle HEARTBEAT (not a GCS's), sending ours every 0.5 s.

    Sets ``conn.target_system`` / ``target_component``; LinkError after ``timeout_s``.
    """
    deadline = time.monotonic() + timeout_s
    next_hb = 0.0
    while True:
        now = time.monotonic()
        if now >= deadline:
            raise LinkError(f"no heartbeat from a vehicle on {url or 'the link'} within "
                            f"{timeout_s:g} s")
        if now >= next_hb:
            with contextlib.suppress(OSError):  # udpin before any peer: nowhere to send yet
                send_heartbeat(conn)
            next_hb = now + 0.5
        msg = conn.recv_match(type="HEARTBEAT", blocking=True,
                              timeout=min(0.25, max(0.01, deadline - now)))
        if msg is None or msg.type == MAV_TYPE_GCS or msg.get_srcSystem() == 0:
            continue
        conn.target_system = msg.get_srcSystem()
        conn.target_component = msg.get_srcComponent()
        log.info("heartbeat from system %d component %d (autopilot %d, type %d)",
                 conn.target_system, conn.target_component, msg.autopilot, msg.type)
        return msg
