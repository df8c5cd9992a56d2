"""The paper's dataset table (clips, hours, texts, objects, subjects) from release rows."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping
from typing import Any

from pipeline.release.index import TEXT_COLUMNS
from schemas.release import Counts, split_column

SPLITS = ("train", "val", "test")


def n_texts(row: Mapping[str, Any]) -> int:
    """Non-empty descriptions of a clip: its texts, rephrasings and simplifications."""
    return sum(1 for c in TEXT_COLUMNS for t in (row.get(c) or []) if t and str(t).strip())


def table_counts(rows: list[Mapping[str, Any]], hand_motion: bool) -> dict[str, Any]:
    """The `Counts` fields of ``rows`` (release rows: ``object``/``subject`` are release keys)."""
    captured = sum(1 for r in rows if r["origin"] == "mocap")
    return dict(
        clips=len(rows), captured=captured, augmented=len(rows) - captured,
        frames=sum(int(r["n_frames"]) for r in rows),
        hours=sum(float(r["duration_s"]) for r in rows) / 3600.0,
        texts=sum(n_texts(r) for r in rows),
        objects=len({r["object"] for r in rows}), subjects=len({r["subject"] for r in rows}),
        hand_motion=hand_motion,
    )


def totals(rows: list[Mapping[str, Any]], hand_motion: bool) -> Counts:
    return Counts(**table_counts(rows, hand_motion))


def split_table(rows: Iterable[Mapping[str, Any]], tasks: Iterable[str]) -> dict[str, dict[str, int]]:
    """task -> split -> clips."""
    rows = list(rows)
    return {t: {s: sum(1 for r in rows if r[split_column(t)] == s) for s in SPLITS} for t in tasks}


def action_table(rows: Iterable[Mapping[str, Any]]) -> dict[str, int]:
    """action label -> clips, labels sorted (unlabelled clips not counted)."""
    return dict(sorted(Counter(str(r["action"]) for r in rows if r.get("action") is not None).items()))
