"""Atomic outputs: all or nothing."""

from __future__ import annotations

import pytest

from mission.core.atomic import staged_dir, write_text_atomic


def test_staged_dir_success_moves_files(tmp_path):
    out = tmp_path / "out"
    with staged_dir(out) as stage:
        (stage / "a.txt").write_text("A")
        (stage / "sub").mkdir()
        (stage / "sub" / "b.txt").write_text("B")
        assert not out.exists()
    assert (out / "a.txt").read_text() == "A" and (out / "sub" / "b.txt").read_text() == "B"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_staged_dir_failure_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError), staged_dir(out) as stage:
        (stage / "a.txt").write_text("A")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_write_text_atomic_replaces(tmp_path):
    p = tmp_path / "x.json"
    write_text_atomic(p, "1")
    write_text_atomic(p, "2")
    assert p.read_text() == "2" and len(list(tmp_path.iterdir())) == 1


def test_files_get_ordinary_permissions(tmp_path):
    import os
    import stat

    p = tmp_path / "r.json"
    write_text_atomic(p, "{}")
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask


# --------------------------------------------------------------- the directory as a whole
def _tree(d):
    return {str(p.relative_to(d)): p.read_text() for p in sorted(d.rglob("*")) if p.is_file()}


def test_staged_dir_replaces_the_whole_directory(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").write_text("old")
    (out / "map.png").write_text("old figure")
    with staged_dir(out, marker="report.json") as stage:
        (stage / "report.json").write_text("new")
    assert _tree(out) == {"report.json": "new"}  # no file of the earlier output survives
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_failure_half_way_keeps_the_previous_output_untouched(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").write_text("old report")
    (out / "trajectory.csv").write_text("old trajectory")
    before = _tree(out)
    with pytest.raises(OSError), staged_dir(out, marker="report.json") as stage:
        (stage / "report.json").write_text("new")
        (stage / "path.csv").write_text("new")
        raise OSError(28, "No space left on device")
    assert _tree(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_interrupt_leaves_no_stage(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt), staged_dir(out) as stage:
        (stage / "a").write_text("A")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_a_directory_of_other_files_is_refused(tmp_path):
    from mission.core.errors import MissionError

    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("precious")
    with pytest.raises(MissionError, match=r"holds no report.json"), \
            staged_dir(home, marker="report.json"):
        pass
    assert _tree(home) == {"thesis.tex": "precious"}
    with pytest.raises(MissionError, match="not a directory"), \
            staged_dir(home / "thesis.tex"):
        pass


def _fake_mount(monkeypatch, out):
    """Make ``out`` behave like a mount point: a rename with one side inside it and the other
    outside fails with EXDEV, and renaming ``out`` itself with EBUSY."""
    import errno
    import os

    real = os.rename
    root = os.path.realpath(out)

    def inside(p):
        p = os.path.realpath(p)
        return p == root or p.startswith(root + os.sep)

    def rename(src, dst, *a, **kw):
        if os.path.realpath(src) == root:
            raise OSError(errno.EBUSY, "Device or resource busy", str(src))
        if inside(src) != inside(dst):
            raise OSError(errno.EXDEV, "Invalid cross-device link", str(src), None, str(dst))
        return real(src, dst, *a, **kw)

    monkeypatch.setattr(os, "rename", rename)
    monkeypatch.setattr(os, "replace", rename)


@pytest.mark.parametrize("detected", [True, False], ids=["detected", "rename-fails"])
def test_cross_device_output_is_staged_inside(tmp_path, monkeypatch, detected):
    import mission.core.atomic as atomic

    out = tmp_path / "mnt"
    out.mkdir()
    (out / "report.json").write_text("old")
    (out / "map.png").write_text("old figure")
    _fake_mount(monkeypatch, out)
    if detected:  # st_dev differs: staged inside from the start
        monkeypatch.setattr(atomic, "_renamable", lambda p: False)
    seen = {}
    with staged_dir(out, marker="report.json") as stage:
        seen["stage_parent"] = stage.parent
        (stage / "report.json").write_text("new")
        (stage / "sub").mkdir()
        (stage / "sub" / "x.txt").write_text("x")
    assert seen["stage_parent"] == (out if detected else tmp_path)
    assert _tree(out) == {"report.json": "new", "sub/x.txt": "x"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mnt"]
    assert sorted(p.name for p in out.iterdir()) == ["report.json", "sub"]


def test_cross_device_failure_keeps_the_previous_output(tmp_path, monkeypatch):
    import mission.core.atomic as atomic

    out = tmp_path / "mnt"
    out.mkdir()
    (out / "report.json").write_text("old")
    _fake_mount(monkeypatch, out)
    monkeypatch.setattr(atomic, "_renamable", lambda p: False)
    with pytest.raises(RuntimeError), staged_dir(out, marker="report.json") as stage:
        (stage / "report.json").write_text("new")
        raise RuntimeError("half-way")
    assert sorted(p.name for p in out.iterdir()) == ["report.json"]
    assert (out / "report.json").read_text() == "old"


_KILLED_WRITER = """
import os, signal, sys
from mission.core.atomic import staged_dir
with staged_dir(sys.argv[1]) as stage:
    (stage / "report.json").write_text("half")
    os.kill(os.getpid(), signal.SIGKILL)
"""


def test_a_killed_writer_leaves_a_stage_the_next_run_removes(tmp_path):
    import os
    import subprocess
    import sys

    out = tmp_path / "out"
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__)))))
    env = dict(os.environ, PYTHONPATH=root)
    r = subprocess.run([sys.executable, "-c", _KILLED_WRITER, str(out)], env=env, timeout=60)
    assert r.returncode == -9
    left = [p.name for p in tmp_path.iterdir()]
    assert len(left) == 1 and left[0].startswith(".out.") and left[0].endswith(".staging")
    with staged_dir(out) as stage:
        (stage / "report.json").write_text("whole")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert _tree(out) == {"report.json": "whole"}


def test_a_live_writers_stage_is_kept_and_a_killed_swap_is_undone(tmp_path):
    import os
    import subprocess
    import sys

    from mission.core.atomic import clean_stale

    out = tmp_path / "out"
    mine = tmp_path / f".out.{os.getpid()}.abc.staging"  # a concurrent writer (alive)
    mine.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, timeout=60).stdout.strip()
    aside = tmp_path / f".out.{dead}.xyz.old"  # killed after moving out aside
    aside.mkdir()
    (aside / "report.json").write_text("previous")
    assert clean_stale(out) == []
    assert mine.is_dir() and (out / "report.json").read_text() == "previous"


def test_out_that_holds_the_working_directory_is_replaced_in_place(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").write_text("old")
    (out / "old.png").write_text("x")
    monkeypatch.chdir(out)
    with staged_dir(".", marker="report.json") as stage:
        (stage / "report.json").write_text("new")
    assert _tree(out) == {"report.json": "new"}
    assert (tmp_path / "out").samefile(".")  # the working directory still exists
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
