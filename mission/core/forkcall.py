"""A call computed in a forked child while the caller goes on: :class:`ForkCall`.

``ForkCall(fn, *args)`` forks the calling process and runs ``fn(*args)`` in the child, which
starts in about a millisecond with every module imported and every object computed so far
(copy-on-write); :meth:`ForkCall.result` waits for the child and returns its value, sent back
pickled (protocol 5) through a pipe. It is for deterministic work the caller would otherwise do
itself, on the second core: a child that cannot be used changes nothing but the time, because
:meth:`~ForkCall.result` then makes the same call inline (``ForkCall.how`` says which ran).
``fn``'s only effect must be its return value (it must not write to its arguments, global state
the caller reads, or files), and the caller must not change the arguments while the call is out.

Inline instead of a child
    not Linux, or no ``os.fork``; a single usable core (nothing to run beside); a thread in the
    process that is not known to be fork-safe (see below); the fork itself failed; and, at
    :meth:`~ForkCall.result`, a child that died, ended without a result, did not answer within
    ``timeout_s`` (it is killed), raised (the inline call then raises the same error with its
    traceback here, exactly as without the fork), or returned a value that does not pickle.

Which threads allow a fork
    A forked child holds one thread, the caller's; a lock another thread held at the fork stays
    held in the child forever. So only the calling thread may run, plus the feeder threads of
    ``multiprocessing`` queues (the figure worker's job queue in ``mission plan``: the thread
    starts with the queue's first ``put``). CPython 3.11's ``multiprocessing/queues.py``
    ``Queue._feed`` holds only its own queue's locks: the queue's ``threading.Condition`` while it
    waits for a job, and its ``_wlock`` (a process-shared semaphore, released by the parent's
    feeder, not by a copy) while it writes one into the queue's pipe; in between it pickles the
    job (objects of modules already imported: no import lock) and writes (GIL released in
    ``write``, no other lock). The child never touches those queues, so none of those locks is
    ever asked for there; logging's locks are reset in a forked child by :mod:`logging` itself.
    Feeder threads are recognised by their target, ``multiprocessing.queues.Queue._feed`` (the
    function object, not the name ``QueueFeederThread``), and the count of the process's
    threads in ``/proc/self/task`` must equal Python's, so a native thread (a BLAS or solver pool)
    that Python does not know of also means inline. Any other thread: inline.

The child
    ignores SIGINT (Ctrl-C reaches the command alone: ``mission.core.childsignals``), is killed
    when the thread that forked it ends (``PR_SET_PDEATHSIG``; else a watcher thread polls its
    parent) and by an alarm ``timeout_s`` after its start, freezes the garbage collector on the
    inherited heap (no collection of the parent's objects, no copy-on-write of its pages), never
    writes to stdout or stderr (file descriptors 1 and 2 go to ``/dev/null``, and
    ``sys.stdout``/``sys.stderr`` are fresh objects, so a buffer inherited from the parent is
    never flushed twice), and ends with :func:`mission.core.childstart.end_helper` (``os._exit``,
    no teardown). The log records and warnings ``fn`` emits there are sent back with the value
    and handled here, in order, by the loggers they were emitted on (and the current
    ``warnings.showwarning``) when :meth:`~ForkCall.result` returns, so ``-v`` prints what the
    inline call would; a child that raised sends none (the inline call emits them).
"""

from __future__ import annotations

import contextlib
import gc
import logging
import math
import os
import pickle
import select
import signal
import sys
import threading
import time
import warnings
import weakref
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from mission.core.childsignals import sigint_ignored
from mission.core.childstart import end_helper

log = logging.getLogger(__name__)

T = TypeVar("T")

DEFAULT_TIMEOUT_S = 600.0
"""How long :meth:`ForkCall.result` waits for a child by default [s]."""

_CHUNK = 1 << 20
_PIPE_SIZE = 1 << 20       # fewer wake-ups for a result of megabytes (Linux's default limit)
_REAP_S = 5.0              # a child that sent its result has only os._exit left
_PR_SET_PDEATHSIG = 1
_OK, _RAISED, _UNPICKLABLE = "ok", "raised", "unpicklable"


def fork_refusal() -> str | None:
    """Why a :class:`ForkCall` made now would run inline (None: it would fork)."""
    if not (sys.platform.startswith("linux") and hasattr(os, "fork")):
        return "no fork on this platform"
    if _cores() < 2:
        return "a single core"
    me = threading.current_thread()
    others = [t for t in threading.enumerate() if t is not me and not _is_queue_feeder(t)]
    if others:
        return f"thread {others[0].name!r} is running"
    try:
        native = len(os.listdir("/proc/self/task"))
    except OSError:
        return "no /proc/self/task to count the threads"
    if native != threading.active_count():
        return f"{native - threading.active_count()} thread(s) Python does not know of"
    return None


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _is_queue_feeder(thread: threading.Thread) -> bool:
    """Whether ``thread`` is a ``multiprocessing`` queue's feeder (by its target function)."""
    queues = sys.modules.get("multiprocessing.queues")
    feed = getattr(getattr(queues, "Queue", None), "_feed", None)
    return feed is not None and getattr(thread, "_target", None) is feed


class ForkCall(Generic[T]):
    """``fn(*args)`` computed in a forked child; :meth:`result` returns its value (or the same
    call made inline, see the module docstring). Use it as a context manager (or call
    :meth:`cancel`) so a child whose result is not wanted (the caller raised) ends at once.

    Attributes
    ----------
    how : "child" while a child computes the value and once its value was used; "inline:
        <why>" when the call ran (or will run, at :meth:`result`) in this process.
    """

    def __init__(self, fn: Callable[..., T], *args: Any,
                 timeout_s: float = DEFAULT_TIMEOUT_S) -> None:
        self._fn: Callable[..., T] | None = fn
        self._args: tuple[Any, ...] = args
        self.timeout_s = float(timeout_s)
        self._pid: int | None = None
        self._fd: int | None = None
        self._deadline = time.monotonic() + self.timeout_s
        self._done = False
        self._value: Any = None
        refusal = fork_refusal()
        if refusal is None:
            refusal = self._start()
        self.how = "child" if refusal is None else f"inline: {refusal}"
        self._finalizer = weakref.finalize(self, _kill, self._pid, self._fd)
        if refusal is not None:
            log.debug("forkcall %s: %s", _name(fn), self.how)

    def _start(self) -> str | None:
        """Fork the child; the reason if it could not be."""
        try:
            r, w = os.pipe()
        except OSError as e:
            return f"no pipe ({e})"
        with contextlib.suppress(OSError, AttributeError):
            import fcntl
            fcntl.fcntl(w, fcntl.F_SETPIPE_SZ, _PIPE_SIZE)
        parent = os.getpid()
        try:
            with sigint_ignored():
                pid = os.fork()
                if pid == 0:   # the child, SIGINT ignored: it never comes back
                    os.close(r)
                    _child(self._fn, self._args, w, parent, self.timeout_s)
        except OSError as e:
            os.close(r)
            os.close(w)
            return f"fork failed ({e})"
        os.close(w)
        self._pid, self._fd = pid, r
        return None

    def result(self) -> T:
        """The value of ``fn(*args)``: the child's, or the call made here (which raises what
        ``fn`` raises)."""
        if not self._done:
            got = self._collect()
            if got is None:
                assert self._fn is not None
                value = self._fn(*self._args)
            else:
                value = got[0]
            self._value, self._done = value, True
            self._fn, self._args = None, ()
        return self._value

    def cancel(self) -> None:
        """End the child now if it still runs (its result is not wanted); :meth:`result` would
        then make the call inline."""
        if self._pid is not None:
            self._finalizer()
            self._pid = self._fd = None
            if self.how == "child":
                self.how = "inline: cancelled"

    def __enter__(self) -> ForkCall[T]:
        return self

    def __exit__(self, *exc: object) -> None:
        self.cancel()

    def _collect(self) -> tuple[T] | None:
        """The child's value as a 1-tuple, its records handled; None (and ``how`` says why) if
        the call is to be made inline."""
        if self._pid is None:
            return None
        pid, fd = self._pid, self._fd
        assert fd is not None
        data, why = _read_all(fd, self._deadline)
        code = _reap(pid, grace_s=0.0 if why else _REAP_S)
        self._finalizer.detach()
        os.close(fd)
        self._pid = self._fd = None
        if why is None and code != 0:
            why = f"the child ended with {_exit_text(code)}"
        outcome: tuple[str, Any] = ("", None)
        events: list[tuple[Any, ...]] = []
        if why is None:
            try:
                outcome, events = pickle.loads(data)
            except Exception as e:  # noqa: BLE001 - a truncated or foreign answer: inline
                why = f"its answer did not unpickle ({type(e).__name__})"
        if why is None and outcome[0] != _OK:
            why = (f"the child raised {outcome[1]}" if outcome[0] == _RAISED else
                   f"its value does not pickle ({outcome[1]})")
        if why is not None:
            self.how = f"inline: {why}"
            log.debug("forkcall %s: %s", _name(self._fn), self.how)
            return None
        log.debug("forkcall %s: computed in child %d", _name(self._fn), pid)
        _replay(events)
        return (outcome[1],)


def _name(fn: Callable[..., Any] | None) -> str:
    return getattr(fn, "__qualname__", repr(fn))


def _read_all(fd: int, deadline: float) -> tuple[bytes, str | None]:
    """Everything the child writes, until its end of file; with the reason it is unusable if
    ``deadline`` (``time.monotonic``) passed first."""
    chunks: list[bytes] = []
    poller = select.poll()
    poller.register(fd, select.POLLIN | select.POLLHUP | select.POLLERR)
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return b"", "the child did not answer in time"
        if not poller.poll(math.ceil(left * 1000)):
            continue
        chunk = os.read(fd, _CHUNK)
        if not chunk:
            return b"".join(chunks), None
        chunks.append(chunk)


def _reap(pid: int, grace_s: float) -> int:
    """Wait up to ``grace_s`` for ``pid`` to end, kill it if it has not, and return its exit code
    (negative: the signal that ended it)."""
    deadline = time.monotonic() + grace_s
    while True:
        try:
            done, status = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            return 0
        if done:
            return os.waitstatus_to_exitcode(status)
        if time.monotonic() >= deadline:
            break
        time.sleep(0.001)
    with contextlib.suppress(OSError):
        os.kill(pid, signal.SIGKILL)
    try:
        return os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
    except ChildProcessError:
        return -signal.SIGKILL


def _kill(pid: int | None, fd: int | None) -> None:
    """End and reap a child whose result nobody will read (cancelled, or its call collected)."""
    if pid is not None:
        _reap(pid, 0.0)
    if fd is not None:
        with contextlib.suppress(OSError):
            os.close(fd)


def _exit_text(code: int) -> str:
    if code < 0:
        with contextlib.suppress(ValueError):
            return f"signal {signal.Signals(-code).name}"
    return f"exit code {code}"


# --- the child ----------------------------------------------------------------------------------
def _child(fn: Callable[..., Any] | None, args: tuple[Any, ...], fd: int, parent: int,
           timeout_s: float) -> None:
    """The forked child: compute, send ``((status, value), events)`` pickled, and end."""
    code = 1
    try:
        gc.freeze()
        _end_with_parent(parent)
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        signal.alarm(max(1, math.ceil(timeout_s) + 1))
        _silence()
        events = _capture()
        try:
            assert fn is not None
            outcome: tuple[str, Any] = (_OK, fn(*args))
        except BaseException as e:  # noqa: BLE001 - the parent makes the call and raises it
            outcome, events = (_RAISED, type(e).__name__), []
        try:
            data = pickle.dumps((outcome, events), protocol=5)
        except Exception as e:  # noqa: BLE001 - the parent makes the call itself
            data = pickle.dumps(((_UNPICKLABLE, type(e).__name__), []), protocol=5)
        with os.fdopen(fd, "wb", buffering=0) as pipe:
            view = memoryview(data)
            while view:
                view = view[pipe.write(view):]
        code = 0
    finally:
        end_helper(code)


def _end_with_parent(parent: int) -> None:
    """SIGKILL when the forking thread ends (Linux's PR_SET_PDEATHSIG), else a watcher thread."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl")
    except (OSError, AttributeError, ImportError):
        threading.Thread(target=_watch, args=(parent,), daemon=True, name="parent-watch").start()
    if os.getppid() != parent:   # gone before the death signal was asked for
        os._exit(1)


def _watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)


def _silence() -> None:
    """Nothing the child writes reaches the parent's stdout or stderr."""
    null = os.open(os.devnull, os.O_WRONLY)
    for fd in (1, 2):
        os.dup2(null, fd)
    os.close(null)
    sys.stdout = open(os.devnull, "w", encoding="utf-8")  # noqa: SIM115 - until os._exit
    sys.stderr = open(os.devnull, "w", encoding="utf-8")  # noqa: SIM115


def _capture() -> list[tuple[Any, ...]]:
    """From now on, every log record (at the logger it was emitted on, before any filter or
    handler) and every warning shown is appended, ready to pickle, to the returned list."""
    events: list[tuple[Any, ...]] = []

    def handle(logger: logging.Logger, record: logging.LogRecord) -> None:
        name = "" if logger is logging.getLogger() else logger.name
        events.append(("log", name, _portable(record)))

    def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
             file: Any = None, line: str | None = None) -> None:
        events.append(("warning", str(message), category, filename, lineno, line))

    logging.Logger.handle = handle  # type: ignore[method-assign]  # this process only
    warnings.showwarning = show
    return events


def _portable(record: logging.LogRecord) -> logging.LogRecord:
    """``record`` with its message formatted and its traceback as text, so it pickles."""
    out = logging.makeLogRecord(record.__dict__)
    out.msg, out.args = record.getMessage(), None
    if record.exc_info:
        out.exc_text = logging.Formatter().formatException(record.exc_info)
    out.exc_info = None
    return out


def _replay(events: list[tuple[Any, ...]]) -> None:
    """Handle the child's records and warnings here, in the order they were emitted."""
    for event in events:
        if event[0] == "log":
            logging.getLogger(event[1]).handle(event[2])
        else:
            _, message, category, filename, lineno, line = event
            warnings.showwarning(message, category, filename, lineno, None, line)
