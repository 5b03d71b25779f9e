"""The server loop: receive → dispatch → autopilot.update → sim.step → telemetry, on UDP links.

One :class:`Server` owns the vehicle (:class:`~simlink.vehicle.sim.Simulation`), its autopilot and
the MAVLink links. Each loop iteration drains every socket, hands each message to the protocol
servers, advances the autopilot and the physics to the clock's time in control ticks (bounded per
iteration, so a flood of packets or a slow CPU slows simulated time instead of stalling the
network), sends the telemetry that is due, and waits in ``select`` until the next tick or packet.

Run it in the foreground (:meth:`Server.run`, what ``simlink serve`` does; Ctrl-C stops it
cleanly), in a thread (:meth:`Server.start` / :meth:`Server.stop`, for in-process tests), or in
lockstep (a :class:`~simlink.harness.clock.LockstepClock` and :meth:`Server.run_until`).
"""

from __future__ import annotations

import logging
import select
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mission.core.geodesy import GeoOrigin
from mission.scenario.model import Scenario
from simlink.autopilot import Autopilot
from simlink.autopilot.events import CurrentChanged, Failsafe, Photo
from simlink.autopilot.params_px4 import ParamStore, sitl_overrides
from simlink.errors import ParameterError
from simlink.harness.clock import RealTimeClock, ServerClock
from simlink.mavlink import ftp, timesync
from simlink.mavlink import telemetry as tm
from simlink.mavlink.battery import Battery
from simlink.mavlink.codec import Codec
from simlink.mavlink.commands import CommandHandler
from simlink.mavlink.events import event_messages, event_record
from simlink.mavlink.heartbeat import heartbeat, statustext
from simlink.mavlink.mission_server import MissionServer
from simlink.mavlink.offboard import OffboardInput
from simlink.mavlink.param_server import ParamServer
from simlink.mavlink.telemetry import Snapshot, StreamScheduler, Telemetry, vehicle_snapshot
from simlink.mavlink.tlog import FlightLog
from simlink.mavlink.transport import Faults, UdpLink
from simlink.vehicle.sim import Simulation

log = logging.getLogger(__name__)

#: accepted simulation speeds (x real time): below 0.05 a 2 ms physics step would sleep for
#: 40 ms of wall time and more (1e-300: for ever, past any --duration), above 1000 the step
#: cannot keep up
SPEED_RANGE = (0.05, 1000.0)
ONBOARD = "onboard"
NORMAL = "normal"
_MAX_TICKS_PER_ITERATION = 25
_MAX_MSGS_PER_ITERATION = 2000
_MAX_WAIT_S = 0.05


@dataclass(frozen=True)
class LinkSpec:
    """One MAVLink endpoint: a pymavlink-style URL and its stream profile (onboard / normal)."""

    url: str
    profile: str = ONBOARD


@dataclass(frozen=True)
class ServeConfig:
    """How to serve: links, speed, faults, signing, logging and rates (simulation time)."""

    links: tuple[LinkSpec, ...] = (LinkSpec("udpout:127.0.0.1:14540"),)
    speed: float = 1.0
    faults: Faults = field(default_factory=Faults)
    signing_key: bytes | None = None
    log_dir: Path | None = None
    control_hz: float = 50.0
    sysid: int = 1
    compid: int = 1

    def __post_init__(self) -> None:
        if not self.links:
            raise ParameterError("ServeConfig.links = (): give at least one link URL")
        for spec in self.links:
            if spec.profile not in (ONBOARD, NORMAL):
                raise ParameterError(f"LinkSpec.profile = {spec.profile!r}: must be "
                                     f"{ONBOARD!r} or {NORMAL!r}")
        lo, hi = SPEED_RANGE
        if not (isinstance(self.speed, int | float) and lo <= self.speed <= hi):
            raise ParameterError(f"ServeConfig.speed = {self.speed!r}: must be in [{lo:g}, "
                                 f"{hi:g}]")
        if not (isinstance(self.control_hz, int | float) and 1 <= self.control_hz <= 500):
            raise ParameterError(f"ServeConfig.control_hz = {self.control_hz!r}: must be in "
                                 "[1, 500]")
        for name in ("sysid", "compid"):
            v = getattr(self, name)
            if not (isinstance(v, int) and 1 <= v <= 255):
                raise ParameterError(f"ServeConfig.{name} = {v!r}: must be 1..255")


class Link:
    """A transport with its codec, stream schedule and outbox (replies go here)."""

    def __init__(self, spec: LinkSpec, index: int, config: ServeConfig,
                 flight_log: FlightLog | None):
        self.spec = spec
        self.transport = UdpLink(spec.url, Faults(config.faults.drop, config.faults.delay_s,
                                                  config.faults.seed + 7919 * index))
        self.codec = Codec(config.sysid, config.compid, signing_key=config.signing_key,
                           link_id=index)
        rates = tm.ONBOARD_RATES_HZ if spec.profile == ONBOARD else tm.NORMAL_RATES_HZ
        self.streams = StreamScheduler(rates)
        self._log = flight_log
        self.broadcast_sink = None  # set by the server
        self.commands: CommandHandler | None = None  # per link: it owns this link's rates

    def reply(self, msg) -> None:
        raw = self.codec.encode(msg)
        if self._log is not None:
            self._log.packet(raw)
        self.transport.send(raw)

    def broadcast(self, msg) -> None:
        self.broadcast_sink(msg)

    @property
    def local_port(self) -> int:
        return self.transport.local_address[1]


class Server:
    """A simulated PX4 vehicle served over MAVLink.

    Parameters
    ----------
    sim : Simulation
        The vehicle (landed, disarmed).
    autopilot : Autopilot
        Its autopilot, built on ``sim`` (see docs/interfaces.md).
    origin : GeoOrigin
        Geodetic origin of the NED frame (the scenario origin).
    config : ServeConfig
    clock : ServerClock, optional
        Default: :class:`RealTimeClock` at ``config.speed``.
    """

    def __init__(self, sim, autopilot, origin: GeoOrigin, config: ServeConfig | None = None,
                 clock: ServerClock | None = None):
        self.sim = sim
        self.ap = autopilot
        self.origin = origin
        self.config = config or ServeConfig()
        self.clock = clock or RealTimeClock(self.config.speed)
        self._t0_sim_s = float(sim.t_s)
        self._boot_ned_m = np.array(sim.pos_ned_m, dtype=float)
        self.links: list[Link] = []
        self.flight_log: FlightLog | None = None
        try:
            for i, spec in enumerate(self.config.links):
                link = Link(spec, i, self.config, None)
                link.broadcast_sink = self._broadcast
                self.links.append(link)
            if self.config.log_dir:  # only once every link is open: no stray log on error
                # tlog stamps in simulated time from the start's wall clock, as `mission fly
                # --sim` writes them: a --speed N log replays at the vehicle's own pace
                unix0 = time.time()
                self.flight_log = FlightLog(
                    self.config.log_dir,
                    unix_time=lambda: unix0 + (self.t_s - self._t0_sim_s))
                for link in self.links:
                    link._log = self.flight_log
        except BaseException:
            for link in self.links:
                link.transport.close()
            raise
        self.battery = Battery()
        self.telemetry = Telemetry(origin, self.battery)
        c = self.config
        self.mission_server = MissionServer(autopilot.missions, c.sysid, c.compid,
                                            set_current=autopilot.set_mission_current)
        self.param_server = ParamServer(autopilot.params, c.sysid, c.compid)
        self.offboard = OffboardInput(autopilot.offboard_setpoint, self._attitude,
                                      c.sysid, c.compid)
        self.ctrl_dt_s = 1.0 / c.control_hz
        self.steps_per_tick = max(1, round(self.ctrl_dt_s / sim.dt_s))
        self.ctrl_dt_s = self.steps_per_tick * sim.dt_s
        self._snap: Snapshot | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._closed = False
        self.ticks = 0
        self.messages_in = 0
        self.photos: list[Photo] = []
        self.failsafes: list[Failsafe] = []
        self._last_mission_current: tuple[int, int, int] | None = None
        self._crash_reported = False
        self._last_update_error = ""
        self._wall_start_s = time.monotonic()

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> Server:
        """Run the loop in a daemon thread (in-process tests); returns self."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run_guarded, name="simlink-serve",
                                            daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop the loop (thread or foreground), close sockets, finish the flight log."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)
        self.close()

    def __enter__(self) -> Server:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def run(self, duration_s: float | None = None) -> None:
        """Serve in the foreground until :meth:`stop` (or ``duration_s`` of simulation time)."""
        end = None if duration_s is None else self.t_s + duration_s
        while not self._stop.is_set() and (end is None or self.t_s + 1e-9 < end):
            self.iterate(until_t_s=end)

    def run_until(self, t_s: float) -> None:
        """Lockstep: advance the clock (if it can be set) and iterate until ``t_s``."""
        setter = getattr(self.clock, "set", None)
        while self.t_s + 1e-9 < t_s and not self._stop.is_set():
            if setter is not None:
                setter(min(t_s, self.t_s + self.ctrl_dt_s) - self._t0_sim_s)
            self.iterate(wait=False)

    def _run_guarded(self) -> None:
        try:
            self.run()
        except Exception:  # noqa: BLE001 - keep the test process alive; the log says why
            log.exception("server loop died")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for link in self.links:
            link.transport.close()
        if self.flight_log is not None:
            self.flight_log.close(self.outcome())

    @property
    def t_s(self) -> float:
        """Simulation time of the vehicle."""
        return float(self.sim.t_s)

    @property
    def ports(self) -> list[int]:
        """Local UDP port of each link (the ephemeral ones tests connect to)."""
        return [link.local_port for link in self.links]

    # ------------------------------------------------------------------ one iteration
    def iterate(self, wait: bool = True, until_t_s: float | None = None) -> None:
        """Receive, dispatch, tick physics up to the clock (never past ``until_t_s``), send
        telemetry; then wait."""
        self._receive()
        target = self.clock.now_s() + self._t0_sim_s
        if until_t_s is not None:
            target = min(target, until_t_s)
        ticks = 0
        while self.t_s + self.ctrl_dt_s <= target + 1e-9 and ticks < _MAX_TICKS_PER_ITERATION:
            self._tick()
            ticks += 1
            if ticks % 5 == 0:
                self._receive()
        behind = self.clock.now_s() + self._t0_sim_s - self.t_s
        if ticks == _MAX_TICKS_PER_ITERATION and behind > 10 * self.ctrl_dt_s:
            self.clock.slip(behind - self.ctrl_dt_s)
        self._send_telemetry()
        self.param_server.poll()
        self.mission_server.poll(self.t_s)
        for link in self.links:
            link.transport.flush()
        if wait:
            self._wait()

    def _wait(self) -> None:
        next_tick = self.t_s + self.ctrl_dt_s - self._t0_sim_s
        timeout = min(_MAX_WAIT_S, self.clock.wall_s_until(next_tick))
        dues = [d for d in (link.transport.next_due_wall_s() for link in self.links) if d]
        if dues:
            timeout = min(timeout, max(0.0, min(dues) - time.monotonic()))
        if timeout <= 0:
            return
        try:
            select.select([link.transport for link in self.links], [], [], timeout)
        except (OSError, ValueError):  # a socket closed under us by stop()
            self._stop.wait(timeout)

    def _receive(self) -> None:
        budget = _MAX_MSGS_PER_ITERATION
        for link in self.links:
            for raw in link.transport.recv():
                for msg in link.codec.decode(raw):
                    if self.flight_log is not None:
                        self.flight_log.packet(msg.get_msgbuf())
                    self.messages_in += 1
                    self._dispatch(msg, link)
                budget -= 1
                if budget <= 0:
                    return

    def _dispatch(self, msg, link: Link) -> None:
        t = self.t_s
        try:
            if self.offboard.handle(msg, t):
                return
            if self._commands(link).handle(msg, link, t):
                return
            if self.mission_server.handle(msg, link, t):
                return
            if self.param_server.handle(msg, link):
                return
            if ftp.handle(msg, link, self.config.sysid, self.config.compid):
                return
            timesync.handle(msg, link, t, self.config.sysid, self.config.compid)
        except Exception:  # noqa: BLE001 - no message may take the vehicle down
            log.exception("handling %s failed", msg.get_type())

    def _commands(self, link: Link) -> CommandHandler:
        if link.commands is None:
            link.commands = CommandHandler(
                self.ap, self._build_message, link.streams.set_interval,
                link.streams.interval_us, self._home_alt_amsl_m, self.config.sysid,
                self.config.compid)
        return link.commands

    # ------------------------------------------------------------------ physics tick
    def _tick(self) -> None:
        t = self.t_s
        try:
            self.ap.update(t)
        except Exception as e:  # noqa: BLE001 - physics goes on; the log says what broke
            key = f"{type(e).__name__}: {e}"
            if key != self._last_update_error:
                log.exception("autopilot update failed at t=%.2f s", t)
                self._last_update_error = key
        self.sim.step(self.steps_per_tick)
        self.battery.step(float(self.sim.motor_power_w), self.ctrl_dt_s)
        self.ticks += 1
        self._snap = None
        self._drain_events()
        if self.flight_log is not None:
            s = self.snapshot()
            p, v = s.pos_ned_m, s.vel_ned_m_s
            self.flight_log.state((s.t_s, *map(float, p), *map(float, v), *s.euler_rad,
                                   s.armed, s.mode.name, s.landed_state,
                                   round(self.battery.remaining, 4)))
        crash = self.sim.crashed
        if crash is not None and not self._crash_reported:
            self._crash_reported = True
            text = f"Crash: {crash.what}"
            log.error("%s at t=%.2f s, NED %s", text, crash.t_s, np.round(crash.pos_ned_m, 2))
            for m in statustext(text[:50], 2):
                self._broadcast(m)
            if self.flight_log is not None:
                self.flight_log.event("crash", crash.t_s, what=crash.what,
                                      pos_ned_m=[float(x) for x in crash.pos_ned_m])

    def _drain_events(self) -> None:
        for ev in self.ap.drain_events():
            for msg in event_messages(ev):
                self._broadcast(msg)
            if isinstance(ev, CurrentChanged):
                self._last_mission_current = (int(ev.seq), int(ev.total), int(ev.state))
            elif isinstance(ev, Photo):
                self.photos.append(ev)
            elif isinstance(ev, Failsafe):
                self.failsafes.append(ev)
            record = event_record(ev, self.t_s)
            if record is not None:
                self._log_event(record[0], record[1], **record[2])

    def _log_event(self, kind: str, t_s: float, **fields) -> None:
        if self.flight_log is not None:
            self.flight_log.event(kind, t_s, **fields)

    # ------------------------------------------------------------------ telemetry
    def snapshot(self) -> Snapshot:
        """The vehicle now, as telemetry sees it (cached per tick)."""
        if self._snap is None:
            self._snap = vehicle_snapshot(self.sim, self.ap, self._boot_ned_m)
        return self._snap

    def _send_telemetry(self) -> None:
        s = self.snapshot()
        self.telemetry.position_target = self.offboard.echo
        for link in self.links:
            if not link.transport.has_peer:
                continue
            for msg_id in link.streams.due(self.t_s):
                try:
                    msg = (heartbeat(s.mode, s.armed, s.system_status) if msg_id == tm.HEARTBEAT
                           else self.telemetry.build(msg_id, s))
                    if msg is not None:
                        link.reply(msg)
                except Exception:  # noqa: BLE001 - one bad field must not stop the others
                    log.exception("telemetry message %d failed", msg_id)
        cur = (s.mission_seq, s.mission_total, s.mission_state)
        if self._last_mission_current is not None and cur != self._last_mission_current:
            self._broadcast(self.telemetry.build(tm.MISSION_CURRENT, s))
        self._last_mission_current = cur

    def _build_message(self, msg_id: int):
        s = self.snapshot()
        if msg_id == tm.HEARTBEAT:
            return heartbeat(s.mode, s.armed, s.system_status)
        self.telemetry.position_target = self.offboard.echo
        return self.telemetry.build(msg_id, s)

    def _broadcast(self, msg) -> None:
        for link in self.links:
            link.reply(msg)

    def _attitude(self) -> tuple[float, tuple[float, float, float, float]]:
        st = self.sim.state
        return float(self.sim.euler_rad[2]), tuple(float(q) for q in st.quat_wxyz)

    def _home_alt_amsl_m(self) -> float:
        home = self.snapshot().home_ned_m
        return float(self.origin.alt_amsl_m - home[2])

    # ------------------------------------------------------------------ summary
    def outcome(self) -> dict:
        """How the run went (for ``outcome.json`` and the CLI's last line)."""
        crash = self.sim.crashed
        return {
            "outcome": "crashed" if crash is not None else "stopped",
            "crash": None if crash is None else {
                "t_s": crash.t_s, "what": crash.what,
                "pos_ned_m": [float(x) for x in crash.pos_ned_m]},
            "sim_time_s": round(self.t_s - self._t0_sim_s, 3),
            "wall_time_s": round(time.monotonic() - self._wall_start_s, 3),
            "ticks": self.ticks,
            "messages_in": self.messages_in,
            "bad_packets": sum(link.codec.bad_packets for link in self.links),
            "rejected_unsigned": sum(link.codec.rejected_unsigned for link in self.links),
            "photos": len(self.photos),
            "failsafes": [{"reason": f.reason, "action": f.action, "t_s": f.t_s}
                          for f in self.failsafes],
            "energy_used_j": round(self.battery.energy_j, 1),
            "battery_remaining": round(self.battery.remaining, 4),
        }


def build_server(scenario: Scenario, config: ServeConfig,
                 clock: ServerClock | None = None) -> Server:
    """The vehicle of ``scenario`` (landed at its start) with its autopilot, served.

    Served on the wall clock (no ``clock``) at ``config.speed`` N, it starts with what PX4
    SITL's startup script sets at ``PX4_SIM_SPEED_FACTOR`` N (COM_OF_LOSS_T = N x 1 s: a client
    pacing its setpoints on the wall clock keeps PX4's 1 s of wall time); in lockstep, PX4's
    defaults."""
    sim = Simulation.from_scenario(scenario)
    params = ParamStore(sitl_overrides(config.speed) if clock is None else None)
    autopilot = Autopilot(sim, scenario.origin, params)
    return Server(sim, autopilot, scenario.origin, config, clock=clock)
