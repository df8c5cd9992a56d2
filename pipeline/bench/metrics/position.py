"""MPMPE: mean per-marker position error, global and root-aligned (OMOMO, InterDiff).

In the units of the input (metres in the release; the paper's o2h table is in cm).
"""

from __future__ import annotations

import torch

from pipeline.bench.metrics.shapes import check_shapes


def mpmpe(pred: torch.Tensor, truth: torch.Tensor) -> float:
    """Mean Euclidean error over markers and frames of pred (...,T,M,3) against truth (...,T,M,3)."""
    check_shapes("mpmpe", pred=(pred, "...,T,M,3"), truth=(truth, "...,T,M,3"))
    pred, truth = torch.as_tensor(pred), torch.as_tensor(truth)
    return float(torch.linalg.vector_norm(pred - truth.to(pred), dim=-1).mean())


def local_mpmpe(pred: torch.Tensor, truth: torch.Tensor, root: int) -> float:
    """MPMPE after moving each frame's ``root`` marker (e.g. the pelvis) of pred (...,T,M,3)
    and of truth (...,T,M,3) to the origin: the pose error without the trajectory error."""
    sizes = check_shapes("local_mpmpe", pred=(pred, "...,T,M,3"), truth=(truth, "...,T,M,3"))
    if not 0 <= root < sizes["M"]:
        raise ValueError(f"local_mpmpe: root must be a marker index in [0, {sizes['M']}), got {root}")
    pred, truth = torch.as_tensor(pred), torch.as_tensor(truth)
    return mpmpe(pred - pred[..., root : root + 1, :], truth - truth[..., root : root + 1, :])
