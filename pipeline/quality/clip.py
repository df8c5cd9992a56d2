"""`clip_quality`: the quality figures of one clip, as Parquet columns and DVC metrics want them."""

from __future__ import annotations

import numpy as np
import torch

from pipeline.body.marker_sets import MarkerSet
from pipeline.body.skinning import SubsetSkinner, full_pose
from pipeline.quality.distances import ObjectSDF
from pipeline.quality.metrics import (
    CONTACT_THRESHOLD,
    contact_ratio,
    foot_sliding,
    hand_object_gap,
    jitter,
    penetration_depth,
    rotation_jitter,
)
from pipeline.quality.posed import family_of, frame_tensors, pose_clip
from pipeline.quality.self_contact import self_penetration, torso_radius
from pipeline.quality.surface import SurfaceSample, quality_surface

BODY_JOINTS = 22  # the joints shared by SMPL-H and SMPL-X: jitter is measured on these
HAND_RELEASE = 0.10  # m: a hand farther than this from the object is not in contact (c_i = 0)


def hand_contact_frames(signed_distance: torch.Tensor, surface: SurfaceSample,
                        release: float = HAND_RELEASE) -> torch.Tensor:
    """(T,2) bool: frames where the left / right hand comes within ``release`` of the object
    (the frames the paper's contact indicator c_i is non-zero on)."""
    sides = [torch.as_tensor(surface.left_hand), torch.as_tensor(surface.right_hand)]
    return torch.stack([signed_distance[:, m].amin(dim=1) <= release for m in sides], dim=1)


def clip_quality(frames: dict[str, np.ndarray], betas: np.ndarray, layer, object_assets: dict,
                 markers: MarkerSet | None = None, fps: float = 30.0,
                 contact_threshold: float = CONTACT_THRESHOLD, hand_contact: np.ndarray | None = None,
                 surface: SurfaceSample | None = None) -> dict[str, float]:
    """Quality figures of one clip (contract frame arrays, betas (B,), its smplx layer, the
    object's assets with the SDF grid).

    penetration_m, contact_ratio (vertex fraction within ``contact_threshold``),
    hand_object_gap_m (mean over both hands' contact frames; ``hand_contact`` (T,2) bool
    overrides the frames, default: where the hand is within 0.10 m), hand_contact_frames,
    jitter_joints (22 body joints, m/s^2), jitter_object (translation, m/s^2),
    jitter_object_rotation (rad/s^2),
    foot_sliding_m (on the marker set's ``foot_contact`` markers when ``markers`` is given,
    else on the surface sample's foot vertices), self_penetration_m (forearms and hands in
    the torso capsule, `pipeline.quality.self_contact`), and with ``markers`` jitter_markers.
    The figures are taken on `quality_surface` (every hand vertex, a fixed body sample), so
    that figures of raw, corrected and augmented clips compare like with like; ``surface``
    is for tests that compare it with another sample.
    """
    surface = surface or quality_surface(layer)
    sdf = ObjectSDF(object_assets, device=layer.v_template.device)
    posed = pose_clip(frames, betas, layer, surface, sdf)
    sd = posed.signed_distance
    weights = torch.as_tensor(surface.weights)
    contact = (torch.as_tensor(np.asarray(hand_contact, dtype=bool)) if hand_contact is not None
               else hand_contact_frames(sd, surface))
    gaps = []
    for side, mask in enumerate((surface.left_hand, surface.right_hand)):
        if bool(contact[:, side].any()):
            gaps.append((hand_object_gap(sd[:, torch.as_tensor(mask)], contact[:, side]), int(contact[:, side].sum())))
    n_contact = sum(n for _, n in gaps)
    figures = {
        "penetration_m": penetration_depth(sd),
        "contact_ratio": contact_ratio(sd, weights, contact_threshold),
        "hand_object_gap_m": sum(g * n for g, n in gaps) / n_contact if n_contact else float("nan"),
        "hand_contact_frames": float(n_contact),
        "jitter_joints": jitter(posed.joints[:, :BODY_JOINTS], fps),
        "jitter_object": jitter(posed.object_translation[:, None], fps),
        "jitter_object_rotation": rotation_jitter(posed.object_rotation, fps),
        "self_penetration_m": self_penetration(posed.vertices, posed.joints, surface,
                                               torso_radius(posed.vertices, posed.joints, surface)),
    }
    if markers is not None:
        marker_points = marker_positions(frames, betas, layer, markers.ids)
        figures["jitter_markers"] = jitter(marker_points, fps)
        figures["foot_sliding_m"] = foot_sliding(marker_points[:, markers.roles["foot_contact"]])
    else:
        figures["foot_sliding_m"] = foot_sliding(posed.vertices[:, torch.as_tensor(surface.feet)])
    return figures


def marker_positions(frames: dict[str, np.ndarray], betas: np.ndarray, layer, marker_ids: np.ndarray) -> torch.Tensor:
    """Marker positions (T,M,3) of a clip for vertex ids (M,)."""
    dtype = layer.v_template.dtype
    t = frame_tensors(frames, dtype=dtype, device=layer.v_template.device)
    with torch.no_grad():
        verts, _ = SubsetSkinner(layer, marker_ids)(
            torch.as_tensor(np.asarray(betas), dtype=dtype), full_pose(t, family_of(layer)), t["body/transl"])
    return verts
