"""The random trajectory offsets of InterAct-X augmentation (numpy only: the filter reads
their range without the optimiser)."""

from __future__ import annotations

import numpy as np

from schemas.optim import AugmentParams


def draw_offset(lowest_height: float, params: AugmentParams, seed: int) -> np.ndarray:
    """The trajectory offset (3,) m: uniform in [-h, h] x [-v, v] x [-h, h]; no vertical part
    when the object's lowest point ``lowest_height`` over the clip is within
    ``ground_contact_m`` of the ground."""
    rng = np.random.default_rng(seed)
    ranges = np.array([params.horizontal_range_m, params.vertical_range_m, params.horizontal_range_m])
    offset = rng.uniform(-1.0, 1.0, 3) * ranges
    if lowest_height <= params.ground_contact_m:
        offset[1] = 0.0
    return offset


def max_offset(params: AugmentParams) -> float:
    """The largest offset (m) `draw_offset` can draw: the corner of its box."""
    return float(np.linalg.norm([params.horizontal_range_m, params.vertical_range_m, params.horizontal_range_m]))
