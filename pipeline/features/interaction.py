"""Interaction features from markers and object pose (InterAct's generative representation).

One function, `interaction_features`, used by the markers stage and by the benchmark
data loaders alike (after canonicalising a clip with `pipeline.motion.canonical`).
Velocities are forward differences per frame (m/frame), the last frame repeating the one
before it.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from pipeline.geometry.frames import posed_object_points
from pipeline.geometry.nearest import nearest_points
from pipeline.geometry.rotations import axis_angle_to_matrix, matrix_to_rotation_6d


@dataclass(frozen=True)
class FeatureConfig:
    foot_markers: tuple[int, ...]  # markers whose heights are a feature (right then left foot)
    contact_markers: tuple[int, ...]  # markers for foot-ground contact labels / foot sliding
    contact_height: float = 0.05  # m: a foot marker lower than this may be in contact
    contact_speed: float = 0.2  # m/s: ... and slower than this
    fps: float = 30.0


def forward_velocity(x: torch.Tensor) -> torch.Tensor:
    """(T,...) -> (T,...) per-frame forward difference, last frame padded with the one before."""
    if x.shape[0] < 2:
        return torch.zeros_like(x)
    v = x[1:] - x[:-1]
    return torch.cat([v, v[-1:]], dim=0)


def interaction_features(
    markers: torch.Tensor,
    object_rotation: torch.Tensor,
    object_translation: torch.Tensor,
    sample_points: torch.Tensor,
    cfg: FeatureConfig,
    object_scale: torch.Tensor | None = None,
) -> dict[str, torch.Tensor]:
    """Per-frame features of one clip.

    markers (T,77,3) in a y-up frame with the ground at y = 0; object_rotation (T,3)
    axis-angle, object_translation (T,3) and object_scale (T,) (None: 1) of the centred
    template; sample_points (P,3) on the template. Returns:
    marker_velocity (T,77,3), foot_height (T,F), foot_contact (T,C) bool,
    object_rot6d (T,6), object_rot6d_velocity (T,6), object_translation (T,3),
    object_translation_velocity (T,3), eta_vector (T,78,3) from each of 77 markers plus a
    ground marker (the object's translation at y = 0) to its nearest posed object point,
    eta_distance (T,78), eta_point (T,78,3) that point in the object frame.
    """
    markers = torch.as_tensor(markers)
    dtype = markers.dtype
    rot = axis_angle_to_matrix(torch.as_tensor(object_rotation, dtype=dtype))
    trans = torch.as_tensor(object_translation, dtype=dtype)
    pts = torch.as_tensor(sample_points, dtype=dtype)
    scale = None if object_scale is None else torch.as_tensor(object_scale, dtype=dtype)
    posed = posed_object_points(pts, rot, trans, scale)  # (T,P,3)
    ground = trans * trans.new_tensor([1.0, 0.0, 1.0])
    queries = torch.cat([markers, ground[:, None]], dim=1)  # (T,78,3)
    idx, vectors, distances = nearest_points(queries, posed)
    foot = list(cfg.foot_markers)
    contact = list(cfg.contact_markers)
    velocity = forward_velocity(markers)
    speed = torch.linalg.vector_norm(velocity[:, contact], dim=-1) * cfg.fps
    rot6d = matrix_to_rotation_6d(rot)
    return {
        "marker_velocity": velocity,
        "foot_height": markers[:, foot, 1],
        "foot_contact": (markers[:, contact, 1] < cfg.contact_height) & (speed < cfg.contact_speed),
        "object_rot6d": rot6d,
        "object_rot6d_velocity": forward_velocity(rot6d),
        "object_translation": trans,
        "object_translation_velocity": forward_velocity(trans),
        "eta_vector": vectors,
        "eta_distance": distances,
        "eta_point": pts[idx],
    }
