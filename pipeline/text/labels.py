"""The keyword rule: the label of a text's first known verb (the vocabulary, `ACTION_LABELS`,
is the default of `annotate.labels` in `schemas.annotate`).

The verbs of a text are its HumanML3D ``VERB`` tokens (already lemmas) when it has them;
otherwise its words, lemmatised by suffix stripping, except those right after a determiner
or possessive (so "with his right hand" does not read as the verb "hand"). The first verb
the rule table knows decides the label, except that preparatory verbs (``_preparatory`` of
the table file: picking up, lifting, holding, turning around) give way to any later known
verb; verbs the table does not know are passed over.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from schemas.annotate import ACTION_LABELS

DATA_DIR = Path(__file__).parent / "data"
VERB_RULES_FILE = DATA_DIR / "verb_rules.json"

_WORD = re.compile(r"[A-Za-z]+(?:'[A-Za-z]+)?")
_NOT_AFTER = frozenset({"a", "an", "the", "his", "her", "their", "its", "my", "your", "our", "one",
                        "right", "left", "both", "each", "this", "that", "other"})
# Words that may follow the verb in a simplified sentence ("sits on", "picks up").
PARTICLES = frozenset({"on", "onto", "up", "down", "over", "off", "out", "into", "around", "with"})
_IRREGULAR_3RD = {"be": "is", "have": "has", "do": "does", "go": "goes"}


@cache
def _rule_table(path: str) -> dict[str, str]:
    raw = json.loads(Path(path).read_text(encoding="utf-8"))
    table: dict[str, str] = {}
    for label, verbs in raw.items():
        if label.startswith("_"):
            continue
        for verb in verbs:
            if verb in table and table[verb] != label:
                raise ValueError(f"{path}: verb {verb!r} maps to both {table[verb]!r} and {label!r}")
            table[verb] = label
    return table


@cache
def _preparatory(path: str) -> frozenset[str]:
    return frozenset(json.loads(Path(path).read_text(encoding="utf-8")).get("_preparatory", []))


def load_preparatory(path: str | Path = VERB_RULES_FILE) -> frozenset[str]:
    """The preparatory verbs of a rule file: lemmas, or 'lemma particle' ('turn around')."""
    return _preparatory(str(path))


def load_verb_rules(path: str | Path = VERB_RULES_FILE) -> dict[str, str]:
    """verb lemma -> label from a JSON file ``{label: [lemma, ...]}`` (keys starting '_' are notes)."""
    return dict(_rule_table(str(path)))


def lemma_candidates(word: str) -> list[str]:
    """Possible lemmas of an English verb form by suffix stripping, most literal first."""
    w = word.lower()
    out = [w]
    if w.endswith("ing") and len(w) > 4:
        stem = w[:-3]
        out += [stem, stem + "e"]
        if len(stem) > 2 and stem[-1] == stem[-2]:
            out.append(stem[:-1])  # sitting -> sit
    if w.endswith("ied") and len(w) > 4:
        out.append(w[:-3] + "y")
    elif w.endswith("ed") and len(w) > 3:
        stem = w[:-2]
        out += [stem, w[:-1]]
        if len(stem) > 2 and stem[-1] == stem[-2]:
            out.append(stem[:-1])
    if w.endswith("ies") and len(w) > 4:
        out.append(w[:-3] + "y")
    elif w.endswith("es") and len(w) > 3:
        out += [w[:-2], w[:-1]]
    elif w.endswith("s") and not w.endswith("ss") and len(w) > 2:
        out.append(w[:-1])
    return list(dict.fromkeys(out))


def _particles(following: Sequence[str]) -> str:
    """The particles right after a verb (at most two: 'down on'), space-joined."""
    out = []
    for word in following:
        if word.lower() not in PARTICLES:
            break
        out.append(word.lower())
    return " ".join(out)


@dataclass(frozen=True)
class Verb:
    lemma: str
    particle: str = ""  # "on" in "sits on", "down on" in "sits down on"; "" when none follows


def verbs(text: str, tokens: Sequence[tuple[str, str]] = (), known: Mapping[str, str] | None = None) -> list[Verb]:
    """The verbs of a text in order: its ``VERB`` tokens when tagged, else its words.

    Untagged words become verbs only when ``known`` (a rule table) has one of their
    `lemma_candidates`; each is returned as that lemma.
    """
    if tokens:
        out = []
        for i, (word, pos) in enumerate(tokens):
            if pos == "VERB":
                out.append(Verb(word.lower(), _particles([w for w, _ in tokens[i + 1:i + 3]])))
        return out
    words = _WORD.findall(text)
    out = []
    for i, word in enumerate(words):
        if i and words[i - 1].lower() in _NOT_AFTER:
            continue
        lemma = next((c for c in lemma_candidates(word) if known is not None and c in known), None)
        if lemma is not None:
            out.append(Verb(lemma, _particles(words[i + 1:i + 3])))
    return out


def rule_verb(text: str, tokens: Sequence[tuple[str, str]] = (), labels: Sequence[str] = ACTION_LABELS,
              rules: Mapping[str, str] | None = None,
              preparatory: frozenset[str] | None = None) -> tuple[Verb, str] | None:
    """(verb, label) of the first non-preparatory verb whose rule gives a label in ``labels``,
    else of the first preparatory one; None if no verb has such a rule.
    ``preparatory``: default `load_preparatory` (pass ``frozenset()`` for plain first-verb)."""
    rules = load_verb_rules() if rules is None else rules
    preparatory = load_preparatory() if preparatory is None else preparatory
    allowed = {x.casefold(): x for x in labels}
    first_preparatory = None
    for verb in verbs(text, tokens, rules):
        label = rules.get(verb.lemma)
        if label is None or label.casefold() not in allowed:
            continue
        if verb.lemma in preparatory or f"{verb.lemma} {verb.particle.split(' ')[0]}" in preparatory:
            first_preparatory = first_preparatory or (verb, allowed[label.casefold()])
            continue
        return verb, allowed[label.casefold()]
    return first_preparatory


def rule_label(text: str, tokens: Sequence[tuple[str, str]] = (), labels: Sequence[str] = ACTION_LABELS,
               rules: Mapping[str, str] | None = None) -> str | None:
    """The keyword rule (`rule_verb`): the label of the text's main known verb, or None."""
    hit = rule_verb(text, tokens, labels, rules)
    return None if hit is None else hit[1]


def third_person(lemma: str) -> str:
    """'carry' -> 'carries', 'push' -> 'pushes', 'sit' -> 'sits'."""
    if lemma in _IRREGULAR_3RD:
        return _IRREGULAR_3RD[lemma]
    if lemma.endswith("y") and len(lemma) > 1 and lemma[-2] not in "aeiou":
        return lemma[:-1] + "ies"
    if lemma.endswith(("s", "sh", "ch", "x", "z", "o")):
        return lemma + "es"
    return lemma + "s"


# Modifiers that dataset object codes glue to the noun ('boxlarge', 'chairwood', 'bigsofa').
_MODIFIERS = {"large": "large", "small": "small", "medium": "medium", "big": "big", "tall": "tall",
              "long": "long", "short": "short", "wood": "wooden", "wooden": "wooden", "white": "white",
              "black": "black", "round": "round", "square": "square"}


def object_phrase(object_name: str | None) -> str:
    """An object code as words: 'soccer_ball' -> 'soccer ball', 'boxlarge' / 'largebox' ->
    'large box', 'chairwood' -> 'wooden chair'; a code without letters (CHAIRS' '17') or none
    -> 'object'."""
    if not object_name or not re.search(r"[A-Za-z]", object_name):
        return "object"
    words = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", object_name).replace("_", " ").replace("-", " ").lower().split()
    if len(words) == 1:
        w = words[0]
        for mod in sorted(_MODIFIERS, key=len, reverse=True):
            if w.endswith(mod) and len(w) > len(mod) + 2:
                return f"{_MODIFIERS[mod]} {w[: -len(mod)]}"
            if w.startswith(mod) and len(w) > len(mod) + 2:
                return f"{_MODIFIERS[mod]} {w[len(mod):]}"
    return " ".join(words)


def simple_sentence(verb: Verb, object_name: str | None) -> str:
    """'A person <verb>s [particle] the <object>.' (the paper's action-to-text template),
    the object code in words (`object_phrase`)."""
    words = ["A person", third_person(verb.lemma)]
    if verb.particle:
        words.append(verb.particle)
    words.append(f"the {object_phrase(object_name)}")
    return " ".join(words) + "."
