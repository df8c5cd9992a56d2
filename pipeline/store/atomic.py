"""Atomic directory output: build in a temporary sibling, then rename into place.

A stage killed mid-write leaves either the previous output intact or no output, never a
partial one: the temporary folder is invisible to readers (it has another name) and the
final step is a rename on the same filesystem.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

TMP_MARK = ".tmp-"
OLD_MARK = ".old-"


def _siblings(target: Path, mark: str) -> list[Path]:
    return sorted(target.parent.glob(f".{target.name}{mark}*"))


def clean_stale(target: Path) -> None:
    """Remove temporary folders that an earlier killed run left beside ``target``.

    A leftover ``.old-`` folder means a run died between its two renames; if ``target``
    itself is missing then, the old output is restored rather than lost.
    """
    for tmp in _siblings(target, TMP_MARK):
        shutil.rmtree(tmp, ignore_errors=True)
    for old in _siblings(target, OLD_MARK):
        if not target.exists():
            os.replace(old, target)
        else:
            shutil.rmtree(old, ignore_errors=True)


@contextmanager
def atomic_dir(target: str | os.PathLike) -> Iterator[Path]:
    """Yield a fresh temporary folder; on success it replaces ``target``, on error it is removed."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(target)
    tmp = target.parent / f".{target.name}{TMP_MARK}{os.getpid()}"
    tmp.mkdir()
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = target.parent / f".{target.name}{OLD_MARK}{os.getpid()}"
    if target.exists():
        os.replace(target, old)
    os.replace(tmp, target)
    shutil.rmtree(old, ignore_errors=True)
