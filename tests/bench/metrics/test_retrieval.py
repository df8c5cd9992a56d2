"""R-Precision on embeddings whose ranks are built in; MM Dist by hand."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.bench.metrics.retrieval import R_PRECISION_BATCH, mm_dist, r_precision


def _batch_with_ranks(offset: float) -> tuple[np.ndarray, np.ndarray]:
    """1-D embeddings: motions at 0, 10, 20, 30; text i sits so that its own motion is the
    (i+1)-th nearest: distances to the motions are (0,..), (4,6,..), (3,7,17,..), (1,9,19,29)."""
    motion = np.array([0.0, 10.0, 20.0, 30.0]) + offset
    text = np.array([0.0, 4.0, 3.0, 1.0]) + offset
    return text[:, None], motion[:, None]


def test_hits_follow_the_built_in_ranks_batch_by_batch():
    text, motion = _batch_with_ranks(0.0)  # ranks 0, 1, 2, 3
    np.testing.assert_allclose(r_precision(text, motion, batch_size=4), [1 / 4, 2 / 4, 3 / 4])
    # a second batch where every pair is nearest, far from the first: 5/8, 6/8, 7/8
    far_motion = 1000.0 + 10.0 * np.arange(4)[:, None]
    text2, motion2 = np.vstack([text, far_motion]), np.vstack([motion, far_motion])
    np.testing.assert_allclose(r_precision(text2, motion2, batch_size=4), [5 / 8, 6 / 8, 7 / 8])
    # an incomplete last batch is dropped: a text far from its motion changes nothing
    text3, motion3 = np.vstack([text2, [[0.0]]]), np.vstack([motion2, [[500.0]]])
    np.testing.assert_allclose(r_precision(text3, motion3, batch_size=4), [5 / 8, 6 / 8, 7 / 8])


def test_only_the_batch_competes():
    # in batches of 2 the pairs (0, 0), (4, 10) | (3, 20), (1, 30): text 2's competitor at 0
    # is in the other batch, so its rank drops from 2 to 0 (hit); text 1 still has motion 0
    # closer (miss), text 3 has motion 20 closer (miss): top-1 = 2/4, where batches of 4 give 1/4
    text, motion = _batch_with_ranks(0.0)
    np.testing.assert_allclose(r_precision(text, motion, top_k=1, batch_size=2), [2 / 4])


def test_unrelated_embeddings_score_chance():
    rng = np.random.default_rng(0)
    n = R_PRECISION_BATCH * 300
    got = r_precision(rng.normal(size=(n, 8)), rng.normal(size=(n, 8)))
    np.testing.assert_allclose(got, np.arange(1, 4) / R_PRECISION_BATCH, atol=0.006)
    aligned = rng.normal(size=(n, 8))
    np.testing.assert_allclose(r_precision(aligned + 0.01 * rng.normal(size=(n, 8)), aligned), [1.0, 1.0, 1.0])


def test_mm_dist_is_the_mean_paired_distance():
    text = np.array([[0.0, 0.0], [1.0, 1.0]])
    motion = np.array([[3.0, 4.0], [1.0, 2.0]])
    assert mm_dist(text, motion) == pytest.approx((5.0 + 1.0) / 2)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match=r"r_precision: motion must have shape \(N,D\) with N=64, D=4, got \(63, 4\)"):
        r_precision(np.zeros((64, 4)), np.zeros((63, 4)))
    with pytest.raises(ValueError, match="N >= batch_size=64"):
        r_precision(np.zeros((10, 4)), np.zeros((10, 4)))
    with pytest.raises(ValueError, match=r"mm_dist: motion must have shape \(N,D\)"):
        mm_dist(np.zeros((3, 4)), np.zeros((3, 5)))
