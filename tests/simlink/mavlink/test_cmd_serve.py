"""``simlink serve`` from the command line: a bounded run with a flight log; bad input → exit 2."""

from __future__ import annotations

import csv
import json
import socket
from pathlib import Path

import pytest
from pymavlink import mavutil

from simlink.cli.main import main

SMALL = str(Path(__file__).resolve().parents[3] / "missions" / "small.json")


def _free_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_serve_runs_for_duration_and_writes_a_replayable_log(tmp_path):
    out = tmp_path / "log"
    rc = main(["serve", "--scenario", SMALL, "--connect", f"udpout:127.0.0.1:{_free_port()}",
               "--listen", "udpin:127.0.0.1:0", "--speed", "20", "--duration", "3",
               "--log", str(out)])
    assert rc == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["events.json", "outcome.json", "session.tlog", "states.csv"]
    tlog = mavutil.mavlink_connection(str(out / "session.tlog"), dialect="common")
    kinds = set()
    n = 0
    stamps = []
    while (m := tlog.recv_match()) is not None:
        kinds.add(m.get_type())
        n += 1
        assert 1.6e9 < m._timestamp < 4e9  # 8-byte big-endian unix µs stamp
        stamps.append(m._timestamp)
    # stamps in simulated time (as mission fly --sim): 3 s of flight span about 3 s of log at
    # 20x (in wall time they spanned about 0.15 s)
    assert 2.0 < stamps[-1] - stamps[0] <= 3.05 and stamps == sorted(stamps)
    assert {"HEARTBEAT", "SYS_STATUS", "ATTITUDE", "GLOBAL_POSITION_INT"} <= kinds
    with open(out / "states.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 150  # 3 s at the 50 Hz control rate
    assert rows[0]["mode"] == "HOLD" and rows[-1]["armed"] == "0"
    outcome = json.loads((out / "outcome.json").read_text())
    assert outcome["outcome"] == "stopped" and abs(outcome["sim_time_s"] - 3.0) < 1e-6


@pytest.mark.parametrize("argv, needle", [
    (["--speed", "-1"], "--speed"),
    # found by a hostile-input sweep: at 1e-300 x the first physics step slept for ever, past
    # --duration
    (["--speed", "1e-300"], "--speed = 1e-300: must be in [0.05, 1000]"),
    (["--speed", "nan"], "--speed = nan: must be in [0.05, 1000]"),
    (["--connect", "tcp:127.0.0.1:5760"], "tcp:127.0.0.1:5760"),
    (["--listen", "udpin:127.0.0.1:99999"], "99999"),
    (["--drop", "1.5"], "drop"),
    (["--signing-key", "/nonexistent/key"], "/nonexistent/key"),
    (["--scenario", "/nonexistent.json"], "nonexistent.json"),
])
def test_bad_input_exit_2_one_line_no_output(tmp_path, capsys, argv, needle):
    out = tmp_path / "log"
    base = ["serve", "--scenario", SMALL, "--duration", "1", "--log", str(out),
            "--connect", f"udpout:127.0.0.1:{_free_port()}"]
    rc = main(base + argv)
    err = capsys.readouterr().err
    assert rc == 2
    assert needle in err and "Traceback" not in err
    assert not out.exists()


def test_ctrl_c_stops_cleanly_and_finishes_the_log(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "log"
    proc = subprocess.Popen(
        [sys.executable, "-m", "simlink.cli.main", "serve", "--scenario", SMALL, "--connect",
         f"udpout:127.0.0.1:{_free_port()}", "--log", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=_as_in_a_terminal)
    try:
        deadline = time.monotonic() + 20
        while not (out / ".session.tlog.part").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "stopped after" in err
    assert (out / "session.tlog").stat().st_size > 0 and (out / "outcome.json").exists()
    assert not list(out.glob(".*.part"))


def _as_in_a_terminal() -> None:
    """The child's Ctrl-C as in a terminal: a test run started in the background (``cmd &``
    ignores SIGINT, and the ignore is inherited) must not leave the command deaf to it."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
