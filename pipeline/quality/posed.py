"""A clip's contract frame arrays as a posed body-surface sample and a posed object.

The bridge from the data contract (``body/*``, ``object/*`` arrays of one clip, y-up,
metres) to tensors: local joint rotations in smplx order, the posed surface sample of
`pipeline.quality.surface`, and the object's rotation matrices and translations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from pipeline.body.models import FAMILIES
from pipeline.body.skinning import SubsetSkinner, full_pose
from pipeline.geometry.rotations import axis_angle_to_matrix
from pipeline.quality.distances import ObjectSDF
from pipeline.quality.surface import SurfaceSample
from schemas.shards import OBJECT_SCALE

POSE_KEYS = ("body/transl", "body/global_orient", "body/body_pose", "body/left_hand_pose",
             "body/right_hand_pose", "object/rotation", "object/translation")


def pose_frames(frames: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays of ``frames`` that pose a clip: `POSE_KEYS`, and ``object/scale`` where present."""
    return {k: frames[k] for k in (*POSE_KEYS, OBJECT_SCALE) if k in frames or k in POSE_KEYS}


def family_of(layer) -> str:
    """'smplx' or 'smplh' from an smplx layer's joint count."""
    n_joints = int(layer.J_regressor.shape[0])
    for family, (_, _, joints) in FAMILIES.items():
        if joints == n_joints:
            return family
    raise ValueError(f"body layer with {n_joints} joints: expected 55 (SMPL-X) or 52 (SMPL-H)")


def check_frames(frames: dict[str, np.ndarray]) -> int:
    """The clip's frame count T, after checking every pose array is there, finite, with T frames."""
    missing = [k for k in POSE_KEYS if k not in frames]
    if missing:
        raise KeyError(f"clip frames: missing arrays {missing}; expected {POSE_KEYS}")
    n = int(np.shape(frames["body/transl"])[0])
    shapes = {"body/body_pose": (n, 21, 3), "body/left_hand_pose": (n, 15, 3), "body/right_hand_pose": (n, 15, 3)}
    for key in POSE_KEYS:
        want = shapes.get(key, (n, 3))
        if tuple(np.shape(frames[key])) != want:
            raise ValueError(f"clip frames: {key} has shape {tuple(np.shape(frames[key]))}, expected {want}")
        if not np.isfinite(np.asarray(frames[key])).all():
            raise ValueError(f"clip frames: {key} holds NaN or inf values; expected finite poses")
    if OBJECT_SCALE in frames:
        scale = np.asarray(frames[OBJECT_SCALE])
        if scale.shape != (n,) or not (np.isfinite(scale).all() and (scale > 0).all()):
            raise ValueError(f"clip frames: {OBJECT_SCALE} has shape {scale.shape} (min "
                             f"{scale.min() if scale.size else 'none'}); expected ({n},) positive finite scales")
    return n


def frame_tensors(frames: dict[str, np.ndarray], dtype=torch.float32, device="cpu") -> dict[str, torch.Tensor]:
    """The pose arrays of ``frames`` (`pose_frames`) as tensors."""
    check_frames(frames)
    return {k: torch.as_tensor(np.asarray(v), dtype=dtype, device=device) for k, v in pose_frames(frames).items()}


def local_rotations(tensors: dict[str, torch.Tensor], family: str) -> torch.Tensor:
    """Local joint rotations (T,J,3,3) in smplx joint order (SMPL-X eyes and jaw at rest)."""
    return axis_angle_to_matrix(full_pose(tensors, family))


@dataclass(frozen=True)
class PosedClip:
    """vertices (T,K,3) of the surface sample, joints (T,J,3), object R (T,3,3), t (T,3),
    signed_distance (T,K) of the vertices to the object (m, < 0 inside)."""

    vertices: torch.Tensor
    joints: torch.Tensor
    object_rotation: torch.Tensor
    object_translation: torch.Tensor
    signed_distance: torch.Tensor


def pose_clip(frames: dict[str, np.ndarray], betas: np.ndarray, layer, surface: SurfaceSample,
              sdf: ObjectSDF, skinner: SubsetSkinner | None = None) -> PosedClip:
    """The clip posed through `SubsetSkinner` at the surface sample (no gradients)."""
    dtype = layer.v_template.dtype
    t = frame_tensors(frames, dtype=dtype, device=layer.v_template.device)
    skinner = skinner or SubsetSkinner(layer, surface.ids)
    with torch.no_grad():
        verts, joints = skinner(torch.as_tensor(np.asarray(betas), dtype=dtype, device=t["body/transl"].device),
                                full_pose(t, family_of(layer)), t["body/transl"])
        rot = axis_angle_to_matrix(t["object/rotation"])
        scale = t.get(OBJECT_SCALE)
        sd = sdf(verts.to(sdf.values.dtype), rot.to(sdf.values.dtype), t["object/translation"].to(sdf.values.dtype),
                 scale=None if scale is None else scale.to(sdf.values.dtype))
    return PosedClip(verts, joints, rot, t["object/translation"], sd)
