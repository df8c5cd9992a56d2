"""The HTTP client against a real server on 127.0.0.1 with scripted answers."""

from __future__ import annotations

import pytest

from pipeline.text.chat import EndpointError, EndpointUnreachable
from tests.text.fakes import KEY_ENV, SECRET, Reply, client


@pytest.fixture(autouse=True)
def api_key(monkeypatch):
    monkeypatch.setenv(KEY_ENV, SECRET)


def test_429_and_5xx_retried_with_backoff(scripted_server):
    statuses = iter([429, 503])

    def script(messages, n):
        status = next(statuses, 200)
        return Reply(content="Hold") if status == 200 else Reply(status=status, body=b"{}", headers={"Retry-After": "0"})

    server = scripted_server(script)
    waits: list[float] = []
    chat = client(server.base_url, backoff=0.01, sleep=waits.append)
    assert chat.complete([{"role": "user", "content": "x"}]) == "Hold"
    assert server.n_requests == 3 and waits == [0.01, 0.02]


def test_retries_exhausted_names_the_endpoint(scripted_server):
    server = scripted_server(lambda m, n: Reply(status=500, body=b"boom"))
    chat = client(server.base_url, max_retries=2)
    with pytest.raises(EndpointUnreachable, match=f"{server.base_url}/chat/completions.*3 tries.*HTTP 500"):
        chat.complete([{"role": "user", "content": "x"}])
    assert server.n_requests == 3


def test_client_error_not_retried_and_key_masked(scripted_server):
    # A server that echoes the Authorization header back in its error body.
    server = scripted_server(lambda m, n: Reply(status=401, body=f"bad key Bearer {SECRET}".encode()))
    with pytest.raises(EndpointError) as err:
        client(server.base_url).complete([{"role": "user", "content": "x"}])
    assert server.n_requests == 1
    assert "HTTP 401" in str(err.value) and server.base_url in str(err.value)
    assert SECRET not in str(err.value) and "***" in str(err.value)


def test_answer_not_in_protocol_is_an_error(scripted_server):
    server = scripted_server(lambda m, n: Reply(body=b'{"result": "Hold"}'))
    with pytest.raises(EndpointError, match=r"choices\[0\]\.message\.content"):
        client(server.base_url).complete([{"role": "user", "content": "x"}])


def test_missing_key_variable_is_named(monkeypatch, scripted_server):
    monkeypatch.delenv(KEY_ENV)
    server = scripted_server()
    with pytest.raises(EndpointError, match=KEY_ENV):
        client(server.base_url).complete([{"role": "user", "content": "x"}])
    assert server.n_requests == 0
    client(server.base_url, api_key_env=None).complete([{"role": "user", "content": "x"}])
    assert "Authorization" not in server.requests[-1]["headers"]


def test_redirect_not_followed(scripted_server):
    # Following it would send the Authorization header to whatever host the server names.
    target = scripted_server()
    server = scripted_server(lambda m, n: Reply(status=307, headers={"Location": target.base_url + "/chat/completions"}))
    with pytest.raises(EndpointError, match="HTTP 307"):
        client(server.base_url).complete([{"role": "user", "content": "x"}])
    assert target.n_requests == 0
