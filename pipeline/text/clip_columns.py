"""Annotate every clip's texts with a backend, and turn the answers into index columns,
per-text rows and the stage's figures.

Index columns of a clip (same for every backend):
- ``text`` list<str>, ``text_origin`` list<str> (user | humanml3d | source | synthetic), aligned;
- ``text_rephrased`` list<str>: every rephrased form of the clip's texts, in text order;
- ``text_simplified`` list<str>: the non-empty simplified forms, in text order;
- ``action`` str: the clip's label: the source's own (``source_action``, InterAct's
  action.txt) where it is one of the labels, else `clip_action` of its texts, ``""`` when
  neither gives one; ``action_origin`` str: ``source`` | ``text`` | ``""``, which of them;
- ``text_backend`` str: the backend(s) that made the rows, ``"+"``-joined (``""``: no text).
The per-text rows (``texts.parquet``) keep which text each derived form belongs to.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import pyarrow as pa

from pipeline.text.attach import ORIGINS, ClipText
from pipeline.text.labels import rule_label
from pipeline.text.records import Annotator, TextAnnotation, clip_action, source_label

TEXT_ROW_SCHEMA = pa.schema([
    ("seq_id", pa.string()), ("text", pa.string()), ("rephrased", pa.list_(pa.string())),
    ("simplified", pa.string()), ("action", pa.string()), ("backend", pa.string()), ("origin", pa.string()),
    ("file", pa.string()), ("line", pa.int64()), ("action_model", pa.string()), ("action_rule", pa.string()),
    ("invalid", pa.string()),
    ("fallback", pa.string()),
])


def annotate_clips(annotator: Annotator, texts: Mapping[str, Sequence[ClipText]],
                   objects: Mapping[str, str], progress: Callable[[int], Any] | None = None
                   ) -> dict[str, list[TextAnnotation]]:
    """seq_id -> one `TextAnnotation` per text. Clips with the same texts and object (an
    augmented clip and its parent) are asked once; the offline backend encodes all in one batch.
    ``progress(n_clips)`` is called first with the number of clips to ask, then with 1 per
    clip answered (a backend without a batch call only)."""
    keys = {sid: (tuple(t.text for t in ts), objects.get(sid)) for sid, ts in texts.items()}
    unique: dict[tuple, tuple[list[str], str | None, list]] = {}
    for sid, key in keys.items():
        if key[0] and key not in unique:
            unique[key] = (list(key[0]), key[1], [t.tokens for t in texts[sid]])
    batch = list(unique.values())
    many = getattr(annotator, "annotate_clips", None)
    if many is not None:
        answers = many(batch)
    else:
        answers = []
        if progress is not None:
            progress(len(batch))
        for t, o, k in batch:
            answers.append(annotator.annotate(t, o, tokens=k))
            if progress is not None:
                progress(1)
    by_key = dict(zip(unique, answers, strict=True))
    return {sid: list(by_key[key]) if key[0] else [] for sid, key in keys.items()}


def clip_columns(texts: Sequence[ClipText], rows: Sequence[TextAnnotation], labels: Sequence[str],
                 source_action: str = "") -> dict[str, Any]:
    """The clip's index columns (module docstring) from its texts, their annotations and the
    action label its source ships (``""``: none)."""
    own = source_label(source_action, labels)
    action = own or clip_action(rows, labels) or ""
    return {
        "text": [t.text for t in texts],
        "text_origin": [t.origin for t in texts],
        "text_rephrased": [x for r in rows for x in r.rephrased],
        "text_simplified": [r.simplified for r in rows if r.simplified],
        "action": action,
        "action_origin": "source" if own else "text" if action else "",
        "text_backend": "+".join(dict.fromkeys(r.backend for r in rows)),
    }


def text_rows(seq_id: str, texts: Sequence[ClipText], rows: Sequence[TextAnnotation],
              labels: Sequence[str]) -> list[dict[str, Any]]:
    """One ``texts.parquet`` row per text. ``action_model`` is the model's own label (the
    embedding label of an offline row, the LLM's answer otherwise) and ``action_rule`` the verb
    rule's (the offline backend's own, or the rule run on the text for an LLM row); ``""``
    where there is none. Their agreement is the stage's rule agreement."""
    out = []
    for t, r in zip(texts, rows, strict=True):
        offline = r.action_embedding is not None
        rule = r.action_rule if offline else rule_label(t.text, t.tokens, labels)
        out.append({"seq_id": seq_id, "text": t.text, "rephrased": list(r.rephrased), "simplified": r.simplified,
                    "action": r.action or "", "backend": r.backend, "origin": t.origin, "file": t.file,
                    "line": t.line, "action_model": (r.action_embedding if offline else r.action) or "",
                    "action_rule": rule or "",
                    "invalid": "; ".join(f"{x.field}: {x.reason}" for x in r.invalid), "fallback": r.fallback})
    return out


def text_table(rows: Sequence[Mapping[str, Any]]) -> pa.Table:
    return pa.Table.from_pylist(list(rows), schema=TEXT_ROW_SCHEMA)


def summary(columns: Mapping[str, Mapping[str, Any]], rows: Sequence[Mapping[str, Any]],
            labels: Sequence[str], source_actions: Mapping[str, str] | None = None,
            text_actions: Mapping[str, str | None] | None = None) -> dict[str, Any]:
    """The stage's figures: texts, clips with text, label distributions, rule agreement, and
    the source's own action labels (``source_actions``: seq_id -> its word, ``""`` for none):
    how many were used, the words outside ``labels``, and how often the label of the clip's
    texts (``text_actions``: seq_id -> `clip_action`) agrees with a used one."""
    shipped = {sid: a for sid, a in (source_actions or {}).items() if a}
    used = [sid for sid in shipped if columns[sid]["action_origin"] == "source"]
    judged = [sid for sid in used if (text_actions or {}).get(sid)]
    clip_actions = Counter(c["action"] for c in columns.values())
    text_actions = Counter(r["action"] for r in rows)
    fired = [r for r in rows if r["action_rule"]]
    agree = sum(r["action_model"] == r["action_rule"] for r in fired)
    return {
        "clips": len(columns),
        "clips_with_text": sum(bool(c["text"]) for c in columns.values()),
        "clips_without_text": sum(not c["text"] for c in columns.values()),
        "clips_without_action": clip_actions.get("", 0),
        "texts": len(rows),
        "texts_by_origin": {o: sum(r["origin"] == o for r in rows) for o in ORIGINS},
        "texts_by_backend": dict(sorted(Counter(r["backend"] for r in rows).items())),
        "texts_without_action": text_actions.get("", 0),
        "invalid_answers": sum(bool(r["invalid"]) for r in rows),
        "fallback_texts": sum(bool(r["fallback"]) for r in rows),
        "label_distribution": {x: clip_actions.get(x, 0) for x in labels},
        "text_label_distribution": {x: text_actions.get(x, 0) for x in labels},
        # how often the model's own label (embedding / LLM) equals the verb rule's, where it fired
        "rule_agreement": {"agree": agree, "rule_fired": len(fired), "texts": len(rows),
                           "rate": agree / len(fired) if fired else None},
        "source_actions": {
            "clips": len(shipped), "used": len(used),
            "outside_labels": sorted({a for sid, a in shipped.items() if sid not in used}),
            "text_label_agrees": sum(text_actions[sid] == columns[sid]["action"] for sid in judged),
            "text_label_judged": len(judged)},
    }
