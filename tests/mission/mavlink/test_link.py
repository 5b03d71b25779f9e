"""mission.mavlink.link: URL parsing (the one place), MAVLink 2 selection, heartbeat wait and
timeout."""

from __future__ import annotations

import socket
import threading
import time

import pytest

from mission.core.errors import LinkError, MissionError
from mission.mavlink.link import open_link, parse_url


@pytest.mark.parametrize("url, kind, host, port", [
    ("udpin:127.0.0.1:14550", "udpin", "127.0.0.1", 14550),
    ("udpout:127.0.0.1:14540", "udpout", "127.0.0.1", 14540),
    ("tcp:localhost:5760", "tcp", "localhost", 5760),
    ("udpin://0.0.0.0:0", "udpin", "0.0.0.0", 0),
    ("udpin::14550", "udpin", "0.0.0.0", 14550),
])
def test_parse_url(url, kind, host, port):
    u = parse_url(url)
    assert (u.kind, u.host, u.port) == (kind, host, port)


@pytest.mark.parametrize("url", ["", "serial:/dev/ttyUSB0:57600", "udpout:127.0.0.1:0",
                                 "udpin:127.0.0.1:70000", "udp 127.0.0.1 14550", "tcp:a b:1",
                                 None])
def test_bad_url_is_a_link_error(url):
    with pytest.raises(LinkError, match="connection URL") as e:
        parse_url(url)
    assert isinstance(e.value, MissionError) and isinstance(e.value, ConnectionError)


def _free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_no_heartbeat_is_a_link_error_in_time():
    t0 = time.monotonic()
    with pytest.raises(LinkError, match="no heartbeat"):
        open_link(f"udpout:127.0.0.1:{_free_port()}", heartbeat_timeout_s=0.5)
    assert time.monotonic() - t0 < 5.0


def test_heartbeat_sets_target_and_mavlink2():
    from pymavlink.dialects.v20 import common as m2

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.1)
    port = sock.getsockname()[1]
    stop = threading.Event()
    mav = m2.MAVLink(None, srcSystem=7, srcComponent=1)
    mav.robust_parsing = True
    seen = []

    def vehicle():
        peer = None
        while not stop.is_set():
            try:
                data, peer = sock.recvfrom(4096)
                seen.extend(mav.parse_buffer(data) or [])
            except TimeoutError:
                pass
            if peer is not None:
                sock.sendto(mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav), peer)

    th = threading.Thread(target=vehicle, daemon=True)
    th.start()
    try:
        conn = open_link(f"udpout:127.0.0.1:{port}", heartbeat_timeout_s=5.0)
        assert (conn.target_system, conn.target_component) == (7, 1)
        assert conn.WIRE_PROTOCOL_VERSION == "2.0"
        conn.close()
        assert any(m.get_type() == "HEARTBEAT" and m.type == 6 for m in seen)
    finally:
        stop.set()
        th.join(2.0)
        sock.close()


def test_tcp_refused_is_a_link_error(capsys):
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    with pytest.raises(LinkError, match=f"cannot open tcp:127.0.0.1:{port}"):
        open_link(f"tcp:127.0.0.1:{port}", heartbeat_timeout_s=0.5)
    assert capsys.readouterr().out == ""  # pymavlink's retry prints are off


def test_tcp_heartbeat():
    from pymavlink.dialects.v20 import common as m2

    srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    srv.settimeout(5.0)
    port = srv.getsockname()[1]
    mav = m2.MAVLink(None, srcSystem=3, srcComponent=1)

    def vehicle():
        try:
            c, _ = srv.accept()
        except TimeoutError:
            return
        with c:
            for _ in range(30):
                try:
                    c.sendall(mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav))
                except OSError:  # the client closed after its heartbeat
                    return
                time.sleep(0.05)

    th = threading.Thread(target=vehicle, daemon=True)
    th.start()
    try:
        conn = open_link(f"tcp:127.0.0.1:{port}", heartbeat_timeout_s=5.0)
        assert conn.target_system == 3
        conn.close()
    finally:
        th.join(3.0)
        srv.close()
