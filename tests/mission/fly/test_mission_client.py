"""The mission protocol client against simlink's mission server (upload -> download ->
identical; 30 % packet loss each way) and a minimal in-test responder (NACK, silence)."""

from __future__ import annotations

import os
import socket
import sys
import threading
import time
from pathlib import Path

import pytest
from qgc_paths import bundled

os.environ.setdefault("MAVLINK20", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "integration"))
from pymavlink.dialects.v20 import common as m2  # noqa: E402
from simlink_fixtures import serve  # noqa: E402

import mission.cli.main as cli  # noqa: E402
from mission.core.errors import LinkError  # noqa: E402
from mission.export.planbuild import PlanOptions, export_plan  # noqa: E402
from mission.fly.mission_client import MissionClient, compare  # noqa: E402
from mission.mavlink.link import open_link  # noqa: E402
from simlink.mavlink.transport import Faults  # noqa: E402


@pytest.fixture(scope="module")
def plan():
    sc, xy = bundled("small.json")
    return export_plan(sc, xy, options=PlanOptions(rally_xy_m=(sc.start_m,))).plan


def test_upload_download_identical_on_simlink(plan):
    srv, _ = serve("small.json", speed=4.0)
    try:
        conn = open_link(f"udpout:127.0.0.1:{srv.ports[0]}", heartbeat_timeout_s=10.0)
        client = MissionClient(conn)
        plans = plan.items_by_type()
        client.upload_and_verify(plans)
        for t, items in plans.items():
            assert len(items) > 0
            assert compare(items, client.download(t), t) == []
            assert [i.command for i in srv.ap.missions.items(t)] == [i.command for i in items]
        client.clear(0)
        assert client.download(0) == []
        conn.close()
    finally:
        srv.stop()


def test_upload_with_30_percent_drop_each_way_completes_and_verifies(plan):
    srv, _ = serve("small.json", speed=4.0, faults=Faults(drop=0.3, seed=5))
    try:
        conn = open_link(f"udpout:127.0.0.1:{srv.ports[0]}", heartbeat_timeout_s=20.0)
        # shorter timers keep the test short (spec defaults take ~11 s here); 5 retries
        client = MissionClient(conn, timeout_s=0.5, item_timeout_s=0.1)
        client.upload_and_verify(plan.items_by_type())
        assert len(srv.ap.missions.items(0)) == len(plan.items)
        conn.close()
    finally:
        srv.stop()


def test_cli_upload_to_simlink(plan, tmp_path, capsys):
    path = tmp_path / "mission.plan"
    plan.write(path)
    srv, _ = serve("small.json", speed=4.0)
    try:
        rc = cli.main(["upload", str(path), "--connect", f"udpout:127.0.0.1:{srv.ports[0]}"])
        assert rc == 0
        assert "verified" in capsys.readouterr().out
        assert len(srv.ap.missions.items(1)) == len(plan.fence_items())
    finally:
        srv.stop()


class _Responder:
    """A vehicle-side endpoint on 127.0.0.1 in a thread: heartbeats, and for the mission
    protocol either ``nack`` (request items, reject item ``nack_at``) or ``silent``."""

    def __init__(self, mode: str, nack_at: int = 2, result: int = 2):
        self.mode, self.nack_at, self.result = mode, nack_at, result
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.mav = m2.MAVLink(None, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        self.stop = threading.Event()
        self.seen: list[str] = []
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _send(self, msg, peer):
        self.sock.sendto(msg.pack(self.mav), peer)

    def _run(self):
        peer, last_hb = None, 0.0
        deadline = time.monotonic() + 30.0
        while not self.stop.is_set() and time.monotonic() < deadline:
            try:
                data, peer = self.sock.recvfrom(4096)
                msgs = self.mav.parse_buffer(data) or []
            except TimeoutError:
                msgs = []
            if peer is not None and time.monotonic() - last_hb > 0.2:
                self._send(m2.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3), peer)
                last_hb = time.monotonic()
            for msg in msgs:
                kind = msg.get_type()
                self.seen.append(kind)
                if self.mode == "float":
                    self._float(msg, peer)
                if self.mode != "nack":
                    continue
                if kind == "MISSION_COUNT":
                    self._send(m2.MAVLink_mission_request_int_message(255, 190, 0,
                                                                      msg.mission_type), peer)
                elif kind == "MISSION_ITEM_INT":
                    if msg.seq == self.nack_at:
                        self._send(m2.MAVLink_mission_ack_message(255, 190, self.result,
                                                                  msg.mission_type), peer)
                    else:
                        self._send(m2.MAVLink_mission_request_int_message(
                            255, 190, msg.seq + 1, msg.mission_type), peer)

    def _float(self, msg, peer):
        """A legacy vehicle: float MISSION_REQUEST, expects MISSION_ITEM in degrees."""
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            self.count, self.items = msg.count, []
            self._send(m2.MAVLink_mission_request_message(255, 190, 0, msg.mission_type), peer)
        elif kind == "MISSION_ITEM" and msg.seq == len(self.items):
            self.items.append(msg)
            if len(self.items) < self.count:
                self._send(m2.MAVLink_mission_request_message(255, 190, msg.seq + 1,
                                                              msg.mission_type), peer)
            else:
                self._send(m2.MAVLink_mission_ack_message(255, 190, 0, msg.mission_type), peer)

    def close(self):
        self.stop.set()
        self.thread.join(2.0)
        self.sock.close()


def test_nack_names_the_item_and_result(plan):
    r = _Responder("nack", nack_at=2, result=m2.MAV_MISSION_UNSUPPORTED_FRAME)
    try:
        conn = open_link(f"udpout:127.0.0.1:{r.port}", heartbeat_timeout_s=5.0)
        with pytest.raises(LinkError, match=r"rejected at item 2 .*MAV_MISSION_UNSUPPORTED_FRAME"):
            MissionClient(conn).upload(plan.mission_items(), 0)
        conn.close()
    finally:
        r.close()


def test_silent_vehicle_times_out_with_retries(plan):
    r = _Responder("silent")
    try:
        conn = open_link(f"udpout:127.0.0.1:{r.port}", heartbeat_timeout_s=5.0)
        client = MissionClient(conn, timeout_s=0.2, item_timeout_s=0.1, retries=3)
        t0 = time.monotonic()
        with pytest.raises(LinkError, match="timeout.*MISSION_COUNT"):
            client.upload(plan.mission_items(), 0)
        assert 0.75 < time.monotonic() - t0 < 5.0  # (3 retries + 1) x 0.2 s
        assert r.seen.count("MISSION_COUNT") >= 3  # re-sent every item_timeout_s
        with pytest.raises(LinkError, match="download: timeout: no MISSION_COUNT"):
            client.download(1)
        conn.close()
    finally:
        r.close()


def test_cli_upload_no_vehicle_exit_2(plan, tmp_path, capsys):
    path = tmp_path / "mission.plan"
    plan.write(path)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    rc = cli.main(["upload", str(path), "--connect", f"udpout:127.0.0.1:{port}",
                   "--timeout-s", "0.5"])
    assert rc == 2
    assert "no heartbeat" in capsys.readouterr().err


def test_legacy_float_requests_get_float_items_in_degrees(plan):
    r = _Responder("float")
    try:
        conn = open_link(f"udpout:127.0.0.1:{r.port}", heartbeat_timeout_s=5.0)
        items = plan.mission_items()
        MissionClient(conn).upload(items, 0)
        assert len(r.items) == len(items) and "MISSION_ITEM_INT" not in r.seen
        for got, want in zip(r.items, items, strict=True):
            assert got.command == want.command and got.frame == want.frame
            if want.frame == 3:
                # float32 degrees: half an ulp at 114 deg is 3.8e-6 deg (hence MISSION_ITEM_INT)
                assert abs(got.x - want.x * 1e-7) < 1e-5 and abs(got.y - want.y * 1e-7) < 1e-5
        conn.close()
    finally:
        r.close()


def test_udpin_link_vehicle_sends_first(plan):
    """We listen (udpin, as for PX4 SITL's 14550); the vehicle sends to us (udpout)."""
    from simlink_fixtures import free_udp_port

    port = free_udp_port()
    conn = open_link(f"udpin:127.0.0.1:{port}", heartbeat_timeout_s=None)
    srv, _ = serve("small.json", url=f"udpout:127.0.0.1:{port}", speed=4.0)
    try:
        from mission.mavlink.link import wait_heartbeat

        wait_heartbeat(conn, 10.0)
        client = MissionClient(conn)
        client.upload_and_verify({0: plan.mission_items()})
        assert len(srv.ap.missions.items(0)) == len(plan.items)
    finally:
        conn.close()
        srv.stop()


class _SteppingClock:
    """A clock that moves 7 s every time it is read (a vehicle that never answers)."""

    def __init__(self):
        self.t = 0.0

    def now_s(self) -> float:
        self.t += 7.0
        return self.t

    def sleep_until(self, t_s: float) -> None:
        self.t = max(self.t, t_s)


class _SilentConn:
    """A connection whose vehicle never answers; records what the client sends."""

    target_system = 1

    def __init__(self):
        self.commands: list[int] = []
        self.heartbeats = 0
        self.mav = self
        self.srcSystem = 255

    def command_long_send(self, _ts, _tc, command, _confirmation, *_params) -> None:
        self.commands.append(int(command))

    def heartbeat_send(self, *_args) -> None:
        self.heartbeats += 1

    def recv_match(self, **_kw):
        return None


def test_timeouts_run_on_the_injected_clock():
    conn, clock = _SilentConn(), _SteppingClock()
    client = MissionClient(conn, timeout_s=30.0, retries=2, clock=clock)
    with pytest.raises(LinkError, match="MAV_CMD_MISSION_START .*timeout"):
        client.start_mission(arm=False)
    assert conn.commands == [300, 300, 300]  # one send per retry, each after a clock timeout
    assert clock.t >= 3 * 30.0
    assert conn.heartbeats >= 3  # the 1 Hz GCS heartbeat runs on clock time too
