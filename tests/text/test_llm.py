"""The LLM backend against a real HTTP server on 127.0.0.1 with scripted answers."""

from __future__ import annotations

import json

import pytest

from pipeline.text.cache import ResponseCache
from pipeline.text.chat import ChatClient, EndpointUnreachable
from pipeline.text.llm import (
    LLMAnnotator,
    Prompts,
    action_messages,
    parse_action,
    parse_rephrased,
    parse_simplified,
)
from pipeline.text.offline import OfflineAnnotator
from pipeline.text.records import Invalid
from schemas.annotate import ACTION_LABELS
from tests.text.fakes import KEY_ENV, SECRET, Reply, client, default_answer

TEXTS = ["A person sits on the stool, then stands up.", "A person lifts the box with both hands."]


@pytest.fixture(autouse=True)
def api_key(monkeypatch):
    monkeypatch.setenv(KEY_ENV, SECRET)


def test_paper_prompts_are_sent():
    prompts = Prompts.load()
    assert prompts.simplify.startswith("I will provide a few sentences describing a human interacting with an object.")
    assert "shorten the description while retaining its meaning" in prompts.simplify
    system = action_messages(prompts, "x", ACTION_LABELS)[0]["content"]
    assert ("from the following set: [Carry, Sit, Swing, Exercise, Rotate, Move, Hold, Drink, Eat, Play, "
            "Adjust, Lift, Kick, Pass, Manipulate]. Your response should be one word only.") in system


def test_in_context_examples_only_for_configured_labels():
    prompts = Prompts.load()
    messages = action_messages(prompts, "A person waves.", ["Sit"])
    assert [m["role"] for m in messages] == ["system", "user", "assistant", "user"]
    assert messages[2]["content"] == "Sit" and messages[-1]["content"] == "A person waves."


def test_labels_parsed_from_the_endpoint(scripted_server, tmp_path):
    server = scripted_server()
    rows = LLMAnnotator(client(server.base_url, tmp_path)).annotate(TEXTS, "stool")
    assert [r.action for r in rows] == ["Sit", "Lift"]
    assert rows[0].simplified == "A person sits on the stool."
    assert rows[0].rephrased == ["Someone sits on the stool, then stands up."]
    assert all(r.backend == "llm:test-model" and r.invalid == [] and r.fallback == "" for r in rows)
    assert server.n_requests == 3 * len(TEXTS)
    sent = server.requests[0]
    assert sent["path"] == "/v1/chat/completions" and sent["json"]["model"] == "test-model"
    assert sent["headers"]["Authorization"] == f"Bearer {SECRET}"


def test_invalid_label_rejected_not_stored(scripted_server, tmp_path):
    def script(messages, n):
        if "single most fitting word" in messages[0]["content"]:
            return Reply(content="Dance")
        return Reply(content=default_answer(messages))

    server = scripted_server(script)
    (row,) = LLMAnnotator(client(server.base_url, tmp_path)).annotate(TEXTS[:1], "stool")
    assert row.action is None
    assert [(i.field, i.answer) for i in row.invalid] == [("action", "Dance")]
    assert "not one of" in row.invalid[0].reason
    assert row.simplified  # the other answers stay


@pytest.mark.parametrize(("answer", "expected"), [
    ("Hold", "Hold"), (" hold.\n", "Hold"), ('"Carry"', "Carry"), ("MANIPULATE", "Manipulate"),
    ("Dance", None), ("Hold Carry", None), ("The answer is Hold", None), ("", None),
])
def test_parse_action(answer, expected):
    got = parse_action(answer, ACTION_LABELS)
    assert got == expected if expected else isinstance(got, Invalid)


def test_parse_simplified_and_rephrased_keep_the_object():
    text = "A person lifts the boxlarge with both hands."
    assert parse_simplified("A person lifts the boxlarge.", text, "boxlarge") == "A person lifts the boxlarge."
    assert isinstance(parse_simplified("A person lifts the box.", text, "boxlarge"), Invalid)
    assert isinstance(parse_simplified("one.\ntwo.", text, "boxlarge"), Invalid)
    assert parse_rephrased("1. Someone raises the boxlarge.\n2. The boxlarge is lifted.", text, "boxlarge", 2) == [
        "Someone raises the boxlarge.", "The boxlarge is lifted."]
    assert isinstance(parse_rephrased("Someone raises the boxlarge.", text, "boxlarge", 2), Invalid)


def test_timeout_retried_then_succeeds(scripted_server, tmp_path):
    def script(messages, n):
        return Reply(content=default_answer(messages), delay=3.0 if n == 1 else 0.0)

    server = scripted_server(script)
    chat = client(server.base_url, tmp_path, timeout=1.0)
    (row,) = LLMAnnotator(chat).annotate(TEXTS[:1], "stool")
    assert row.action == "Sit" and row.invalid == []
    assert chat.n_requests == 4  # 1 timed out + 3 answered
    assert server.n_requests == 4


def test_cache_hit_on_rerun_costs_nothing(scripted_server, tmp_path):
    server = scripted_server()
    first = LLMAnnotator(client(server.base_url, tmp_path)).annotate(TEXTS, "stool")
    n = server.n_requests
    assert n == 3 * len(TEXTS)
    again = LLMAnnotator(client(server.base_url, tmp_path)).annotate(TEXTS, "stool")  # a fresh process's view
    assert server.n_requests == n
    assert [r.to_row() for r in again] == [r.to_row() for r in first]
    other_model = LLMAnnotator(client(server.base_url, tmp_path, model="other")).annotate(TEXTS[:1], "stool")
    assert server.n_requests == n + 3 and other_model[0].backend == "llm:other"


def test_key_absent_from_every_file_and_message(scripted_server, tmp_path, closed_port_url, bow_encoder):
    cache_dir, out_dir = tmp_path / "cache", tmp_path / "out"
    server = scripted_server()
    rows = LLMAnnotator(client(server.base_url, cache_dir)).annotate(TEXTS, "stool")
    offline = OfflineAnnotator(encoder=bow_encoder)
    fallback = LLMAnnotator(client(closed_port_url, cache_dir, max_retries=0), fallback_offline=True,
                            offline=offline).annotate(["A person kicks the ball."], "ball")
    out_dir.mkdir()
    (out_dir / "rows.jsonl").write_text("".join(json.dumps(r.to_row()) + "\n" for r in rows + fallback))
    with pytest.raises(EndpointUnreachable) as err:
        LLMAnnotator(client(closed_port_url, cache_dir, max_retries=0)).annotate(["A person waves."], "flag")
    files = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert {p.name for p in files} == {"responses.jsonl", "rows.jsonl"}
    for path in files:
        assert SECRET.encode() not in path.read_bytes(), path
    assert SECRET not in str(err.value) and SECRET not in repr(err.value)
    assert SECRET not in fallback[0].fallback


def test_unreachable_endpoint_raises_naming_it(closed_port_url, tmp_path):
    chat = client(closed_port_url, tmp_path, max_retries=1)
    with pytest.raises(EndpointUnreachable, match=f"LLM endpoint {closed_port_url}/chat/completions"):
        LLMAnnotator(chat).annotate(TEXTS, "stool")
    assert chat.n_requests == 2


def test_unreachable_falls_back_offline_when_allowed(closed_port_url, tmp_path, bow_encoder):
    chat = client(closed_port_url, tmp_path, max_retries=1)
    offline = OfflineAnnotator(encoder=bow_encoder)
    rows = LLMAnnotator(chat, fallback_offline=True, offline=offline).annotate(TEXTS, "stool")
    assert [r.backend for r in rows] == [offline.name] * len(TEXTS)
    assert [r.action for r in rows] == ["Sit", "Lift"]
    assert all(closed_port_url in r.fallback for r in rows)
    assert chat.n_requests == 2  # the endpoint is tried once per call, not once per text


def test_cached_answers_still_used_while_the_endpoint_is_down(scripted_server, closed_port_url, tmp_path, bow_encoder):
    server = scripted_server()
    LLMAnnotator(client(server.base_url, tmp_path)).annotate(TEXTS[:1], "stool")
    # Same cache, the endpoint now down: the cached text stays an LLM row, the new one falls back.
    cache = ResponseCache(tmp_path)
    down = ChatClient(closed_port_url, "test-model", KEY_ENV, timeout=1.0, max_retries=0, cache=cache)
    for msg in LLMAnnotator(client(server.base_url)).requests(TEXTS[0]):  # same prompts, other URL key
        cache.put(down.key(msg), ResponseCache(tmp_path).get(client(server.base_url).key(msg)))
    rows = LLMAnnotator(down, fallback_offline=True, offline=OfflineAnnotator(encoder=bow_encoder)).annotate(TEXTS, "stool")
    assert rows[0].backend == "llm:test-model" and rows[0].fallback == ""
    assert rows[1].backend.startswith("offline:") and rows[1].fallback
