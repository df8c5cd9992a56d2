"""Object motion errors: translation error, O_err on rotation matrices, and the rotation
error on quaternions (wxyz, `pipeline.geometry.rotations`), where q and -q are one rotation.

T_err: mean L2 distance of translations. O_err (OMOMO's h2o metric): mean
||I - R_pred R_gt^T||_F, 2 sqrt(2) sin(theta / 2) for a rotation error of angle theta.
Quaternion error (InterDiff's p2f metric): mean min(||q - q_gt||_1, ||q + q_gt||_1).
Rotation angle error: mean geodesic angle (rad), 2 acos(|<q, q_gt>|) for unit quaternions.
"""

from __future__ import annotations

import torch

from pipeline.bench.metrics.shapes import check_shapes
from pipeline.geometry.rotations import quaternion_to_matrix, relative_rotation_angle


def translation_error(pred: torch.Tensor, truth: torch.Tensor) -> float:
    """T_err: mean L2 distance of object translations pred (...,3) from truth (...,3)."""
    check_shapes("translation_error", pred=(pred, "...,3"), truth=(truth, "...,3"))
    pred, truth = torch.as_tensor(pred), torch.as_tensor(truth)
    return float(torch.linalg.vector_norm(pred - truth.to(pred), dim=-1).mean())


def orientation_error(pred: torch.Tensor, truth: torch.Tensor) -> float:
    """O_err: mean ||I - R_pred R_gt^T||_F of rotation matrices pred (...,3,3), truth (...,3,3)."""
    check_shapes("orientation_error", pred=(pred, "...,3,3"), truth=(truth, "...,3,3"))
    pred, truth = torch.as_tensor(pred), torch.as_tensor(truth)
    eye = torch.eye(3, dtype=pred.dtype, device=pred.device)
    residual = eye - pred @ truth.to(pred).transpose(-1, -2)
    return float(torch.linalg.matrix_norm(residual).mean())


def quaternion_error(pred: torch.Tensor, truth: torch.Tensor) -> float:
    """Mean min(||q - q_gt||_1, ||q + q_gt||_1) of unit quaternions pred (...,4), truth (...,4)."""
    check_shapes("quaternion_error", pred=(pred, "...,4"), truth=(truth, "...,4"))
    pred, truth = torch.as_tensor(pred), torch.as_tensor(truth)
    truth = truth.to(pred)
    same, flipped = (pred - truth).abs().sum(-1), (pred + truth).abs().sum(-1)
    return float(torch.minimum(same, flipped).mean())


def rotation_angle_error(pred: torch.Tensor, truth: torch.Tensor) -> float:
    """Mean geodesic angle (rad, in [0, pi]) between quaternions pred (...,4) and truth (...,4)."""
    check_shapes("rotation_angle_error", pred=(pred, "...,4"), truth=(truth, "...,4"))
    pred, truth = torch.as_tensor(pred), torch.as_tensor(truth)
    angle = relative_rotation_angle(quaternion_to_matrix(pred), quaternion_to_matrix(truth.to(pred)))
    return float(angle.mean())
