"""What the release reads: each source's split folder, opened once, and its quality figures.

A source that cannot be read, or whose frame arrays or statics do not match the other
sources', is not released; `SourceInput.error` says why and `items` lists what it held
(its clips when the index can be read, else the folder itself) for rejects.parquet.
"""

from __future__ import annotations

import json
import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from pipeline.release.files import tree_sha256
from pipeline.store import StageReader
from pipeline.store.stage import FRAMES, OBJECTS, SEQUENCES, STATICS
from pipeline.store.tables import read_table

Layout = dict[str, tuple[int, ...]]


@dataclass
class SourceInput:
    name: str
    path: Path
    input_hash: str | None = None
    reader: StageReader | None = None
    rows: list[dict[str, Any]] = field(default_factory=list)
    objects: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    seq_statics: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (S, ...) by statics row
    statics_row: dict[str, int] = field(default_factory=dict)  # seq_id -> row in seq_statics
    shared_statics: dict[str, np.ndarray] = field(default_factory=dict)  # 'v_template/<subject>' -> array
    arrays: Layout = field(default_factory=dict)  # frame array -> trailing shape
    error: str | None = None
    items: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.error is None

    def static_layout(self) -> Layout:
        return {k: tuple(v.shape[1:]) for k, v in self.seq_statics.items()}


def open_source(name: str, path: str | os.PathLike) -> SourceInput:
    """Open data/split/<name>; on any failure the result carries the error instead."""
    src = SourceInput(name, Path(path))
    if not src.path.is_dir():
        src.error, src.items = f"{src.path}: no split output here; run split@{name} first", [name]
        return src
    src.input_hash = tree_sha256(src.path)
    where = src.path / SEQUENCES
    try:
        src.rows = read_table(where).to_pylist()
        src.items = [str(r["seq_id"]) for r in src.rows]
        where = src.path
        src.reader = StageReader(src.path)
        where = src.path / FRAMES
        frames = zarr.open_group(where, mode="r")
        src.arrays = {n: tuple(frames[n].shape[1:]) for n in src.reader.array_names}
        where = src.path / OBJECTS
        src.objects = src.reader.objects()
        where = src.path / STATICS
        _read_statics(src, src.reader.statics())
    except Exception as err:  # any unreadable part makes the whole source unreleasable
        src.reader = None
        src.error = f"{where}: cannot be read ({type(err).__name__}: {err})"
        src.items = src.items or [name]
    return src


def _read_statics(src: SourceInput, group: zarr.Group) -> None:
    ids = list(group.attrs.get("seq_ids", []))
    for name, arr in group.arrays():
        if ids:
            if arr.shape[:1] != (len(ids),):
                raise ValueError(f"{src.path / STATICS}: static '{name}' has shape {arr.shape}, "
                                 f"expected ({len(ids)}, ...) (one row per seq_ids entry)")
            src.seq_statics[name] = np.asarray(arr[...])
        else:
            src.shared_statics[name] = np.asarray(arr[...])
    src.statics_row = {s: i for i, s in enumerate(ids)}
    for gname, sub in group.groups():
        for key, arr in sub.arrays():
            src.shared_statics[f"{gname}/{key}"] = np.asarray(arr[...])


def reference_layout(layouts: dict[str, tuple[Layout, int]]) -> Layout:
    """source -> (its layout, its clips)  =>  the layout the most clips have (ties: the
    alphabetically first source's), which the release then requires of every source."""
    votes: Counter = Counter()
    first: dict[tuple, str] = {}
    for source in sorted(layouts):
        layout, clips = layouts[source]
        key = tuple(sorted(layout.items()))
        votes[key] += clips
        first.setdefault(key, source)
    if not votes:
        return {}
    best = min(votes, key=lambda k: (-votes[k], first[k]))
    return dict(best)


def layout_mismatch(found: Layout, want: Layout, what: str) -> str | None:
    """Why ``found`` is not ``want`` (missing, extra, other shapes), or None when equal."""
    if found == want:
        return None
    parts = []
    if missing := sorted(set(want) - set(found)):
        parts.append(f"missing {missing}")
    if extra := sorted(set(found) - set(want)):
        parts.append(f"extra {extra}")
    for n in sorted(set(found) & set(want)):
        if found[n] != want[n]:
            parts.append(f"'{n}' has trailing shape {found[n]}, expected {want[n]}")
    return f"{what} differ from the other sources': " + "; ".join(parts)


def load_quality(folder: str | os.PathLike, sources: list[str]) -> tuple[dict[str, dict | None], list[str]]:
    """source -> its quality figures (metrics/quality/<source>.json) or None; and notes on
    what was absent or unreadable."""
    out: dict[str, dict | None] = {}
    notes = []
    for source in sources:
        path = Path(folder) / f"{source}.json"
        out[source] = None
        if not path.exists():
            notes.append(f"{path}: absent, no quality figures for {source}")
            continue
        try:
            doc = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as err:
            notes.append(f"{path}: not readable JSON ({err}); quality figures of {source} left out")
            continue
        if not isinstance(doc, dict):
            notes.append(f"{path}: expected a JSON object with keys raw/corrected/augmented, "
                         f"found {type(doc).__name__}; left out")
            continue
        out[source] = doc
    return out, notes
