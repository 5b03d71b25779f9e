"""simlink in the caller's process: the flight clocks and the vehicle ``mission fly --sim`` and
the tests fly against.

:class:`SimVehicle` serves one loopback link (``udpin`` on a free port) from a simlink server in
this process. Its clock (a :class:`mission.mavlink.flightclock.Clock`) is the simulator itself:
:class:`LockstepSimClock` (default) advances simlink to each deadline the streamer sleeps to, so
a flight runs as fast as the CPU allows and stays deterministic; :class:`FollowSimClock` reads
the time of a simulator running in its own thread at ``speed`` times real time.
``during_flight(vehicle, info)`` is called with every progress update of the flight (``info``
is the client's ``mission.fly.flighttypes.FlightUpdate``; simlink reads it as a
:class:`FlightProgressView`): scripted events such as :func:`cut_link_at` happen to the vehicle
there.
"""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any, Protocol

from mission.core.errors import MissionError
from mission.mavlink.flightclock import Clock
from mission.scenario.model import Scenario
from simlink.harness.clock import LockstepClock
from simlink.harness.serve import LinkSpec, ServeConfig, Server, build_server
from simlink.mavlink.transport import Faults

log = logging.getLogger(__name__)

class FlightProgressView(Protocol):
    """What simlink reads of the client's progress update (``mission.fly.flighttypes.FlightUpdate``;
    simlink does not import the client)."""

    @property
    def phase(self) -> str: ...

    @property
    def t_s(self) -> float: ...


DuringFlight = Callable[["SimVehicle", FlightProgressView], None]
"""Called with the vehicle and each progress update of a flight; may raise KeyboardInterrupt."""


class LockstepSimClock:
    """A :class:`Clock` that *is* the simulator: sleeping advances simlink to the deadline."""

    def __init__(self, server: Server):
        self.server = server
        self._dt = float(server.ctrl_dt_s)
        self._t0 = float(server.t_s)

    def now_s(self) -> float:
        return float(self.server.t_s)

    @contextlib.contextmanager
    def running(self) -> Iterator[None]:
        """Let the simulator run on its own (as fast as it goes) while the caller blocks on
        the wall clock (the mission uploader's timeouts)."""
        stop = threading.Event()

        def pace() -> None:
            while not stop.is_set():
                self.server.run_until(self.server.t_s + self._dt)
                time.sleep(0.0005)

        th = threading.Thread(target=pace, name="lockstep-pacer", daemon=True)
        th.start()
        try:
            yield
        finally:
            stop.set()
            th.join(5.0)

    def sleep_until(self, t_s: float) -> None:
        k = math.ceil((t_s - self._t0) / self._dt - 1e-6)
        target = self._t0 + k * self._dt
        if target > self.server.t_s + 1e-9:
            self.server.run_until(target)


class FollowSimClock:
    """A :class:`Clock` reading a threaded simulator's own time (it runs at ``--speed`` and may
    slip behind when the CPU is short): deadlines stay in simulation time either way."""

    def __init__(self, server: Server, stall_s: float = 5.0):
        self.server = server
        self.stall_s = stall_s

    def now_s(self) -> float:
        return float(self.server.t_s)

    def sleep_until(self, t_s: float) -> None:
        last, since = self.server.t_s, time.monotonic()
        while self.server.t_s < t_s - 1e-9:
            time.sleep(0.0005)
            if self.server.t_s != last:
                last, since = self.server.t_s, time.monotonic()
            elif time.monotonic() - since > self.stall_s:
                raise MissionError(f"the simulator stopped at t = {last:.2f} s")


class SimVehicle:
    """simlink in this process, serving one loopback link (udpin on a free port).

    Parameters
    ----------
    scenario : the vehicle stands at its start.
    speed : None for lockstep (:class:`LockstepSimClock`), else times real time in a thread
        (:class:`FollowSimClock`).
    faults : packet loss / delay on the link (none by default).
    during_flight : called with this vehicle and each progress update of the flight.
    """

    def __init__(self, scenario: Scenario, speed: float | None, faults: Faults | None = None,
                 during_flight: DuringFlight | None = None):
        self.lockstep = speed is None
        self.during_flight = during_flight
        config = ServeConfig(links=(LinkSpec("udpin:127.0.0.1:0"),),
                             speed=1.0 if speed is None else float(speed),
                             faults=faults or Faults())
        self.server = build_server(scenario, config,
                                   clock=LockstepClock() if self.lockstep else None)
        self.url = f"udpout:127.0.0.1:{self.server.ports[0]}"
        self.clock: Clock = (LockstepSimClock(self.server) if self.lockstep
                             else FollowSimClock(self.server))
        if not self.lockstep:
            self.server.start()

    def observe(self, info: FlightProgressView) -> None:
        """One progress update of the flight: runs ``during_flight``."""
        if self.during_flight is not None:
            self.during_flight(self, info)

    def cut_link(self) -> None:
        """Fault injection: from now on every packet is lost in both directions."""
        for link in self.server.links:
            link.transport.set_faults(Faults(drop=1.0))

    def settle(self, max_s: float = 60.0) -> None:
        """Let the vehicle finish what it does alone (failsafe, landing) for up to ``max_s``."""
        end = self.clock.now_s() + max_s
        while self.clock.now_s() < end and (self.server.sim.armed or not self.server.ap.landed):
            if self.server.sim.crashed is not None:
                break
            self.clock.sleep_until(self.clock.now_s() + 0.5)

    def facts(self) -> dict[str, Any]:
        """What the simulator knows and the link may not have told (failsafes, crash, photos)."""
        s = self.server
        crash = s.sim.crashed
        return {"final_mode": s.ap.mode.name, "armed": bool(s.sim.armed),
                "landed": bool(s.ap.landed),
                "failsafes": [{"reason": f.reason, "action": f.action, "t_s": round(f.t_s, 2)}
                              for f in s.failsafes],
                "crash": None if crash is None else {"what": crash.what,
                                                     "t_s": round(float(crash.t_s), 2)},
                "photos": len(s.photos), "energy_used_j": round(float(s.battery.energy_j), 1),
                "sim_time_s": round(float(s.t_s), 2)}

    def close(self) -> None:
        self.server.stop()


def cut_link_at(t_s: float, then: DuringFlight | None = None) -> DuringFlight:
    """A ``during_flight`` script: cut the link once the flight phase reaches ``t_s``
    (simulation seconds), then run ``then`` (if any) on every update."""
    state = {"cut": False}

    def script(vehicle: SimVehicle, info: FlightProgressView) -> None:
        if not state["cut"] and info.phase == "fly" and info.t_s >= t_s:
            state["cut"] = True
            log.warning("cutting the link at t = %.1f s", info.t_s)
            vehicle.cut_link()
        if then is not None:
            then(vehicle, info)
    return script
