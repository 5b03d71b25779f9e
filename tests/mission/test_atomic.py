"""Atomic outputs: all or nothing."""

from __future__ import annotations

import pytest

from mission.atomic import staged_dir, write_text_atomic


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
