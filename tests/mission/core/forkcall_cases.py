"""The cases of test_forkcall.py that need a process a child can be forked from.

A test runner's process may run threads (and numpy's BLAS pool): ``ForkCall`` would run inline
there. ``python forkcall_cases.py CASE`` runs one case in a fresh single-threaded interpreter
(no numpy) and prints one JSON line: what the case saw. Nothing else goes to stdout.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import sys
import threading
import time
import traceback
import warnings
from pathlib import Path

from mission.core import forkcall
from mission.core.forkcall import ForkCall

PARENT = os.getpid()
log = logging.getLogger("cases.work")


def in_child() -> bool:
    return os.getpid() != PARENT


def where(x: int) -> tuple[int, int]:
    return os.getpid(), 2 * x


def result() -> dict:
    call = ForkCall(where, 21)
    pid, value = call.result()
    return {"how": call.how, "value": value, "child_pid_differs": pid != PARENT,
            "again": call.result()[1]}


def _marked_raise(marker: str) -> None:
    with open(marker, "a", encoding="utf-8") as f:
        f.write(f"{os.getpid()}\n")
    raise ValueError("no such plan")


def raises() -> dict:
    marker = sys.argv[2]
    call = ForkCall(_marked_raise, marker)
    try:
        call.result()
    except ValueError as e:
        frames = [f.name for f in traceback.extract_tb(e.__traceback__)]
        pids = [int(p) for p in Path(marker).read_text().split()]
        return {"how": call.how, "error": str(e), "last_frame": frames[-1],
                "ran_in": ["child" if p != PARENT else "parent" for p in pids]}
    return {"how": call.how, "error": None}


def _dies(how: str) -> str:
    if in_child():
        if how == "kill":
            os.kill(os.getpid(), signal.SIGKILL)
        os._exit(3)
    return "inline value"


def killed() -> dict:
    call = ForkCall(_dies, "kill")
    value = call.result()
    return {"how": call.how, "value": value}


def exits() -> dict:
    call = ForkCall(_dies, "exit")
    value = call.result()
    return {"how": call.how, "value": value}


def _slow_in_child() -> str:
    if in_child():
        time.sleep(120)
    return "inline value"


def times_out() -> dict:
    call = ForkCall(_slow_in_child, timeout_s=0.5)
    pid = call._pid
    value = call.result()
    return {"how": call.how, "value": value, "child_gone": _gone(pid)}


def cancelled() -> dict:
    pids = []
    try:
        with ForkCall(_slow_in_child) as call:
            pids.append(call._pid)
            raise KeyError("the caller failed")
    except KeyError:
        pass
    return {"how": call.how, "child_gone": _gone(pids[0]), "value": call.result()}


def _gone(pid: int | None) -> bool:
    """Reaped (not a process of ours any more, not even a zombie)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def unpicklable() -> dict:
    call = ForkCall(threading.Lock)
    value = call.result()
    return {"how": call.how, "is_lock": hasattr(value, "acquire")}


def sigint() -> dict:
    call = ForkCall(signal.getsignal, signal.SIGINT)
    value = call.result()
    return {"how": call.how, "child_ignores": value == signal.SIG_IGN,
            "parent_default": signal.getsignal(signal.SIGINT) == signal.default_int_handler}


def _noisy(n: int) -> int:
    if in_child():
        print("CHILD-NOISE on stdout", flush=True)
        print("CHILD-NOISE on stderr", file=sys.stderr, flush=True)
        os.write(1, b"CHILD-NOISE fd 1\n")
    log.debug("debug %d of %s", n, "work")
    log.info("info %.2f", n / 3)
    logging.getLogger("cases.quiet").info("dropped by the parent's filter")
    try:
        raise RuntimeError("inside")
    except RuntimeError:
        log.exception("failed step %d", n)
    warnings.warn(f"careful with {n}", UserWarning, stacklevel=1)
    log.warning("last")
    return n + 1


def logs() -> dict:
    lines: list[str] = []

    class Keep(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            lines.append(self.format(record))

    h = Keep()
    h.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.addHandler(h)
    root.setLevel(logging.DEBUG)
    logging.getLogger("cases.quiet").addFilter(lambda r: False)
    logging.captureWarnings(True)
    logging.getLogger(forkcall.__name__).setLevel(logging.WARNING)
    call = ForkCall(_noisy, 4)
    forked = (call.result(), list(lines), call.how)
    lines.clear()
    refuse = forkcall.fork_refusal
    forkcall.fork_refusal = lambda: "inline for the comparison"
    try:
        inline = ForkCall(_noisy, 4)
        inline_value = inline.result()
    finally:
        forkcall.fork_refusal = refuse
    return {"how": forked[2], "value": forked[0], "lines": forked[1],
            "inline_how": inline.how, "inline_value": inline_value, "inline_lines": list(lines)}


def threads() -> dict:
    import multiprocessing

    q = multiprocessing.get_context("fork").Queue()
    q.put("starts its feeder thread")
    with_feeder = forkcall.fork_refusal()
    call = ForkCall(where, 1)
    feeder_how = call.how
    call.result()
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, name="some-worker", daemon=True)
    other.start()
    with_other = forkcall.fork_refusal()
    other_call = ForkCall(where, 2)
    value = other_call.result()[1]
    stop.set()
    other.join()
    q.close()
    q.cancel_join_thread()
    return {"feeder_threads": sum(forkcall._is_queue_feeder(t) for t in threading.enumerate()),
            "with_feeder": with_feeder, "feeder_how": feeder_how,
            "with_other": with_other, "other_how": other_call.how, "value": value}


def orphan() -> dict:
    """The parent ends at once: the child (sleeping for two minutes) must end with it."""
    call = ForkCall(_slow_in_child)
    print(json.dumps({"child": call._pid}), flush=True)
    os._exit(0)


CASES = {f.__name__: f for f in (result, raises, killed, exits, times_out, cancelled,
                                 unpicklable, sigint, logs, threads, orphan)}

if __name__ == "__main__":
    print(json.dumps(CASES[sys.argv[1]]()), flush=True)
