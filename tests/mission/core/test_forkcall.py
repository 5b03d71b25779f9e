"""ForkCall: the value from a forked child, or the same call inline whenever the child cannot be
used (mission.core.forkcall).

The cases that fork run in a fresh interpreter (``forkcall_cases.py``): this test process may
run threads, and then every call is inline by design.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from processes import left_after

from mission.core import forkcall
from mission.core.forkcall import ForkCall

ROOT = Path(__file__).resolve().parents[3]
CASES = Path(__file__).with_name("forkcall_cases.py")
linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forks on Linux only")


def _case(name: str, *args: str, timeout_s: float = 120.0
          ) -> tuple[dict, subprocess.CompletedProcess]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    res = subprocess.run([sys.executable, str(CASES), name, *args], capture_output=True,
                         text=True, timeout=timeout_s, cwd=ROOT, env=env)
    assert res.returncode == 0, res.stdout + res.stderr
    return json.loads(res.stdout.splitlines()[-1]), res


@pytest.fixture
def two_cores(monkeypatch):
    """The fork path is taken on a single-core machine too (there it is refused by design)."""
    if forkcall._cores() < 2:
        pytest.skip("a single core: ForkCall runs inline by design")


@linux
def test_the_value_comes_from_a_forked_child(two_cores) -> None:
    got, res = _case("result")
    assert got == {"how": "child", "value": 42, "child_pid_differs": True, "again": 42}
    assert res.stderr == ""


@linux
def test_a_child_that_raises_makes_the_call_raise_here_with_its_traceback(two_cores,
                                                                           tmp_path) -> None:
    got, _ = _case("raises", str(tmp_path / "marker"))
    assert got["error"] == "no such plan"
    assert got["last_frame"] == "_marked_raise"   # the inline call's own traceback
    assert got["ran_in"] == ["child", "parent"]
    assert got["how"] == "inline: the child raised ValueError"


@linux
@pytest.mark.parametrize(("case", "why"), [("killed", "signal SIGKILL"),
                                           ("exits", "exit code 3")])
def test_a_child_that_dies_without_a_result_is_replaced_by_the_inline_call(two_cores, case,
                                                                            why) -> None:
    got, _ = _case(case)
    assert got["value"] == "inline value"
    assert got["how"] == f"inline: the child ended with {why}"


@linux
def test_a_child_that_does_not_answer_in_time_is_killed(two_cores) -> None:
    got, _ = _case("times_out")
    assert got == {"how": "inline: the child did not answer in time", "value": "inline value",
                   "child_gone": True}


@linux
def test_a_cancelled_call_ends_its_child_at_once(two_cores) -> None:
    got, _ = _case("cancelled")
    assert got == {"how": "inline: cancelled", "child_gone": True, "value": "inline value"}


@linux
def test_a_value_that_does_not_pickle_is_computed_inline(two_cores) -> None:
    got, _ = _case("unpicklable")
    assert got == {"how": "inline: its value does not pickle (TypeError)", "is_lock": True}


@linux
def test_the_child_ignores_sigint_and_the_parent_keeps_its_handler(two_cores) -> None:
    got, _ = _case("sigint")
    assert got == {"how": "child", "child_ignores": True, "parent_default": True}


@linux
def test_log_records_and_warnings_of_the_child_are_handled_here_as_inline(two_cores) -> None:
    got, res = _case("logs")
    assert got["how"] == "child"
    assert got["inline_how"] == "inline: inline for the comparison"
    assert got["value"] == got["inline_value"] == 5
    assert got["lines"] == got["inline_lines"]
    text = "\n".join(got["lines"])
    for expected in ("DEBUG cases.work: debug 4 of work", "INFO cases.work: info 1.33",
                     "ERROR cases.work: failed step 4", "RuntimeError: inside",
                     "UserWarning: careful with 4", "WARNING cases.work: last"):
        assert expected in text
    assert "dropped" not in text   # the parent's logger filter applied, as inline
    # the child writes nothing: the only noise is the inline call's own
    assert res.stdout.count("CHILD-NOISE") == 0
    assert res.stderr.count("CHILD-NOISE") == 0


@linux
def test_a_queue_feeder_thread_allows_a_fork_any_other_thread_does_not(two_cores) -> None:
    got, _ = _case("threads")
    assert got["feeder_threads"] == 1
    assert got["with_feeder"] is None and got["feeder_how"] == "child"
    assert got["with_other"] == "thread 'some-worker' is running"
    assert got["other_how"] == "inline: thread 'some-worker' is running"
    assert got["value"] == 4


@linux
def test_the_child_ends_with_its_parent(two_cores) -> None:
    got, _ = _case("orphan")
    pid = got["child"]
    assert not left_after([pid]), f"forked child {pid} outlived its parent"


def test_a_running_thread_means_inline_with_the_same_value() -> None:
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, name="busy", daemon=True)
    other.start()
    try:
        call = ForkCall(divmod, 17, 5)
        assert call.how == "inline: thread 'busy' is running"
        assert call.result() == (3, 2)
    finally:
        stop.set()
        other.join()


def test_without_os_fork_the_call_is_inline(monkeypatch) -> None:
    monkeypatch.delattr(os, "fork")
    call = ForkCall(divmod, 17, 5)
    assert call.how == "inline: no fork on this platform"
    assert call.result() == (3, 2)


def test_an_inline_call_raises_what_the_function_raises(monkeypatch) -> None:
    monkeypatch.delattr(os, "fork")
    call = ForkCall(divmod, 1, 0)
    with pytest.raises(ZeroDivisionError):
        call.result()
