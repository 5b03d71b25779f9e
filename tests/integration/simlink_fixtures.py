"""Helpers for loopback flights: a served simlink vehicle on an ephemeral 127.0.0.1 port."""

from __future__ import annotations

import socket
import time
from pathlib import Path

from mission.scenario.model import Scenario
from simlink.harness.serve import LinkSpec, ServeConfig, build_server

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def serve(scenario: str = "small.json", *, url: str | None = None, speed: float = 4.0, **cfg):
    """A started :class:`simlink.harness.serve.Server` for ``missions/<scenario>``.

    ``url``: the vehicle's link (default: listen on an ephemeral port, ``udpin:127.0.0.1:0``).
    """
    sc = Scenario.from_file(MISSIONS / scenario)
    config = ServeConfig(links=(LinkSpec(url or "udpin:127.0.0.1:0"),), speed=speed, **cfg)
    return build_server(sc, config).start(), sc


def wait_for(pred, timeout_s: float, step_s: float = 0.05, what: str = "condition"):
    """Poll ``pred()`` until truthy or ``timeout_s`` wall seconds; return its value or raise."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(step_s)
    raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")


def upload_items(conn, items) -> int:
    """Upload ``items`` (MISSION_ITEM_INT messages) to system 1 over the pymavlink ``conn``
    as a ground station does (MISSION_COUNT, then each item requested); the MISSION_ACK type.
    Bounded: 10 s."""
    conn.mav.mission_count_send(1, 1, len(items), 0)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        m = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
                            blocking=True, timeout=0.5)
        if m is None:
            continue
        if m.get_type() == "MISSION_ACK":
            return m.type
        conn.mav.send(items[m.seq])
    raise AssertionError("mission upload did not finish")
