"""UDP endpoints from pymavlink-style URLs, and seeded fault injection."""

from __future__ import annotations

import socket
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st

from simlink.mavlink.transport import EndpointUrl, Faults, TransportError, UdpLink, parse_url


@pytest.mark.parametrize("url, want", [
    ("udpin:127.0.0.1:14550", EndpointUrl("udpin", "127.0.0.1", 14550)),
    ("udpout:127.0.0.1:14540", EndpointUrl("udpout", "127.0.0.1", 14540)),
    ("udpin://0.0.0.0:14540", EndpointUrl("udpin", "0.0.0.0", 14540)),
    ("udpin::14550", EndpointUrl("udpin", "127.0.0.1", 14550)),
    ("udpin:14550", EndpointUrl("udpin", "127.0.0.1", 14550)),
    ("udpin:localhost:0", EndpointUrl("udpin", "localhost", 0)),
])
def test_parse_url(url, want):
    assert parse_url(url) == want


@pytest.mark.parametrize("url", ["tcp:127.0.0.1:5760", "udpout:127.0.0.1:0", "udpin:1.2.3.4",
                                 "udpin:127.0.0.1:70000", "", "udp://:14540", "serial:/dev/x"])
def test_parse_url_rejects_with_the_url_in_the_message(url):
    with pytest.raises(TransportError) as e:
        parse_url(url)
    assert repr(url) in str(e.value)


def test_udpin_replies_to_last_sender_and_udpout_sends():
    srv = UdpLink("udpin:127.0.0.1:0")
    try:
        port = srv.local_address[1]
        assert srv.local_address[0] == "127.0.0.1" and not srv.has_peer
        out = UdpLink(f"udpout:127.0.0.1:{port}")
        try:
            out.send(b"hello")
            got = _recv_until(srv)
            assert got == [b"hello"] and srv.has_peer
            srv.send(b"back")
            assert _recv_until(out) == [b"back"]
        finally:
            out.close()
    finally:
        srv.close()


def test_port_in_use_is_a_clear_error():
    a = UdpLink("udpin:127.0.0.1:0")
    try:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        try:
            with pytest.raises(TransportError, match=str(port)):
                UdpLink(f"udpin:127.0.0.1:{port}")
        finally:
            s.close()
    finally:
        a.close()


def _recv_until(link, n=1, timeout_s=2.0):
    got = []
    deadline = time.monotonic() + timeout_s
    while len(got) < n and time.monotonic() < deadline:
        got += link.recv()
        link.flush()
        time.sleep(0.001)
    return got


class _FakeTime:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


@given(seed=st.integers(0, 10**6), drop=st.floats(0.05, 0.95))
def test_drop_is_seeded_and_about_the_fraction(seed, drop):
    from simlink.mavlink.transport import _Direction
    a = _Direction(Faults(drop=drop, seed=seed), 1, _FakeTime())
    b = _Direction(Faults(drop=drop, seed=seed), 1, _FakeTime())
    pa = [a.admit(b"x", None) for _ in range(2000)]
    pb = [b.admit(b"x", None) for _ in range(2000)]
    assert pa == pb  # same seed, same losses
    lost = pa.count(False) / 2000
    assert abs(lost - drop) < 0.06


def test_delay_holds_packets_until_due_in_order():
    from simlink.mavlink.transport import _Direction
    clock = _FakeTime()
    d = _Direction(Faults(delay_s=0.1), 2, clock)
    for k in range(3):
        assert not d.admit(bytes([k]), None)
    assert d.due() == []
    clock.t = 0.099
    assert d.due() == []
    clock.t = 0.1
    assert [p for p, _ in d.due()] == [b"\x00", b"\x01", b"\x02"]
    assert d.next_due_wall_s() is None


def test_faults_validate():
    with pytest.raises(TransportError, match="drop"):
        Faults(drop=1.5)
    with pytest.raises(TransportError, match="delay"):
        Faults(delay_s=-1)
