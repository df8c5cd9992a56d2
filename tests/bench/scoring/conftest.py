"""A SYNTHETIC release for the scoring tests (tests/bench/evaluator/clips.py: random-walk
clips, not captured motion) and one torch thread (a 2-core machine shared with other jobs)."""

from __future__ import annotations

import pytest
import torch

from tests.bench.data.factories import build_release
from tests.bench.evaluator.clips import CLIPS


@pytest.fixture(autouse=True)
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def release(tmp_path_factory):
    return build_release(tmp_path_factory.mktemp("scoring-release"), CLIPS) / "InterAct"
