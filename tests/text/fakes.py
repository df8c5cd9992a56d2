"""Test doubles of the text tests: a real OpenAI-compatible HTTP server on 127.0.0.1 with
scripted answers, and a small deterministic encoder that stands in for the sentence model."""

from __future__ import annotations

import json
import re
import threading
import time
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np

from pipeline.text.cache import ResponseCache
from pipeline.text.chat import ChatClient


@dataclass
class Reply:
    status: int = 200
    content: str | None = None  # chat answer; None: ``body`` is sent as is
    body: bytes = b""
    delay: float = 0.0  # seconds to sleep before answering
    headers: dict[str, str] = field(default_factory=dict)


def chat_body(content: str) -> bytes:
    return json.dumps({"id": "x", "object": "chat.completion",
                       "choices": [{"index": 0, "message": {"role": "assistant", "content": content},
                                    "finish_reason": "stop"}]}).encode()


def default_answer(messages: list[dict[str, str]]) -> str:
    """A plausible scripted answer for the three prompts of the LLM backend."""
    system, text = messages[0]["content"], messages[-1]["content"]
    if "shorten" in system:
        return text.split(",")[0].rstrip(".") + "."
    if "rephrase" in system:
        return text.replace("A person", "Someone", 1)
    words = text.lower()
    for verb, label in (("sit", "Sit"), ("kick", "Kick"), ("lift", "Lift"), ("carr", "Carry")):
        if verb in words:
            return label
    return "Hold"


class ScriptedServer:
    """``POST /v1/chat/completions`` answered by ``script(messages, n) -> Reply`` (n: the
    request's 1-based number). Records every request (path, headers, JSON body)."""

    def __init__(self, script: Callable[[list[dict[str, str]], int], Reply] | None = None):
        self.script = script or (lambda messages, n: Reply(content=default_answer(messages)))
        self.requests: list[dict] = []
        self._lock = threading.Lock()
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # keep the test output clean
                pass

            def do_POST(self):
                length = int(self.headers.get("Content-Length", 0))
                payload = json.loads(self.rfile.read(length) or b"{}")
                with server._lock:
                    server.requests.append({"path": self.path, "headers": dict(self.headers), "json": payload})
                    n = len(server.requests)
                reply = server.script(payload.get("messages", []), n)
                if reply.delay:
                    time.sleep(reply.delay)
                body = chat_body(reply.content) if reply.content is not None else reply.body
                try:
                    self.send_response(reply.status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(body)))
                    for k, v in reply.headers.items():
                        self.send_header(k, v)
                    self.end_headers()
                    self.wfile.write(body)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up (timeout test)

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.05},
                                       daemon=True)

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"

    @property
    def n_requests(self) -> int:
        with self._lock:
            return len(self.requests)

    def __enter__(self) -> ScriptedServer:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self.thread.join(timeout=5)


class BagOfWordsEncoder:
    """Texts -> (N,64) unit bag-of-words vectors (crc32 of each lowercased word); a fast,
    deterministic stand-in for the sentence model where the model itself is not under test."""

    name = "test-bag-of-words"

    def __init__(self, dim: int = 64):
        self.dim = dim
        self.calls: list[list[str]] = []

    def encode(self, texts: Sequence[str]) -> np.ndarray:
        self.calls.append(list(texts))
        out = np.zeros((len(texts), self.dim), dtype=np.float32)
        for i, text in enumerate(texts):
            for word in re.findall(r"[a-z]+", text.lower()):
                out[i, zlib.crc32(word.encode()) % self.dim] += 1.0
        return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)


# The API key the tests put in the environment; it must never reach a file or a message.
KEY_ENV = "INTERACT_TEST_LLM_KEY"
SECRET = "sk-test-7f3a9c1e5b2d4068a1c3e5f7092b4d6f"


def client(url: str, cache_dir: Path | None = None, **kw) -> ChatClient:
    """A `ChatClient` with short timeouts and the test key variable; ``kw`` overrides."""
    opts = {"model": "test-model", "api_key_env": KEY_ENV, "timeout": 2.0, "max_retries": 2, "backoff": 0.01}
    opts.update(kw)
    return ChatClient(url, cache=ResponseCache(cache_dir) if cache_dir else None, **opts)
