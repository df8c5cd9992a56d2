"""Physical plausibility of generated interactions: penetration, contact ratio, foot sliding.

The figures are the data stages' own (`pipeline.quality.metrics`), here applied to
generated body points (vertices or markers) and object motion, so that generated and
released clips are measured by one implementation.
"""

from __future__ import annotations

import torch

from pipeline.bench.metrics.shapes import check_shapes
from pipeline.quality.distances import ObjectSDF
from pipeline.quality.metrics import (
    CONTACT_THRESHOLD,
    FOOT_HEIGHT,
    contact_ratio,
    penetration_depth,
)
from pipeline.quality.metrics import foot_sliding as clip_foot_sliding


def interaction_plausibility(points: torch.Tensor, rotation: torch.Tensor, translation: torch.Tensor,
                             sdf: ObjectSDF, scale: torch.Tensor | None = None,
                             threshold: float = CONTACT_THRESHOLD) -> dict[str, float]:
    """Penetration (m) and contact ratio of one clip's body points (T,K,3) against its object
    posed by rotation (T,3,3), translation (T,3) and ``scale`` (T,) (None: 1), through the
    object's SDF grid ``sdf``; contact within ``threshold`` (the paper's 0.02 m)."""
    shapes = {"points": (points, "T,K,3"), "rotation": (rotation, "T,3,3"), "translation": (translation, "T,3")}
    if scale is not None:
        shapes["scale"] = (scale, "T")
    check_shapes("interaction_plausibility", **shapes)
    as_tensor = {"dtype": sdf.values.dtype, "device": sdf.values.device}
    points, rotation, translation = (torch.as_tensor(a, **as_tensor) for a in (points, rotation, translation))
    signed = sdf(points, rotation, translation, scale=None if scale is None else torch.as_tensor(scale, **as_tensor))
    return {"penetration_m": penetration_depth(signed),
            "contact_ratio": contact_ratio(signed, threshold=threshold)}


def foot_sliding(foot_points: torch.Tensor, height: float = FOOT_HEIGHT, up: int = 1) -> float:
    """Foot sliding (m per frame and point) of foot points (...,T,F,3), y-up by default: the
    clip figure of `pipeline.quality.metrics.foot_sliding` (the floor is each clip's lowest
    foot height), averaged over the clips of the leading axes."""
    check_shapes("foot_sliding", foot_points=(foot_points, "...,T,F,3"))
    clips = torch.as_tensor(foot_points)
    clips = clips.reshape(-1, *clips.shape[-3:])
    return float(sum(clip_foot_sliding(clip, height, up) for clip in clips) / max(len(clips), 1))
