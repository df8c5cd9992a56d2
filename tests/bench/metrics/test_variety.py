"""Diversity and Multimodality on point sets whose pair distances are known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.bench.metrics.variety import DIVERSITY_PAIRS, diversity, multimodality


def _simplex(n: int, side: float) -> np.ndarray:
    """n points (n,n) all at distance ``side`` from each other."""
    return np.eye(n) * side / math.sqrt(2.0)


def test_diversity_of_equidistant_points_is_their_distance_so_no_sample_pairs_with_itself():
    # any self-pair would add a 0 and pull the mean below the side
    assert diversity(_simplex(DIVERSITY_PAIRS, 2.5)) == pytest.approx(2.5, rel=1e-12)
    for seed in range(20):  # with 3 samples a self-pair would be drawn a third of the time
        assert diversity(_simplex(3, 1.0), pairs=3, seed=seed) == pytest.approx(1.0, rel=1e-12)


def test_diversity_of_gaussian_samples_is_the_mean_rayleigh_distance():
    # x, y ~ N(0, I_2): x - y ~ N(0, 2 I_2), so |x - y| is Rayleigh(sqrt 2) with mean sqrt(pi)
    rng = np.random.default_rng(0)
    features = rng.normal(size=(20_000, 2))
    assert diversity(features, pairs=10_000, seed=1) == pytest.approx(math.sqrt(math.pi), abs=0.04)
    assert diversity(features, seed=3) == diversity(features, seed=3)
    assert diversity(features, seed=3) != diversity(features, seed=4)


def test_multimodality_over_all_pairs_by_hand():
    # text 0: generations at 0, 1, 3 -> pair distances 1, 3, 2 (mean 2); text 1: all at 5 -> 0
    features = np.array([[[0.0], [1.0], [3.0]], [[5.0], [5.0], [5.0]]])
    assert multimodality(features, pairs=None) == pytest.approx(1.0)
    assert multimodality(features, pairs=3, seed=5) == pytest.approx(1.0)  # all 3 pairs drawn
    one = multimodality(features[:1], pairs=1, seed=5)
    assert one in (1.0, 2.0, 3.0)


def test_multimodality_stays_within_each_text():
    # per text equidistant generations (side 1 and 3): drawn pairs give exactly (1 + 3) / 2,
    # however far the texts' groups are apart
    features = np.stack([_simplex(6, 1.0), _simplex(6, 3.0) + 100.0])
    assert multimodality(features, pairs=10, seed=2) == pytest.approx(2.0, rel=1e-12)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="N >= pairs=300"):
        diversity(np.zeros((299, 4)))
    with pytest.raises(ValueError, match=r"diversity: features must have shape \(N,D\), got \(5,\)"):
        diversity(np.zeros(5), pairs=2)
    with pytest.raises(ValueError, match=r"multimodality: features must have shape \(M,R,D\)"):
        multimodality(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="pairs=10"):
        multimodality(np.zeros((4, 4, 3)))  # 4 generations make only 6 pairs
