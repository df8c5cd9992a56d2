"""A client for any OpenAI-compatible chat endpoint (``POST {base_url}/chat/completions``).

Standard library only. Timeouts, dropped connections, HTTP 429 and 5xx are retried with
exponential backoff (``backoff * 2**attempt`` seconds, at least what a ``Retry-After``
header asks, at most ``max_backoff``); other HTTP errors stop at once. Answers are read
from and written to a `ResponseCache` when one is given, so a rerun sends nothing.

The API key is read from the environment variable named by ``api_key_env`` at request
time, sent only in the ``Authorization`` header, and masked in every error message.
Redirects are not followed, so the header never travels to another host.
"""

from __future__ import annotations

import http.client
import json
import os
import time
import urllib.error
import urllib.request
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pipeline.text.cache import ResponseCache, request_key

Messages = list[dict[str, str]]
_MASK = "***"


class _NoRedirect(urllib.request.HTTPRedirectHandler):
    def redirect_request(self, req, fp, code, msg, headers, newurl):
        return None  # the 3xx then surfaces as an HTTPError


_OPENER = urllib.request.build_opener(_NoRedirect)


class EndpointError(RuntimeError):
    """The endpoint answered in a way no retry can fix (bad request, auth, not the protocol)."""

    def __init__(self, endpoint: str, message: str):
        self.endpoint = endpoint
        super().__init__(f"LLM endpoint {endpoint}: {message}")


class EndpointUnreachable(EndpointError):
    """No answer from the endpoint after every retry (refused, timed out, 429 or 5xx)."""


@dataclass
class ChatClient:
    base_url: str
    model: str
    api_key_env: str | None = None
    timeout: float = 60.0
    max_retries: int = 5
    backoff: float = 1.0
    max_backoff: float = 60.0
    temperature: float = 0.0
    cache: ResponseCache | None = None
    sleep: Callable[[float], None] = time.sleep
    n_requests: int = field(default=0, init=False)  # HTTP attempts made, retries included

    @property
    def endpoint(self) -> str:
        return self.base_url.rstrip("/") + "/chat/completions"

    def payload(self, messages: Messages) -> dict[str, Any]:
        return {"model": self.model, "messages": messages, "temperature": self.temperature}

    def key(self, messages: Messages) -> str:
        return request_key(self.base_url, self.model, self.payload(messages))

    def cached(self, messages: Messages) -> str | None:
        """The cached answer to ``messages``, or None; sends nothing."""
        return None if self.cache is None else self.cache.get(self.key(messages))

    def complete(self, messages: Messages) -> str:
        """The answer text (``choices[0].message.content``) to ``messages``."""
        hit = self.cached(messages)
        if hit is not None:
            return hit
        content = self._post(self.payload(messages))
        if self.cache is not None:
            self.cache.put(self.key(messages), content, self.model)
        return content

    def _api_key(self) -> str | None:
        if not self.api_key_env:
            return None
        value = os.environ.get(self.api_key_env)
        if not value:
            raise EndpointError(self.endpoint, f"environment variable {self.api_key_env} (llm.api_key_env) "
                                               "is not set; it must hold the API key")
        return value

    def _post(self, payload: dict[str, Any]) -> str:
        api_key = self._api_key()
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if api_key:
            headers["Authorization"] = f"Bearer {api_key}"
        body = json.dumps(payload).encode("utf-8")

        def masked(text: str) -> str:
            return text.replace(api_key, _MASK) if api_key else text

        last = "no attempt"
        for attempt in range(self.max_retries + 1):
            asked_wait = 0.0
            self.n_requests += 1
            request = urllib.request.Request(self.endpoint, data=body, headers=headers, method="POST")
            try:
                with _OPENER.open(request, timeout=self.timeout) as response:
                    return _content(response.read(), self.endpoint, masked)
            except urllib.error.HTTPError as err:
                if err.code != 429 and err.code < 500:
                    detail = masked(_excerpt(err.read() if err.fp is not None else b""))
                    raise EndpointError(self.endpoint, f"HTTP {err.code} {err.reason}: {detail}") from None
                last = f"HTTP {err.code} {err.reason}"
                asked_wait = _retry_after(err.headers.get("Retry-After"))
            except (urllib.error.URLError, TimeoutError, ConnectionError, http.client.HTTPException) as err:
                reason = err.reason if isinstance(err, urllib.error.URLError) else err
                last = masked(f"{type(reason).__name__}: {reason}")
            if attempt < self.max_retries:
                self.sleep(min(max(self.backoff * 2**attempt, asked_wait), self.max_backoff))
        raise EndpointUnreachable(self.endpoint, f"no answer after {self.max_retries + 1} tries "
                                                 f"(timeout {self.timeout} s; last: {last})")


def _retry_after(value: str | None) -> float:
    try:
        return max(float(value), 0.0) if value else 0.0
    except ValueError:
        return 0.0


def _excerpt(raw: bytes, limit: int = 300) -> str:
    text = raw.decode("utf-8", errors="replace").strip()
    return text if len(text) <= limit else text[:limit] + "..."


def _content(raw: bytes, endpoint: str, masked: Callable[[str], str]) -> str:
    """``choices[0].message.content`` of a chat completion response body."""
    try:
        content = json.loads(raw)["choices"][0]["message"]["content"]
    except (ValueError, KeyError, IndexError, TypeError):
        raise EndpointError(endpoint, "answer is not an OpenAI chat completion "
                                      f"(choices[0].message.content): {masked(_excerpt(raw))}") from None
    if not isinstance(content, str):
        raise EndpointError(endpoint, f"choices[0].message.content is {type(content).__name__}, expected text")
    return content
