"""Contact of a marker group with the object, frame by frame, and its agreement with the
ground truth: precision, recall, accuracy and F1 (the OMOMO contact metrics).

A frame is in contact when the nearest object point to any marker of the group (e.g. the
fingertips) is closer than 0.05 m.
"""

from __future__ import annotations

import torch

from pipeline.bench.metrics.shapes import check_shapes
from pipeline.geometry.nearest import nearest_points

CONTACT_DISTANCE = 0.05  # m: the benchmark's contact threshold (OMOMO)


def contact_frames(markers: torch.Tensor, object_points: torch.Tensor,
                   threshold: float = CONTACT_DISTANCE) -> torch.Tensor:
    """(...,T) bool: frames where a marker of markers (...,T,K,3) is closer than ``threshold``
    to a point of object_points (...,T,P,3) (the posed object's vertices or samples)."""
    check_shapes("contact_frames", markers=(markers, "...,T,K,3"), object_points=(object_points, "...,T,P,3"))
    markers, object_points = torch.as_tensor(markers), torch.as_tensor(object_points)
    _, _, distance = nearest_points(markers, object_points.to(markers))
    return distance.amin(dim=-1) < threshold


def contact_scores(pred: torch.Tensor, truth: torch.Tensor) -> dict[str, float]:
    """Precision, recall, accuracy and F1 of contact frames pred (...,T) against truth (...,T)
    (bool), per sequence (the last axis) and averaged over the leading axes.

    A sequence with no predicted contact frame has precision 1, one with no true contact
    frame recall 1 (nothing was wrong or missed); F1 is 0 where precision and recall are.
    """
    check_shapes("contact_scores", pred=(pred, "...,T"), truth=(truth, "...,T"))
    pred, truth = torch.as_tensor(pred, dtype=torch.bool), torch.as_tensor(truth, dtype=torch.bool)
    if pred.shape[-1] == 0:
        raise ValueError(f"contact_scores: pred must have shape (...,T) with T >= 1, got {tuple(pred.shape)}")
    tp = (pred & truth).sum(-1).double()
    predicted, actual = pred.sum(-1).double(), truth.sum(-1).double()
    one = torch.ones_like(tp)
    precision = torch.where(predicted > 0, tp / predicted.clamp_min(1.0), one)
    recall = torch.where(actual > 0, tp / actual.clamp_min(1.0), one)
    accuracy = (pred == truth).double().mean(-1)
    total = precision + recall
    f1 = torch.where(total > 0, 2.0 * precision * recall / total.clamp_min(1e-12), torch.zeros_like(tp))
    return {"precision": float(precision.mean()), "recall": float(recall.mean()),
            "accuracy": float(accuracy.mean()), "f1": float(f1.mean())}
