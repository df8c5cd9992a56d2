"""Variety of generated motions: Diversity over the whole set, Multimodality within a text.

Both are mean Euclidean distances between embeddings of randomly drawn pairs of distinct
samples (Guo et al. 2022), drawn from a seeded generator so that a figure is reproducible.
"""

from __future__ import annotations

import numpy as np

from pipeline.bench.metrics.shapes import check_shapes

DIVERSITY_PAIRS = 300  # HumanML3D's diversity_times
MULTIMODALITY_PAIRS = 10  # HumanML3D's multimodality_times, per text


def diversity(features: np.ndarray, pairs: int = DIVERSITY_PAIRS, seed: int = 0) -> float:
    """Mean distance over ``pairs`` random pairs (i, j), i != j, of features (N,D), N >= pairs.

    The first members are ``pairs`` distinct samples (as in HumanML3D); each is paired with
    a uniformly drawn other sample, so that no sample is paired with itself.
    """
    sizes = check_shapes("diversity", features=(features, "N,D"))
    n = sizes["N"]
    if n < max(pairs, 2):
        raise ValueError(f"diversity: features must have shape (N,D) with N >= pairs={pairs} and N >= 2, "
                         f"got {np.shape(features)}")
    x = np.asarray(features, dtype=np.float64)
    rng = np.random.default_rng(seed)
    first = rng.choice(n, size=pairs, replace=False)
    second = (first + rng.integers(1, n, size=pairs)) % n
    return float(np.linalg.norm(x[first] - x[second], axis=1).mean())


def multimodality(features: np.ndarray, pairs: int | None = MULTIMODALITY_PAIRS, seed: int = 0) -> float:
    """Mean distance between generations of one text, over texts: features (M,R,D), R >= 2
    generations per text. Per text ``pairs`` distinct unordered pairs of its generations are
    drawn (None: all R (R-1) / 2 of them)."""
    sizes = check_shapes("multimodality", features=(features, "M,R,D"))
    n_texts, n_gen = sizes["M"], sizes["R"]
    i, j = np.triu_indices(n_gen, k=1)
    if n_texts == 0 or n_gen < 2 or (pairs is not None and not 1 <= pairs <= i.size):
        raise ValueError(f"multimodality: features must have shape (M,R,D) with M >= 1 and "
                         f"R (R-1) / 2 >= pairs={pairs}, got {np.shape(features)}")
    x = np.asarray(features, dtype=np.float64)
    if pairs is None:
        return float(np.linalg.norm(x[:, i] - x[:, j], axis=-1).mean())
    rng = np.random.default_rng(seed)
    chosen = np.stack([rng.choice(i.size, size=pairs, replace=False) for _ in range(n_texts)])  # (M,pairs)
    texts = np.arange(n_texts)[:, None]
    return float(np.linalg.norm(x[texts, i[chosen]] - x[texts, j[chosen]], axis=-1).mean())
