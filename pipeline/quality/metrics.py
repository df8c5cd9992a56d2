"""Per-clip quality figures of a human-object interaction, as pure functions of arrays.

Penetration and contact ratio follow the paper (Table 2): penetration is, per frame, the
largest penetration depth (the maximum of the negative signed distances of the human
vertices to the object surface), averaged over the clip; contact ratio is the fraction of
human vertices within a distance threshold of the object, averaged over the clip. Jitter
is the mean acceleration magnitude (of points, or the angular acceleration of a rotation
track); foot sliding is the OMOMO / InterAct FS figure; the
hand-object gap is how far the hand stays off the object where it should touch.
Distances are in metres, times in frames unless an ``fps`` is given.
"""

from __future__ import annotations

import torch

from pipeline.geometry.rotations import matrix_to_axis_angle

CONTACT_THRESHOLD = 0.02  # m: BEHAVE's contact threshold, the paper's epsilon
FOOT_HEIGHT = 0.04  # m: FS counts foot points lower than this above the floor


def penetration_depth(signed_distance: torch.Tensor) -> float:
    """Mean over frames of the largest penetration depth (m); signed_distance (T,K), < 0 inside."""
    depth = (-signed_distance).clamp_min(0.0).amax(dim=1)
    return float(depth.mean())


def contact_ratio(signed_distance: torch.Tensor, weights: torch.Tensor | None = None,
                  threshold: float = CONTACT_THRESHOLD) -> float:
    """Mean over frames of the fraction of vertices closer than ``threshold`` to the object
    (inside counts as closer); signed_distance (T,K), weights (K,) vertices each stands for."""
    near = (signed_distance < threshold).to(signed_distance.dtype)
    if weights is None:
        return float(near.mean())
    w = weights.to(near)
    return float((near @ w / w.sum()).mean())


def hand_object_gap(signed_distance: torch.Tensor, contact: torch.Tensor) -> float:
    """Mean over contact frames of the hand's distance off the object (m), 0 when it touches
    or penetrates; signed_distance (T,K) of one hand's vertices, contact (T,) bool. NaN when
    there is no contact frame."""
    if not bool(contact.any()):
        return float("nan")
    gap = signed_distance.amin(dim=1).clamp_min(0.0)
    return float(gap[contact].mean())


def jitter(positions: torch.Tensor, fps: float) -> float:
    """Mean acceleration magnitude (m/s^2) of points (T,K,3) sampled at ``fps``; 0 below 3 frames."""
    if positions.shape[0] < 3:
        return 0.0
    accel = positions[2:] - 2.0 * positions[1:-1] + positions[:-2]
    return float(torch.linalg.vector_norm(accel, dim=-1).mean() * fps**2)


def rotation_jitter(rotations: torch.Tensor, fps: float) -> float:
    """Mean angular acceleration magnitude (rad/s^2) of rotations (T,3,3) sampled at ``fps``;
    0 below 3 frames. The angular velocity between frames i and i+1 is the axis-angle of
    R_{i+1} R_i^T (world frame) times ``fps``; its frame-to-frame change times ``fps`` is the
    acceleration."""
    if rotations.shape[0] < 3:
        return 0.0
    step = matrix_to_axis_angle(rotations[1:] @ rotations[:-1].transpose(-1, -2))  # (T-1,3) rad per frame
    return float(torch.linalg.vector_norm(step[1:] - step[:-1], dim=-1).mean() * fps**2)


def foot_sliding(foot_points: torch.Tensor, height: float = FOOT_HEIGHT, up: int = 1) -> float:
    """FS of foot points (T,F,3) (m per frame and point): the horizontal displacement from frame
    t to t+1 of each point lower than ``height`` above the floor at t, weighted by
    ``2 - 2^(h/height)``, summed and divided by frames x points. The floor is the lowest
    foot height of the clip."""
    n_frames, n_points = foot_points.shape[:2]
    if n_frames < 2:
        return 0.0
    h = foot_points[..., up] - foot_points[..., up].min()
    horizontal = [a for a in range(3) if a != up]
    step = torch.linalg.vector_norm(foot_points[1:, :, horizontal] - foot_points[:-1, :, horizontal], dim=-1)
    low = h[:-1] < height
    weight = 2.0 - torch.pow(2.0, h[:-1] / height)
    return float((step * weight * low).sum() / (n_frames * n_points))


def contact_indicator(distance: torch.Tensor, touch: float = 0.02, release: float = 0.10) -> torch.Tensor:
    """The paper's contact indicator c_i (T,) of per-frame distances (T,): 1 at or below
    ``touch``, 0 above ``release``, the linear ramp between (-12.5 d + 1.25 for the
    published 0.02 / 0.10 m)."""
    ramp = (release - distance) / (release - touch)
    return ramp.clamp(0.0, 1.0)
