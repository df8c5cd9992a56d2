"""Reading a benchmark model's checkpoint: a ``torch.save`` dict with a ``format`` number
(the evaluator's, the generator's), refused with the file named when it is missing,
unreadable or of another format."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch


class CheckpointError(ValueError):
    """A checkpoint file that is missing, unreadable, or made for other inputs or settings."""


def read_checkpoint(path: str | os.PathLike, kind: str, format_: int, train_hint: str) -> dict[str, Any]:
    """The checkpoint dict of ``path`` on the CPU (tensors only: ``weights_only``); CheckpointError
    naming the file where there is none (``train_hint``: how to make one), where torch cannot
    read it as a ``kind`` checkpoint, or where its ``format`` is not ``format_``."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no checkpoint here; {train_hint}")
    try:
        saved = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises pickle, zip and runtime errors alike
        raise CheckpointError(f"{path}: cannot read it as {kind} checkpoint ({err})") from None
    found = saved.get("format") if isinstance(saved, dict) else type(saved).__name__
    if found != format_:
        raise CheckpointError(f"{path}: checkpoint format {found!r}; expected {format_}")
    return saved
