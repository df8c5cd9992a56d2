"""Rigid changes of the world frame applied to a sequence's body and object parameters.

For a world change ``x' = R x + t``, smplx parameters transform as
``global_orient' = R * global_orient`` and ``transl' = R (transl + J0) - J0 + t``, because
smplx rotates the body about its rest root joint J0 before adding ``transl``.
"""

from __future__ import annotations

import numpy as np
import torch

from pipeline.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle


def _compose(rotation: np.ndarray, axis_angle: np.ndarray) -> np.ndarray:
    r = torch.as_tensor(rotation, dtype=torch.float64)
    m = axis_angle_to_matrix(torch.as_tensor(np.asarray(axis_angle), dtype=torch.float64))
    return matrix_to_axis_angle(r @ m).numpy()


def transform_sequence(frames: dict[str, np.ndarray], rotation: np.ndarray, translation: np.ndarray,
                       pelvis_rest: np.ndarray) -> dict[str, np.ndarray]:
    """Frame arrays after the world change x' = R x + t (R (3,3), t (3,), J0 (3,))."""
    R = np.asarray(rotation, dtype=np.float64)
    t = np.asarray(translation, dtype=np.float64)
    j0 = np.asarray(pelvis_rest, dtype=np.float64)
    out = dict(frames)
    out["body/global_orient"] = _compose(R, frames["body/global_orient"])
    out["body/transl"] = (np.asarray(frames["body/transl"]) + j0) @ R.T - j0 + t
    out["object/rotation"] = _compose(R, frames["object/rotation"])
    out["object/translation"] = np.asarray(frames["object/translation"]) @ R.T + t
    return out


def object_vertices(template: np.ndarray, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Posed object vertices (T,V,3) from the centred template (V,3), axis-angle (T,3), t (T,3)."""
    R = axis_angle_to_matrix(torch.as_tensor(np.asarray(rotation), dtype=torch.float64)).numpy()
    return np.einsum("tij,vj->tvi", R, np.asarray(template, dtype=np.float64)) + np.asarray(translation)[:, None]
