"""Which texts belong to which clip: user annotations, source texts, the synthetic
fixture's own texts, and inheritance by augmented clips.

Clip rows (dicts of a stage index) carry what the align stage wrote: ``sequence`` (the
parent seq_id), ``clip_start`` / ``clip_stop`` (30 fps frames within the sequence; until
align writes ``clip_stop`` it is ``clip_start + n_frames``) and ``segment``
(``"<file>:<line>"`` of the annotation line the clip was cut from, ``""`` for even cuts).

Order of a clip's texts: user annotations (``user`` for InterAct ``text#start#end`` CSV,
``humanml3d`` for HumanML3D text files), then the source's own texts (``source``: the
``text`` column of the ingest rows, e.g. OMOMO's JSON), then the synthetic fixture's texts
(``synthetic``). A text already present (same string) is not repeated. An augmented clip
(``parent_id`` naming a clip of the same index) gets exactly its parent's texts.

Annotation files map to clips so: a line with a time range attaches to the clip whose
``segment`` names it (or, failing that, the clip of the file's sequence cut at the same
frames, within one frame); a whole-sequence line (``0.0#0.0``) attaches to the clip whose
native name is the file's stem, else to every clip of the sequence whose native name is the
stem, else to the clips whose ``official_name`` (align's column: the clip's name in the
official InterAct release, ``<sequence>_<first frame>``, see
`pipeline.motion.clips.official_clip_name`) is the stem - so InterAct's per-clip text files
attach without renaming. A line that reaches no clip is an `AnnotationIssue`, never dropped
silently.
"""

from __future__ import annotations

import os
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline.text.annotations import (
    AnnotationIssue,
    Annotations,
    TextRecord,
    annotation_files,
    read_path,
)

ORIGINS = ("user", "humanml3d", "source", "synthetic")
ORIGIN_OF_FORMAT = {"interact": "user", "humanml3d": "humanml3d"}


@dataclass(frozen=True)
class ClipText:
    """One text of a clip and where it came from."""

    text: str
    origin: str  # one of ORIGINS
    file: str = ""
    line: int = 0  # 1-based line in ``file``; 0 when the text is not from a line of a file
    tokens: tuple[tuple[str, str], ...] = ()


def native_name(seq_id: str) -> str:
    """'behave/Date03_Sub03_boxlarge_hand_0' -> 'Date03_Sub03_boxlarge_hand_0'."""
    return seq_id.split("/", 1)[1] if "/" in seq_id else seq_id


def clip_range(row: Mapping[str, Any]) -> tuple[int, int]:
    """(clip_start, clip_stop) of a clip row in 30 fps frames of its sequence."""
    start = int(row.get("clip_start") or 0)
    stop = row.get("clip_stop")
    return start, int(stop) if stop is not None else start + int(row["n_frames"])


def is_augmented(row: Mapping[str, Any]) -> bool:
    parent = row.get("parent_id")
    return row.get("origin") == "augmented" and isinstance(parent, str) and parent != ""


def inheriting(rows: Sequence[Mapping[str, Any]]) -> set[str]:
    """seq_ids of the augmented rows whose parent is among ``rows`` (they take its texts)."""
    ids = {r["seq_id"] for r in rows}
    return {r["seq_id"] for r in rows if is_augmented(r) and r["parent_id"] in ids}


def read_annotations(path: str | os.PathLike) -> tuple[Annotations, dict[str, str]]:
    """Every line of every annotation file under ``path`` (`read_path`), and file -> its format."""
    out = Annotations()
    for found in read_path(path).values():
        out.extend(found)
    formats = {str(f): fmt for f, fmt in annotation_files(path)}
    return out, formats


def _norm(file: str) -> str:
    return os.path.normpath(os.path.abspath(file))


def parse_segment(segment: str) -> tuple[str, int] | None:
    """``"<file>:<line>"`` -> (file, line); None for ``""`` or a value without a line number."""
    file, sep, line = str(segment or "").rpartition(":")
    if not sep or not file or not line.isdigit():
        return None
    return file, int(line)


def user_texts(rows: Sequence[Mapping[str, Any]], annotations: Annotations, formats: Mapping[str, str],
               fps: float = 30.0) -> tuple[dict[str, list[ClipText]], list[AnnotationIssue]]:
    """seq_id -> its user texts (in file, line order), and the lines that reached no clip.

    Augmented rows with their parent present are left out here (they inherit, see `clip_texts`)."""
    skip = inheriting(rows)
    captured = [r for r in rows if r["seq_id"] not in skip]
    by_segment: dict[tuple[str, int], list[str]] = defaultdict(list)
    by_name_line: dict[tuple[str, int], list[str]] = defaultdict(list)
    for r in captured:
        seg = parse_segment(r.get("segment") or "")
        if seg is not None:
            by_segment[(_norm(seg[0]), seg[1])].append(r["seq_id"])
            by_name_line[(Path(seg[0]).name, seg[1])].append(r["seq_id"])
    clip_by_name = {native_name(r["seq_id"]): r["seq_id"] for r in captured}
    clips_by_official: dict[str, list[str]] = defaultdict(list)
    for r in captured:
        if r.get("official_name"):
            clips_by_official[str(r["official_name"])].append(r["seq_id"])
    clips_of_seq: dict[str, list[Mapping[str, Any]]] = defaultdict(list)
    for r in captured:
        clips_of_seq[native_name(str(r.get("sequence") or r["seq_id"]))].append(r)
    names = [Path(f).name for f in formats]
    unique_names = {n for n in names if names.count(n) == 1}

    out: dict[str, list[ClipText]] = defaultdict(list)
    issues: list[AnnotationIssue] = []
    for rec in annotations.records:
        fmt = formats.get(rec.file, "interact")
        stem = Path(rec.file).stem
        targets = _targets(rec, stem, fps, by_segment, by_name_line, unique_names, clip_by_name, clips_of_seq,
                           clips_by_official)
        if isinstance(targets, str):
            issues.append(AnnotationIssue(rec.file, rec.line, targets))
            continue
        for sid in targets:
            out[sid].append(ClipText(rec.text, ORIGIN_OF_FORMAT[fmt], rec.file, rec.line, rec.tokens))
    return dict(out), issues


def _targets(rec: TextRecord, stem: str, fps: float, by_segment, by_name_line, unique_names, clip_by_name,
             clips_of_seq, clips_by_official) -> list[str] | str:
    """The clips a record attaches to, or why it attaches to none."""
    seq_clips = clips_of_seq.get(stem, [])
    if rec.whole:
        if stem in clip_by_name:
            return [clip_by_name[stem]]
        if seq_clips:
            return sorted(r["seq_id"] for r in seq_clips)
        if stem in clips_by_official:
            return sorted(clips_by_official[stem])
        return (f"whole-sequence text: file name {stem!r} names no clip or sequence of this source "
                "(nor the official InterAct name <sequence>_<first frame> of a clip cut here)")
    hit = by_segment.get((_norm(rec.file), rec.line))
    if not hit and Path(rec.file).name in unique_names:
        hit = by_name_line.get((Path(rec.file).name, rec.line))
    if hit:
        return sorted(hit)
    a, b = round(rec.start * fps), round(rec.end * fps)
    same = [r["seq_id"] for r in seq_clips
            if abs(clip_range(r)[0] - a) <= 1 and abs(clip_range(r)[1] - b) <= 1]
    if same:
        return sorted(same)
    if not seq_clips:
        return f"segment [{rec.start}, {rec.end}] s: file name {stem!r} names no sequence of this source"
    last = max(clip_range(r)[1] for r in seq_clips) / fps
    where = (f"outside the sequence's clips (they end at {last:.3f} s)" if rec.end > last + 1.0 / fps
             else "no clip was cut at it (align rejected it, or ran without these annotations)")
    return f"segment [{rec.start}, {rec.end}] s (frames {a}-{b}) matches no clip: {where}"


def source_texts(row: Mapping[str, Any]) -> list[ClipText]:
    """The texts the source itself ships for the clip (the index's ``text`` column)."""
    return [ClipText(str(t), "source") for t in (row.get("text") or []) if str(t).strip()]


def _truth_files(root: Path, file: str) -> tuple[str, str]:
    """(path of a row's native file relative to the source root, the '#...' tag after it)."""
    path, _, tag = str(file).partition("#")
    try:
        rel = os.path.relpath(os.path.abspath(path), os.path.abspath(root))
    except ValueError:  # another drive (Windows)
        rel = path
    return Path(rel).as_posix(), tag


def match_truth(rows: Sequence[Mapping[str, Any]], truth: Sequence[Mapping[str, Any]],
                root: str | os.PathLike) -> dict[str, Mapping[str, Any]]:
    """seq_id -> the synthetic fixture's truth row of the clip, for captured rows whose
    native file (``file`` column, relative to the source ``root``) is one of a truth clip's
    ``files``.

    Where several truth clips share that file (one array file for all CHAIRS clips, one
    joblib dump for many OMOMO clips), the one whose ``clip_name`` is the row's ``#tag`` or
    the native name of its sequence is taken; a row that still matches none or several
    has no truth."""
    root = Path(root)
    by_file: dict[str, list[Mapping[str, Any]]] = defaultdict(list)
    for t in truth:
        for f in t.get("files") or []:
            by_file[Path(f).as_posix()].append(t)
    out: dict[str, Mapping[str, Any]] = {}
    skip = inheriting(rows)
    for r in rows:
        if r["seq_id"] in skip or not r.get("file"):
            continue
        rel, tag = _truth_files(root, r["file"])
        cands = by_file.get(rel, [])
        if len(cands) > 1:
            seq_name = native_name(str(r.get("sequence") or r["seq_id"]))
            cands = [t for t in cands if t.get("clip_name") in (tag, seq_name)]
        if len(cands) == 1:
            out[r["seq_id"]] = cands[0]
    return out


def synthetic_texts(rows: Sequence[Mapping[str, Any]], truth: Sequence[Mapping[str, Any]],
                    root: str | os.PathLike) -> dict[str, list[ClipText]]:
    """seq_id -> the synthetic fixture's own texts (the ``text`` of its `match_truth` row)."""
    return {sid: [ClipText(str(x), "synthetic") for x in t.get("text") or [] if str(x).strip()]
            for sid, t in match_truth(rows, truth, root).items()}


def clip_texts(rows: Sequence[Mapping[str, Any]], *sources: Mapping[str, Iterable[ClipText]]
               ) -> tuple[dict[str, list[ClipText]], int]:
    """seq_id -> the clip's texts from ``sources`` in the order given (first occurrence of a
    string kept), with augmented clips taking their parent's; and how many repeats were left out.

    An augmented clip whose parent is not in ``rows`` (the parent was filtered out) is
    treated as captured: it carries its parent's columns (segment, sequence, text)."""
    skip = inheriting(rows)
    out: dict[str, list[ClipText]] = {}
    repeats = 0
    for r in rows:
        sid = r["seq_id"]
        if sid in skip:
            continue
        seen: set[str] = set()
        texts = []
        for src in sources:
            for t in src.get(sid, []):
                if t.text in seen:
                    repeats += 1
                    continue
                seen.add(t.text)
                texts.append(t)
        out[sid] = texts
    parents = {r["seq_id"]: r.get("parent_id") for r in rows}
    for r in rows:
        sid = r["seq_id"]
        if sid in out:
            continue
        root, chain = sid, {sid}
        while root not in out:
            root = parents[root]
            if root in chain:
                raise ValueError(f"parent_id cycle through {sorted(chain)}")
            chain.add(root)
        out[sid] = list(out[root])
    return out, repeats
