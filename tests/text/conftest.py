"""Fixtures of the text tests (the doubles themselves are in ``fakes.py``)."""

from __future__ import annotations

import socket

import pytest

from tests.text.fakes import BagOfWordsEncoder, ScriptedServer


@pytest.fixture
def scripted_server():
    """A factory: ``scripted_server(script=None)`` starts a `ScriptedServer`, stopped after the test."""
    started: list[ScriptedServer] = []

    def start(script=None) -> ScriptedServer:
        server = ScriptedServer(script).__enter__()
        started.append(server)
        return server

    yield start
    for server in started:
        server.__exit__(None, None, None)


@pytest.fixture
def closed_port_url() -> str:
    """A base URL on 127.0.0.1 whose port nothing listens on."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"http://127.0.0.1:{port}/v1"


@pytest.fixture
def bow_encoder() -> BagOfWordsEncoder:
    return BagOfWordsEncoder()
