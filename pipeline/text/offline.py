"""The offline backend: action labels from sentence embeddings and the verb rule; no network.

Each label has a few prototype phrases (``data/label_prototypes.json``, ``{object}``
filled in with the clip's object); a text's embedding label is the label of its most
similar prototype. When the keyword rule on the text's verb fires it decides the label
(``rule_priority``): the rule table is explicit and reviewable, while the embedding
label is the fallback for verbs the table does not know. Both labels are kept on every row
so their agreement can be measured. Rephrasing is left empty; the simplified form is the
paper's action template 'A person <verb>s the <object>.' built from the verb the rule
fired on, and empty when it fired on none (a verb the table does not know, such as 'use'
or 'have', gives no sentence worth keeping).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Protocol

import numpy as np

from pipeline.text.embedding import SentenceEncoder, best_labels, cosine_similarity, label_scores
from pipeline.text.labels import (
    DATA_DIR,
    load_verb_rules,
    rule_verb,
    simple_sentence,
    third_person,
)
from pipeline.text.records import TextAnnotation
from schemas.annotate import ACTION_LABELS, check_labels

PROTOTYPES_FILE = DATA_DIR / "label_prototypes.json"
Tokens = Sequence[tuple[str, str]]


class Encoder(Protocol):
    name: str

    def encode(self, texts: Sequence[str]) -> np.ndarray: ...


def load_prototypes(path: str | Path = PROTOTYPES_FILE) -> dict[str, list[str]]:
    """label -> prototype phrases from a JSON file (keys starting '_' are notes)."""
    raw = json.loads(Path(path).read_text(encoding="utf-8"))
    return {k: list(v) for k, v in raw.items() if not k.startswith("_")}


def prototype_phrases(labels: Sequence[str], prototypes: Mapping[str, Sequence[str]],
                      object_name: str | None) -> tuple[list[str], np.ndarray]:
    """The phrases of every label in order, and (P,) the label index of each. A label with
    no phrases gets the action template 'A person <label>s the <object>.'."""
    obj = object_name or "object"
    phrases, index = [], []
    for j, label in enumerate(labels):
        own = prototypes.get(label) or [f"A person {third_person(label.lower())} the {{object}}."]
        phrases += [p.replace("{object}", obj) for p in own]
        index += [j] * len(own)
    return phrases, np.asarray(index, dtype=np.int64)


class OfflineAnnotator:
    """Offline labels (embedding similarity + verb rule) and rule-based simplified texts."""

    def __init__(self, labels: Sequence[str] = ACTION_LABELS, encoder: Encoder | None = None,
                 prototypes: Mapping[str, Sequence[str]] | None = None,
                 rules: Mapping[str, str] | None = None, rule_priority: bool = True):
        self.labels = check_labels(labels)
        self.encoder = encoder if encoder is not None else SentenceEncoder()
        self.prototypes = load_prototypes() if prototypes is None else dict(prototypes)
        self.rules = load_verb_rules() if rules is None else dict(rules)
        self.rule_priority = rule_priority
        self.name = f"offline:{self.encoder.name}+verb-rules"
        self._prototype_cache: dict[str | None, tuple[np.ndarray, np.ndarray]] = {}

    def _prototype_embeddings(self, object_name: str | None) -> tuple[np.ndarray, np.ndarray]:
        if object_name not in self._prototype_cache:
            phrases, index = prototype_phrases(self.labels, self.prototypes, object_name)
            self._prototype_cache[object_name] = (self.encoder.encode(phrases), index)
        return self._prototype_cache[object_name]

    def embedding_labels(self, texts: Sequence[str], object_name: str | None = None) -> tuple[list[str], np.ndarray]:
        """(N,) texts -> their embedding labels and (N,) best similarities."""
        if not texts:
            return [], np.zeros(0)
        proto, index = self._prototype_embeddings(object_name)
        scores = label_scores(cosine_similarity(self.encoder.encode(texts), proto), index, len(self.labels))
        idx, best = best_labels(scores)
        return [self.labels[i] for i in idx], best

    def annotate(self, texts: list[str], object_name: str | None = None,
                 tokens: Sequence[Tokens] | None = None) -> list[TextAnnotation]:
        """One row per text; ``tokens``: HumanML3D (lemma, POS) pairs per text, when known."""
        tokens = list(tokens) if tokens is not None else [()] * len(texts)
        if len(tokens) != len(texts):
            raise ValueError(f"tokens: expected one entry per text ({len(texts)}), found {len(tokens)}")
        embedded, similarity = self.embedding_labels(texts, object_name)
        out = []
        for text, toks, emb, sim in zip(texts, tokens, embedded, similarity, strict=True):
            hit = rule_verb(text, toks, self.labels, self.rules)
            rule = None if hit is None else hit[1]
            out.append(TextAnnotation(
                text=text, rephrased=[], simplified=simple_sentence(hit[0], object_name) if hit else "",
                action=rule if (rule is not None and self.rule_priority) else emb, backend=self.name,
                action_rule=rule, action_embedding=emb, similarity=float(sim)))
        return out

    def annotate_clips(self, clips: Sequence[tuple[list[str], str | None, Sequence[Tokens] | None]]
                       ) -> list[list[TextAnnotation]]:
        """`annotate` for many (texts, object_name, tokens) clips, their texts encoded in one batch."""
        self.encoder.encode([t for texts, _, _ in clips for t in texts])
        return [self.annotate(texts, obj, toks) for texts, obj, toks in clips]


def agreement(rows: Sequence[TextAnnotation]) -> tuple[int, int]:
    """(rows whose embedding label equals the rule label, rows where the rule fired)."""
    fired = [r for r in rows if r.action_rule is not None]
    return sum(r.action_embedding == r.action_rule for r in fired), len(fired)
