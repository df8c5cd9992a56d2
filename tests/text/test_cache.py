from __future__ import annotations

import json

from pipeline.text.cache import CACHE_FILE, ResponseCache, request_key


def test_key_depends_on_endpoint_model_and_payload():
    payload = {"messages": [{"role": "user", "content": "x"}], "temperature": 0.0}
    key = request_key("http://h/v1", "m", payload)
    assert key == request_key("http://h/v1/", "m", dict(reversed(list(payload.items()))))
    assert len({key, request_key("http://g/v1", "m", payload), request_key("http://h/v1", "n", payload),
                request_key("http://h/v1", "m", {**payload, "temperature": 1.0})}) == 4


def test_answers_persist_across_instances_and_bad_lines_are_counted(tmp_path):
    cache = ResponseCache(tmp_path / "c")
    assert cache.get("k1") is None and not (tmp_path / "c").exists()  # nothing written until a put
    cache.put("k1", "Hold", "m")
    cache.put("k1", "Hold", "m")  # same answer: not written twice
    cache.put("k2", "Caf\u00e9\nline two", "m")
    path = tmp_path / "c" / CACHE_FILE
    with path.open("a", encoding="utf-8") as f:
        f.write('{"key": "k3", "content"')  # an interrupted write
    again = ResponseCache(tmp_path / "c")
    assert (again.get("k1"), again.get("k2"), again.get("k3")) == ("Hold", "Caf\u00e9\nline two", None)
    assert len(again) == 2 and again.n_corrupt == 1
    rows = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()[:2]]
    assert [sorted(r) for r in rows] == [["content", "key", "model"]] * 2
