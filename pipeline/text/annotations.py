"""Readers for human text annotations: InterAct ``text#start#end`` and HumanML3D
``caption#word/POS ...#start#end`` lines.

Times are seconds from the start of the sequence (or clip) the file belongs to;
``0.0#0.0`` means the whole of it. A malformed line (too few ``#`` fields, a time that is
not a number, ``end < start``, a range outside the sequence when its duration is given,
empty text) becomes an `AnnotationIssue` naming the file and line, and is skipped. Every
other line becomes a `TextRecord` whose text is the line's text field byte for byte; only
the line ending (``\\n``, ``\\r\\n`` or a lone ``\\r``) is removed. InterAct's per-clip
``text.txt`` files end their lines with a lone ``\\r`` (``process/process_text.py`` writes
``'%s#%s#%s#%s\\r'`` per text; its loader reads them in universal-newline mode).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

FORMATS = ("interact", "humanml3d")
# File suffix -> format, where a path holds annotation files of either kind.
SUFFIX_FORMATS = {".csv": "interact", ".txt": "humanml3d"}
# Fields after the text: InterAct start, end; HumanML3D tokens, start, end.
_TRAILING_FIELDS = {"interact": 2, "humanml3d": 3}
# Line endings: \n, \r\n, and the lone \r of InterAct's text.txt files.
_LINE_END_BYTES = re.compile(rb"\r\n|\n|\r")
# One frame at 30 fps: annotation times are rounded by hand.
DEFAULT_TOLERANCE = 1.0 / 30.0


@dataclass(frozen=True)
class TextRecord:
    """One annotated text segment of a sequence."""

    text: str
    start: float  # seconds; start == end == 0 means the whole sequence
    end: float
    file: str
    line: int  # 1-based
    tokens: tuple[tuple[str, str], ...] = ()  # HumanML3D (lemma, POS) pairs; () for InterAct

    @property
    def whole(self) -> bool:
        return self.start == 0.0 and self.end == 0.0


@dataclass(frozen=True)
class AnnotationIssue:
    """A line that was not read, and why."""

    file: str
    line: int
    reason: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.reason}"


@dataclass
class Annotations:
    """What a reader returns: the records it kept and the issues of the lines it skipped."""

    records: list[TextRecord] = field(default_factory=list)
    issues: list[AnnotationIssue] = field(default_factory=list)
    n_lines: int = 0

    def extend(self, other: Annotations) -> None:
        self.records.extend(other.records)
        self.issues.extend(other.issues)
        self.n_lines += other.n_lines


def split_lines(raw: bytes, file: str) -> tuple[list[str | None], list[AnnotationIssue]]:
    """Lines of a UTF-8 file without their endings (``\\n``, ``\\r\\n``, ``\\r``); a final
    line ending ends the last line. A line that is not UTF-8 comes back as None with an issue
    naming it; the other lines, before and after it, are read (line endings are split on
    as bytes, which never occur inside a UTF-8 sequence)."""
    lines = _LINE_END_BYTES.split(raw)
    if lines and lines[-1] == b"":
        lines.pop()
    out: list[str | None] = []
    issues = []
    for number, line in enumerate(lines, start=1):
        try:
            out.append(line.decode("utf-8"))
        except UnicodeDecodeError as err:
            out.append(None)
            issues.append(AnnotationIssue(file, number, f"not UTF-8 text ({err.reason} at byte {err.start} of the line)"))
    return out, issues


def parse_tokens(field_text: str) -> tuple[tuple[str, str], ...]:
    """HumanML3D ``word/POS word/POS`` -> ((word, POS), ...); a token without ``/`` gets POS ''."""
    out = []
    for token in field_text.split():
        word, sep, pos = token.rpartition("/")
        out.append((word, pos) if sep else (token, ""))
    return tuple(out)


def _time(value: str, name: str) -> float | str:
    try:
        t = float(value)
    except ValueError:
        return f"{name} time {value!r} is not a number"
    if not math.isfinite(t):
        return f"{name} time {value!r} is not finite"
    return t


def parse_line(line: str, fmt: str, file: str, line_no: int, duration: float | None = None,
               tolerance: float = DEFAULT_TOLERANCE) -> TextRecord | AnnotationIssue:
    """One annotation line -> `TextRecord`, or the `AnnotationIssue` saying why it is not one.

    The text is everything before the last 2 (InterAct) or 3 (HumanML3D) ``#``, so a text
    that itself holds ``#`` is kept whole.
    """
    if fmt not in _TRAILING_FIELDS:
        raise ValueError(f"annotation format {fmt!r}: expected one of {FORMATS}")
    n = _TRAILING_FIELDS[fmt]
    layout = "text#start#end" if fmt == "interact" else "caption#tokens#start#end"
    if "#" not in line:
        return AnnotationIssue(file, line_no, f"no '#' (expected {layout})" if line.strip() else "empty line")
    parts = line.rsplit("#", n)
    if len(parts) != n + 1:
        return AnnotationIssue(file, line_no, f"{len(parts)} '#'-separated fields, expected {n + 1} ({layout})")
    text = parts[0]
    if not text.strip():
        return AnnotationIssue(file, line_no, "empty text")
    start, end = _time(parts[-2], "start"), _time(parts[-1], "end")
    for t in (start, end):
        if isinstance(t, str):
            return AnnotationIssue(file, line_no, t)
    if start < 0:
        return AnnotationIssue(file, line_no, f"start {start} s is negative")
    if not (start == 0.0 and end == 0.0):
        if end <= start:
            return AnnotationIssue(file, line_no, f"end {end} s is not after start {start} s")
        if duration is not None and end > duration + tolerance:
            return AnnotationIssue(file, line_no, f"range [{start}, {end}] s is outside the sequence "
                                                  f"of {duration:.3f} s")
    tokens = parse_tokens(parts[1]) if fmt == "humanml3d" else ()
    return TextRecord(text=text, start=start, end=end, file=file, line=line_no, tokens=tokens)


def parse_text(raw: bytes, fmt: str, file: str, duration: float | None = None,
               tolerance: float = DEFAULT_TOLERANCE) -> Annotations:
    """All lines of one annotation file's bytes."""
    lines, issues = split_lines(raw, file)
    out = Annotations(issues=issues, n_lines=len(lines))
    for i, line in enumerate(lines, start=1):
        if line is None:  # not UTF-8: already an issue
            continue
        item = parse_line(line, fmt, file, i, duration, tolerance)
        (out.issues if isinstance(item, AnnotationIssue) else out.records).append(item)
    out.issues.sort(key=lambda issue: issue.line)
    return out


def read_file(path: str | os.PathLike, fmt: str, duration: float | None = None,
              tolerance: float = DEFAULT_TOLERANCE) -> Annotations:
    """One InterAct CSV (``fmt='interact'``) or HumanML3D text file (``fmt='humanml3d'``).

    ``duration``: the sequence's length in seconds, when known; ranges past it are issues.
    """
    path = Path(path)
    return parse_text(path.read_bytes(), fmt, str(path), duration, tolerance)


def clip_name(path: str | os.PathLike) -> str:
    """The clip a HumanML3D-style file annotates: its name without ``.txt`` (InterAct's
    per-clip files: ``<sequence>_<first frame>``, `pipeline.motion.clips.official_clip_name`)."""
    return Path(path).stem


def read_folder(folder: str | os.PathLike, fmt: str = "humanml3d",
                durations: Mapping[str, float] | None = None, pattern: str = "*.txt",
                tolerance: float = DEFAULT_TOLERANCE) -> dict[str, Annotations]:
    """Every annotation file of a folder, keyed by `clip_name`, in sorted order.

    ``durations``: clip name -> seconds, for the range check of the clips it names.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: annotation folder not found")
    durations = durations or {}
    return {clip_name(p): read_file(p, fmt, durations.get(clip_name(p)), tolerance)
            for p in sorted(folder.glob(pattern))}


def annotation_files(path: str | os.PathLike) -> list[tuple[Path, str]]:
    """(file, format) of an annotation path: one file, or a folder's ``*.csv`` and ``*.txt``
    files in sorted order; the format follows the suffix (`SUFFIX_FORMATS`)."""
    path = Path(path)
    if path.is_file():
        files = [path]
    elif path.is_dir():
        files = sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in SUFFIX_FORMATS)
    else:
        raise FileNotFoundError(f"{path}: annotation file or folder not found (sources.<source>.annotations)")
    out = []
    for f in files:
        fmt = SUFFIX_FORMATS.get(f.suffix.lower())
        if fmt is None:
            raise ValueError(f"{f}: annotation file suffix {f.suffix!r}: expected one of {sorted(SUFFIX_FORMATS)} "
                             "(.csv: InterAct text#start#end, .txt: HumanML3D caption#tokens#start#end)")
        out.append((f, fmt))
    return out


def read_path(path: str | os.PathLike, durations: Mapping[str, float] | None = None,
              tolerance: float = DEFAULT_TOLERANCE) -> dict[str, Annotations]:
    """Every annotation file of `annotation_files`, keyed by `clip_name` (files of both
    formats with one name are merged); ``durations``: name -> seconds, for the range check."""
    durations = durations or {}
    out: dict[str, Annotations] = {}
    for f, fmt in annotation_files(path):
        out.setdefault(clip_name(f), Annotations()).extend(read_file(f, fmt, durations.get(clip_name(f)), tolerance))
    return out


def all_issues(annotations: Iterable[Annotations]) -> list[AnnotationIssue]:
    return [issue for a in annotations for issue in a.issues]
