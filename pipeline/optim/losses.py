"""The terms of the correction and augmentation objectives, as pure functions of tensors.

Each returns a scalar: a mean over frames of a per-frame sum (so weights do not depend on
the clip's length). Vertex sums take optional per-vertex weights (K,), the number of
full-mesh vertices each sampled vertex stands for.
"""

from __future__ import annotations

import torch

EPS = 1e-12  # keeps norms differentiable at zero


def _weigh(values: torch.Tensor, weights: torch.Tensor | None) -> torch.Tensor:
    return values if weights is None else values * weights


def penetration(signed_distance: torch.Tensor, weights: torch.Tensor | None = None) -> torch.Tensor:
    """E_pene: -sum_k min(sd_k, 0) per frame; signed_distance (N,K), < 0 inside."""
    return _weigh((-signed_distance).clamp_min(0.0), weights).sum(-1).mean()


def contact(distance: torch.Tensor, indicator: torch.Tensor, weights: torch.Tensor | None = None) -> torch.Tensor:
    """E_cont: c_i * sum_j d_j[i] per frame; distance (N,K) >= 0, indicator c (N,), weights
    (K,) or (N,K) (zero for vertices left out)."""
    return (indicator * _weigh(distance, weights).sum(-1)).mean()


def smoothness(x: torch.Tensor, velocity_weight: float = 1.0, acceleration_weight: float = 1.0) -> torch.Tensor:
    """E_smooth: squared first and second differences along the frames of x (N,...)."""
    total = x.new_zeros(())
    if x.shape[0] >= 2:
        v = x[1:] - x[:-1]
        total = total + velocity_weight * v.pow(2).reshape(v.shape[0], -1).sum(-1).sum() / x.shape[0]
        if x.shape[0] >= 3:
            a = v[1:] - v[:-1]
            total = total + acceleration_weight * a.pow(2).reshape(a.shape[0], -1).sum(-1).sum() / x.shape[0]
    return total


def frame_norm(x: torch.Tensor) -> torch.Tensor:
    """Per-frame L2 norm (N,) of x (N,...), differentiable at zero."""
    return torch.sqrt(x.reshape(x.shape[0], -1).pow(2).sum(-1) + EPS)


def reconstruction(x: torch.Tensor, target: torch.Tensor, squared: bool = True) -> torch.Tensor:
    """E_rec: ||x_i - x*_i||^2 per frame (``squared``) or the paper's plain norm; x, target (N,...)."""
    if squared:
        return (x - target).pow(2).reshape(x.shape[0], -1).sum(-1).mean()
    return frame_norm(x - target).mean()


def range_of_motion(pose: torch.Tensor, lower: torch.Tensor, upper: torch.Tensor) -> torch.Tensor:
    """E_prior: ||min(p - lower, 0)||^2 + ||max(p - upper, 0)||^2 per frame; pose (N,...)
    and limits broadcastable to it."""
    below = (lower - pose).clamp_min(0.0)
    above = (pose - upper).clamp_min(0.0)
    return (below.pow(2) + above.pow(2)).reshape(pose.shape[0], -1).sum(-1).mean()


def below_ground(heights: torch.Tensor, weights: torch.Tensor | None = None) -> torch.Tensor:
    """Depth below the ground y = 0 summed per frame; heights (N,K)."""
    return _weigh((-heights).clamp_min(0.0), weights).sum(-1).mean()


def foot_skate(feet: torch.Tensor, planted: torch.Tensor, up: int = 1) -> torch.Tensor:
    """Horizontal step lengths of foot points (N,F,3) from frame i to i+1 where planted (N-1,F)."""
    if feet.shape[0] < 2:
        return feet.new_zeros(())
    horizontal = [a for a in range(3) if a != up]
    step = feet[1:, :, horizontal] - feet[:-1, :, horizontal]
    length = torch.sqrt(step.pow(2).sum(-1) + EPS)
    return (length * planted).sum() / feet.shape[0]


def alignment(distance: torch.Tensor, reference: torch.Tensor, eps: float) -> torch.Tensor:
    """E_align: sum over pairs of (D_hat - D)^2 / (D_hat + eps)^2 per frame; distance,
    reference (N,P) (pairs that do not exist carry reference = inf and count zero)."""
    relative = (reference - distance) / (reference + eps)
    relative = torch.where(torch.isfinite(reference), relative, torch.zeros_like(relative))
    return relative.pow(2).sum(-1).mean()


def regularisation(x: torch.Tensor, target: torch.Tensor, free: torch.Tensor, beta: float) -> torch.Tensor:
    """E_reg: beta * sum m ||h - h*|| + (1 / beta) * sum ||h - h*|| per frame, norms per joint;
    x, target (N,J,D); free (J,) bool marks joints in contact (m = 0 there)."""
    per_joint = torch.sqrt((x - target).pow(2).sum(-1) + EPS)  # (N,J)
    mask = (~free).to(x.dtype)
    return (beta * (per_joint * mask).sum(-1) + per_joint.sum(-1) / beta).mean()
