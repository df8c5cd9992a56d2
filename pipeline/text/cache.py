"""A response cache on disk: one JSON line per answer, keyed by a hash of what was asked.

The key is the SHA-256 of (base URL, model, request payload); the API key is never part of
a request payload and never reaches this file. Lines are appended with one ``write`` on a
file opened for appending, so parallel writers do not tear each other's lines; a line that
does not parse (an interrupted write) is counted in ``n_corrupt`` and ignored.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

CACHE_FILE = "responses.jsonl"


def request_key(base_url: str, model: str, payload: Any) -> str:
    """Hex SHA-256 of the endpoint, the model and the JSON payload (keys sorted)."""
    blob = json.dumps([base_url.rstrip("/"), model, payload], sort_keys=True, ensure_ascii=False,
                      separators=(",", ":"))
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


class ResponseCache:
    """key -> answer text, kept in ``<folder>/responses.jsonl``."""

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)
        self.path = self.folder / CACHE_FILE
        self._answers: dict[str, str] = {}
        self.n_corrupt = 0
        if self.path.is_file():
            for line in self.path.read_text(encoding="utf-8").splitlines():
                try:
                    row = json.loads(line)
                    self._answers[row["key"]] = row["content"]
                except (ValueError, KeyError, TypeError):
                    self.n_corrupt += 1

    def __len__(self) -> int:
        return len(self._answers)

    def get(self, key: str) -> str | None:
        return self._answers.get(key)

    def put(self, key: str, content: str, model: str = "") -> None:
        if self._answers.get(key) == content:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        line = json.dumps({"key": key, "model": model, "content": content}, ensure_ascii=False) + "\n"
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line.encode("utf-8"))
        finally:
            os.close(fd)
        self._answers[key] = content
