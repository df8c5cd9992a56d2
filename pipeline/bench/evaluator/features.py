"""The interaction encoder's per-frame input from a text-task sample (t2i, a2i).

Per frame: the human group (the markers, normalised), the object group (its 6D rotation and
translation, normalised) and the object's BPS code, the same on every frame, so that the
encoder sees which object moves.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

GROUPS = ("human", "object")  # of pipeline.bench.data's samples; "contact" (eta) is not an input


def interaction_frames(sample: Mapping[str, Any], groups: tuple[str, ...] = GROUPS) -> np.ndarray:
    """(L, F) float32 from a sample's groups, each (L, D_g), and its ``bps`` (P,3):
    F = sum of the D_g + 3P."""
    parts = [np.asarray(sample[g], dtype=np.float32) for g in groups]
    bps = np.asarray(sample["bps"], dtype=np.float32).reshape(1, -1)
    return np.concatenate([*parts, np.broadcast_to(bps, (len(parts[0]), bps.shape[1]))], axis=1)


def training_item(sample: Mapping[str, Any], sentence: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(sentence embedding (E,), frames (L, F), mask (L,) bool) of a sample whose text has the
    frozen Sentence-BERT embedding ``sentence`` (E,): what `train_evaluator` takes."""
    return np.asarray(sentence, dtype=np.float32), interaction_frames(sample), np.asarray(sample["mask"], dtype=bool)
