from __future__ import annotations

import pytest

from pipeline.store.atomic import atomic_dir, clean_stale


def test_error_inside_leaves_previous_output(tmp_path):
    target = tmp_path / "out"
    with atomic_dir(target, stage="test") as tmp:
        (tmp / "a.txt").write_text("first")
    with pytest.raises(RuntimeError), atomic_dir(target, stage="test") as tmp:
        (tmp / "a.txt").write_text("second")
        raise RuntimeError("stage failed")
    assert (target / "a.txt").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_death_between_renames_restores_old_output(tmp_path):
    target = tmp_path / "out"
    old = tmp_path / ".out.old-123"
    old.mkdir()
    (old / "a.txt").write_text("previous")
    clean_stale(target)
    assert (target / "a.txt").read_text() == "previous"
