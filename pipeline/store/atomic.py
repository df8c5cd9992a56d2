"""Atomic directory output: build in a temporary sibling, then rename into place.

A stage killed mid-write leaves either the previous output intact or no output, never a
partial one: the temporary folder is invisible to readers (it has another name) and the
final step is a rename on the same filesystem. Only a folder the stage may replace is
replaced (`pipeline.store.output.check_output_dir`, checked before the temporary folder is
made); a committed folder always carries a ``manifest.json`` naming its stage and source.
A write that fails for want of space (a full disk, a quota, a file size limit) becomes an
`OutputWriteError` naming the output folder.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from pipeline.store.errors import DISK_FULL_ERRNOS, OutputWriteError
from pipeline.store.output import MANIFEST, check_output_dir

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
def atomic_dir(
    target: str | os.PathLike,
    *,
    stage: str,
    source: str = "",
    inputs: Iterable[str | os.PathLike] = (),
    force: bool = False,
) -> Iterator[Path]:
    """Yield a fresh temporary folder; on success it replaces ``target``, on error it is removed.

    ``target`` must be a folder ``stage`` (for ``source``) may replace (`check_output_dir`:
    ``inputs`` are what it reads, ``force`` allows another stage's output). Where the body
    writes no manifest.json, a minimal one naming stage and source marks the folder as ours.
    """
    target = Path(target)
    check_output_dir(target, stage, source, inputs=inputs, force=force)
    target.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(target)
    tmp = target.parent / f".{target.name}{TMP_MARK}{os.getpid()}"
    tmp.mkdir()
    try:
        yield tmp
        if not (tmp / MANIFEST).exists():
            (tmp / MANIFEST).write_text(json.dumps({"source": source, "stage": stage}, indent=2) + "\n")
    except BaseException as err:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(err, OSError) and err.errno in DISK_FULL_ERRNOS:
            where = f" ({err.filename})" if err.filename else ""
            raise OutputWriteError(str(target), f"{err.strerror or err}{where}", target.exists()) from err
        raise
    old = target.parent / f".{target.name}{OLD_MARK}{os.getpid()}"
    if target.exists():
        os.replace(target, old)
    os.replace(tmp, target)
    if old.is_symlink():  # --out was a link: the folder it points at is left alone
        old.unlink()
    else:
        shutil.rmtree(old, ignore_errors=True)
