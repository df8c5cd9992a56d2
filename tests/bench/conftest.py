"""One torch thread for every benchmark test (a 2-core machine shared with other jobs)."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    yield
