"""The interaction encoder's frames from t2i samples of a SYNTHETIC release."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.bench.data.datasets import T2IDataset
from pipeline.bench.evaluator.features import interaction_frames, training_item
from tests.bench.data.factories import build_release, splits
from tests.release.factories import Clip

CLIPS = {"grab": [  # SYNTHETIC
    Clip("s1_mug_0", n_frames=40, splits=splits("train")),
    Clip("s2_ball_0", subject="s2", object="ball", n_frames=30, splits=splits("train")),
]}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> T2IDataset:
    return T2IDataset(build_release(tmp_path_factory.mktemp("evaluator"), CLIPS) / "InterAct", "train")


def test_frames_are_markers_object_motion_and_the_bps_on_every_frame(dataset):
    sample = dataset[0]
    frames = interaction_frames(sample)
    bps = sample["bps"].reshape(-1)
    assert frames.dtype == np.float32
    assert frames.shape == (300, 231 + 9 + bps.size)
    np.testing.assert_array_equal(frames[:, :231], sample["human"])
    np.testing.assert_array_equal(frames[:, 231:240], sample["object"])
    np.testing.assert_array_equal(frames[:, 240:], np.broadcast_to(bps, (300, bps.size)))


def test_training_item_pairs_the_sentence_embedding_with_frames_and_mask(dataset):
    sample = dataset[1]
    sentence, frames, mask = training_item(sample, np.ones(384))
    assert sentence.shape == (384,) and sentence.dtype == np.float32
    np.testing.assert_array_equal(frames, interaction_frames(sample))
    assert mask.dtype == bool and mask.sum() == sample["length"]
    # different objects, different BPS columns
    assert not np.array_equal(interaction_frames(dataset[0])[0, 240:], frames[0, 240:])
