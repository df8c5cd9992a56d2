"""SYNTHETIC clips of the evaluator's release tests (tests/bench/data/factories.py writes
their random-walk motion): t2i train 6 usable clips, test 4 usable (R@3 needs 3) plus one
without text, which the t2i dataset skips."""

from __future__ import annotations

from tests.bench.data.factories import splits
from tests.release.factories import Clip

CLIPS = {
    "grab": [
        *(Clip(f"s1_mug_{i}", n_frames=60 + 10 * i, splits=splits("train"), texts=1 + i % 2) for i in range(4)),
        Clip("s2_ball_0", subject="s2", object="ball", n_frames=80, splits=splits("train")),
        Clip("s2_ball_1", subject="s2", object="ball", n_frames=70, splits=splits("test"), texts=0),
        Clip("s2_ball_2", subject="s2", object="ball", n_frames=90, splits=splits("test")),
        Clip("s1_mug_4", n_frames=75, splits=splits("test")),
    ],
    "imhd": [
        Clip("s1_bat_0", object="bat", n_frames=65, splits=splits("train")),
        Clip("s1_bat_1", object="bat", n_frames=85, splits=splits("test")),
        Clip("s1_bat_2", object="bat", n_frames=55, splits=splits("test")),
    ],
}
N_TRAIN, N_TEST = 6, 4
# every t2i clip in train or val: the test split is empty
NO_TEST = {"grab": [Clip("s1_mug_0", n_frames=60, splits=splits("train")),
                    Clip("s1_mug_1", n_frames=60, splits=splits("train", t2i="val"))]}
# every t2i clip in test or val: the train split is empty
NO_TRAIN = {"grab": [Clip("s1_mug_0", n_frames=60, splits=splits("test")),
                     Clip("s1_mug_1", n_frames=60, splits=splits("val"))]}
