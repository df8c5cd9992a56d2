"""Which folders a stage may write into (and so replace when it commits).

A stage replaces its output folder whole (`pipeline.store.atomic`), so the folder must be
one it may lose: absent, empty, or a previous output of the same stage and source (its
``manifest.json`` says so). With ``force`` it may also replace the output of another stage
or source of this toolkit, never a folder of other files, nor a file. The output may not be,
lie inside, or contain one of the stage's inputs (symlinks resolved).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

from pipeline.store.errors import OutputDirError

MANIFEST = "manifest.json"


def output_owner(folder: str | os.PathLike) -> tuple[str, str] | None:
    """(stage, source) that ``folder``'s manifest.json names, or None when it has none of ours."""
    path = Path(folder) / MANIFEST
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(data, dict):
        return None
    stage, source = data.get("stage"), data.get("source")
    if not isinstance(stage, str) or not isinstance(source, str) or not stage:
        return None
    return stage, source


def _label(stage: str, source: str) -> str:
    return f"{stage} {source}" if source else stage


def check_output_dir(
    out: str | os.PathLike,
    stage: str,
    source: str = "",
    *,
    inputs: Iterable[str | os.PathLike] = (),
    force: bool = False,
) -> None:
    """Raise `OutputDirError` unless ``stage`` (for ``source``) may replace ``out``.

    ``inputs`` are the folders (or files) the stage reads; ``force`` allows replacing a
    previous output of another stage or source.
    """
    out = Path(out)
    where = out.resolve()
    for given in inputs:
        inp = Path(given).resolve()
        if where == inp:
            raise OutputDirError(f"{out}: the output folder is the stage's input {given}; writing it would "
                                 "delete what the stage reads. Choose another output folder (--out)")
        if where.is_relative_to(inp):
            raise OutputDirError(f"{out}: the output folder lies inside the stage's input {given}; choose an "
                                 "output folder outside it (--out)")
        if inp.is_relative_to(where):
            raise OutputDirError(f"{out}: the output folder contains the stage's input {given}; replacing it "
                                 "would delete the input. Choose another output folder (--out)")
    if not out.exists() and not out.is_symlink():
        return
    if not out.is_dir():
        raise OutputDirError(f"{out}: is a file, not a folder; a stage writes a folder here and will not "
                             "replace a file. Move the file away or choose another output folder (--out)")
    if not any(out.iterdir()):
        return
    owner = output_owner(out)
    if owner is None:
        raise OutputDirError(f"{out}: the folder holds files that no stage of this toolkit wrote (no "
                             f"{MANIFEST} naming a stage and source); nothing was changed. Choose a new or "
                             "empty output folder (--out); --force does not replace such a folder")
    if owner == (stage, source) or force:
        return
    raise OutputDirError(f"{out}: holds the output of {_label(*owner)}, not of {_label(stage, source)}; "
                         "nothing was changed. Pass --force to replace it, or choose another output "
                         "folder (--out)")
