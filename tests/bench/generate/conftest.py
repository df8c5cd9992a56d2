"""A SYNTHETIC release for the generator tests: the task-dataset tests' clips
(tests/bench/data/conftest.py), built once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.bench.data.conftest import CLIPS
from tests.bench.data.factories import build_release


@pytest.fixture(scope="session")
def release(tmp_path_factory) -> Path:
    """data/release/InterAct of the SYNTHETIC clips."""
    return build_release(tmp_path_factory.mktemp("bench-generate"), CLIPS) / "InterAct"
