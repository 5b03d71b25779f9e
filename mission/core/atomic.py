"""Atomic outputs: a failed command leaves no partial files, a finished one no stale ones.

Files are written to a temporary sibling and renamed into place (``write_text_atomic``). An
output directory is replaced **as a whole** (``staged_dir``): it is built as a staging directory
beside it (``.NAME.PID.XXXX.staging``) and swapped in only once everything succeeded, so ``DIR``
holds either the previous complete output or the new one, never a mix (no file of an earlier plan
survives beside a new one).

When ``DIR`` cannot be renamed -- it is a mount point, or its parent is on another filesystem
(the usual container volume; a rename then fails with EXDEV or EBUSY) -- the stage is made
*inside* ``DIR`` (``DIR/.smoothcover.PID.XXXX.staging``) and, on success, the old entries are moved
aside into a hidden directory and the new ones renamed in (each rename within one filesystem).

A process killed with SIGKILL cannot clean up: every staging directory carries the pid of its
writer, and the next ``staged_dir`` on the same ``DIR`` removes those whose process is gone.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from mission.core.errors import OutputError

log = logging.getLogger(__name__)

_INNER = ".smoothcover"
"""Name prefix of staging and trash directories made inside the output directory."""

_TAGGED = re.compile(r"^\.(?P<name>.*)\.(?P<pid>\d+)\.[^.]+\.(?P<kind>staging|old)$")
_CANNOT_RENAME = (errno.EXDEV, errno.EBUSY, errno.EPERM, errno.EACCES, errno.ENOTSUP)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same directory, then rename."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs are ordinary files
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_replaceable(out_dir: str | Path, marker: str | None = None) -> Path:
    """The resolved ``out_dir``, or OutputError when ``staged_dir`` must not replace it.

    ``out_dir`` may be missing or empty; an existing non-empty directory is replaced only if it
    holds ``marker`` (e.g. ``report.json``: an earlier output of the same command), so a typo
    such as ``--out ~`` never deletes a directory of unrelated files.
    """
    out = Path(os.path.realpath(os.path.abspath(out_dir)))
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {str(out_dir)!r}: exists and is not a directory")
    if out.parent == out:
        raise OutputError(f"--out {str(out_dir)!r}: cannot replace the root directory")
    if marker is not None and out.is_dir():
        entries = [e for e in os.listdir(out) if not _is_ours(e)]
        if entries and marker not in entries:
            raise OutputError(f"--out {str(out_dir)!r}: exists, is not empty and holds no "
                              f"{marker} (not an earlier output): choose a new or empty "
                              "directory")
    return out


@contextlib.contextmanager
def staged_dir(out_dir: str | Path, *, marker: str | None = None) -> Iterator[Path]:
    """Yield an empty staging directory; on success it replaces ``out_dir`` as a whole, on any
    exception (KeyboardInterrupt included) it is deleted and ``out_dir`` is left as it was.

    Parameters
    ----------
    out_dir : the output directory (created if missing; its parents too).
    marker : a file name an existing non-empty ``out_dir`` must hold to be replaced
        (see ``check_replaceable``); None replaces any directory.

    Raises
    ------
    OutputError : ``out_dir`` is a file, the root, or a non-empty directory without ``marker``.
    OSError : the filesystem refused (permissions, full disk).
    """
    out = check_replaceable(out_dir, marker)
    out.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(out)
    cwd = Path(os.path.realpath(os.getcwd()))
    # out cannot be swapped when it is a mount point, or holds this process's working directory
    inside = out.is_dir() and (not _renamable(out) or cwd == out or out in cwd.parents)
    stage = _make_stage(out if inside else out.parent, _INNER if inside else f".{out.name}")
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    try:
        if inside:
            _swap_inside(stage, out)
        else:
            _swap_sibling(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def clean_stale(out_dir: str | Path) -> list[Path]:
    """Remove staging directories of ``out_dir`` whose writer process no longer runs (a
    SIGKILL'd plan); put back a previous output a killed swap had moved aside. Returns what was
    removed."""
    out = Path(out_dir)
    removed: list[Path] = []
    places = [(out.parent, f".{out.name}")]
    if out.is_dir():
        places.append((out, _INNER))
    for where, prefix in places:
        with contextlib.suppress(OSError):
            for entry in sorted(os.listdir(where)):
                m = _TAGGED.match(entry)
                if not m or f".{m['name']}" != prefix or _alive(int(m["pid"])):
                    continue
                path = where / entry
                if m["kind"] == "old" and where == out.parent and not out.exists():
                    os.rename(path, out)  # killed between the two renames of a swap
                    log.warning("restored %s from an interrupted swap", out)
                    continue
                shutil.rmtree(path, ignore_errors=True)
                removed.append(path)
                log.info("removed stale staging directory %s", path)
    return removed


# ---------------------------------------------------------------------------- internals
def _make_stage(where: Path, prefix: str, kind: str = "staging") -> Path:
    stage = Path(tempfile.mkdtemp(prefix=f"{prefix}.{os.getpid()}.", suffix=f".{kind}",
                                  dir=where))
    os.chmod(stage, 0o777 & ~_umask())
    return stage


def _swap_sibling(stage: Path, out: Path) -> None:
    """Rename ``stage`` to ``out``; an existing ``out`` is first renamed aside, then deleted."""
    if not out.exists():
        try:
            os.rename(stage, out)
            return
        except OSError as e:
            if e.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                raise
    old = Path(str(_make_stage(out.parent, f".{out.name}", "old")))
    os.rmdir(old)  # a unique name for the previous output
    try:
        os.rename(out, old)
    except OSError as e:
        if e.errno not in _CANNOT_RENAME:
            raise
        # out cannot move (a mount point after all): move the stage's files inside it
        inner = _make_stage(out, _INNER)
        _move_entries(stage, inner)
        shutil.rmtree(stage, ignore_errors=True)
        _swap_inside(inner, out)
        return
    try:
        os.rename(stage, out)
    except BaseException:
        os.rename(old, out)  # put the previous output back
        raise
    shutil.rmtree(old, ignore_errors=True)


def _swap_inside(stage: Path, out: Path) -> None:
    """``stage`` is inside ``out``: move out's other entries aside, the stage's entries in."""
    trash = _make_stage(out, _INNER, "old")
    for entry in os.listdir(out):
        if entry != stage.name and entry != trash.name and not _is_ours(entry):
            os.rename(out / entry, trash / entry)
    _move_entries(stage, out)
    shutil.rmtree(stage, ignore_errors=True)
    shutil.rmtree(trash, ignore_errors=True)


def _move_entries(src: Path, dst: Path) -> None:
    for entry in sorted(os.listdir(src)):
        try:
            os.rename(src / entry, dst / entry)
        except OSError as e:
            if e.errno != errno.EXDEV:
                raise
            shutil.move(str(src / entry), str(dst / entry))  # copies across filesystems


def _renamable(out: Path) -> bool:
    """Whether ``out`` can be renamed within its parent (same filesystem, not a mount)."""
    try:
        return not os.path.ismount(out) and os.stat(out).st_dev == os.stat(out.parent).st_dev
    except OSError:
        return False


def _is_ours(entry: str) -> bool:
    m = _TAGGED.match(entry)
    return bool(m) and f".{m['name']}" == _INNER


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's process
    except (OverflowError, ValueError):
        return False  # not a pid this system can have
    return True
