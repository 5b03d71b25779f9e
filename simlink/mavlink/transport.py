"""UDP endpoints named by pymavlink-style URLs, with seeded fault injection per direction.

URLs: ``udpin:HOST:PORT`` binds and listens (replies go to whoever spoke last, as pymavlink and
PX4 do); ``udpout:HOST:PORT`` sends to that address from an ephemeral local port (PX4 SITL's API
link: ``udpout:127.0.0.1:14540``). MAVSDK-style ``udpin://HOST:PORT`` is accepted too. HOST
defaults to 127.0.0.1, never to all interfaces: pass ``0.0.0.0`` explicitly to expose the vehicle.

Fault injection (:class:`Faults`): each direction (in, out) drops a packet with probability
``drop`` and delays the rest by ``delay_s`` wall seconds, from its own seeded random stream, so
a failing test replays exactly. Delays are wall time (they model the network, not the vehicle).
"""

from __future__ import annotations

import errno
import heapq
import logging
import random
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass

from mission.core.errors import LinkError
from mission.mavlink.link import LinkUrl
from mission.mavlink.link import parse_url as _parse_link_url
from simlink.errors import SimlinkError

log = logging.getLogger(__name__)

_MAX_DATAGRAM = 65535
_MAX_RECV_PER_CALL = 512


class TransportError(SimlinkError, ValueError):
    """A bad endpoint URL or an endpoint that cannot be opened (names the URL)."""


EndpointUrl = LinkUrl
"""A parsed endpoint (``kind`` "udpin" or "udpout", ``host``, ``port``): mission.mavlink.link's
type."""


def parse_url(url: str, *, default_host: str = "127.0.0.1") -> EndpointUrl:
    """Parse ``udpin:HOST:PORT`` / ``udpout:HOST:PORT`` (also ``udpin://HOST:PORT``, ``udpin:PORT``)
    with :func:`mission.mavlink.link.parse_url`, the project's one URL parser; a missing HOST is
    ``default_host`` (loopback: the vehicle is never exposed unless asked).

    Raises
    ------
    TransportError
        Naming the URL and what is wrong with it.
    """
    try:
        return _parse_link_url(url, kinds=("udpin", "udpout"), default_host=default_host)
    except LinkError as e:
        raise TransportError(str(e).replace("connection URL", "endpoint URL")) from None


@dataclass(frozen=True)
class Faults:
    """Fault injection for one link: ``drop`` probability in [0, 1], ``delay_s`` >= 0, ``seed``."""

    drop: float = 0.0
    delay_s: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not 0.0 <= self.drop <= 1.0:
            raise TransportError(f"drop = {self.drop!r}: must be a fraction in [0, 1]")
        if not 0.0 <= self.delay_s <= 60.0:
            raise TransportError(f"delay = {self.delay_s * 1e3!r} ms: must be in [0, 60000]")

    @property
    def active(self) -> bool:
        return self.drop > 0.0 or self.delay_s > 0.0


class _Direction:
    """One direction's fault state: a seeded stream and a queue of delayed packets."""

    def __init__(self, faults: Faults, salt: int, monotonic: Callable[[], float]):
        self.faults = faults
        self.rng = random.Random(faults.seed * 1000003 + salt)
        self.monotonic = monotonic
        self.queue: list[tuple[float, int, bytes, tuple[str, int] | None]] = []
        self.counter = 0
        self.dropped = 0

    def admit(self, data: bytes, addr: tuple[str, int] | None) -> bool:
        """False if the packet is dropped; queued if delayed; True if it may pass now."""
        if self.faults.drop > 0.0 and self.rng.random() < self.faults.drop:
            self.dropped += 1
            return False
        if self.faults.delay_s > 0.0:
            self.counter += 1
            heapq.heappush(self.queue, (self.monotonic() + self.faults.delay_s, self.counter,
                                        data, addr))
            return False
        return True

    def due(self) -> list[tuple[bytes, tuple[str, int] | None]]:
        now = self.monotonic()
        out = []
        while self.queue and self.queue[0][0] <= now:
            _, _, data, addr = heapq.heappop(self.queue)
            out.append((data, addr))
        return out

    def next_due_wall_s(self) -> float | None:
        return self.queue[0][0] if self.queue else None


class UdpLink:
    """A non-blocking UDP endpoint carrying raw MAVLink datagrams.

    Parameters
    ----------
    url : str
        ``udpin:HOST:PORT`` or ``udpout:HOST:PORT``.
    faults : Faults, optional
        Drop/delay injection; the in and out directions use independent seeded streams.
    monotonic : callable, optional
        Wall clock for delays (injected in tests).
    """

    def __init__(self, url: str, faults: Faults | None = None,
                 monotonic: Callable[[], float] = time.monotonic):
        self.url = parse_url(url)
        self.faults = faults or Faults()
        self._in = _Direction(self.faults, 1, monotonic)
        self._out = _Direction(self.faults, 2, monotonic)
        self.packets_in = 0
        self.packets_out = 0
        self._peer: tuple[str, int] | None = None
        family = socket.AF_INET6 if ":" in self.url.host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            sock.setblocking(False)
            if self.url.kind == "udpin":
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                sock.bind((self.url.host, self.url.port))
            else:
                bind_host = "127.0.0.1" if self.url.host in ("127.0.0.1", "localhost") else ""
                sock.bind((bind_host, 0))
                self._peer = (self.url.host, self.url.port)
        except OSError as e:
            sock.close()
            raise TransportError(f"endpoint URL = {str(self.url)!r}: cannot open: {e}") from e
        self._sock = sock
        log.info("link %s open (local %s:%d)", self.url, *self.local_address)

    def set_faults(self, faults: Faults) -> None:
        """Inject ``faults`` from now on, in both directions (each keeps its seeded stream)."""
        self.faults = faults
        self._in.faults = faults
        self._out.faults = faults

    @property
    def local_address(self) -> tuple[str, int]:
        """(host, port) the socket is bound to (the ephemeral port for udpin:...:0)."""
        addr = self._sock.getsockname()
        return addr[0], addr[1]

    @property
    def has_peer(self) -> bool:
        """True once there is somewhere to send to (always for udpout)."""
        return self._peer is not None

    @property
    def dropped_in(self) -> int:
        return self._in.dropped

    @property
    def dropped_out(self) -> int:
        return self._out.dropped

    def fileno(self) -> int:
        return self._sock.fileno()

    def recv(self) -> list[bytes]:
        """Every datagram available now (after fault injection), oldest first."""
        out: list[bytes] = []
        for data, addr in self._in.due():
            self._note_peer(addr)
            out.append(data)
        for _ in range(_MAX_RECV_PER_CALL):
            try:
                data, addr = self._sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as e:  # ICMP port unreachable surfaces here on Linux: harmless
                if e.errno in (errno.ECONNREFUSED, errno.ECONNRESET):
                    continue
                log.warning("link %s: receive failed: %s", self.url, e)
                break
            self.packets_in += 1
            if self._in.admit(data, addr[:2]):
                self._note_peer(addr[:2])
                out.append(data)
        return out

    def send(self, data: bytes) -> None:
        """Send one datagram to the peer (silently nothing before a udpin peer is known)."""
        if self._out.admit(data, None):
            self._sendto(data)

    def flush(self) -> None:
        """Send delayed outgoing packets that are due."""
        for data, _ in self._out.due():
            self._sendto(data)

    def next_due_wall_s(self) -> float | None:
        """Monotonic wall time of the next delayed packet (in or out), or None."""
        times = [t for t in (self._in.next_due_wall_s(), self._out.next_due_wall_s())
                 if t is not None]
        return min(times) if times else None

    def close(self) -> None:
        self._sock.close()

    def _note_peer(self, addr: tuple[str, int] | None) -> None:
        if addr is not None and self.url.kind == "udpin" and addr != self._peer:
            log.info("link %s: peer %s:%d", self.url, addr[0], addr[1])
            self._peer = addr

    def _sendto(self, data: bytes) -> None:
        if self._peer is None:
            return
        try:
            self._sock.sendto(data, self._peer)
            self.packets_out += 1
        except (BlockingIOError, InterruptedError):
            log.debug("link %s: send buffer full, packet dropped", self.url)
        except OSError as e:
            if e.errno not in (errno.ECONNREFUSED, errno.ECONNRESET):
                log.debug("link %s: send failed: %s", self.url, e)
