"""What an annotation backend returns per text, and the interface every backend has."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol


@dataclass(frozen=True)
class Invalid:
    """An answer a backend rejected: which field, why, and (an excerpt of) what it said."""

    field: str  # action | rephrased | simplified
    reason: str
    answer: str = ""


@dataclass
class TextAnnotation:
    """One text with its derived forms and action label, and the backend that made them."""

    text: str
    rephrased: list[str] = field(default_factory=list)
    simplified: str = ""
    action: str | None = None  # one of the labels, or None when no valid label was given
    backend: str = ""  # e.g. 'offline:all-MiniLM-L6-v2+verb-rules', 'llm:gpt-4'
    invalid: list[Invalid] = field(default_factory=list)
    fallback: str = ""  # why an offline backend stood in for the one asked for; '' if none
    # How an offline label came about (None for LLM rows).
    action_rule: str | None = None
    action_embedding: str | None = None
    similarity: float | None = None

    def to_row(self) -> dict[str, Any]:
        return asdict(self)


class Annotator(Protocol):
    """A backend: texts of one clip (and its object) -> one `TextAnnotation` per text, in order.
    ``tokens``: each text's HumanML3D (lemma, POS) pairs when known; a backend may ignore them."""

    name: str

    def annotate(self, texts: list[str], object_name: str | None = None,
                 tokens: Sequence[Sequence[tuple[str, str]]] | None = None) -> list[TextAnnotation]: ...


def clip_action(annotations: Sequence[TextAnnotation], labels: Sequence[str]) -> str | None:
    """The clip's label: the most frequent valid label of its texts, ties to the earlier
    label in ``labels``; None when no text has one."""
    counts = Counter(a.action for a in annotations if a.action is not None)
    if not counts:
        return None
    order = {x: i for i, x in enumerate(labels)}
    return min(counts, key=lambda x: (-counts[x], order.get(x, len(order))))


def source_label(action: str, labels: Sequence[str]) -> str | None:
    """The label of ``labels`` that a source's own action names (case aside: InterAct's
    action.txt writes ``lift`` for ``Lift``); None for ``""`` or a word outside ``labels``."""
    by_word = {x.lower(): x for x in labels}
    return by_word.get(action.strip().lower())
