"""The LLM backend: the paper's prompts through an OpenAI-compatible endpoint, answers
validated strictly.

Per text, three requests: rephrase, simplify (system message = the prompt, user message =
the text) and the action label (the paper's prompt, in-context examples as earlier turns,
then the text). An answer that fails validation is recorded in ``invalid`` and its field
left empty, never stored as if it were valid. A rejected answer stays in the response
cache, so a rerun gives the same row at no cost (clear the cache to ask again).

When the endpoint is unreachable (`EndpointUnreachable`), the call raises, naming the
endpoint, unless ``fallback_offline``: then that text and every later text of the call
whose answers are not all cached are annotated by the offline backend, with the reason in
``fallback``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from pipeline.text.chat import ChatClient, EndpointUnreachable, Messages
from pipeline.text.records import Annotator, Invalid, TextAnnotation
from schemas.annotate import ACTION_LABELS, check_labels

PROMPTS_DIR = Path(__file__).parent / "prompts"
_NUMBERING = re.compile(r"^\s*(?:\d+[.)]|[-*\u2022])\s+")
_EDGE = " \t\"'`.,;:!?()[]{}*"


@dataclass(frozen=True)
class Prompts:
    simplify: str
    rephrase: str
    rephrase_count: str  # '{n}' -> how many
    action: str  # '{labels}' -> the label list
    action_examples: tuple[tuple[str, str], ...]  # (text, label)

    @classmethod
    def load(cls, folder: str | Path = PROMPTS_DIR) -> Prompts:
        folder = Path(folder)

        def read(name: str) -> str:
            return (folder / name).read_text(encoding="utf-8").removesuffix("\n")

        raw = json.loads((folder / "action_examples.json").read_text(encoding="utf-8"))
        examples = tuple((e["text"], e["label"]) for e in raw["examples"])
        return cls(read("simplify.txt"), read("rephrase.txt"), read("rephrase_count.txt"),
                   read("action.txt"), examples)


def simplify_messages(prompts: Prompts, text: str) -> Messages:
    return [{"role": "system", "content": prompts.simplify}, {"role": "user", "content": text}]


def rephrase_messages(prompts: Prompts, text: str, n: int = 1) -> Messages:
    system = prompts.rephrase if n == 1 else prompts.rephrase + " " + prompts.rephrase_count.replace("{n}", str(n))
    return [{"role": "system", "content": system}, {"role": "user", "content": text}]


def action_messages(prompts: Prompts, text: str, labels: Sequence[str]) -> Messages:
    allowed = {x.casefold() for x in labels}
    messages = [{"role": "system", "content": prompts.action.replace("{labels}", ", ".join(labels))}]
    for example, label in prompts.action_examples:
        if label.casefold() in allowed:
            messages += [{"role": "user", "content": example}, {"role": "assistant", "content": label}]
    return messages + [{"role": "user", "content": text}]


def _excerpt(answer: str, limit: int = 200) -> str:
    return answer if len(answer) <= limit else answer[:limit] + "..."


def parse_action(answer: str, labels: Sequence[str]) -> str | Invalid:
    """A one-word answer naming a label (case, quotes and end punctuation aside) -> that
    label as spelt in ``labels``; anything else -> `Invalid`."""
    word = answer.strip().strip(_EDGE)
    if not word or len(word.split()) != 1:
        return Invalid("action", f"expected one word from {list(labels)}", _excerpt(answer))
    by_fold = {x.casefold(): x for x in labels}
    if word.casefold() not in by_fold:
        return Invalid("action", f"label {word!r} is not one of {list(labels)}", _excerpt(answer))
    return by_fold[word.casefold()]


def _keeps_object(answer: str, text: str, object_name: str | None) -> bool:
    """The prompts ask that the object's name stay unchanged: if the text names it, so must the answer."""
    if not object_name or object_name.casefold() not in text.casefold():
        return True
    return object_name.casefold() in answer.casefold()


def parse_simplified(answer: str, text: str, object_name: str | None) -> str | Invalid:
    out = answer.strip()
    if not out:
        return Invalid("simplified", "empty answer", answer)
    if "\n" in out:
        return Invalid("simplified", "expected one description, found several lines", _excerpt(answer))
    if not _keeps_object(out, text, object_name):
        return Invalid("simplified", f"object name {object_name!r} of the text is missing", _excerpt(answer))
    return out


def parse_rephrased(answer: str, text: str, object_name: str | None, n: int = 1) -> list[str] | Invalid:
    lines = [ln.strip() for ln in answer.strip().splitlines() if ln.strip()]
    if n > 1:
        lines = [_NUMBERING.sub("", ln) for ln in lines]
    if len(lines) != n:
        return Invalid("rephrased", f"expected {n} line(s), found {len(lines)}", _excerpt(answer))
    missing = [ln for ln in lines if not _keeps_object(ln, text, object_name)]
    if missing:
        return Invalid("rephrased", f"object name {object_name!r} of the text is missing", _excerpt(answer))
    return lines


class LLMAnnotator:
    """Rephrased, simplified and action label for each text from an OpenAI-compatible endpoint."""

    def __init__(self, client: ChatClient, labels: Sequence[str] = ACTION_LABELS, prompts: Prompts | None = None,
                 n_rephrase: int = 1, fallback_offline: bool = False,
                 offline: Annotator | Callable[[], Annotator] | None = None):
        if n_rephrase < 1:
            raise ValueError(f"n_rephrase: expected >= 1, found {n_rephrase}")
        self.client = client
        self.labels = check_labels(labels)
        self.prompts = prompts if prompts is not None else Prompts.load()
        self.n_rephrase = n_rephrase
        self.fallback_offline = fallback_offline
        self._offline = offline
        self.name = f"llm:{client.model}"

    def offline(self) -> Annotator:
        """The backend that stands in when the endpoint is unreachable (built on first use)."""
        if self._offline is None:
            from pipeline.text.offline import OfflineAnnotator

            self._offline = OfflineAnnotator(self.labels)
        elif not hasattr(self._offline, "annotate"):
            self._offline = self._offline()
        return self._offline

    def requests(self, text: str) -> tuple[Messages, Messages, Messages]:
        """(rephrase, simplify, action) messages for one text."""
        return (rephrase_messages(self.prompts, text, self.n_rephrase), simplify_messages(self.prompts, text),
                action_messages(self.prompts, text, self.labels))

    def _row(self, text: str, answers: Sequence[str], object_name: str | None) -> TextAnnotation:
        rephrased = parse_rephrased(answers[0], text, object_name, self.n_rephrase)
        simplified = parse_simplified(answers[1], text, object_name)
        action = parse_action(answers[2], self.labels)
        found = (rephrased, simplified, action)
        return TextAnnotation(
            text=text, backend=self.name, invalid=[x for x in found if isinstance(x, Invalid)],
            rephrased=[] if isinstance(rephrased, Invalid) else rephrased,
            simplified="" if isinstance(simplified, Invalid) else simplified,
            action=None if isinstance(action, Invalid) else action)

    def annotate(self, texts: list[str], object_name: str | None = None,
                 tokens: Sequence[Sequence[tuple[str, str]]] | None = None) -> list[TextAnnotation]:
        """One row per text. ``tokens`` (HumanML3D POS pairs) only help an offline fallback."""
        tokens = list(tokens) if tokens is not None else [()] * len(texts)
        if len(tokens) != len(texts):
            raise ValueError(f"tokens: expected one entry per text ({len(texts)}), found {len(tokens)}")
        out: list[TextAnnotation] = []
        down: str = ""  # why the endpoint is taken as down for the rest of this call
        for text, toks in zip(texts, tokens, strict=True):
            requests = self.requests(text)
            answers = [self.client.cached(m) for m in requests]
            if not down and any(a is None for a in answers):
                try:
                    answers = [a if a is not None else self.client.complete(m) for a, m in zip(answers, requests, strict=True)]
                except EndpointUnreachable as err:
                    if not self.fallback_offline:
                        raise
                    down = str(err)
            if any(a is None for a in answers):
                row = self.offline().annotate([text], object_name, tokens=[toks])[0]
                row.fallback = f"offline fallback: {down}"
                out.append(row)
            else:
                out.append(self._row(text, answers, object_name))
        return out
