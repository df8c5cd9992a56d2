from __future__ import annotations

from pathlib import Path

import pytest

from tests.bench.data.factories import build_release, splits
from tests.release.factories import Clip

# SYNTHETIC clips: which split each is in per task, and the cases the datasets must handle
CLIPS = {
    "grab": [
        Clip("s1_mug_0", n_frames=320, splits=splits("train"), texts=2),  # longer than 300: cropped
        Clip("s1_mug_1", n_frames=90, splits=splits("train")),  # shorter than a window: padded
        Clip("s1_mug_2", n_frames=30, splits=splits("train")),  # shorter than a p2f window
        Clip("s2_ball_0", subject="s2", object="ball", n_frames=150, splits=splits("train"), action=None),
        Clip("s2_ball_1", subject="s2", object="ball", n_frames=140, splits=splits("test", o2h="val"), texts=0),
        Clip("s1_mug_3", n_frames=200, splits=splits("test", h2o="train")),
    ],
    "imhd": [
        Clip("s1_bat_0", object="bat", n_frames=260, splits=splits("train")),
        Clip("s1_bat_1", object="bat", n_frames=180, splits=splits("test", o2h="val")),
    ],
}


@pytest.fixture(scope="session")
def release(tmp_path_factory) -> Path:
    """data/release/InterAct of the SYNTHETIC clips."""
    return build_release(tmp_path_factory.mktemp("bench-data"), CLIPS) / "InterAct"
