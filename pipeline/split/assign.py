"""Train/test (and optional val) membership of every clip, per task.

A clip's split follows from a hash of (seed, task, the id of its group), never from the
other clips: ``u = sha256(f"{seed}:{task}:{group}")`` read as a number in [0, 1) goes to
``test`` when ``u < test_ratio``, to ``val`` when ``u < test_ratio + val_ratio``, else
to ``train``. Adding or removing clips therefore never moves another clip, and each
source's test share is ``test_ratio`` in expectation (not exactly: an exact count per
source would move clips whenever one is added).

A group is a captured clip with every augmented clip descending from it (``parent_id``
chains), so an augmentation always lands in its parent's split. By task:
- t2i, p2f: random, test ratio 1/10 (9:1); a2i uses exactly the t2i split (the paper: "the
  same data split ... as the text-to-interaction task");
- h2o: random, test ratio 1/11 (10:1);
- o2h: object-disjoint: a group is ``test`` when any of its clips has a held-out object of
  its source, else ``train`` (``val`` drawn from train by the hash when asked);
- with ``official_test`` (a list of clip names, e.g. InterAct's ``test_seq.txt``), a group
  is ``test`` when any of its clips is named there, else ``train``/``val`` as above.
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from schemas.split import PAPER_O2H_TEST_OBJECTS, TASKS, TEST_RATIOS

SPLIT_OF_TASK = {"a2i": "t2i"}  # tasks that share another task's split exactly
SPLITS = ("train", "val", "test")


@dataclass(frozen=True)
class Clip:
    seq_id: str  # '<source>/<native name>'
    source: str
    object: str
    parent_id: str | None = None  # the clip an augmented clip was made from
    official_name: str | None = None  # the clip's name in the official InterAct release

    @property
    def native_name(self) -> str:
        return self.seq_id.split("/", 1)[1] if "/" in self.seq_id else self.seq_id


def object_key(name: str) -> str:
    """Object names compared case- and punctuation-blind ('soccer_ball' == 'SoccerBall')."""
    return re.sub(r"[^0-9a-z]", "", str(name).lower())


def unit_hash(seed: int, task: str, key: str) -> float:
    """sha256(f'{seed}:{task}:{key}') as a number in [0, 1) (its first 8 bytes / 2**64)."""
    digest = hashlib.sha256(f"{seed}:{task}:{key}".encode()).digest()
    return int.from_bytes(digest[:8], "big") / 2.0**64


def as_clips(clips: Any) -> list[Clip]:
    """Clips from a pyarrow Table, a pandas DataFrame, or an iterable of mappings or
    (seq_id, source, object[, parent_id]) tuples."""
    if hasattr(clips, "to_pylist"):
        clips = clips.to_pylist()
    elif hasattr(clips, "to_dict") and hasattr(clips, "columns"):
        clips = clips.to_dict("records")
    out = []
    for i, c in enumerate(clips):
        if isinstance(c, Clip):
            out.append(c)
            continue
        if isinstance(c, Mapping):
            missing = [k for k in ("seq_id", "source", "object") if k not in c]
            if missing:
                raise ValueError(f"clip {i}: missing field(s) {missing}; expected seq_id, source, object[, parent_id]")
            row = (c["seq_id"], c["source"], c["object"], c.get("parent_id"), c.get("official_name"))
        else:
            row = tuple(c)
            if len(row) not in (3, 4):
                raise ValueError(f"clip {i}: expected (seq_id, source, object[, parent_id]), found {c!r}")
            row = row + (None,) * (5 - len(row))
        parent, official = (None if v is None or v != v or v == "" else str(v) for v in row[3:5])  # NaN, '' -> None
        out.append(Clip(str(row[0]), str(row[1]), str(row[2]), parent, official))
    return out


def group_roots(clips: Sequence[Clip]) -> dict[str, str]:
    """seq_id -> the id of its group: the first ancestor (by ``parent_id``) that is not
    itself augmented, or the last id the chain names when that one is not in ``clips``."""
    by_id: dict[str, Clip] = {}
    for c in clips:
        if c.seq_id in by_id:
            raise ValueError(f"seq_id {c.seq_id!r} appears twice; expected unique clip ids")
        by_id[c.seq_id] = c
    roots: dict[str, str] = {}
    for c in clips:
        seen, cur = [c.seq_id], c
        while cur.parent_id is not None:
            if cur.parent_id in seen:
                raise ValueError(f"parent_id cycle through {seen + [cur.parent_id]}")
            seen.append(cur.parent_id)
            if cur.parent_id not in by_id:
                break
            cur = by_id[cur.parent_id]
        roots[c.seq_id] = seen[-1]
    return roots


def read_official_list(path: str | os.PathLike) -> list[str]:
    """Clip names, one a line (blank lines skipped), as in InterAct's ``test_seq.txt``."""
    return [ln.strip() for ln in Path(path).read_text(encoding="utf-8").splitlines() if ln.strip()]


def _names(clip: Clip) -> set[str]:
    # An entry with a '/' names a seq_id; one without the native or the official clip name.
    return {clip.seq_id, clip.native_name} | ({clip.official_name} if clip.official_name else set())


def _listed(clip: Clip, names: set[str]) -> bool:
    return bool(_names(clip) & names)


def assign_splits(clips: Any, task: str, seed: int = 0, ratios: Mapping[str, float] | None = None,
                  held_out_objects: Mapping[str, Iterable[str]] | None = None,
                  official_test: Iterable[str] | None = None, val_ratio: float = 0.0) -> dict[str, str]:
    """seq_id -> 'train' | 'val' | 'test' for every clip (see the module docstring).

    ``ratios``: test share per task, overriding `TEST_RATIOS`; ``held_out_objects``: o2h
    test objects per source (default `PAPER_O2H_TEST_OBJECTS`; a source not named keeps
    all its clips out of test); ``official_test``: clip names whose groups are the test
    split (t2i, a2i, h2o, p2f); ``val_ratio``: share of non-test groups drawn into ``val``.
    """
    if task not in TASKS:
        raise ValueError(f"task {task!r}: expected one of {TASKS}")
    ratios = {**TEST_RATIOS, **(ratios or {})}
    split_task = SPLIT_OF_TASK.get(task, task)
    test_ratio = 0.0 if task == "o2h" else float(ratios[split_task])
    if not 0.0 <= test_ratio <= 1.0 or not 0.0 <= val_ratio <= 1.0 - test_ratio:
        raise ValueError(f"ratios: expected 0 <= test ({test_ratio}) and 0 <= val ({val_ratio}) "
                         "with test + val <= 1")
    clips = as_clips(clips)
    roots = group_roots(clips)
    forced_test: set[str] = set()
    if task == "o2h":
        held = PAPER_O2H_TEST_OBJECTS if held_out_objects is None else held_out_objects
        keys = {src: {object_key(o) for o in objs} for src, objs in held.items()}
        forced_test = {roots[c.seq_id] for c in clips if object_key(c.object) in keys.get(c.source, ())}
    elif official_test is not None:
        names = set(official_test)
        forced_test = {roots[c.seq_id] for c in clips if _listed(c, names)}
        # a listed parent that is not among the clips (filtered out) still takes its augmentations along
        forced_test |= {r for r in set(roots.values()) if r in names or r.split("/", 1)[-1] in names}
        test_ratio = 0.0
    out = {}
    for c in clips:
        root = roots[c.seq_id]
        if root in forced_test:
            out[c.seq_id] = "test"
            continue
        u = unit_hash(seed, split_task, root)
        out[c.seq_id] = "test" if u < test_ratio else "val" if u < test_ratio + val_ratio else "train"
    return out


def unmatched_official(clips: Any, official_test: Iterable[str]) -> list[str]:
    """Names of ``official_test`` that match no clip (report them: a cut or naming mismatch)."""
    clips = as_clips(clips)
    known = set().union(*(_names(c) for c in clips)) if clips else set()
    return sorted(set(official_test) - known)


def unmatched_held_out(clips: Any, held_out_objects: Mapping[str, Iterable[str]] | None = None) -> dict[str, list[str]]:
    """source -> its held-out objects that no clip of that source has (sources with clips only)."""
    held = PAPER_O2H_TEST_OBJECTS if held_out_objects is None else held_out_objects
    have: dict[str, set[str]] = {}
    for c in as_clips(clips):
        have.setdefault(c.source, set()).add(object_key(c.object))
    return {src: sorted(o for o in objs if object_key(o) not in have[src])
            for src, objs in held.items() if src in have and any(object_key(o) not in have[src] for o in objs)}


def split_counts(clips: Any, splits: Mapping[str, str]) -> dict[str, dict[str, int]]:
    """source -> split -> number of clips."""
    out: dict[str, dict[str, int]] = {}
    for c in as_clips(clips):
        per = out.setdefault(c.source, {s: 0 for s in SPLITS})
        per[splits[c.seq_id]] += 1
    return out


def split_columns(clips: Any, seed: int = 0, ratios: Mapping[str, float] | None = None,
                  held_out_objects: Mapping[str, Iterable[str]] | None = None,
                  official_test: Iterable[str] | None = None, val_ratio: float = 0.0) -> dict[str, dict[str, str]]:
    """seq_id -> {'split_<task>': 'train' | 'val' | 'test'} for every task of `TASKS`
    (`assign_splits` per task with the same arguments)."""
    clips = as_clips(clips)
    official = None if official_test is None else list(official_test)
    per_task = {task: assign_splits(clips, task, seed, ratios, held_out_objects, official, val_ratio)
                for task in TASKS}
    return {c.seq_id: {f"split_{task}": per_task[task][c.seq_id] for task in TASKS} for c in clips}
