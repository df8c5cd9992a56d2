"""Text-motion alignment: R-Precision and MM Dist (Guo et al. 2022, the HumanML3D protocol).

Both compare a text's embedding with its paired motion's embedding by Euclidean distance,
in the contrastive evaluator's feature space.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import cdist

from pipeline.bench.metrics.shapes import check_shapes

R_PRECISION_BATCH = 64  # the paper's batch (Table 1); HumanML3D uses 32


def r_precision(text: np.ndarray, motion: np.ndarray, top_k: int = 3,
                batch_size: int = R_PRECISION_BATCH) -> np.ndarray:
    """R-Precision top-1..top_k (top_k,) of paired embeddings text (N,D), motion (N,D).

    The pairs are cut, in the order given, into batches of ``batch_size`` (an incomplete
    last batch is dropped, as HumanML3D's loader does; shuffle before to draw batches at
    random). In each batch every text ranks the batch's motions by Euclidean distance; it
    is a top-k hit when fewer than k motions are strictly closer than its own. Hits over
    all texts of the full batches.
    """
    sizes = check_shapes("r_precision", text=(text, "N,D"), motion=(motion, "N,D"))
    if not 1 <= top_k <= batch_size:
        raise ValueError(f"r_precision: need 1 <= top_k <= batch_size, got top_k={top_k}, batch_size={batch_size}")
    n_batches = sizes["N"] // batch_size
    if n_batches == 0:
        raise ValueError(f"r_precision: text must have shape (N,D) with N >= batch_size={batch_size}, "
                         f"got {np.shape(text)}")
    text, motion = np.asarray(text, dtype=np.float64), np.asarray(motion, dtype=np.float64)
    hits = np.zeros(top_k)
    for b in range(n_batches):
        rows = slice(b * batch_size, (b + 1) * batch_size)
        distance = cdist(text[rows], motion[rows])
        rank = (distance < np.diag(distance)[:, None]).sum(axis=1)  # motions closer than the pair
        hits += (rank[:, None] < np.arange(1, top_k + 1)).sum(axis=0)
    return hits / (n_batches * batch_size)


def mm_dist(text: np.ndarray, motion: np.ndarray) -> float:
    """MM Dist: mean Euclidean distance between paired embeddings text (N,D), motion (N,D)."""
    check_shapes("mm_dist", text=(text, "N,D"), motion=(motion, "N,D"))
    diff = np.asarray(text, dtype=np.float64) - np.asarray(motion, dtype=np.float64)
    return float(np.linalg.norm(diff, axis=1).mean())
