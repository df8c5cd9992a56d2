"""Dataset figures from per-clip quality figures: the rows of the paper's Table 2.

Each figure of `pipeline.quality.clip.clip_quality` is a mean over a clip's frames (the
hand-object gap: over its hand-contact frames), so the dataset figure is the mean over
all frames of all clips: the clip figures weighted by their frame counts (the gap by its
contact-frame counts). Clips whose figure is missing (None or NaN) do not count for it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

TABLE_FIGURES = ("penetration_m", "contact_ratio", "hand_object_gap_m", "jitter_joints", "jitter_object",
                 "jitter_object_rotation", "foot_sliding_m", "self_penetration_m")
GAP = "hand_object_gap_m"


def _present(value) -> bool:
    return value is not None and math.isfinite(float(value))


def dataset_figures(clips: Sequence[dict], n_frames: Sequence[int]) -> dict[str, float | int | None]:
    """``clips`` (the per-clip figures, keyed as `clip_quality` names them) with their frame
    counts -> ``clips``, ``frames`` and the weighted mean of each of `TABLE_FIGURES` (None
    where no clip has it)."""
    if len(clips) != len(n_frames):
        raise ValueError(f"dataset_figures: {len(clips)} clips but {len(n_frames)} frame counts")
    out: dict[str, float | int | None] = {"clips": len(clips), "frames": int(sum(n_frames))}
    for name in TABLE_FIGURES:
        total = weight = 0.0
        for figures, n in zip(clips, n_frames, strict=True):
            value = figures.get(name)
            w = float(figures.get("hand_contact_frames") or 0) if name == GAP else float(n)
            if _present(value) and w > 0:
                total += float(value) * w
                weight += w
        out[name] = total / weight if weight else None
    return out
