"""A SYNTHETIC release for the scoring tests (tests/bench/evaluator/clips.py: random-walk
clips, not captured motion)."""

from __future__ import annotations

import pytest

from tests.bench.data.factories import build_release
from tests.bench.evaluator.clips import CLIPS


@pytest.fixture(scope="session")
def release(tmp_path_factory):
    return build_release(tmp_path_factory.mktemp("scoring-release"), CLIPS) / "InterAct"
